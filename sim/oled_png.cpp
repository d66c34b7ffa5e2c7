// SPDX-License-Identifier: Apache-2.0
#include "oled_png.h"

#include <exception>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "hal_display.h"

namespace db::sim {

bool oled_save_png(const uint8_t *fb, const std::string &path, std::string &err)
{
	cv::Mat1b px(HAL_DISPLAY_HEIGHT, HAL_DISPLAY_WIDTH);
	for (int y = 0; y < HAL_DISPLAY_HEIGHT; y++)
		for (int x = 0; x < HAL_DISPLAY_WIDTH; x++)
			px(y, x) = hal_fb_get(fb, x, y) ? 255 : 0;
	cv::Mat1b big;
	// Nearest neighbour: each display pixel an exact square.
	cv::resize(px, big, cv::Size(), kOledPngScale, kOledPngScale, cv::INTER_NEAREST);
	try {
		if (!cv::imwrite(path, big)) {
			err = path + ": cannot write the OLED image";
			return false;
		}
	} catch (const std::exception &e) { // cv::Exception: e.g. no PNG encoder for the name
		err = path + ": " + e.what();
		return false;
	}
	return true;
}

} // namespace db::sim
