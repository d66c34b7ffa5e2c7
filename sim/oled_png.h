// SPDX-License-Identifier: Apache-2.0
//
// The robot's OLED as a picture: the simulator saves the last frame the control stack presented
// (hal_sim_wire.h: the exchange's fb, SSD1306 layout of hal_display.h) as a PNG, so a scenario or
// a person can look at what the diver would have seen.  Same look and size as the fake HAL's
// hal_fake_display_save_png: kOledPngScale x the display (512 x 256), lit pixels white, dark ones
// black, each display pixel an exact square.
#ifndef DB_SIM_OLED_PNG_H
#define DB_SIM_OLED_PNG_H

#include <cstdint>
#include <string>

namespace db::sim {

constexpr int kOledPngScale = 4;

// Save fb (HAL_DISPLAY_FB_BYTES bytes) as a PNG at path; false with err = "path: why" when it
// cannot be written.  Not for the lockstep's hot path: it encodes and writes a file.
bool oled_save_png(const uint8_t *fb, const std::string &path, std::string &err);

} // namespace db::sim
#endif
