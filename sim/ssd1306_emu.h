// SPDX-License-Identifier: Apache-2.0
//
// An emulated SSD1306 128x64 OLED controller behind the I2C bus interface the display driver uses
// (hal/linux/i2c_bus.h): the command stream (with each command's argument bytes, across writes),
// horizontal and page addressing with the column/page window, display data into its 1 KB GDDRAM,
// display on/off and the charge pump.  What it shows is ram() when on() (the simulator can save it
// with sim/oled_png.h).  Fault for tests and HIL: no acknowledge.  Thread-safe.
#ifndef SIM_SSD1306_EMU_H
#define SIM_SSD1306_EMU_H

#include <cstdint>
#include <mutex>

#include "../hal/linux/i2c_bus.h"
#include "hal_display.h"

namespace db::sim {

class Ssd1306Emulator {
public:
	Ssd1306Emulator();
	i2c_bus *bus() { return &bus_; }

	void set_nack(bool on);
	void set_delay_us(unsigned us);        // each transaction takes this long (the wire's time)
	bool on() const;                       // display on and the charge pump enabled
	void ram(uint8_t out[HAL_DISPLAY_FB_BYTES]) const;
	uint64_t data_bytes() const;           // display data written so far
	uint64_t unknown_commands() const;

private:
	static int op_command(i2c_bus *b, uint8_t addr, uint8_t cmd);
	static int op_read_block(i2c_bus *b, uint8_t addr, uint8_t cmd, uint8_t *data, size_t n);
	static int op_write_block(i2c_bus *b, uint8_t addr, uint8_t cmd, const uint8_t *data, size_t n);
	void command_byte(uint8_t c);
	void data_byte(uint8_t v);

	i2c_bus bus_{};
	mutable std::mutex mu_;
	bool nack_ = false;
	unsigned delay_us_ = 0;
	uint8_t ram_[HAL_DISPLAY_FB_BYTES] = {};
	bool display_on_ = false, pump_ = false;
	int mode_ = 2; // 0 horizontal, 1 vertical, 2 page (the reset default)
	int col_ = 0, page_ = 0;
	int col_lo_ = 0, col_hi_ = 127, page_lo_ = 0, page_hi_ = 7;
	uint8_t cmd_ = 0;   // the command whose arguments are being read
	int args_left_ = 0;
	uint8_t args_[6] = {};
	int nargs_ = 0;
	uint64_t data_bytes_ = 0, unknown_ = 0;
};

} // namespace db::sim

#endif
