/* SPDX-License-Identifier: Apache-2.0 */
/* config/hardware.ini: the key table, and the checks that need more than one key. */
#include "hardware_config.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "db_config.h"

#define OFF(f) offsetof(struct hardware_config, f)
#define SZ(f) sizeof(((struct hardware_config *)0)->f)
#define KB(sec, key, field, def, help) {sec, key, DB_CONFIG_BOOL, OFF(field), 0, 0, 0, def, help}
#define KS(sec, key, field, def, help) {sec, key, DB_CONFIG_STRING, OFF(field), SZ(field), 0, 0, def, help}
#define KI(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_INT, OFF(field), 0, lo, hi, def, help}
#define KD(sec, key, field, lo, hi, def, help) {sec, key, DB_CONFIG_DOUBLE, OFF(field), 0, lo, hi, def, help}
#define KIS(sec, key, field, lo, hi, def, help) \
	{sec, key, DB_CONFIG_INTS, OFF(field), CANOPEN_MAX_NODES, lo, hi, def, help}
#define GPIO_LINE(name, idx, chip_, offset_, low_)                                                    \
	KS("gpio", name "_chip", gpio.line[idx].chip, chip_, "gpiochipN or a /dev path; empty = not wired"), \
	KI("gpio", name "_offset", gpio.line[idx].offset, 0, 1023, offset_, "line offset on the chip"),   \
	KB("gpio", name "_active_low", gpio.line[idx].active_low, low_, "true: asserted at 0 V")
#define GPIO_DEBOUNCE(name, idx, deb) \
	KD("gpio", name "_debounce_ms", gpio.line[idx].debounce_ms, 0, 1000, deb, "ms the level must hold")

