/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The linux board: the robot's real devices, composed from config/hardware.ini.  Each enabled
 * device is opened by its backend in hal/linux/; a disabled one gets the absent ops (-ENODEV).
 * Opening stops at the first device that fails, closes what it opened, and says which device
 * and what went wrong.  The CANopen master is started here, so the drives are configured while
 * the control stack waits for its sensors, and processed from the clock's on_wake hook every
 * tick.
 */
#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "absent.h"
#include "can_socketcan.h"
#include "canopen_master.h"
#include "console_serial.h"
#include "depth_ms5837.h"
#include "display_ssd1306.h"
#include "gpio_gpiod.h"
#include "gps_gpsd.h"
#include "hal_backends.h"
#include "hardware_config.h"
#include "hull_ms5611.h"
#include "i2c_sock.h"
#include "imu_mip.h"
#include "linux.h"
#include "motor_canopen.h"

#define ERR_LEN 256

struct linux_board {
	struct hardware_config hw;
	struct linux_clock clock;
	struct hal_clock hclock; /* stamps the sensors' samples; lives as long as they do */
	struct udp_link link;
	bool link_open;
	struct can_socketcan can;
	bool can_open;
	struct canopen_master master;
	struct imu_mip imu;
	bool imu_open;
	struct ms5837 *depth;
	struct ms5611 *hull;
	struct ssd1306 *oled;
	struct gpio_gpiod gpio;
	bool gpio_open;
	struct console_serial console;
	bool console_open;
	struct gps_gpsd *gps;
	struct absent_counts absent;
	/* I2C buses "sim:SOCKET": the simulator's chip emulators (HIL); one per distinct socket,
	 * shared by the devices on it (i2c_sock.h).  /dev/i2c-N buses each driver opens itself. */
	struct i2c_bus sim_bus[3];
	char sim_bus_path[3][128];
	unsigned sim_buses;
};

#define SIM_BUS_PREFIX "sim:"

/* The bus a driver should use for path: NULL (the driver opens the i2c-dev node itself) or a
 * socket bus to the simulator.  0 or -errno with e filled. */
static int bus_for(struct linux_board *lb, const char *path, struct i2c_bus **out, char *e)
{
	*out = NULL;
	if (strncmp(path, SIM_BUS_PREFIX, strlen(SIM_BUS_PREFIX)))
		return 0;
	const char *sock = path + strlen(SIM_BUS_PREFIX);
	for (unsigned i = 0; i < lb->sim_buses; i++)
		if (!strcmp(lb->sim_bus_path[i], sock)) {
			*out = &lb->sim_bus[i];
			return 0;
		}
	if (lb->sim_buses == sizeof lb->sim_bus / sizeof lb->sim_bus[0] || strlen(sock) >= sizeof lb->sim_bus_path[0]) {
		snprintf(e, ERR_LEN, "too many simulator buses, or a socket path over %zu characters",
			 sizeof lb->sim_bus_path[0] - 1);
		return -EINVAL;
	}
	struct i2c_bus *b = &lb->sim_bus[lb->sim_buses];
	int rc = i2c_sock_open(b, sock, e);
	if (rc)
		return rc;
	snprintf(lb->sim_bus_path[lb->sim_buses], sizeof lb->sim_bus_path[0], "%s", sock);
	lb->sim_buses++;
	*out = b;
	return 0;
}

/* Runs in the loop right after each wake-up: bounded, never blocks (canopen_master.h). */
static void linux_on_wake(void *user, uint64_t now_us)
{
	struct linux_board *lb = user;
	canopen_master_process(&lb->master, now_us);
}

static void linux_board_free(struct linux_board *lb)
{
	gps_gpsd_close(lb->gps);
	if (lb->console_open)
		console_serial_close(&lb->console);
	if (lb->gpio_open)
		gpio_gpiod_close(&lb->gpio);
	ssd1306_close(lb->oled);
	ms5611_close(lb->hull);
	ms5837_close(lb->depth);
	for (unsigned i = 0; i < lb->sim_buses; i++)
		i2c_sock_close(&lb->sim_bus[i]); /* after the drivers using them */
	lb->sim_buses = 0;
	if (lb->imu_open)
		imu_mip_close(&lb->imu);
	if (lb->can_open)
		can_socketcan_close(&lb->can);
	if (lb->link_open)
		udp_link_close(&lb->link);
	free(lb);
}

