// SPDX-License-Identifier: Apache-2.0
//
// The simulator's side of hal/linux/i2c_sock.h: a UNIX SOCK_SEQPACKET socket on which each
// request is one I2C transaction, handed to the chip emulator at that address (sim/ms5837_emu.h,
// sim/ssd1306_emu.h: anything with i2c_bus ops).  No chip at an address is a NACK (-EIO), as on a
// real bus.  Serves every client from its own thread until destroyed.
#ifndef SIM_I2C_HOST_H
#define SIM_I2C_HOST_H

#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "../hal/linux/i2c_bus.h"

namespace db::sim {

class I2cHost {
public:
	I2cHost() = default;
	~I2cHost();
	I2cHost(const I2cHost &) = delete;
	I2cHost &operator=(const I2cHost &) = delete;

	// The chip answering at addr (7-bit); the caller keeps it alive while the host runs.
	void attach(uint8_t addr, i2c_bus *chip);
	// Listen at path (an old socket file there is replaced) and serve.  False with err.
	bool start(const std::string &path, std::string &err);
	void stop();

	uint64_t transactions() const { return transactions_; }
	uint64_t bad_requests() const { return bad_; }

private:
	void serve();

	std::string path_;
	int listen_fd_ = -1, wake_[2] = {-1, -1};
	std::map<uint8_t, i2c_bus *> chips_;
	std::thread thread_;
	std::atomic<uint64_t> transactions_{0}, bad_{0};
};

} // namespace db::sim

#endif
