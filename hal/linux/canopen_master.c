/* SPDX-License-Identifier: Apache-2.0 */
/*
 * CANopen master (see canopen_master.h).  Written by hand: Debian 12 packages no C CANopen stack
 * (docs/hardware.md says what was looked at); the subset a CiA 402 master needs is small.
 *
 * PDO maps (configured by SDO at start-up; the drive's defaults are not trusted):
 *   RPDO1 0x200+id  sync (type 1)   0x607A target position i32, 0x60B1 velocity offset i32   8 B
 *   RPDO2 0x300+id  event (type 255) 0x6040 controlword u16, 0x6072 max torque u16          4 B
 *   TPDO1 0x180+id  sync (type 1)   0x6041 statusword u16, 0x6064 position actual i32,
 *                                   0x6078 current actual i16                                8 B
 *   TPDO2 0x280+id  sync (type 1)   0x606C velocity actual i32, 0x2010 temperature i16      6 B
 * The controlword rides on an event-driven PDO (sent on change and every rpdo2_refresh_syncs
 * SYNCs) so the cyclic RPDO carries position and velocity feed-forward in one frame.
 *
 * Bus load, 6 drives, 1 Mbit/s, 11-bit ids, worst-case stuffing (bits = 47 + 8n + (33 + 8n)/4):
 *   SYNC (0 B) 55, RPDO1 (8 B) 135, TPDO1 (8 B) 135, TPDO2 (6 B) 115, RPDO2 (4 B) 95, HB (1 B) 65
 *   per SYNC: 55 + 6 * (135 + 135 + 115) + 6 * 95 / 25 = 2387.8 bits
 *   at 1 kHz: 2.39 Mbit/s = 239 % (does not fit, as the brief says); at 500 Hz 119 %;
 *   at 250 Hz: 596 950 bit/s + heartbeats 6 * 65 * 20 Hz = 7 800 bit/s -> 0.605 of 1 Mbit/s.
 * So SYNC runs at 250 Hz (CANOPEN_SYNC_PERIOD_US); the 1 kHz loop's setpoints are sampled at each
 * SYNC and the drive interpolates over 0x60C2 (the SYNC period).  canopen_bus_load_worst()
 * computes the same sum from the configuration, and a test measures it on the in-memory bus.
 */
#include "canopen_master.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define SDO_ABORT_TOGGLE  0x05030000u
#define SDO_ABORT_TIMEOUT 0x05040000u
#define SDO_ABORT_CMD     0x05040001u
#define POS_RESYNC_AFTER  3 /* tunable: implausible position jumps in a row before we believe them */

static const double two_pi = 6.283185307179586;

/* ---- small helpers ------------------------------------------------------------------------- */