static void linux_board_close(struct hal_board *b)
{
	struct linux_board *lb = b->priv;
	if (lb->can_open) /* the legs limp, not frozen at their last setpoint, when the stack stops */
		for (unsigned i = 0; i < lb->master.cfg.n_nodes; i++)
			(void)canopen_master_disable(&lb->master, i);
	linux_board_free(lb);
	b->priv = NULL;
}

/* The CANopen master's counters: what came in, what was refused and why, the bus's state changes
 * and the drives' supervision (bus-level faults in the HIL suite are asserted on this line). */
static void linux_board_report(const struct hal_board *b, char *buf, size_t len)
{
	const struct linux_board *lb = b->priv;
	if (!lb || !lb->can_open)
		return;
	const struct canopen_master_stats *s = &lb->master.stats;
	snprintf(buf, len,
		 "can %s: rx %u frames, tx %u (%u failed); rejected: %u bad length, %u out of range, %u bad "
		 "statusword, %u unknown id; %u error frames, %u bus-off, %u error-passive, %u restarts; %u "
		 "heartbeat losses, %u PDO timeouts, %u EMCY",
		 lb->can.ifname, s->rx_frames, s->tx_frames, s->tx_errors, s->rx_bad_length, s->rx_out_of_range,
		 s->bad_statusword, s->rx_unknown_id, s->rx_error_frames, s->bus_off_events, s->error_passive_events,
		 s->bus_restarts, s->heartbeat_losses, s->pdo_timeouts, s->emcy);
}

/* "hardware [section] where: the backend's message" */
static int fail(char *err, const char *section, const char *where, const char *what, int rc)
{
	char tmp[ERR_LEN];
	snprintf(tmp, sizeof tmp, "%s", what);
	snprintf(err, ERR_LEN, "hardware [%.12s] %.60s: %.160s", section, where, tmp);
	return rc;
}

static int open_can(struct linux_board *lb, char *err)
{
	char e[ERR_LEN] = "";
	const struct hardware_config *hw = &lb->hw;
	int rc = can_socketcan_open(&lb->can, hw->can.interface, lb->clock.epoch_ns / 1000, hw->can.rcvbuf_bytes, e);
	if (rc)
		return fail(err, "can", hw->can.interface, e, rc);
	lb->can_open = true;
	struct canopen_master_config mc;
	hardware_config_canopen(hw, &mc);
	if ((rc = canopen_master_init(&lb->master, &mc, &lb->can.port, e)))
		return fail(err, "can", hw->can.interface, e, rc);
	uint64_t now = 0;
	(void)hal_clock_now(&lb->hclock, &now);
	canopen_master_start(&lb->master, now);
	lb->clock.on_wake = linux_on_wake;
	lb->clock.user = lb;
	return 0;
}

