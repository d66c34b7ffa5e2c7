// SPDX-License-Identifier: Apache-2.0
#include "ssd1306_emu.h"

#include <cerrno>
#include <chrono>
#include <thread>
#include <cstring>

#include "../hal/linux/display_ssd1306.h"

namespace db::sim {

namespace {
// Argument bytes of each multi-byte command (SSD1306 datasheet, command table).
int args_of(uint8_t c)
{
	switch (c) {
	case 0x81: case 0x20: case 0xA8: case 0xD3: case 0xD5: case 0xD9: case 0xDA: case 0xDB: case 0x8D:
		return 1;
	case 0x21: case 0x22:
		return 2;
	case 0x26: case 0x27:
		return 6;
	case 0x29: case 0x2A:
		return 5;
	case 0xA3:
		return 2;
	default:
		return 0;
	}
}

bool single(uint8_t c)
{
	return c <= 0x1F || (c >= 0x40 && c <= 0x7F) || (c >= 0xB0 && c <= 0xB7) || c == 0xAE || c == 0xAF ||
	       c == 0xA0 || c == 0xA1 || c == 0xA4 || c == 0xA5 || c == 0xA6 || c == 0xA7 || c == 0xC0 ||
	       c == 0xC8 || c == 0x2E || c == 0x2F || c == 0xE3;
}
} // namespace

Ssd1306Emulator::Ssd1306Emulator()
{
	static const i2c_bus_ops ops = {op_command, op_read_block, op_write_block};
	bus_.ops = &ops;
	bus_.priv = this;
	bus_.fd = -1;
}

void Ssd1306Emulator::set_nack(bool on)
{
	std::lock_guard<std::mutex> l(mu_);
	nack_ = on;
}

void Ssd1306Emulator::set_delay_us(unsigned us)
{
	std::lock_guard<std::mutex> l(mu_);
	delay_us_ = us;
}

bool Ssd1306Emulator::on() const
{
	std::lock_guard<std::mutex> l(mu_);
	return display_on_ && pump_;
}

void Ssd1306Emulator::ram(uint8_t out[HAL_DISPLAY_FB_BYTES]) const
{
	std::lock_guard<std::mutex> l(mu_);
	std::memcpy(out, ram_, HAL_DISPLAY_FB_BYTES);
}

uint64_t Ssd1306Emulator::data_bytes() const
{
	std::lock_guard<std::mutex> l(mu_);
	return data_bytes_;
}

uint64_t Ssd1306Emulator::unknown_commands() const
{
	std::lock_guard<std::mutex> l(mu_);
	return unknown_;
}

void Ssd1306Emulator::command_byte(uint8_t c)
{
	if (args_left_) {
		args_[nargs_++] = c;
		if (--args_left_)
			return;
		switch (cmd_) {
		case 0x20: mode_ = args_[0] & 3; break;
		case 0x21:
			col_lo_ = args_[0] & 127;
			col_hi_ = args_[1] & 127;
			col_ = col_lo_;
			break;
		case 0x22:
			page_lo_ = args_[0] & 7;
			page_hi_ = args_[1] & 7;
			page_ = page_lo_;
			break;
		case 0x8D: pump_ = (args_[0] & 0x04) != 0; break;
		default: break; // contrast, timing, geometry: accepted, not modelled
		}
		return;
	}
	int n = args_of(c);
	if (n) {
		cmd_ = c;
		args_left_ = n;
		nargs_ = 0;
		return;
	}
	if (!single(c)) {
		unknown_++;
		return;
	}
	if (c == 0xAE || c == 0xAF)
		display_on_ = c == 0xAF;
	else if (c <= 0x0F)
		col_ = (col_ & 0xF0) | c; // page mode: lower column nibble
	else if (c <= 0x1F)
		col_ = (col_ & 0x0F) | ((c & 0x0F) << 4);
	else if (c >= 0xB0 && c <= 0xB7)
		page_ = c & 7;
}

void Ssd1306Emulator::data_byte(uint8_t v)
{
	ram_[page_ * HAL_DISPLAY_WIDTH + (col_ & 127)] = v;
	data_bytes_++;
	if (mode_ == 0) { // horizontal: along the window's columns, then the next page, wrapping
		if (++col_ > col_hi_) {
			col_ = col_lo_;
			if (++page_ > page_hi_)
				page_ = page_lo_;
		}
	} else if (mode_ == 1) { // vertical
		if (++page_ > page_hi_) {
			page_ = page_lo_;
			if (++col_ > col_hi_)
				col_ = col_lo_;
		}
	} else if (col_ < 127) { // page mode: stays on the page
		col_++;
	}
}

int Ssd1306Emulator::op_command(i2c_bus *b, uint8_t addr, uint8_t)
{
	auto *e = static_cast<Ssd1306Emulator *>(b->priv);
	std::lock_guard<std::mutex> l(e->mu_);
	return e->nack_ || addr != SSD1306_ADDR ? -EIO : 0; // a lone control byte: nothing to do
}

int Ssd1306Emulator::op_read_block(i2c_bus *, uint8_t, uint8_t, uint8_t *, size_t)
{
	return -EIO; // write-only over I2C
}

int Ssd1306Emulator::op_write_block(i2c_bus *b, uint8_t addr, uint8_t control, const uint8_t *data, size_t n)
{
	auto *e = static_cast<Ssd1306Emulator *>(b->priv);
	unsigned delay;
	{
		std::lock_guard<std::mutex> l(e->mu_);
		delay = e->delay_us_;
	}
	if (delay)
		std::this_thread::sleep_for(std::chrono::microseconds(delay));
	std::lock_guard<std::mutex> l(e->mu_);
	if (e->nack_ || addr != SSD1306_ADDR)
		return -EIO;
	bool is_data = control & 0x40;
	for (size_t i = 0; i < n; i++) {
		if (is_data)
			e->data_byte(data[i]);
		else
			e->command_byte(data[i]);
	}
	return 0;
}

} // namespace db::sim