static void put_u16(uint8_t *p, uint16_t v)
{
	p[0] = (uint8_t)v;
	p[1] = (uint8_t)(v >> 8);
}
static void put_u32(uint8_t *p, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		p[i] = (uint8_t)(v >> (8 * i));
}
static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static uint32_t get_u32(const uint8_t *p)
{
	return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static int32_t clamp_i32(double v)
{
	if (!(v > -2147483648.0))
		return INT32_MIN;
	if (v > 2147483647.0)
		return INT32_MAX;
	return (int32_t)lround(v);
}

enum cia402_state cia402_decode(uint16_t sw)
{
	if ((sw & 0x4F) == 0x00)
		return CIA402_NOT_READY;
	if ((sw & 0x4F) == 0x40)
		return CIA402_SWITCH_ON_DISABLED;
	if ((sw & 0x6F) == 0x21)
		return CIA402_READY_TO_SWITCH_ON;
	if ((sw & 0x6F) == 0x23)
		return CIA402_SWITCHED_ON;
	if ((sw & 0x6F) == 0x27)
		return CIA402_OPERATION_ENABLED;
	if ((sw & 0x6F) == 0x07)
		return CIA402_QUICK_STOP_ACTIVE;
	if ((sw & 0x4F) == 0x0F)
		return CIA402_FAULT_REACTION_ACTIVE;
	if ((sw & 0x4F) == 0x08)
		return CIA402_FAULT;
	return CIA402_UNKNOWN;
}

const char *cia402_state_name(enum cia402_state s)
{
	static const char *const names[] = {
		[CIA402_UNKNOWN] = "unknown",
		[CIA402_NOT_READY] = "not ready to switch on",
		[CIA402_SWITCH_ON_DISABLED] = "switch on disabled",
		[CIA402_READY_TO_SWITCH_ON] = "ready to switch on",
		[CIA402_SWITCHED_ON] = "switched on",
		[CIA402_OPERATION_ENABLED] = "operation enabled",
		[CIA402_QUICK_STOP_ACTIVE] = "quick stop active",
		[CIA402_FAULT_REACTION_ACTIVE] = "fault reaction active",
		[CIA402_FAULT] = "fault",
	};
	return (unsigned)s < sizeof(names) / sizeof(names[0]) ? names[s] : "unknown";
}

const char *canopen_emcy_class(uint16_t code)
{
	if (code == 0x0000)
		return "error reset";
	if ((code >> 8) == 0xFF)
		return "device specific";
	switch (code >> 12) {
	case 0x1: return "generic";
	case 0x2: return "current";
	case 0x3: return "voltage";
	case 0x4: return "temperature";
	case 0x5: return "device hardware";
	case 0x6: return "device software";
	case 0x7: return "additional modules";
	case 0x8:
		return (code & 0xFF00) == 0x8100 ? "communication" : (code & 0xFF00) == 0x8200 ? "protocol" : "monitoring";
	case 0x9: return "external";
	case 0xF: return "additional functions";
	default: return "unknown";
	}
}

/* ---- configuration ------------------------------------------------------------------------- */

void canopen_master_config_default(struct canopen_master_config *cfg)
{
	memset(cfg, 0, sizeof(*cfg));
	cfg->n_nodes = CANOPEN_MAX_NODES;
	for (unsigned i = 0; i < CANOPEN_MAX_NODES; i++) {
		cfg->node_id[i] = (uint8_t)(11 + i);
		cfg->direction[i] = 1;
	}
	cfg->sync_period_us = CANOPEN_SYNC_PERIOD_US;
	cfg->bitrate_bps = 1000000;
	cfg->heartbeat_ms = CANOPEN_HEARTBEAT_MS;
	cfg->heartbeat_timeout_ms = CANOPEN_HEARTBEAT_TIMEOUT_MS;
	cfg->sdo_timeout_us = 50000;       /* tunable: a drive answers SDO within a few ms */
	cfg->sdo_retries = 3;
	cfg->boot_timeout_us = 1000000;    /* tunable: drives boot in well under a second */
	cfg->bus_off_restart_us = 100000;  /* tunable: CiA 301 suggests waiting, not hammering */
	cfg->pdo_timeout_us = 8 * CANOPEN_SYNC_PERIOD_US;
	cfg->rpdo2_refresh_syncs = 25;     /* 100 ms at 250 Hz */
	cfg->state_poll_us = 0; /* the error frames say it; libsocketcan's query blocks on netlink */
	cfg->gear_ratio = 100;
	cfg->encoder_counts_per_rev = CANOPEN_ENCODER_COUNTS_PER_REV;
	cfg->max_speed_rad_s = 20;
}

double canopen_bus_load_worst(const struct canopen_master_config *cfg)
{
	if (!cfg->sync_period_us || !cfg->bitrate_bps)
		return INFINITY;
	double per_sync = db_can_frame_bits(false, 0, true);
	double per_node = db_can_frame_bits(false, 8, true) + db_can_frame_bits(false, 8, true) +
			  db_can_frame_bits(false, 6, true);
	if (cfg->rpdo2_refresh_syncs)
		per_node += db_can_frame_bits(false, 4, true) / (double)cfg->rpdo2_refresh_syncs;
	per_sync += cfg->n_nodes * per_node;
	double bps = per_sync * 1e6 / cfg->sync_period_us;
	if (cfg->heartbeat_ms)
		bps += cfg->n_nodes * db_can_frame_bits(false, 1, true) * 1000.0 / cfg->heartbeat_ms;
	return bps / cfg->bitrate_bps;
}

/* ---- sending ------------------------------------------------------------------------------- */

static int tx(struct canopen_master *m, uint32_t id, uint8_t dlc, const uint8_t *data)
{
	if (m->bus == DB_CAN_STATE_BUS_OFF)
		return -ENETDOWN;
	struct db_can_frame f = {.id = id, .dlc = dlc};
	if (dlc)
		memcpy(f.data, data, dlc);
	int rc = db_can_send(m->port, &f);
	if (rc == 0) {
		m->stats.tx_frames++;
		return 0;
	}
	m->stats.tx_errors++;
	return rc;
}

int canopen_nmt_send(struct canopen_master *m, enum canopen_nmt_cmd cmd, uint8_t node_id)
{
	uint8_t d[2] = {(uint8_t)cmd, node_id};
	return tx(m, CANOPEN_COB_NMT, 2, d);
}

/* ---- the start-up script ------------------------------------------------------------------- */

static void step_write(struct canopen_node *n, uint16_t index, uint8_t sub, uint8_t size, uint32_t value)
{
	if (n->n_steps < CANOPEN_MAX_SDO_STEPS)
		n->script[n->n_steps++] = (struct canopen_sdo_step){
			.kind = SDO_STEP_WRITE, .index = index, .sub = sub, .size = size, .value = value};
}

static void step_read(struct canopen_node *n, enum sdo_step_kind kind, uint16_t index, uint8_t sub, uint32_t expect,
		      uint32_t mask, uint8_t store)
{
	if (n->n_steps < CANOPEN_MAX_SDO_STEPS)
		n->script[n->n_steps++] = (struct canopen_sdo_step){
			.kind = (uint8_t)kind, .index = index, .sub = sub, .value = expect, .mask = mask, .store = store};
}

/* One PDO: disable it (COB-ID bit 31), set the type, clear the map, map, count, enable. */
static void step_pdo(struct canopen_node *n, uint16_t comm, uint16_t map, uint32_t cob, uint8_t type,
		     const uint32_t *entries, uint8_t count)
{
	step_write(n, comm, 1, 4, 0x80000000u | cob);
	step_write(n, comm, 2, 1, type);
	step_write(n, map, 0, 1, 0);
	for (uint8_t k = 0; k < count; k++)
		step_write(n, map, (uint8_t)(k + 1), 4, entries[k]);
	step_write(n, map, 0, 1, count);
	step_write(n, comm, 1, 4, cob);
}

static void build_script(const struct canopen_master *m, struct canopen_node *n)
{
	static const uint32_t rpdo1[] = {0x607A0020, 0x60B10020};
	static const uint32_t rpdo2[] = {0x60400010, 0x60720010};
	static const uint32_t tpdo1[] = {0x60410010, 0x60640020, 0x60780010};
	static const uint32_t tpdo2[] = {0x606C0020, 0x20100010};
	uint8_t id = n->id;
	n->n_steps = 0;
	step_read(n, SDO_STEP_READ_CHECK, 0x1000, 0, CIA402_DEVICE_PROFILE, 0xFFFF, 0);
	step_read(n, SDO_STEP_READ_STORE, 0x1000, 0, 0, 0, SDO_STORE_DEVICE_TYPE);
	step_read(n, SDO_STEP_READ_STRING, 0x1008, 0, 0, 0, 0);
	step_write(n, 0x1017, 0, 2, m->cfg.heartbeat_ms);
	step_read(n, SDO_STEP_READ_STORE, CIA402_OBJ_RATED_TORQUE, 0, 0, 0, SDO_STORE_RATED_TORQUE);
	step_read(n, SDO_STEP_READ_STORE, CIA402_OBJ_RATED_CURRENT, 0, 0, 0, SDO_STORE_RATED_CURRENT);
	step_pdo(n, 0x1400, 0x1600, CANOPEN_COB_RPDO1 + id, 1, rpdo1, 2);
	step_pdo(n, 0x1401, 0x1601, CANOPEN_COB_RPDO2 + id, 255, rpdo2, 2);
	step_pdo(n, 0x1800, 0x1A00, CANOPEN_COB_TPDO1 + id, 1, tpdo1, 3);
	step_pdo(n, 0x1801, 0x1A01, CANOPEN_COB_TPDO2 + id, 1, tpdo2, 2);
	step_write(n, CIA402_OBJ_QUICKSTOP_OPT, 0, 2, 2); /* quick stop: ramp, then Switch On Disabled */
	/* interpolation period = the SYNC period, in ms (exponent -3) */
	step_write(n, CIA402_OBJ_INTERP_PERIOD, 1, 1, (m->cfg.sync_period_us + 500) / 1000);
	step_write(n, CIA402_OBJ_INTERP_PERIOD, 2, 1, (uint8_t)(int8_t)-3);
	step_write(n, CIA402_OBJ_MODE, 0, 1, CIA402_MODE_CSP);
	step_read(n, SDO_STEP_READ_CHECK, CIA402_OBJ_MODE_DISPLAY, 0, CIA402_MODE_CSP, 0xFF, 0);
}

/* ---- SDO client ---------------------------------------------------------------------------- */

static void sdo_request(struct canopen_master *m, struct canopen_node *n, uint64_t now_us)
{
	const struct canopen_sdo_step *s = &n->script[n->step];
	uint8_t d[8] = {0};
	put_u16(&d[1], s->index);
	d[3] = s->sub;
	if (s->kind == SDO_STEP_WRITE) {
		d[0] = (uint8_t)(0x23 | ((4 - s->size) << 2)); /* initiate download, expedited, size given */
		put_u32(&d[4], s->value);
		n->sdo = SDO_WAIT_DOWNLOAD;
	} else {
		d[0] = 0x40; /* initiate upload */
		n->sdo = SDO_WAIT_UPLOAD;
	}
	n->sdo_deadline_us = now_us + m->cfg.sdo_timeout_us;
	(void)tx(m, CANOPEN_COB_SDO_RX + n->id, 8, d);
}

static void sdo_abort(struct canopen_master *m, struct canopen_node *n, uint32_t code)
{
	const struct canopen_sdo_step *s = &n->script[n->step];
	uint8_t d[8] = {0x80};
	put_u16(&d[1], s->index);
	d[3] = s->sub;
	put_u32(&d[4], code);
	(void)tx(m, CANOPEN_COB_SDO_RX + n->id, 8, d);
}

static void node_set_phase(struct canopen_node *n, enum canopen_node_phase p, uint64_t now_us)
{
	n->phase = p;
	n->phase_since_us = now_us;
}

static void node_latch_fault(struct canopen_node *n)
{
	n->fault_latched = true;
	n->fault_reset = false;
	n->target = CANOPEN_TARGET_DISABLED; /* if the drive still listens, its power stage goes off */
}

static void node_begin_config(struct canopen_master *m, struct canopen_node *n, uint64_t now_us)
{
	node_set_phase(n, CANOPEN_PHASE_CONFIG, now_us);
	n->step = 0;
	n->sdo_tries = 0;
	n->have_sample = false;
	n->hb_seen = false;
	n->hb_lost = false;
	n->pdo_lost = false;
	n->rpdo2_sent = false;
	n->device_name[0] = '\0';
	sdo_request(m, n, now_us);
}

static void sdo_step_done(struct canopen_master *m, struct canopen_node *n, uint64_t now_us)
{
	n->sdo = SDO_IDLE;
	n->sdo_tries = 0;
	if (++n->step < n->n_steps) {
		sdo_request(m, n, now_us);
		return;
	}
	/* configured: start the node, PDOs flow from the next SYNC */
	(void)canopen_nmt_send(m, CANOPEN_NMT_START, n->id);
	node_set_phase(n, CANOPEN_PHASE_READY, now_us);
	n->tpdo1_us = now_us;
	n->hb_last_us = now_us;
	n->rpdo2_age_syncs = 0;
}

static void sdo_step_failed(struct canopen_master *m, struct canopen_node *n, uint64_t now_us, bool retry)
{
	n->sdo = SDO_IDLE;
	if (retry && ++n->sdo_tries <= m->cfg.sdo_retries) {
		sdo_request(m, n, now_us);
		return;
	}
	n->config_failures++;
	node_set_phase(n, CANOPEN_PHASE_FAILED, now_us);
}

static void sdo_value(struct canopen_master *m, struct canopen_node *n, uint32_t v, unsigned size, uint64_t now_us)
{
	const struct canopen_sdo_step *s = &n->script[n->step];
	switch (s->kind) {
	case SDO_STEP_READ_CHECK:
		if ((v & s->mask) != s->value) {
			m->stats.sdo_check_failures++;
			sdo_step_failed(m, n, now_us, false); /* not the device we expect: do not insist */
			return;
		}
		break;
	case SDO_STEP_READ_STORE:
		if (s->store == SDO_STORE_DEVICE_TYPE)
			n->device_type = v;
		else if (s->store == SDO_STORE_RATED_TORQUE)
			n->rated_torque_mnm = v;
		else if (s->store == SDO_STORE_RATED_CURRENT)
			n->rated_current_ma = v;
		break;
	case SDO_STEP_READ_STRING:
		for (unsigned k = 0; k < size && k < CANOPEN_NAME_LEN - 1; k++)
			n->device_name[k] = (char)(v >> (8 * k));
		n->device_name[size < CANOPEN_NAME_LEN - 1 ? size : CANOPEN_NAME_LEN - 1] = '\0';
		break;
	default:
		break;
	}
	sdo_step_done(m, n, now_us);
}

static void sdo_segment_request(struct canopen_master *m, struct canopen_node *n, uint64_t now_us)
{
	uint8_t d[8] = {(uint8_t)(0x60 | (n->sdo_toggle << 4))};
	n->sdo = SDO_WAIT_SEGMENT;
	n->sdo_deadline_us = now_us + m->cfg.sdo_timeout_us;
	(void)tx(m, CANOPEN_COB_SDO_RX + n->id, 8, d);
}

static void sdo_response(struct canopen_master *m, struct canopen_node *n, const struct db_can_frame *f,
			 uint64_t now_us)
{
	if (f->dlc != 8) {
		m->stats.rx_bad_length++;
		return;
	}
	const uint8_t *d = f->data;
	if (n->sdo == SDO_IDLE || n->phase != CANOPEN_PHASE_CONFIG) {
		m->stats.sdo_unexpected++;
		return;
	}
	const struct canopen_sdo_step *s = &n->script[n->step];
	bool mux = get_u16(&d[1]) == s->index && d[3] == s->sub;
	if (d[0] == 0x80) {
		m->stats.sdo_aborts_rx++;
		if (mux || n->sdo == SDO_WAIT_SEGMENT)
			sdo_step_failed(m, n, now_us, true);
		return;
	}
	switch (n->sdo) {
	case SDO_WAIT_DOWNLOAD:
		if (d[0] != 0x60 || !mux) {
			m->stats.sdo_unexpected++; /* a stale answer to an earlier try: wait for ours */
			return;
		}
		sdo_step_done(m, n, now_us);
		return;
	case SDO_WAIT_UPLOAD: {
		if ((d[0] & 0xE0) != 0x40 || !mux) {
			m->stats.sdo_unexpected++;
			return;
		}
		if (d[0] & 0x02) { /* expedited */
			unsigned size = (d[0] & 0x01) ? 4u - ((d[0] >> 2) & 3u) : 4u;
			uint32_t v = get_u32(&d[4]);
			if (size < 4)
				v &= (1u << (8 * size)) - 1u;
			sdo_value(m, n, v, size, now_us);
			return;
		}
		if (s->kind != SDO_STEP_READ_STRING) {
			m->stats.sdo_unexpected++; /* a segmented answer for a number: wrong object */
			sdo_abort(m, n, SDO_ABORT_CMD);
			sdo_step_failed(m, n, now_us, false);
			return;
		}
		n->str_len = 0;
		n->sdo_toggle = 0;
		sdo_segment_request(m, n, now_us);
		return;
	}
	case SDO_WAIT_SEGMENT: {
		if ((d[0] & 0xE0) != 0x00) {
			m->stats.sdo_unexpected++;
			return;
		}
		if (((d[0] >> 4) & 1u) != n->sdo_toggle) {
			m->stats.sdo_toggle_errors++;
			sdo_abort(m, n, SDO_ABORT_TOGGLE);
			sdo_step_failed(m, n, now_us, true);
			return;
		}
		unsigned len = 7u - ((d[0] >> 1) & 7u);
		for (unsigned k = 0; k < len && n->str_len < CANOPEN_NAME_LEN - 1; k++)
			n->device_name[n->str_len++] = (char)d[1 + k];
		n->device_name[n->str_len] = '\0';
		if (d[0] & 0x01) {
			sdo_step_done(m, n, now_us);
			return;
		}
		n->sdo_toggle ^= 1u;
		sdo_segment_request(m, n, now_us);
		return;
	}
	default:
		m->stats.sdo_unexpected++;
		return;
	}
}

/* ---- received process data ----------------------------------------------------------------- */

static void on_tpdo1(struct canopen_master *m, struct canopen_node *n, const struct db_can_frame *f, uint64_t now_us)
{
	/* The loop's time, not the frame's receive stamp (f->timestamp_us): that one comes from the
	 * wall clock through SO_TIMESTAMP, and a clock step (NTP, gpsd) would disable or trip the PDO
	 * timeout. */
	const uint64_t t_us = now_us;
	if (f->dlc != 8) {
		m->stats.rx_bad_length++;
		return;
	}
	uint16_t sw = get_u16(&f->data[0]);
	int32_t raw = (int32_t)get_u32(&f->data[2]);
	int16_t cur = (int16_t)get_u16(&f->data[6]);
	enum cia402_state st = cia402_decode(sw);
	if (st == CIA402_UNKNOWN) {
		m->stats.bad_statusword++;
		return;
	}
	if (cur > 10000 || cur < -10000) { /* 10x rated current: no drive delivers that */
		m->stats.rx_out_of_range++;
		return;
	}
	if (n->have_sample) {
		int32_t delta = (int32_t)((uint32_t)raw - (uint32_t)n->pos_raw);
		double dt_s = (double)(int64_t)(t_us - n->tpdo1_us) * 1e-6;
		if (!(dt_s > 0))
			dt_s = m->cfg.sync_period_us * 1e-6;
		double max_counts = 2.0 * m->cfg.max_speed_rad_s * m->counts_per_rad * dt_s + 1000.0;
		if (fabs((double)delta) > max_counts && ++n->pos_rejects < POS_RESYNC_AFTER) {
			m->stats.rx_out_of_range++;
			return;
		}
		n->pos_counts += delta;
	} else {
		n->pos_counts = raw;
	}
	n->pos_rejects = 0;
	n->pos_raw = raw;
	n->statusword = sw;
	n->state = st;
	n->current_permille = cur;
	n->tpdo1_us = t_us;
	/* Sampled at the last SYNC (TPDO1 is synchronous); before the first, on receipt. */
	n->sample_us = m->sync_us && m->sync_us <= t_us ? m->sync_us : t_us;
	n->tpdo1_count++;
	n->have_sample = true;
	n->pdo_lost = false;
	if ((st == CIA402_FAULT || st == CIA402_FAULT_REACTION_ACTIVE) && !n->fault_reset && !n->fault_latched)
		node_latch_fault(n);
	if (st != CIA402_FAULT && st != CIA402_FAULT_REACTION_ACTIVE) {
		n->fault_reset = false;
		n->reset_edges = 0;
	}
}

static void on_tpdo2(struct canopen_master *m, struct canopen_node *n, const struct db_can_frame *f)
{
	if (f->dlc != 6) {
		m->stats.rx_bad_length++;
		return;
	}
	int32_t vel = (int32_t)get_u32(&f->data[0]);
	int16_t temp = (int16_t)get_u16(&f->data[4]);
	double vmax = 2.0 * m->cfg.max_speed_rad_s * m->counts_per_rad;
	if (fabs((double)vel) > vmax) {
		m->stats.rx_out_of_range++;
	} else {
		n->vel_counts_s = vel;
	}
	if (temp < -400 || temp > 2000) { /* -40..200 C: anything else is a broken sensor or frame */
		m->stats.rx_out_of_range++;
	} else {
		n->temperature_dc = temp;
	}
}

static void on_emcy(struct canopen_master *m, struct canopen_node *n, const struct db_can_frame *f)
{
	if (f->dlc != 8) {
		m->stats.rx_bad_length++;
		return;
	}
	m->stats.emcy++;
	n->emcy_count++;
	n->emcy_code = get_u16(&f->data[0]);
	n->emcy_register = f->data[2];
}

static void on_heartbeat(struct canopen_master *m, struct canopen_node *n, const struct db_can_frame *f,
			 uint64_t now_us)
{
	if (f->dlc != 1) {
		m->stats.rx_bad_length++;
		return;
	}
	uint8_t s = f->data[0] & 0x7F; /* bit 7: the node-guarding toggle, unused with heartbeats */
	if (s == CANOPEN_NMT_BOOTUP) {
		m->stats.bootups++;
		n->bootups++;
		n->nmt = CANOPEN_NMT_PREOPERATIONAL;
		if (n->phase == CANOPEN_PHASE_READY) {
			m->stats.unexpected_bootups++; /* the drive reset itself: its set-up is gone */
			node_latch_fault(n);
		}
		node_begin_config(m, n, now_us);
		return;
	}
	if (s != CANOPEN_NMT_STOPPED && s != CANOPEN_NMT_OPERATIONAL && s != CANOPEN_NMT_PREOPERATIONAL) {
		m->stats.rx_out_of_range++;
		return;
	}
	n->nmt = (enum canopen_nmt_state)s;
	n->hb_seen = true;
	n->hb_lost = false;
	n->hb_last_us = now_us;
	if (n->phase == CANOPEN_PHASE_READY && s == CANOPEN_NMT_STOPPED) {
		/* stopped by someone else's NMT: no PDOs until started again */
		m->stats.unexpected_nmt++;
		(void)canopen_nmt_send(m, CANOPEN_NMT_START, n->id);
	}
	if (n->phase == CANOPEN_PHASE_READY && s == CANOPEN_NMT_PREOPERATIONAL &&
	    now_us - n->phase_since_us > 2u * m->cfg.heartbeat_ms * 1000u) {
		/* fell back to pre-operational (a reset whose boot-up we missed): set it up again */
		node_latch_fault(n);
		node_begin_config(m, n, now_us);
	}
}

static struct canopen_node *find_node(struct canopen_master *m, unsigned id)
{
	for (unsigned i = 0; i < m->cfg.n_nodes; i++)
		if (m->node[i].id == id)
			return &m->node[i];
	return NULL;
}

static void bus_recovered(struct canopen_master *m, uint64_t now_us)
{
	m->bus = DB_CAN_STATE_ACTIVE;
	m->stats.bus_restarts++;
	for (unsigned i = 0; i < m->cfg.n_nodes; i++) {
		struct canopen_node *n = &m->node[i];
		n->hb_last_us = now_us; /* grace: the drives' frames were not lost to them, only to us */
		n->tpdo1_us = now_us;
		n->sdo_deadline_us = now_us + m->cfg.sdo_timeout_us;
		n->rpdo2_sent = false;
	}
	m->next_sync_us = now_us;
}

static void bus_off(struct canopen_master *m, uint64_t now_us)
{
	if (m->bus == DB_CAN_STATE_BUS_OFF)
		return;
	m->bus = DB_CAN_STATE_BUS_OFF;
	m->stats.bus_off_events++;
	m->bus_off_since_us = now_us;
	for (unsigned i = 0; i < m->cfg.n_nodes; i++)
		node_latch_fault(&m->node[i]); /* no setpoints reach the legs now */
}

static void on_error_frame(struct canopen_master *m, const struct db_can_frame *f, uint64_t now_us)
{
	m->stats.rx_error_frames++;
	if (f->id & DB_CAN_ERR_BUSOFF) {
		bus_off(m, now_us);
		return;
	}
	if (f->id & DB_CAN_ERR_RESTARTED) {
		if (m->bus == DB_CAN_STATE_BUS_OFF)
			bus_recovered(m, now_us);
		return;
	}
	if ((f->id & DB_CAN_ERR_CRTL) && f->dlc >= 2 && m->bus != DB_CAN_STATE_BUS_OFF) {
		uint8_t d = f->data[1];
		if (d & (DB_CAN_ERR_CRTL_RX_PASSIVE | DB_CAN_ERR_CRTL_TX_PASSIVE)) {
			if (m->bus != DB_CAN_STATE_PASSIVE)
				m->stats.error_passive_events++;
			m->bus = DB_CAN_STATE_PASSIVE;
		} else if (d & (DB_CAN_ERR_CRTL_RX_WARNING | DB_CAN_ERR_CRTL_TX_WARNING)) {
			m->bus = DB_CAN_STATE_WARNING;
		} else if (d & DB_CAN_ERR_CRTL_ACTIVE) {
			m->bus = DB_CAN_STATE_ACTIVE;
		}
	}
}

static void on_frame(struct canopen_master *m, const struct db_can_frame *f, uint64_t now_us)
{
	if (f->flags & DB_CAN_FLAG_ERR) {
		on_error_frame(m, f, now_us);
		return;
	}
	m->stats.rx_frames++;
	if (f->flags & DB_CAN_FLAG_EXT) {
		m->stats.rx_ext++; /* CANopen uses 11-bit ids only */
		return;
	}
	if (f->flags & DB_CAN_FLAG_RTR) {
		m->stats.rx_rtr++;
		return;
	}
	if (f->dlc > 8) {
		m->stats.rx_bad_length++;
		return;
	}
	unsigned fc = f->id & 0x780, nid = f->id & 0x7F;
	struct canopen_node *n = nid ? find_node(m, nid) : NULL;
	if (!n) {
		m->stats.rx_unknown_id++; /* NMT, SYNC, other masters' traffic, nodes we do not drive */
		return;
	}
	switch (fc) {
	case CANOPEN_COB_EMCY: on_emcy(m, n, f); return;
	case CANOPEN_COB_TPDO1:
		if (n->phase == CANOPEN_PHASE_READY)
			on_tpdo1(m, n, f, now_us);
		return;
	case CANOPEN_COB_TPDO2:
		if (n->phase == CANOPEN_PHASE_READY)
			on_tpdo2(m, n, f);
		return;
	case CANOPEN_COB_SDO_TX: sdo_response(m, n, f, now_us); return;
	case CANOPEN_COB_HEARTBEAT: on_heartbeat(m, n, f, now_us); return;
	default:
		m->stats.rx_unknown_id++; /* e.g. an RPDO or SDO request from someone else */
		return;
	}
}

/* ---- control ------------------------------------------------------------------------------- */

static uint16_t controlword_for(const struct canopen_node *n)
{
	enum cia402_state s = n->state;
	switch (n->target) {
	case CANOPEN_TARGET_QUICK_STOP:
		return 0x0002;
	case CANOPEN_TARGET_DISABLED:
		return s == CIA402_QUICK_STOP_ACTIVE ? 0x0000 : 0x0006;
	case CANOPEN_TARGET_ENABLED:
	default:
		break;
	}
	switch (s) {
	case CIA402_FAULT:
	case CIA402_FAULT_REACTION_ACTIVE:
		if (!n->fault_reset)
			return 0x0006;
		/* Fault reset acts on the rising edge of bit 7: raise it, and hold it until a statusword
		 * sampled after the edge comes back (two TPDO1s: one may have been in flight).  Still
		 * Fault then: drop it for one RPDO2 and try again, a few times at most. */
		if (!(n->sent_controlword & 0x0080))
			return 0x0080;
		return n->tpdo1_count - n->reset_edge_tpdo >= 2 ? 0x0006 : 0x0080;
	case CIA402_READY_TO_SWITCH_ON: return 0x0007;                 /* switch on */
	case CIA402_SWITCHED_ON:
	case CIA402_OPERATION_ENABLED: return 0x000F;                  /* enable operation */
	case CIA402_QUICK_STOP_ACTIVE: return 0x0000;                  /* disable voltage: to SOD */
	case CIA402_SWITCH_ON_DISABLED:
	case CIA402_NOT_READY:
	case CIA402_UNKNOWN:
	default: return 0x0006;                                        /* shutdown */
	}
}

static void node_supervise(struct canopen_master *m, struct canopen_node *n, uint64_t now_us)
{
	switch (n->phase) {
	case CANOPEN_PHASE_WAIT_BOOT:
	case CANOPEN_PHASE_FAILED:
		if (now_us - n->phase_since_us >= m->cfg.boot_timeout_us) {
			(void)canopen_nmt_send(m, CANOPEN_NMT_RESET_COMM, n->id);
			node_set_phase(n, CANOPEN_PHASE_WAIT_BOOT, now_us);
		}
		return;
	case CANOPEN_PHASE_CONFIG:
		if (n->sdo != SDO_IDLE && now_us >= n->sdo_deadline_us) {
			m->stats.sdo_timeouts++;
			sdo_abort(m, n, SDO_ABORT_TIMEOUT);
			sdo_step_failed(m, n, now_us, true);
		}
		return;
	case CANOPEN_PHASE_READY:
		break;
	}
	if (n->hb_seen && !n->hb_lost && now_us - n->hb_last_us >= m->cfg.heartbeat_timeout_ms * 1000u) {
		n->hb_lost = true;
		n->hb_losses++;
		m->stats.heartbeat_losses++;
		node_latch_fault(n);
	}
	if (!n->pdo_lost && now_us > n->tpdo1_us && now_us - n->tpdo1_us > m->cfg.pdo_timeout_us) {
		n->pdo_lost = true;
		m->stats.pdo_timeouts++;
		node_latch_fault(n);
	}
	if (n->state != CIA402_OPERATION_ENABLED)
		n->have_cmd = n->have_cmd && n->target == CANOPEN_TARGET_ENABLED;
	n->controlword = controlword_for(n);
}

static void send_rpdo2(struct canopen_master *m, struct canopen_node *n)
{
	uint8_t d[4];
	put_u16(&d[0], n->controlword);
	put_u16(&d[2], n->torque_permille);
	if (tx(m, CANOPEN_COB_RPDO2 + n->id, 4, d) == 0) {
		if ((n->controlword & 0x0080) && !(n->sent_controlword & 0x0080)) {
			n->reset_edge_tpdo = n->tpdo1_count; /* a fault reset edge went out */
			if (++n->reset_edges > CANOPEN_FAULT_RESET_TRIES) {
				n->fault_reset = false; /* the fault stays: the leg reports it until enable */
				m->stats.fault_reset_failures++;
			}
		}
		n->sent_controlword = n->controlword;
		n->sent_torque_permille = n->torque_permille;
		n->rpdo2_sent = true;
		n->rpdo2_age_syncs = 0;
	}
}

static void send_sync(struct canopen_master *m, uint64_t now_us)
{
	if (tx(m, CANOPEN_COB_SYNC, 0, NULL) == 0) {
		m->stats.sync_sent++;
		m->sync_us = now_us;
	}
	for (unsigned i = 0; i < m->cfg.n_nodes; i++) {
		struct canopen_node *n = &m->node[i];
		if (n->phase != CANOPEN_PHASE_READY || !n->have_sample)
			continue;
		bool live = n->state == CIA402_OPERATION_ENABLED && n->target == CANOPEN_TARGET_ENABLED && n->have_cmd;
		/* Not live (not enabled yet, a fault latched, no setpoint since enable): the target is
		 * where the leg is now, so that whatever state the drive is in it never jumps to an
		 * old setpoint (the walk turns legs full circles: an old one may be turns away). */
		int64_t target = live ? n->cmd_counts : n->pos_counts;
		uint8_t d[8];
		put_u32(&d[0], (uint32_t)(uint64_t)target); /* modulo 2^32: the drive's position wraps too */
		put_u32(&d[4], (uint32_t)(live ? n->vel_offset_counts_s : 0));
		(void)tx(m, CANOPEN_COB_RPDO1 + n->id, 8, d);
		if (m->cfg.rpdo2_refresh_syncs && ++n->rpdo2_age_syncs >= m->cfg.rpdo2_refresh_syncs)
			n->rpdo2_sent = false;
	}
}

/* ---- public -------------------------------------------------------------------------------- */

int canopen_master_init(struct canopen_master *m, const struct canopen_master_config *cfg,
			struct db_can_port *port, char *err)
{
	memset(m, 0, sizeof(*m));
	if (!cfg->n_nodes || cfg->n_nodes > CANOPEN_MAX_NODES) {
		snprintf(err, 256, "canopen: %u nodes (1..%d)", cfg->n_nodes, CANOPEN_MAX_NODES);
		return -EINVAL;
	}
	for (unsigned i = 0; i < cfg->n_nodes; i++) {
		if (cfg->node_id[i] < 1 || cfg->node_id[i] > 127) {
			snprintf(err, 256, "canopen: node id %u of leg %u outside 1..127", cfg->node_id[i], i);
			return -EINVAL;
		}
		for (unsigned j = 0; j < i; j++)
			if (cfg->node_id[j] == cfg->node_id[i]) {
				snprintf(err, 256, "canopen: node id %u used twice", cfg->node_id[i]);
				return -EINVAL;
			}
		if (cfg->direction[i] != 1 && cfg->direction[i] != -1) {
			snprintf(err, 256, "canopen: direction of leg %u is %d (+1 or -1)", i, cfg->direction[i]);
			return -EINVAL;
		}
	}
	if (cfg->sync_period_us < 1000 || cfg->sync_period_us > 255000 || !cfg->heartbeat_ms ||
	    cfg->heartbeat_timeout_ms <= cfg->heartbeat_ms || !cfg->sdo_timeout_us || !cfg->boot_timeout_us ||
	    cfg->pdo_timeout_us < cfg->sync_period_us) {
		snprintf(err, 256, "canopen: timing out of range (SYNC 1..255 ms, heartbeat timeout > period, "
				   "PDO timeout >= SYNC period)");
		return -EINVAL;
	}
	if (!(cfg->gear_ratio > 0) || !cfg->encoder_counts_per_rev || !(cfg->max_speed_rad_s > 0)) {
		snprintf(err, 256, "canopen: gear ratio, encoder counts and max speed must be positive");
		return -EINVAL;
	}
	double load = canopen_bus_load_worst(cfg);
	if (load > 0.70) {
		snprintf(err, 256, "canopen: worst-case bus load %.2f > 0.70 at SYNC %u us: lower the rate", load,
			 cfg->sync_period_us);
		return -EINVAL;
	}
	m->cfg = *cfg;
	m->port = port;
	m->counts_per_rad = cfg->encoder_counts_per_rev * cfg->gear_ratio / two_pi;
	m->bus = DB_CAN_STATE_ACTIVE;
	for (unsigned i = 0; i < cfg->n_nodes; i++) {
		struct canopen_node *n = &m->node[i];
		n->id = cfg->node_id[i];
		n->nmt = CANOPEN_NMT_UNKNOWN;
		n->torque_permille = 1000;
		build_script(m, n);
	}
	return 0;
}

void canopen_master_start(struct canopen_master *m, uint64_t now_us)
{
	m->started = true;
	m->next_sync_us = now_us + m->cfg.sync_period_us;
	m->last_state_poll_us = now_us;
	for (unsigned i = 0; i < m->cfg.n_nodes; i++)
		node_set_phase(&m->node[i], CANOPEN_PHASE_WAIT_BOOT, now_us);
	(void)canopen_nmt_send(m, CANOPEN_NMT_RESET_COMM, 0); /* all nodes: each answers with boot-up */
}

static void poll_state(struct canopen_master *m, uint64_t now_us)
{
	bool due = m->cfg.state_poll_us && now_us - m->last_state_poll_us >= m->cfg.state_poll_us;
	if (!due)
		return;
	m->last_state_poll_us = now_us;
	enum db_can_state st;
	if (db_can_state(m->port, &st) != 0)
		return; /* -ENOTSUP (vcan): the error frames are all we know */
	if (st == DB_CAN_STATE_BUS_OFF)
		bus_off(m, now_us);
	else if (m->bus == DB_CAN_STATE_BUS_OFF && (st == DB_CAN_STATE_ACTIVE || st == DB_CAN_STATE_WARNING))
		bus_recovered(m, now_us); /* restarted by the kernel (restart-ms) without telling us */
	else if (st == DB_CAN_STATE_PASSIVE && m->bus != DB_CAN_STATE_PASSIVE) {
		m->stats.error_passive_events++;
		m->bus = st;
	} else if (st == DB_CAN_STATE_ACTIVE || st == DB_CAN_STATE_WARNING)
		m->bus = st;
}

void canopen_master_process(struct canopen_master *m, uint64_t now_us)
{
	if (!m->started)
		return;
	struct db_can_frame f;
	for (unsigned k = 0; k < CANOPEN_RX_PER_PROCESS && db_can_recv(m->port, &f) == 0; k++)
		on_frame(m, &f, now_us);
	poll_state(m, now_us);
	if (m->bus == DB_CAN_STATE_BUS_OFF) {
		if (now_us - m->bus_off_since_us >= m->cfg.bus_off_restart_us) {
			m->bus_off_since_us = now_us; /* try again after as long if this does not work */
			int rc = db_can_restart(m->port);
			(void)rc; /* 0: a RESTARTED error frame follows; -ENOTSUP: the kernel restarts it */
		}
		return;
	}
	for (unsigned i = 0; i < m->cfg.n_nodes; i++) {
		struct canopen_node *n = &m->node[i];
		node_supervise(m, n, now_us);
		if (n->phase == CANOPEN_PHASE_READY && n->have_sample &&
		    (!n->rpdo2_sent || n->controlword != n->sent_controlword ||
		     n->torque_permille != n->sent_torque_permille))
			send_rpdo2(m, n);
	}
	if (now_us >= m->next_sync_us) {
		send_sync(m, now_us);
		m->next_sync_us += m->cfg.sync_period_us;
		if (m->next_sync_us <= now_us) /* late by more than a period: do not burst */
			m->next_sync_us = now_us + m->cfg.sync_period_us;
	}
}

static bool node_ready(const struct canopen_node *n)
{
	return n->phase == CANOPEN_PHASE_READY && n->have_sample && !n->hb_lost && !n->pdo_lost;
}

bool canopen_master_all_ready(const struct canopen_master *m)
{
	if (m->bus == DB_CAN_STATE_BUS_OFF)
		return false;
	for (unsigned i = 0; i < m->cfg.n_nodes; i++)
		if (!node_ready(&m->node[i]))
			return false;
	return true;
}

int canopen_master_enable(struct canopen_master *m, unsigned i)
{
	if (i >= m->cfg.n_nodes)
		return -EINVAL;
	struct canopen_node *n = &m->node[i];
	if (m->bus == DB_CAN_STATE_BUS_OFF || !node_ready(n))
		return -EIO;
	if (n->target != CANOPEN_TARGET_ENABLED || n->fault_latched)
		n->have_cmd = false;
	n->fault_reset = n->fault_latched || n->state == CIA402_FAULT || n->state == CIA402_FAULT_REACTION_ACTIVE;
	n->reset_edges = 0;
	n->fault_latched = false;
	n->target = CANOPEN_TARGET_ENABLED;
	return 0;
}

int canopen_master_disable(struct canopen_master *m, unsigned i)
{
	if (i >= m->cfg.n_nodes)
		return -EINVAL;
	m->node[i].target = CANOPEN_TARGET_DISABLED;
	m->node[i].have_cmd = false;
	return 0;
}

int canopen_master_quick_stop(struct canopen_master *m, unsigned i)
{
	if (i >= m->cfg.n_nodes)
		return -EINVAL;
	m->node[i].target = CANOPEN_TARGET_QUICK_STOP;
	m->node[i].have_cmd = false;
	return 0;
}

int64_t canopen_rad_to_counts(const struct canopen_master *m, unsigned i, double angle_rad)
{
	double c = angle_rad * m->counts_per_rad * m->cfg.direction[i];
	if (c > 9.0e18)
		c = 9.0e18;
	if (c < -9.0e18)
		c = -9.0e18;
	return (int64_t)llround(c) + m->cfg.zero_offset_counts[i];
}

double canopen_counts_to_rad(const struct canopen_master *m, unsigned i, int64_t counts)
{
	return (double)(counts - m->cfg.zero_offset_counts[i]) * m->cfg.direction[i] / m->counts_per_rad;
}

int canopen_master_set_target(struct canopen_master *m, unsigned i, double angle_rad, double velocity_ff_rad_s,
			      double torque_limit_n_m)
{
	if (i >= m->cfg.n_nodes)
		return -EINVAL;
	if (!isfinite(angle_rad) || !isfinite(velocity_ff_rad_s) || !(torque_limit_n_m >= 0) ||
	    fabs(angle_rad) > 1e9)
		return -EINVAL;
	struct canopen_node *n = &m->node[i];
	if (n->target != CANOPEN_TARGET_ENABLED || n->fault_latched)
		return -EPERM;
	n->cmd_counts = canopen_rad_to_counts(m, i, angle_rad);
	n->vel_offset_counts_s = clamp_i32(velocity_ff_rad_s * m->counts_per_rad * m->cfg.direction[i]);
	/* per mille of the motor's rated torque seen through the gearbox (efficiency not counted:
	 * the limit errs on the generous side by 1/eta) */
	double rated_leg_n_m = (n->rated_torque_mnm ? n->rated_torque_mnm : 1000) * 1e-3 * m->cfg.gear_ratio;
	double pm = torque_limit_n_m / rated_leg_n_m * 1000.0;
	n->torque_permille = (uint16_t)(pm > 65535.0 ? 65535 : lround(pm));
	n->have_cmd = true;
	return 0;
}

int canopen_master_get(const struct canopen_master *m, unsigned i, struct canopen_drive_state *st)
{
	if (i >= m->cfg.n_nodes)
		return -EINVAL;
	const struct canopen_node *n = &m->node[i];
	if (!n->have_sample)
		return -EAGAIN;
	st->ready = node_ready(n) && m->bus != DB_CAN_STATE_BUS_OFF;
	st->state = n->state;
	st->fault = n->fault_latched || n->state == CIA402_FAULT || n->state == CIA402_FAULT_REACTION_ACTIVE ||
		    !st->ready;
	st->angle_rad = canopen_counts_to_rad(m, i, n->pos_counts);
	st->velocity_rad_s = (double)n->vel_counts_s * m->cfg.direction[i] / m->counts_per_rad;
	st->current_a = n->current_permille * 1e-3 * (n->rated_current_ma * 1e-3) * m->cfg.direction[i];
	st->temperature_c = n->temperature_dc * 0.1;
	st->timestamp_us = n->sample_us;
	st->emcy_code = n->emcy_code;
	st->emcy_count = n->emcy_count;
	return 0;
}