static int open_devices(struct linux_board *lb, const struct hal_udp_config *udp, char *err)
{
	const struct hardware_config *hw = &lb->hw;
	char e[ERR_LEN] = "";
	int rc;
	struct hal_udp_config u = {.bind = hw->link.bind, .peer = hw->link.peer, .rcvbuf_bytes = hw->link.rcvbuf_bytes};
	if (udp && udp->bind)
		u.bind = udp->bind;
	if (udp && udp->peer)
		u.peer = udp->peer;
	if ((rc = udp_link_open(&lb->link, &u, e)))
		return fail(err, "link", u.bind, e, rc);
	lb->link_open = true;
	if (hw->can.enabled && (rc = open_can(lb, err)))
		return rc;
	if (hw->imu.enabled) {
		struct imu_mip_config c = {hw->imu.device, hw->imu.baud, hw->imu.rate_hz, hw->imu.reply_timeout_ms};
		if ((rc = imu_mip_open(&lb->imu, &c, &lb->hclock, e)))
			return fail(err, "imu", hw->imu.device, e, rc);
		lb->imu_open = true;
	}
	if (hw->depth.enabled) {
		struct ms5837_config c = {hw->depth.bus, hw->depth.addr, hw->depth.osr, hw->depth.rate_hz};
		struct i2c_bus *bus;
		if ((rc = bus_for(lb, hw->depth.bus, &bus, e)) || (rc = ms5837_open(&lb->depth, &c, bus, &lb->hclock, e)))
			return fail(err, "depth", hw->depth.bus, e, rc);
	}
	if (hw->hull.enabled) {
		struct ms5611_config c = {hw->hull.bus, hw->hull.addr, hw->hull.osr, hw->hull.rate_hz};
		struct i2c_bus *bus;
		if ((rc = bus_for(lb, hw->hull.bus, &bus, e)) || (rc = ms5611_open(&lb->hull, &c, bus, &lb->hclock, e)))
			return fail(err, "hull", hw->hull.bus, e, rc);
	}
	if (hw->oled.enabled) {
		struct ssd1306_config c = {hw->oled.bus, hw->oled.addr, (uint8_t)hw->oled.contrast, hw->oled.flip};
		struct i2c_bus *bus;
		if ((rc = bus_for(lb, hw->oled.bus, &bus, e)) || (rc = ssd1306_open(&lb->oled, &c, bus, e)))
			return fail(err, "oled", hw->oled.bus, e, rc);
	}
	if (hw->gpio.enabled) {
		struct gpio_line_config c[HAL_GPIO_LINES];
		for (unsigned i = 0; i < HAL_GPIO_LINES; i++) {
			const struct hw_gpio_line *l = &hw->gpio.line[i];
			c[i] = (struct gpio_line_config){l->chip[0] ? l->chip : NULL, (unsigned)l->offset, l->active_low,
							 l->debounce_ms};
		}
		if ((rc = gpio_gpiod_open(&lb->gpio, c, &lb->hclock, e)))
			return fail(err, "gpio", "lines", e, rc);
		lb->gpio_open = true;
	}
	if (hw->console.enabled) {
		if ((rc = console_serial_open(&lb->console, hw->console.device, hw->console.baud, e)))
			return fail(err, "console", hw->console.device, e, rc);
		lb->console_open = true;
	}
	if (hw->gps.enabled) {
		struct gps_gpsd_config c = {hw->gps.host, hw->gps.port, hw->gps.stale_s};
		if ((rc = gps_gpsd_open(&lb->gps, &c, &lb->hclock, e)))
			return fail(err, "gps", hw->gps.host, e, rc);
	}
	return 0;
}

