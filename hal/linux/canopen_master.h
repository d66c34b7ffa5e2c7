/* SPDX-License-Identifier: Apache-2.0 */
/*
 * CANopen master for the six leg drives: CiA 301 (NMT, boot-up, heartbeat consumer, SYNC producer,
 * SDO client, PDOs configured by SDO at start-up, EMCY consumer) and the CiA 402 drive profile
 * (state machine to Operation Enabled, fault reset, quick stop, cyclic synchronous position).
 * docs/hardware.md has the node ids, the PDO maps, the SYNC rate and the bus-load budget.
 *
 * Runs on any CAN port (hal_can.h): SocketCAN on the robot, the in-memory bus in tests.  All state
 * is in struct canopen_master, sized by constants: nothing is allocated, nothing blocks.  The loop
 * calls canopen_master_process() every tick with the time; it drains what was received, runs the
 * SDO transfers, the timers, and sends SYNC and the RPDOs when due.
 *
 * Bad input (wrong length, unknown id, out-of-range value, SDO protocol error) is counted in
 * canopen_master_stats and otherwise ignored.
 *
 * Units at this interface are the leg's (radians, rad/s, N*m, A, deg C); the drive's are encoder
 * counts (motor side, before the gearbox), counts/s, per mille of rated torque and current, and
 * 0.1 deg C.  Positions are modulo 2^32 counts on the wire and unwrapped here, so a leg may turn
 * for ever (the land gait recirculates).
 */
#ifndef HAL_LINUX_CANOPEN_MASTER_H
#define HAL_LINUX_CANOPEN_MASTER_H

#include <stdbool.h>
#include <stdint.h>

#include "hal_can.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CANOPEN_MAX_NODES 6
#define CANOPEN_MAX_SDO_STEPS 48
#define CANOPEN_NAME_LEN 32

/* ---- the wire: function codes (CiA 301 predefined connection set) and the objects we use ---- */
#define CANOPEN_COB_NMT       0x000u
#define CANOPEN_COB_SYNC      0x080u
#define CANOPEN_COB_EMCY      0x080u /* + node id */
#define CANOPEN_COB_TPDO1     0x180u
#define CANOPEN_COB_RPDO1     0x200u
#define CANOPEN_COB_TPDO2     0x280u
#define CANOPEN_COB_RPDO2     0x300u
#define CANOPEN_COB_SDO_TX    0x580u /* server -> client */
#define CANOPEN_COB_SDO_RX    0x600u /* client -> server */
#define CANOPEN_COB_HEARTBEAT 0x700u

enum canopen_nmt_cmd {
	CANOPEN_NMT_START = 0x01,
	CANOPEN_NMT_STOP = 0x02,
	CANOPEN_NMT_PREOP = 0x80,
	CANOPEN_NMT_RESET_NODE = 0x81,
	CANOPEN_NMT_RESET_COMM = 0x82,
};

/* NMT state as a heartbeat reports it. */
enum canopen_nmt_state {
	CANOPEN_NMT_BOOTUP = 0x00,
	CANOPEN_NMT_STOPPED = 0x04,
	CANOPEN_NMT_OPERATIONAL = 0x05,
	CANOPEN_NMT_PREOPERATIONAL = 0x7F,
	CANOPEN_NMT_UNKNOWN = 0xFF,
};

/* Object dictionary entries (index << 8 | subindex is how the tables write them). */
#define CIA402_OBJ_CONTROLWORD   0x6040
#define CIA402_OBJ_STATUSWORD    0x6041
#define CIA402_OBJ_QUICKSTOP_OPT 0x605A
#define CIA402_OBJ_MODE          0x6060
#define CIA402_OBJ_MODE_DISPLAY  0x6061
#define CIA402_OBJ_POSITION      0x6064 /* position actual value, counts, INTEGER32 */
#define CIA402_OBJ_VELOCITY      0x606C /* velocity actual value, counts/s, INTEGER32 */
#define CIA402_OBJ_MAX_TORQUE    0x6072 /* per mille of rated torque, UNSIGNED16 */
#define CIA402_OBJ_RATED_CURRENT 0x6075 /* mA, UNSIGNED32 */
#define CIA402_OBJ_RATED_TORQUE  0x6076 /* mN*m, UNSIGNED32 */
#define CIA402_OBJ_TORQUE        0x6077 /* torque actual, per mille of rated, INTEGER16 */
#define CIA402_OBJ_CURRENT       0x6078 /* current actual, per mille of rated, INTEGER16 */
#define CIA402_OBJ_TARGET_POS    0x607A /* counts, INTEGER32 */
#define CIA402_OBJ_VEL_OFFSET    0x60B1 /* counts/s, INTEGER32 */
#define CIA402_OBJ_INTERP_PERIOD 0x60C2 /* :01 value, :02 exponent (s): the SYNC period */
#define CIA402_OBJ_ERROR_CODE    0x603F
#define DB_OBJ_TEMPERATURE       0x2010 /* manufacturer: drive/winding temperature, 0.1 C, INTEGER16 */
#define CIA402_DEVICE_PROFILE    402u   /* 0x1000 bits 0..15 */
#define CIA402_MODE_CSP          8

