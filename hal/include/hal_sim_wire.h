/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The lockstep wire protocol between divebuddy-sim and its clients: the control stack's HAL sim
 * backend, and the vision stack.  One AF_UNIX SOCK_SEQPACKET connection per client (message
 * boundaries kept, reliable, ordered); same machine, so structs travel in native layout, guarded
 * by a magic, a version and a size check on every message.
 *
 * Control (1 kHz, one exchange per tick):
 *   client HELLO -> sim WELCOME -> sim STEP(t=0) -> client ACT -> sim STEP(t+1ms) -> ...
 *   A STEP carries the sensor state at its time and the MAVLink datagrams that reached the robot
 *   since the last one; an ACT carries the outputs computed from that STEP plus datagrams sent.
 * Vision (at its frame rate, in lockstep with simulated time):
 *   client HELLO(udp_port) -> sim WELCOME -> sim VSTEP -> client VDONE -> sim VSTEP -> ...
 *   A VSTEP says how many datagrams the sim relayed to the client's UDP port since the last one
 *   (the client reads exactly that many before acting); a VDONE says how many the client sent to
 *   the sim's relay port (the sim reads exactly that many).  That count handshake makes the
 *   moment each command reaches the control stack a deterministic function of simulated time.
 *   With a camera, the sim renders each frame into a shared-memory ring (db_frame_ring.h, named
 *   in WELCOME), steps the vision stack at that frame's time and names the frame in the VSTEP;
 *   it renders nothing more until VDONE (frame-lockstep), whose checksum proves what was seen.
 * Either side may send END; the sim sends it when the scenario is over.
 */
#ifndef HAL_SIM_WIRE_H
#define HAL_SIM_WIRE_H

#include <errno.h>
#include <stdint.h>

#include "hal_depth.h"
#include "hal_display.h"
#include "hal_gpio.h"
#include "hal_gps.h"
#include "hal_hull.h"
#include "hal_imu.h"
#include "hal_motor.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SIM_WIRE_MAGIC 0x44425357u /* "WSBD" */
#define SIM_WIRE_VERSION 3
#define SIM_WIRE_MAX_MSG 16384     /* bytes, any message */
#define SIM_WIRE_TICK_US 1000      /* the control tick the simulator steps */

enum sim_wire_type {
	SIM_WIRE_HELLO = 1,
	SIM_WIRE_WELCOME = 2,
	SIM_WIRE_STEP = 3,
	SIM_WIRE_ACT = 4,
	SIM_WIRE_VSTEP = 5,
	SIM_WIRE_VDONE = 6,
	SIM_WIRE_END = 7,
};

enum sim_wire_role { SIM_WIRE_ROLE_CONTROL = 1, SIM_WIRE_ROLE_VISION = 2 };

struct sim_wire_header {
	uint32_t magic;
	uint16_t version;
	uint16_t type;
	uint32_t length; /* whole message, header included */
	uint32_t reserved;
};

struct sim_wire_hello {
	struct sim_wire_header h;
	uint32_t role;
	uint32_t pid;
	uint16_t udp_port; /* vision: where it receives MAVLink (127.0.0.1) */
	uint16_t reserved[3];
};

struct sim_wire_welcome {
	struct sim_wire_header h;
	uint64_t seed;
	uint32_t tick_us;
	uint32_t vision_period_us; /* vision: the lockstep step it gets */
	uint16_t relay_port;       /* vision: where the sim relays MAVLink to the robot */
	uint16_t reserved[3];
	char frame_ring[64];       /* vision: the camera's shared-memory ring, "" = no camera */
};

/* A variable tail of records follows STEP and ACT: datagrams and console lines. */
enum sim_wire_record { SIM_WIRE_REC_DATAGRAM = 1, SIM_WIRE_REC_CONSOLE = 2 };
struct sim_wire_record_header {
	uint16_t kind;
	uint16_t length; /* payload bytes that follow */
};

struct sim_wire_step {
	struct sim_wire_header h;
	uint64_t time_us;
	struct hal_imu_sample imu;
	int32_t imu_status;   /* 0, -EAGAIN (no sample yet) or -EIO */
	int32_t depth_status;
	struct hal_depth_sample depth;
	struct hal_motor_state motor[HAL_MOTOR_LEGS];
	int32_t gpio[HAL_GPIO_LINES];
	struct hal_gps_fix gps;
	double battery_v;
	struct hal_hull_sample hull;
	int32_t hull_status;  /* 0, -EAGAIN (no conversion yet) or -EIO */
	uint32_t records;     /* number of records in the tail */
	uint32_t reserved;
};

struct sim_wire_act {
	struct sim_wire_header h;
	uint64_t time_us;     /* the STEP these outputs answer */
	uint8_t motor_enable[HAL_MOTOR_LEGS]; /* 1 = the control stack wants the drive enabled */
	uint8_t display_dirty;
	uint8_t reserved0;
	struct hal_motor_cmd motor[HAL_MOTOR_LEGS];
	int32_t gpio_out[HAL_GPIO_LINES];
	uint8_t fb[HAL_DISPLAY_FB_BYTES];
	uint32_t records;
	uint32_t reserved;
};

struct sim_wire_vstep {
	struct sim_wire_header h;
	uint64_t time_us;
	uint32_t datagrams_sent; /* relayed to the client's UDP port since the last VSTEP */
	uint32_t reserved;
	uint64_t frame;          /* a new camera frame in the ring (1, 2, ...), 0 = none */
	uint64_t frame_t_us;     /* the time it shows (== time_us) */
};

struct sim_wire_vdone {
	struct sim_wire_header h;
	uint64_t time_us;        /* the VSTEP this answers */
	uint32_t datagrams_sent; /* sent by the client to the relay port while handling it */
	uint32_t finished;       /* 1: the client's job is done (a scripted mission ended) */
	int32_t exit_status;     /* with finished: 0 success, else the reason it failed */
	uint32_t reserved;
	uint64_t frame;          /* the frame the client looked at, 0 = none */
	uint64_t frame_checksum; /* db_frame_checksum() of its pixels as the client read them */
};

struct sim_wire_end {
	struct sim_wire_header h;
	int32_t reason; /* 0 scenario complete, else a negative errno */
	uint32_t reserved;
};

static inline void sim_wire_init(struct sim_wire_header *h, enum sim_wire_type type, uint32_t length)
{
	h->magic = SIM_WIRE_MAGIC;
	h->version = SIM_WIRE_VERSION;
	h->type = (uint16_t)type;
	h->length = length;
	h->reserved = 0;
}

/* 0 when a received buffer of n bytes is a well-formed message of the given type, else -EPROTO. */
static inline int sim_wire_check(const void *buf, long n, enum sim_wire_type type, uint32_t min_len)
{
	const struct sim_wire_header *h = (const struct sim_wire_header *)buf;
	if (n < (long)sizeof *h || h->magic != SIM_WIRE_MAGIC || h->version != SIM_WIRE_VERSION ||
	    h->length != (uint32_t)n || h->type != type || (uint32_t)n < min_len)
		return -EPROTO;
	return 0;
}

#ifdef __cplusplus
}
#endif
#endif
