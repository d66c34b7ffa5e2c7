// SPDX-License-Identifier: Apache-2.0
//
// An emulated MS5837-30BA pressure sensor behind the I2C bus interface the depth driver uses
// (hal/linux/i2c_bus.h): reset, PROM words with a valid CRC-4 (the datasheet's example
// calibration), D1/D2 conversions that take the datasheet's time at each oversampling ratio (an
// ADC read before one completes returns 0, as the chip does), and ADC values that the datasheet's
// compensation turns back into the pressure and temperature it was given.  Faults for tests and
// HIL: no acknowledge (bus error), a corrupted PROM word, ADC reads of 0.
// Thread-safe: the driver's worker calls the bus while a test or the simulator sets the values.
#ifndef SIM_MS5837_EMU_H
#define SIM_MS5837_EMU_H

#include <chrono>
#include <cstdint>
#include <mutex>

#include "../hal/linux/i2c_bus.h"

namespace db::sim {

class Ms5837Emulator {
public:
	Ms5837Emulator();
	i2c_bus *bus() { return &bus_; }

	void set(double pressure_pa, double temperature_c);
	void set_nack(bool on);          // every transaction fails with -EIO
	void corrupt_prom(bool on);      // PROM word 3 read with a bit flipped
	void set_zero_adc(bool on);      // ADC reads return 0
	uint64_t conversions() const;    // D1 + D2 conversions started

private:
	static int op_command(i2c_bus *b, uint8_t addr, uint8_t cmd);
	static int op_read_block(i2c_bus *b, uint8_t addr, uint8_t cmd, uint8_t *data, size_t n);
	static int op_write_block(i2c_bus *b, uint8_t addr, uint8_t cmd, const uint8_t *data, size_t n);
	void raw_values(uint32_t *d1, uint32_t *d2) const;

	i2c_bus bus_{};
	mutable std::mutex mu_;
	uint16_t prom_[7];
	double pressure_pa_ = 101325, temperature_c_ = 20;
	bool nack_ = false, corrupt_ = false, zero_ = false;
	uint8_t pending_ = 0; // the conversion command in progress (0: none)
	unsigned conv_us_ = 0;
	std::chrono::steady_clock::time_point conv_start_;
	uint64_t conversions_ = 0;
};

} // namespace db::sim

#endif