enum cia402_state {
	CIA402_UNKNOWN = 0,
	CIA402_NOT_READY,
	CIA402_SWITCH_ON_DISABLED,
	CIA402_READY_TO_SWITCH_ON,
	CIA402_SWITCHED_ON,
	CIA402_OPERATION_ENABLED,
	CIA402_QUICK_STOP_ACTIVE,
	CIA402_FAULT_REACTION_ACTIVE,
	CIA402_FAULT,
};

/* Decode a statusword (CiA 402 table of bits 0..3, 5, 6). */
enum cia402_state cia402_decode(uint16_t statusword);
const char *cia402_state_name(enum cia402_state s);
/* The CiA 301 class of an emergency error code ("current", "temperature", "communication"...). */
const char *canopen_emcy_class(uint16_t error_code);

/* ---- configuration ------------------------------------------------------------------------- */

/* tunable: fault reset edges sent for one fault before the master gives up (enable retries) */
#define CANOPEN_FAULT_RESET_TRIES 5

struct canopen_master_config {
	unsigned n_nodes;                      /* 1..CANOPEN_MAX_NODES */
	uint8_t node_id[CANOPEN_MAX_NODES];    /* 1..127: config/aqua.ini [legs] can_node_id */
	int8_t direction[CANOPEN_MAX_NODES];   /* +1 or -1: drive's positive sense vs the leg's */
	int32_t zero_offset_counts[CANOPEN_MAX_NODES]; /* drive position at leg angle 0 */
	uint32_t sync_period_us;               /* SYNC and RPDO/TPDO cycle: see CANOPEN_SYNC_PERIOD_US */
	uint32_t bitrate_bps;                  /* for the load budget: 1000000 */
	uint16_t heartbeat_ms;                 /* written to each drive's 0x1017 */
	uint16_t heartbeat_timeout_ms;         /* consumer: a node silent this long is lost */
	uint32_t sdo_timeout_us;               /* one SDO request without answer */
	unsigned sdo_retries;                  /* per step, then the node's start-up has failed */
	uint32_t boot_timeout_us;              /* no boot-up: reset that node again after this */
	uint32_t bus_off_restart_us;           /* bus-off: wait this long, then restart */
	uint32_t pdo_timeout_us;               /* no TPDO1 this long from an operational node: lost */
	unsigned rpdo2_refresh_syncs;          /* controlword RPDO (event-driven) resent this often anyway */
	uint32_t state_poll_us;                /* ask the port for the controller state; 0 (the
	                                          default) never: on SocketCAN that is a netlink round
	                                          trip that can block behind RTNL, so the loop relies
	                                          on the error frames (bus-off, passive, restarted) */
	/* units: config/aqua.ini [motor] gear_ratio, max_speed_rad_s; encoder: see the default */
	double gear_ratio;
	uint32_t encoder_counts_per_rev;       /* motor side, after quadrature */
	double max_speed_rad_s;                /* at the leg: faster samples are out of range */
};

/* tunable: defaults; canopen_master_config_default fills these. */
#define CANOPEN_SYNC_PERIOD_US 4000u  /* 250 Hz: 6 drives fit 1 Mbit/s at <= 70 % (docs/hardware.md) */
#define CANOPEN_HEARTBEAT_MS 50u
#define CANOPEN_HEARTBEAT_TIMEOUT_MS 125u /* 2.5 producer periods: one lost heartbeat is not a loss */
#define CANOPEN_ENCODER_COUNTS_PER_REV 4096u /* plausible: 1024-line encoder x 4; not yet in aqua.ini */