static const struct db_config_key keys[] = {
	KB("can", "enabled", can.enabled, "true", "the six leg drives on CANopen"),
	KS("can", "interface", can.interface, "can0", "SocketCAN interface (can0, vcan0)"),
	KI("can", "bitrate", can.bitrate_bps, 10000, 1000000, "1000000",
	   "bit/s, as set by ip link (documents it and sizes the load budget)"),
	KIS("can", "node_ids", can.node_id, 1, 127, "11 12 13 14 15 16", "six ids 1..127, leg order FL ML HL FR MR HR"),
	KIS("can", "direction", can.direction, -1, 1, "1 1 1 1 1 1", "six of +1 or -1: drive sense vs the leg's"),
	KIS("can", "zero_offset_counts", can.zero_offset_counts, -2147483647, 2147483647, "0 0 0 0 0 0",
	    "six drive positions at leg angle 0, counts"),
	KI("can", "counts_per_rev", can.counts_per_rev, 4, 1 << 24, "4096", "motor encoder counts per turn, after quadrature"),
	KD("can", "gear_ratio", can.gear_ratio, 1, 10000, "100", "motor turns per leg turn (config/aqua.ini [motor])"),
	KD("can", "max_speed_rad_s", can.max_speed_rad_s, 0.1, 200, "20", "leg rad/s; samples beyond 2x are implausible"),
	KD("can", "sync_hz", can.sync_hz, 10, 1000, "250", "SYNC and PDO rate, Hz (1e6 / sync_hz must be whole us)"),
	KI("can", "heartbeat_ms", can.heartbeat_ms, 10, 1000, "50", "written to each drive's 0x1017"),
	KI("can", "heartbeat_timeout_ms", can.heartbeat_timeout_ms, 20, 5000, "125", "a drive silent this long is lost"),
	KI("can", "pdo_timeout_ms", can.pdo_timeout_ms, 0, 5000, "0",
	   "no status PDO this long from an operational drive: lost; 0 = 8 SYNC periods"),
	KI("can", "rcvbuf_bytes", can.rcvbuf_bytes, 0, 1 << 24, "0", "socket receive buffer; 0 = kernel default"),

	KB("imu", "enabled", imu.enabled, "true", "MicroStrain MIP IMU on a serial line"),
	KS("imu", "device", imu.device, "/dev/ttyS1", "serial device"),
	KI("imu", "baud", imu.baud, 115200, 921600, "115200", "115200, 230400, 460800 or 921600"),
	KD("imu", "rate_hz", imu.rate_hz, 1, 1000, "100", "samples per s; must divide the IMU's base rate"),
	KI("imu", "reply_timeout_ms", imu.reply_timeout_ms, 10, 5000, "200", "per start-up command"),

	KB("depth", "enabled", depth.enabled, "true", "MS5837-30BA depth sensor on I2C"),
	KS("depth", "bus", depth.bus, "/dev/i2c-1", "i2c-dev node, or sim:SOCKET (the simulator's chip emulators, HIL)"),
	KS("depth", "addr", depth_addr_text, "0x76", "7-bit I2C address, 0x03..0x77 (the MS5837's is 0x76)"),
	KI("depth", "osr", depth.osr, 256, 8192, "4096", "oversampling 256, 512, 1024, 2048, 4096 or 8192"),
	KD("depth", "rate_hz", depth.rate_hz, 1, 100, "50", "D1 + D2 conversions per s (OSR 4096: at most 50)"),

	KB("hull", "enabled", hull.enabled, "false", "MS5611 barometer inside the hull, on I2C"),
	KS("hull", "bus", hull.bus, "/dev/i2c-1", "i2c-dev node, or sim:SOCKET (the simulator's chip emulators, HIL)"),
	KS("hull", "addr", hull_addr_text, "0x77", "7-bit I2C address (MS5611: 0x77 with CSB low, 0x76 high)"),
	KI("hull", "osr", hull.osr, 256, 4096, "4096", "oversampling 256, 512, 1024, 2048 or 4096"),
	KD("hull", "rate_hz", hull.rate_hz, 1, 50, "10", "conversions per s"),

	KB("oled", "enabled", oled.enabled, "true", "SSD1306 128x64 OLED on I2C"),
	KS("oled", "bus", oled.bus, "/dev/i2c-1", "i2c-dev node, or sim:SOCKET (the simulator's chip emulators, HIL)"),
	KS("oled", "addr", oled_addr_text, "0x3C", "7-bit I2C address (SSD1306: 0x3C or 0x3D)"),
	KB("oled", "flip", oled.flip, "false", "true: rotate 180 degrees (mounted upside down)"),
	KI("oled", "contrast", oled.contrast, 1, 255, "207", "1..255"),

	KB("gpio", "enabled", gpio.enabled, "true", "leak, kill switch, LED and power enable through libgpiod"),
	GPIO_LINE("leak", HAL_GPIO_LEAK, "gpiochip0", "17", "false"),
	GPIO_DEBOUNCE("leak", HAL_GPIO_LEAK, "20"),
	GPIO_LINE("kill", HAL_GPIO_KILL, "gpiochip0", "27", "true"),
	GPIO_DEBOUNCE("kill", HAL_GPIO_KILL, "20"),
	GPIO_LINE("led", HAL_GPIO_LED, "gpiochip0", "22", "false"),
	GPIO_LINE("power_en", HAL_GPIO_POWER_EN, "gpiochip0", "23", "false"),

	KB("console", "enabled", console.enabled, "true", "the operator's serial console"),
	KS("console", "device", console.device, "/dev/ttyS0", "serial device"),
	KI("console", "baud", console.baud, 9600, 921600, "115200", "9600, 19200, 38400, 57600, 115200 ... 921600"),

	KB("gps", "enabled", gps.enabled, "true", "GPS through gpsd"),
	KS("gps", "host", gps.host, "localhost", "gpsd's host"),
	KS("gps", "port", gps.port, "2947", "gpsd's port"),
	KD("gps", "stale_s", gps.stale_s, 0.1, 600, "3", "s: an older fix reads as no fix"),

	KS("link", "bind", link.bind, "0.0.0.0:14660", "[ADDR:]PORT the vision stack's MAVLink arrives on"),
	KS("link", "peer", link.peer, "192.168.2.2:14661", "HOST:PORT telemetry goes to (the vision computer)"),
	KI("link", "rcvbuf_bytes", link.rcvbuf_bytes, 0, 1 << 24, "32768", "UDP receive buffer; 0 = the default"),
};
#define NKEYS (sizeof keys / sizeof keys[0])

