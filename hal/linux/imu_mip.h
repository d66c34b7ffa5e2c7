/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The IMU over a serial line: a MicroStrain 3DM-GX5 class AHRS speaking MIP (common/include/
 * db_mip.h).  imu_mip_open() configures it (idle, ping, base rate, message format: accelerometer,
 * gyro and filter quaternion in one packet at rate_hz, stream on, resume), waiting for each ACK;
 * then the hal_imu read op, called every tick, drains at most IMU_MIP_READ_MAX bytes without
 * blocking, resynchronises after garbage, and publishes a sample per valid data packet.
 * Conventions: the sensor is mounted FRD with its quaternion NED -> body as hal_imu.h wants.
 */
#ifndef HAL_LINUX_IMU_MIP_H
#define HAL_LINUX_IMU_MIP_H

#include <stdbool.h>
#include <stdint.h>

#include "db_mip.h"
#include "hal_clock.h"
#include "hal_imu.h"

#ifdef __cplusplus
extern "C" {
#endif

/* tunable: bytes read per tick at most; 115200 baud brings about 12 per ms, so this only bounds
 * the work a babbling line can cause. */
#define IMU_MIP_READ_MAX 512

struct imu_mip_config {
	const char *device;  /* e.g. /dev/ttyS1 or a pty */
	int baud;            /* 115200, 230400, 460800 or 921600 */
	double rate_hz;      /* sample rate asked for; the device's base rate must be a multiple */
	int reply_timeout_ms; /* per command at start-up; 0: 200 */
};

struct imu_mip_stats {
	uint64_t rx_bytes;
	uint64_t samples;          /* published */
	uint64_t incomplete;       /* data packets without all three fields */
	uint64_t invalid;          /* fields present but not finite or not plausible */
	uint64_t read_errors;      /* read(2) failed (the device vanished: EIO) */
	struct db_mip_parser_stats parser;
};

struct imu_mip {
	int fd;
	struct hal_clock *clock;
	struct db_mip_parser parser;
	struct hal_imu_sample latest;
	bool have_sample;
	bool failed;               /* the last read(2) failed: read returns -EIO */
	uint16_t base_rate_hz;
	struct imu_mip_stats stats;
};

/*
 * Open and configure.  clock stamps the samples (receive time).  0, or a negative errno with err
 * (256 bytes) saying what failed: -ENOENT no such device, -ETIMEDOUT the device did not answer a
 * command, -EPROTO it refused one (NACK), -EINVAL a bad config (baud, rate not a divisor of the
 * base rate).
 */
int imu_mip_open(struct imu_mip *m, const struct imu_mip_config *cfg, struct hal_clock *clock, char *err);
void imu_mip_close(struct imu_mip *m);

/* The hal_imu ops over m (imu->priv = m). */
extern const struct hal_imu_ops imu_mip_ops;

#ifdef __cplusplus
}
#endif
#endif