/* The defaults above, node ids 11..16 (aqua.ini), gear ratio 100, direction +1. */
void canopen_master_config_default(struct canopen_master_config *cfg);

/*
 * Worst-case bus load of the cyclic traffic this configuration produces, as a fraction of the
 * bitrate: SYNC + per node RPDO1, TPDO1, TPDO2 every SYNC, RPDO2 every rpdo2_refresh_syncs, the
 * heartbeats; every frame with its maximum stuffing.  docs/hardware.md shows the sum.
 */
double canopen_bus_load_worst(const struct canopen_master_config *cfg);

/* ---- runtime ------------------------------------------------------------------------------- */

enum canopen_node_phase {
	CANOPEN_PHASE_WAIT_BOOT = 0, /* reset sent, waiting for the boot-up message */
	CANOPEN_PHASE_CONFIG,        /* running the start-up SDO script */
	CANOPEN_PHASE_READY,         /* configured and NMT started: PDOs flow */
	CANOPEN_PHASE_FAILED,        /* the script failed; the node is reset again after boot_timeout */
};

enum canopen_target {
	CANOPEN_TARGET_DISABLED = 0, /* power stage off (Ready to Switch On) */
	CANOPEN_TARGET_ENABLED,      /* Operation Enabled, tracking the setpoint */
	CANOPEN_TARGET_QUICK_STOP,   /* quick stop, then (option code 2) Switch On Disabled */
};

enum sdo_step_kind { SDO_STEP_WRITE = 1, SDO_STEP_READ_CHECK, SDO_STEP_READ_STORE, SDO_STEP_READ_STRING };
enum sdo_store { SDO_STORE_DEVICE_TYPE = 1, SDO_STORE_RATED_TORQUE, SDO_STORE_RATED_CURRENT };

struct canopen_sdo_step {
	uint8_t kind; /* enum sdo_step_kind */
	uint8_t sub;
	uint8_t size; /* bytes, 1..4 for expedited */
	uint16_t index;
	uint32_t value; /* WRITE: the value; READ_CHECK: the expected value under mask */
	uint32_t mask;
	uint8_t store; /* READ_STORE: enum sdo_store, where the value goes */
};

enum sdo_client_state { SDO_IDLE = 0, SDO_WAIT_DOWNLOAD, SDO_WAIT_UPLOAD, SDO_WAIT_SEGMENT };

struct canopen_node {
	uint8_t id;
	enum canopen_node_phase phase;
	uint64_t phase_since_us;
	/* SDO client (one channel, one transfer at a time) */
	struct canopen_sdo_step script[CANOPEN_MAX_SDO_STEPS];
	unsigned n_steps, step;
	enum sdo_client_state sdo;
	uint64_t sdo_deadline_us;
	unsigned sdo_tries;
	uint8_t sdo_toggle;
	unsigned str_len;
	/* from the drive's object dictionary */
	uint32_t device_type, rated_torque_mnm, rated_current_ma;
	char device_name[CANOPEN_NAME_LEN];
	/* heartbeat consumer */
	enum canopen_nmt_state nmt;
	bool hb_seen, hb_lost;
	uint64_t hb_last_us;
	/* process data in (TPDO1, TPDO2) */
	bool have_sample;
	uint16_t statusword;
	enum cia402_state state;
	int32_t pos_raw;
	unsigned pos_rejects; /* consecutive implausible jumps: accepted after a few (resync) */
	int64_t pos_counts; /* unwrapped */
	int32_t vel_counts_s;
	int16_t current_permille, temperature_dc;
	uint64_t tpdo1_us;         /* loop time of the last TPDO1 (supervision) */
	uint64_t sample_us;        /* when the drive sampled it: the SYNC it answers (a synchronous
	                              TPDO), in loop time: the state's timestamp */
	bool pdo_lost;
	/* process data out (RPDO1, RPDO2) */
	enum canopen_target target;
	bool have_cmd;             /* a setpoint came since the last enable */
	int64_t cmd_counts;        /* unwrapped: the setpoint */
	int32_t vel_offset_counts_s;
	uint16_t torque_permille, sent_torque_permille;
	uint16_t controlword, sent_controlword;
	bool rpdo2_sent;
	unsigned rpdo2_age_syncs;
	bool fault_latched;        /* drive fault or lost communication; cleared by enable */
	bool fault_reset;          /* enable() asked for a fault reset */
	uint32_t tpdo1_count;      /* TPDO1s taken */
	uint32_t reset_edge_tpdo;  /* tpdo1_count when the last fault reset edge went out */
	unsigned reset_edges;      /* edges sent for this fault */
	/* EMCY consumer */
	uint16_t emcy_code;
	uint8_t emcy_register;
	uint32_t emcy_count;
	uint32_t hb_losses, bootups, config_failures;
};

