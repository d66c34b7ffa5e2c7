/* SPDX-License-Identifier: Apache-2.0 */
#include "i2c_sock.h"

#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/un.h>
#include <unistd.h>

/* One transaction at a time in this process: the replies of two drivers on one socket must not
 * cross (the MS5837 and the SSD1306 share the robot's bus too). */
static pthread_mutex_t sock_mu = PTHREAD_MUTEX_INITIALIZER;

static int transact(struct i2c_bus *bus, const struct i2c_sock_request *rq, struct i2c_sock_reply *rp)
{
	pthread_mutex_lock(&sock_mu);
	int rc = 0;
	ssize_t w = send(bus->fd, rq, sizeof *rq, MSG_NOSIGNAL);
	if (w != (ssize_t)sizeof *rq) {
		rc = w < 0 ? -errno : -EIO;
	} else {
		ssize_t r = recv(bus->fd, rp, sizeof *rp, 0);
		if (r < 0)
			rc = errno == EAGAIN || errno == EWOULDBLOCK ? -ETIMEDOUT : -errno;
		else if (r != (ssize_t)sizeof *rp || rp->n > I2C_BUS_BLOCK_MAX)
			rc = -EIO; /* the host went away (0) or sent nonsense */
		else
			rc = rp->rc;
	}
	pthread_mutex_unlock(&sock_mu);
	return rc;
}

static int sock_command(struct i2c_bus *bus, uint8_t addr, uint8_t cmd)
{
	struct i2c_sock_request rq = {.op = I2C_SOCK_COMMAND, .addr = addr, .cmd = cmd};
	struct i2c_sock_reply rp;
	return transact(bus, &rq, &rp);
}

static int sock_read_block(struct i2c_bus *bus, uint8_t addr, uint8_t cmd, uint8_t *data, size_t n)
{
	if (n < 1 || n > I2C_BUS_BLOCK_MAX)
		return -EINVAL;
	struct i2c_sock_request rq = {.op = I2C_SOCK_READ_BLOCK, .addr = addr, .cmd = cmd, .n = (uint8_t)n};
	struct i2c_sock_reply rp;
	int rc = transact(bus, &rq, &rp);
	if (rc)
		return rc;
	if (rp.n != n)
		return -EIO;
	memcpy(data, rp.data, n);
	return 0;
}

static int sock_write_block(struct i2c_bus *bus, uint8_t addr, uint8_t cmd, const uint8_t *data, size_t n)
{
	if (n > I2C_BUS_BLOCK_MAX)
		return -EINVAL;
	struct i2c_sock_request rq = {.op = I2C_SOCK_WRITE_BLOCK, .addr = addr, .cmd = cmd, .n = (uint8_t)n};
	if (n)
		memcpy(rq.data, data, n);
	struct i2c_sock_reply rp;
	return transact(bus, &rq, &rp);
}

static const struct i2c_bus_ops i2c_sock_ops = {
	.command = sock_command,
	.read_block = sock_read_block,
	.write_block = sock_write_block,
};

int i2c_sock_open(struct i2c_bus *bus, const char *path, char *err)
{
	bus->ops = &i2c_sock_ops;
	bus->priv = NULL;
	bus->fd = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
	if (bus->fd < 0) {
		int e = errno;
		snprintf(err, 256, "i2c-sock: socket: %s", strerror(e));
		return -e;
	}
	struct sockaddr_un a = {.sun_family = AF_UNIX};
	if (strlen(path) >= sizeof a.sun_path) {
		snprintf(err, 256, "i2c-sock: path too long: %s", path);
		i2c_sock_close(bus);
		return -ENAMETOOLONG;
	}
	strcpy(a.sun_path, path);
	if (connect(bus->fd, (struct sockaddr *)&a, sizeof a)) {
		int e = errno;
		snprintf(err, 256, "i2c-sock: cannot connect to %s: %s (is the simulator's I2C host running?)", path,
			 strerror(e));
		i2c_sock_close(bus);
		return -e;
	}
	struct timeval tv = {.tv_sec = 0, .tv_usec = I2C_SOCK_TIMEOUT_MS * 1000};
	setsockopt(bus->fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
	setsockopt(bus->fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
	return 0;
}

void i2c_sock_close(struct i2c_bus *bus)
{
	if (bus->fd >= 0)
		close(bus->fd);
	bus->fd = -1;
}