static int key_index(const char *section, const char *name)
{
	for (size_t i = 0; i < NKEYS; i++)
		if (!strcmp(keys[i].section, section) && !strcmp(keys[i].name, name))
			return (int)i;
	return -1;
}

void hardware_config_default(struct hardware_config *hw)
{
	memset(hw, 0, sizeof *hw);
	char why[128];
	for (size_t i = 0; i < NKEYS; i++)
		(void)db_config_parse_value(&keys[i], keys[i].dflt, hw, why, sizeof why); /* tested */
	hw->depth.addr = 0x76;
	hw->hull.addr = 0x77;
	hw->oled.addr = 0x3C;
}

/* One error about a value the table accepted, at the line it was set on (or the file's name
 * alone when the default is at fault, which the shipped defaults never are). */
static int bad(char *err, const char *path, const int *lines, const char *section, const char *name,
	       const char *what)
{
	int k = key_index(section, name);
	int line = k >= 0 ? lines[k] : 0;
	if (line > 0)
		snprintf(err, HW_CONFIG_ERR_LEN, "%s:%d: [%s] %s: %s", path, line, section, name, what);
	else
		snprintf(err, HW_CONFIG_ERR_LEN, "%s: [%s] %s (default): %s", path, section, name, what);
	return -EINVAL;
}

static bool parse_addr(const char *text, uint8_t *addr)
{
	char *end;
	long v = strtol(text, &end, 0);
	if (!*text || *end || v < 0x03 || v > 0x77)
		return false;
	*addr = (uint8_t)v;
	return true;
}

static bool tty_baud(int baud, bool imu)
{
	static const int imu_rates[] = {115200, 230400, 460800, 921600};
	static const int tty_rates[] = {9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600};
	const int *r = imu ? imu_rates : tty_rates;
	size_t n = imu ? sizeof imu_rates / sizeof *imu_rates : sizeof tty_rates / sizeof *tty_rates;
	for (size_t i = 0; i < n; i++)
		if (r[i] == baud)
			return true;
	return false;
}

static bool osr_ok(int osr, int max)
{
	for (int o = 256; o <= max; o *= 2)
		if (o == osr)
			return true;
	return false;
}