struct canopen_master_stats {
	uint32_t rx_frames, tx_frames, tx_errors, sync_sent;
	uint32_t rx_unknown_id, rx_bad_length, rx_out_of_range, rx_rtr, rx_ext;
	uint32_t sdo_aborts_rx, sdo_toggle_errors, sdo_timeouts, sdo_unexpected, sdo_check_failures;
	uint32_t emcy, heartbeat_losses, bootups, unexpected_bootups, unexpected_nmt, pdo_timeouts, bad_statusword;
	uint32_t rx_error_frames, bus_off_events, error_passive_events, bus_restarts;
	uint32_t fault_reset_failures; /* a drive still faulted after CANOPEN_FAULT_RESET_TRIES resets */
};

struct canopen_master {
	struct canopen_master_config cfg;
	struct db_can_port *port;
	struct canopen_node node[CANOPEN_MAX_NODES];
	double counts_per_rad; /* at the leg */
	bool started;
	uint64_t next_sync_us, last_state_poll_us;
	uint64_t sync_us;          /* loop time of the last SYNC sent (0: none yet) */
	enum db_can_state bus;
	uint64_t bus_off_since_us;
	bool restart_tried;
	struct canopen_master_stats stats;
};

/* State of one drive in leg units, for the HAL. */
struct canopen_drive_state {
	bool ready;            /* configured, NMT operational, heartbeat and PDOs alive */
	bool fault;            /* drive fault, lost heartbeat / PDOs, bus-off: latched until enable */
	enum cia402_state state;
	double angle_rad, velocity_rad_s, current_a, temperature_c;
	uint64_t timestamp_us; /* when the drive sampled it: the SYNC its TPDO1 answers (loop time) */
	uint16_t emcy_code;
	uint32_t emcy_count;
};

/*
 * Check cfg and set m up on port (the master keeps the pointer; the caller owns the port).
 * -EINVAL and a message in err (256 bytes) for a bad configuration.
 */
int canopen_master_init(struct canopen_master *m, const struct canopen_master_config *cfg,
			struct db_can_port *port, char *err);
/* Reset every node (NMT reset communication) and begin the start-up. */
void canopen_master_start(struct canopen_master *m, uint64_t now_us);
/* Once per loop tick: never blocks, bounded work (at most CANOPEN_RX_PER_PROCESS frames). */
void canopen_master_process(struct canopen_master *m, uint64_t now_us);
#define CANOPEN_RX_PER_PROCESS 128

/* Drive control by node index 0..n_nodes-1.  -EINVAL index out of range. */
int canopen_master_enable(struct canopen_master *m, unsigned i);   /* -EIO: node not ready */
int canopen_master_disable(struct canopen_master *m, unsigned i);
int canopen_master_quick_stop(struct canopen_master *m, unsigned i);
/* Setpoint for the next RPDO1.  -EINVAL non-finite; -EPERM not enabled or fault latched. */
int canopen_master_set_target(struct canopen_master *m, unsigned i, double angle_rad, double velocity_ff_rad_s,
			      double torque_limit_n_m);
/* -EINVAL index; -EAGAIN no TPDO yet. */
int canopen_master_get(const struct canopen_master *m, unsigned i, struct canopen_drive_state *st);
int canopen_nmt_send(struct canopen_master *m, enum canopen_nmt_cmd cmd, uint8_t node_id);
bool canopen_master_all_ready(const struct canopen_master *m);

/* Unit conversion (exposed for tests and the emulator's cross-check). */
int64_t canopen_rad_to_counts(const struct canopen_master *m, unsigned i, double angle_rad);
double canopen_counts_to_rad(const struct canopen_master *m, unsigned i, int64_t counts);

#ifdef __cplusplus
}
#endif
#endif
