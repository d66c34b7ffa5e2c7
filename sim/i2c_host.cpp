// SPDX-License-Identifier: Apache-2.0
#include "i2c_host.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "../hal/linux/i2c_sock.h"

namespace db::sim {

I2cHost::~I2cHost()
{
	stop();
}

void I2cHost::attach(uint8_t addr, i2c_bus *chip)
{
	chips_[addr] = chip;
}

bool I2cHost::start(const std::string &path, std::string &err)
{
	sockaddr_un a{};
	a.sun_family = AF_UNIX;
	if (path.size() >= sizeof a.sun_path) {
		err = "i2c host: socket path too long: " + path;
		return false;
	}
	std::strcpy(a.sun_path, path.c_str());
	listen_fd_ = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
	if (listen_fd_ < 0 || pipe(wake_)) {
		err = std::string("i2c host: ") + std::strerror(errno);
		return false;
	}
	unlink(path.c_str());
	if (bind(listen_fd_, (sockaddr *)&a, sizeof a) || listen(listen_fd_, 8)) {
		err = "i2c host: cannot listen on " + path + ": " + std::strerror(errno);
		return false;
	}
	path_ = path;
	thread_ = std::thread([this] { serve(); });
	return true;
}

void I2cHost::stop()
{
	if (thread_.joinable()) {
		char b = 1;
		(void)!write(wake_[1], &b, 1);
		thread_.join();
	}
	for (int *fd : {&listen_fd_, &wake_[0], &wake_[1]})
		if (*fd >= 0) {
			close(*fd);
			*fd = -1;
		}
	if (!path_.empty())
		unlink(path_.c_str());
	path_.clear();
}

void I2cHost::serve()
{
	std::vector<int> clients;
	for (;;) {
		std::vector<pollfd> p = {{wake_[0], POLLIN, 0}, {listen_fd_, POLLIN, 0}};
		for (int c : clients)
			p.push_back({c, POLLIN, 0});
		if (poll(p.data(), p.size(), -1) < 0) {
			if (errno == EINTR)
				continue;
			break;
		}
		if (p[0].revents)
			break;
		if (p[1].revents & POLLIN) {
			int c = accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
			if (c >= 0)
				clients.push_back(c);
		}
		for (size_t k = 2; k < p.size(); k++) {
			int c = p[k].fd;
			if (!p[k].revents)
				continue;
			i2c_sock_request rq;
			ssize_t r = recv(c, &rq, sizeof rq, 0);
			if (r <= 0) {
				close(c);
				clients.erase(std::find(clients.begin(), clients.end(), c));
				continue;
			}
			i2c_sock_reply rp{};
			auto chip = chips_.find(rq.addr);
			if (r != (ssize_t)sizeof rq || rq.n > I2C_BUS_BLOCK_MAX) {
				bad_++;
				rp.rc = -EINVAL;
			} else if (chip == chips_.end()) {
				rp.rc = -EIO; // nobody acknowledges this address
			} else if (rq.op == I2C_SOCK_COMMAND) {
				rp.rc = (int16_t)i2c_bus_command(chip->second, rq.addr, rq.cmd);
			} else if (rq.op == I2C_SOCK_READ_BLOCK) {
				rp.rc = (int16_t)i2c_bus_read_block(chip->second, rq.addr, rq.cmd, rp.data, rq.n);
				rp.n = rp.rc == 0 ? rq.n : 0;
			} else if (rq.op == I2C_SOCK_WRITE_BLOCK) {
				rp.rc = (int16_t)i2c_bus_write_block(chip->second, rq.addr, rq.cmd, rq.data, rq.n);
			} else {
				bad_++;
				rp.rc = -EINVAL;
			}
			transactions_++;
			(void)send(c, &rp, sizeof rp, MSG_NOSIGNAL);
		}
	}
	for (int c : clients)
		close(c);
}

} // namespace db::sim