static int check(const char *path, struct hardware_config *hw, const int *lines, char *err)
{
	char what[256];
	/* [can] */
	for (unsigned i = 0; i < CANOPEN_MAX_NODES; i++) {
		if (hw->can.direction[i] == 0)
			return bad(err, path, lines, "can", "direction", "each direction is +1 or -1, not 0");
		for (unsigned j = 0; j < i; j++)
			if (hw->can.node_id[i] == hw->can.node_id[j]) {
				snprintf(what, sizeof what, "node id %d appears twice (legs %u and %u); each drive "
					 "needs its own", hw->can.node_id[i], j + 1, i + 1);
				return bad(err, path, lines, "can", "node_ids", what);
			}
	}
	double period_us = 1e6 / hw->can.sync_hz;
	if (fabs(period_us - round(period_us)) > 1e-6)
		return bad(err, path, lines, "can", "sync_hz", "1e6 / sync_hz must be a whole number of us (e.g. 250, 200, 125)");
	if (hw->can.heartbeat_timeout_ms <= hw->can.heartbeat_ms)
		return bad(err, path, lines, "can", "heartbeat_timeout_ms", "must be longer than heartbeat_ms");
	struct canopen_master_config mc;
	hardware_config_canopen(hw, &mc);
	double load = canopen_bus_load_worst(&mc);
	if (hw->can.enabled && load > HW_CAN_LOAD_LIMIT) {
		snprintf(what, sizeof what, "the cyclic traffic of six drives at %g Hz is %.0f %% of %d bit/s "
			 "worst case, above the %.0f %% budget (lower sync_hz)", hw->can.sync_hz, load * 100,
			 hw->can.bitrate_bps, HW_CAN_LOAD_LIMIT * 100);
		return bad(err, path, lines, "can", "sync_hz", what);
	}
	/* serial lines */
	if (!tty_baud(hw->imu.baud, true))
		return bad(err, path, lines, "imu", "baud", "115200, 230400, 460800 or 921600 (what the IMU speaks)");
	if (!tty_baud(hw->console.baud, false))
		return bad(err, path, lines, "console", "baud", "a standard tty rate: 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600");
	/* I2C */
	if (!parse_addr(hw->depth_addr_text, &hw->depth.addr))
		return bad(err, path, lines, "depth", "addr", "a 7-bit address 0x03..0x77, e.g. 0x76");
	if (!parse_addr(hw->hull_addr_text, &hw->hull.addr))
		return bad(err, path, lines, "hull", "addr", "a 7-bit address 0x03..0x77, e.g. 0x77");
	if (!parse_addr(hw->oled_addr_text, &hw->oled.addr))
		return bad(err, path, lines, "oled", "addr", "a 7-bit address 0x03..0x77, e.g. 0x3C");
	if (!osr_ok(hw->depth.osr, 8192))
		return bad(err, path, lines, "depth", "osr", "256, 512, 1024, 2048, 4096 or 8192");
	if (!osr_ok(hw->hull.osr, 4096))
		return bad(err, path, lines, "hull", "osr", "256, 512, 1024, 2048 or 4096");
	if (hw->depth.enabled && hw->hull.enabled && !strcmp(hw->depth.bus, hw->hull.bus) &&
	    hw->depth.addr == hw->hull.addr)
		return bad(err, path, lines, "hull", "addr", "the depth sensor has that address on the same bus");
	if (hw->oled.enabled && hw->depth.enabled && !strcmp(hw->depth.bus, hw->oled.bus) &&
	    hw->depth.addr == hw->oled.addr)
		return bad(err, path, lines, "oled", "addr", "the depth sensor has that address on the same bus");
	return 0;
}

int hardware_config_load(const char *path, struct hardware_config *hw, char *err)
{
	int lines[NKEYS];
	memset(hw, 0, sizeof *hw);
	int rc = db_config_load_lines(path, keys, NKEYS, hw, NULL, NULL, lines, err);
	if (rc)
		return rc;
	return check(path, hw, lines, err);
}

void hardware_config_canopen(const struct hardware_config *hw, struct canopen_master_config *out)
{
	canopen_master_config_default(out);
	out->n_nodes = CANOPEN_MAX_NODES;
	for (unsigned i = 0; i < CANOPEN_MAX_NODES; i++) {
		out->node_id[i] = (uint8_t)hw->can.node_id[i];
		out->direction[i] = (int8_t)(hw->can.direction[i] < 0 ? -1 : 1);
		out->zero_offset_counts[i] = hw->can.zero_offset_counts[i];
	}
	out->bitrate_bps = (uint32_t)hw->can.bitrate_bps;
	out->sync_period_us = hw->can.sync_hz > 0 ? (uint32_t)lround(1e6 / hw->can.sync_hz) : 0;
	out->pdo_timeout_us = 8 * out->sync_period_us; /* 8 SYNC periods, as the default */
	out->heartbeat_ms = (uint16_t)hw->can.heartbeat_ms;
	out->heartbeat_timeout_ms = (uint16_t)hw->can.heartbeat_timeout_ms;
	if (hw->can.pdo_timeout_ms > 0)
		out->pdo_timeout_us = (uint32_t)hw->can.pdo_timeout_ms * 1000u;
	out->gear_ratio = hw->can.gear_ratio;
	out->encoder_counts_per_rev = (uint32_t)hw->can.counts_per_rev;
	out->max_speed_rad_s = hw->can.max_speed_rad_s;
}