int hal_linux_open_udp(const struct hal_board_config *cfg, const struct hal_udp_config *udp,
		       struct hal_board *b, char *err)
{
	const char *path = cfg->hardware_file && *cfg->hardware_file ? cfg->hardware_file : HAL_DEFAULT_HARDWARE_FILE;
	struct linux_board *lb = calloc(1, sizeof *lb); /* start-up only */
	if (!lb) {
		snprintf(err, ERR_LEN, "linux board: out of memory");
		return -ENOMEM;
	}
	char cerr[HW_CONFIG_ERR_LEN];
	int rc = hardware_config_load(path, &lb->hw, cerr);
	if (rc) {
		snprintf(err, ERR_LEN, "%.255s", cerr);
		free(lb);
		return rc;
	}
	linux_clock_open(&lb->clock);
	lb->hclock = (struct hal_clock){&linux_clock_ops, &lb->clock};
	if ((rc = open_devices(lb, udp, err))) {
		linux_board_free(lb);
		return rc;
	}
	const struct hardware_config *hw = &lb->hw;
	*b = (struct hal_board){
		.clock = lb->hclock,
		.motor = {&absent_motor_ops, NULL},
		.imu = {&absent_imu_ops, NULL},
		.depth = {&absent_depth_ops, NULL},
		.gpio = {&absent_gpio_ops, NULL},
		.display = {&absent_display_ops, &lb->absent},
		.console = {&absent_console_ops, &lb->absent},
		.gps = {&absent_gps_ops, NULL},
		/* No battery monitor: the drives' DC link voltage (0x6079) is not in their PDOs, and
		 * the power board's ADC has no driver yet (docs/hardware.md). */
		.power = {&absent_power_ops, NULL},
		.hull = {&absent_hull_ops, NULL},
		.link = {&udp_link_ops, &lb->link},
		.close = linux_board_close,
		.report = linux_board_report,
		.priv = lb,
	};
	if (hw->can.enabled)
		motor_canopen_open(&b->motor, &lb->master);
	if (lb->imu_open)
		b->imu = (struct hal_imu){&imu_mip_ops, &lb->imu};
	if (lb->depth)
		b->depth = (struct hal_depth){&ms5837_ops, lb->depth};
	if (lb->hull)
		b->hull = (struct hal_hull){&ms5611_ops, lb->hull};
	if (lb->oled)
		b->display = (struct hal_display){&ssd1306_ops, lb->oled};
	if (lb->gpio_open)
		b->gpio = (struct hal_gpio){&gpio_gpiod_ops, &lb->gpio};
	if (lb->console_open)
		b->console = (struct hal_console){&console_serial_ops, &lb->console};
	if (lb->gps)
		b->gps = (struct hal_gps){&gps_gpsd_ops, lb->gps};
	return 0;
}

int hal_linux_open(const struct hal_board_config *cfg, struct hal_board *b, char *err)
{
	return hal_linux_open_udp(cfg, NULL, b, err);
}

static struct linux_board *linux_of(const struct hal_board *b)
{
	return b->close == linux_board_close ? b->priv : NULL;
}

int hal_linux_describe(const struct hal_board *b, char *buf, size_t len)
{
	const struct linux_board *lb = linux_of(b);
	if (!lb)
		return -ENOTSUP;
	const struct hardware_config *hw = &lb->hw;
	char absent[128] = "";
	size_t n = 0;
#define ABSENT(on, name) \
	if (!(on))       \
		n += (size_t)snprintf(absent + n, sizeof absent - n, "%s%s", n ? " " : "", name)
	ABSENT(hw->can.enabled, "drives");
	ABSENT(hw->imu.enabled, "imu");
	ABSENT(hw->depth.enabled, "depth");
	ABSENT(hw->hull.enabled, "hull");
	ABSENT(hw->oled.enabled, "oled");
	ABSENT(hw->gpio.enabled, "gpio");
	ABSENT(hw->console.enabled, "console");
	ABSENT(hw->gps.enabled, "gps");
#undef ABSENT
	snprintf(buf, len, "linux board: drives %s, imu %s, depth %s, hull %s, oled %s, console %s, gps %s:%s; "
		 "no battery monitor; disabled: %s",
		 hw->can.enabled ? hw->can.interface : "-", hw->imu.enabled ? hw->imu.device : "-",
		 hw->depth.enabled ? hw->depth.bus : "-", hw->hull.enabled ? hw->hull.bus : "-",
		 hw->oled.enabled ? hw->oled.bus : "-", hw->console.enabled ? hw->console.device : "-",
		 hw->gps.enabled ? hw->gps.host : "-", hw->gps.enabled ? hw->gps.port : "-",
		 absent[0] ? absent : "none");
	return 0;
}

int hal_linux_get_stats(const struct hal_board *b, struct hal_linux_stats *out)
{
	const struct linux_board *lb = linux_of(b);
	if (!lb)
		return -ENOTSUP;
	memset(out, 0, sizeof *out);
	out->can_open = lb->can_open;
	out->drives_ready = lb->can_open && canopen_master_all_ready(&lb->master);
	out->imu_samples = lb->imu_open ? lb->imu.stats.samples : 0;
	out->display_dropped = lb->absent.frames_dropped;
	out->console_dropped = lb->absent.lines_dropped;
	return 0;
}
