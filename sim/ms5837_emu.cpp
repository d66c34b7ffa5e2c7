// SPDX-License-Identifier: Apache-2.0
#include "ms5837_emu.h"

#include <cerrno>

#include "../hal/linux/depth_ms5837.h"

namespace db::sim {

namespace {
// The datasheet's example calibration (MS5837-30BA, C1..C6); word 0 carries the CRC-4.
constexpr uint16_t kCoefficients[7] = {0x0000, 34982, 36352, 20328, 22354, 26646, 26146};

// The largest v in [1, 2^24) whose value f(v) stays at or below target (f increasing).
template <typename F> uint32_t invert(F f, double target)
{
	uint32_t lo = 1, hi = (1u << 24) - 1;
	while (lo < hi) {
		uint32_t mid = lo + (hi - lo + 1) / 2;
		if (f(mid) <= target)
			lo = mid;
		else
			hi = mid - 1;
	}
	return lo;
}
} // namespace

Ms5837Emulator::Ms5837Emulator()
{
	static const i2c_bus_ops ops = {op_command, op_read_block, op_write_block};
	bus_.ops = &ops;
	bus_.priv = this;
	bus_.fd = -1;
	for (int i = 0; i < 7; i++)
		prom_[i] = kCoefficients[i];
	prom_[0] = (uint16_t)(prom_[0] | ms5837_crc4(prom_) << 12);
}

void Ms5837Emulator::set(double pressure_pa, double temperature_c)
{
	std::lock_guard<std::mutex> l(mu_);
	pressure_pa_ = pressure_pa;
	temperature_c_ = temperature_c;
}

void Ms5837Emulator::set_nack(bool on)
{
	std::lock_guard<std::mutex> l(mu_);
	nack_ = on;
}

void Ms5837Emulator::corrupt_prom(bool on)
{
	std::lock_guard<std::mutex> l(mu_);
	corrupt_ = on;
}

void Ms5837Emulator::set_zero_adc(bool on)
{
	std::lock_guard<std::mutex> l(mu_);
	zero_ = on;
}

uint64_t Ms5837Emulator::conversions() const
{
	std::lock_guard<std::mutex> l(mu_);
	return conversions_;
}

// D2 for the temperature, then D1 for the pressure at that D2, through the driver's own
// compensation (tested against the datasheet's worked example in test/unit/depth_ms5837_test.cpp).
void Ms5837Emulator::raw_values(uint32_t *d1, uint32_t *d2) const
{
	*d2 = invert(
		[this](uint32_t v) {
			double p, t;
			return ms5837_compute(prom_, 4000000, v, &p, &t) ? t : -1e9;
		},
		temperature_c_);
	const uint32_t dd2 = *d2;
	*d1 = invert(
		[this, dd2](uint32_t v) {
			double p, t;
			return ms5837_compute(prom_, v, dd2, &p, &t) ? p : -1e9;
		},
		pressure_pa_);
}

int Ms5837Emulator::op_command(i2c_bus *b, uint8_t addr, uint8_t cmd)
{
	auto *e = static_cast<Ms5837Emulator *>(b->priv);
	std::lock_guard<std::mutex> l(e->mu_);
	if (e->nack_ || addr != MS5837_ADDR)
		return -EIO;
	if (cmd == MS5837_CMD_RESET) {
		e->pending_ = 0;
		return 0;
	}
	bool d1 = cmd >= MS5837_CMD_D1 && cmd <= MS5837_CMD_D1 + 10 && !(cmd & 1);
	bool d2 = cmd >= MS5837_CMD_D2 && cmd <= MS5837_CMD_D2 + 10 && !(cmd & 1);
	if (!d1 && !d2)
		return -EIO; // the chip does not acknowledge an unknown command
	int k = (cmd & 0x0f) / 2;
	e->pending_ = cmd;
	e->conv_us_ = ms5837_conversion_us(256 << k);
	e->conv_start_ = std::chrono::steady_clock::now();
	e->conversions_++;
	return 0;
}

int Ms5837Emulator::op_read_block(i2c_bus *b, uint8_t addr, uint8_t cmd, uint8_t *data, size_t n)
{
	auto *e = static_cast<Ms5837Emulator *>(b->priv);
	std::lock_guard<std::mutex> l(e->mu_);
	if (e->nack_ || addr != MS5837_ADDR)
		return -EIO;
	if (cmd >= MS5837_CMD_PROM && cmd <= MS5837_CMD_PROM + 12 && !(cmd & 1) && n == 2) {
		int i = (cmd - MS5837_CMD_PROM) / 2;
		uint16_t w = e->prom_[i];
		if (e->corrupt_ && i == 3)
			w ^= 0x0100;
		data[0] = (uint8_t)(w >> 8);
		data[1] = (uint8_t)w;
		return 0;
	}
	if (cmd == MS5837_CMD_ADC_READ && n == 3) {
		uint32_t v = 0;
		auto done = e->conv_start_ + std::chrono::microseconds(e->conv_us_);
		if (e->pending_ && !e->zero_ && std::chrono::steady_clock::now() >= done) {
			uint32_t d1, d2;
			e->raw_values(&d1, &d2);
			v = e->pending_ < MS5837_CMD_D2 ? d1 : d2;
		}
		e->pending_ = 0; // a read ends the conversion, finished or not (the chip then reads 0)
		data[0] = (uint8_t)(v >> 16);
		data[1] = (uint8_t)(v >> 8);
		data[2] = (uint8_t)v;
		return 0;
	}
	return -EIO;
}

int Ms5837Emulator::op_write_block(i2c_bus *, uint8_t, uint8_t, const uint8_t *, size_t)
{
	return -EIO; // the MS5837 takes no data bytes
}

} // namespace db::sim
