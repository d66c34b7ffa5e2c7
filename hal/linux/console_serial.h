/* SPDX-License-Identifier: Apache-2.0 */
/*
 * The operator's serial console over a tty (termios, raw, 8N1): lines out with CR LF, lines in
 * ended by CR, LF or both.  Never blocks: output the tty cannot take now waits in a fixed queue
 * (sent on the next call), a line that does not fit is dropped and counted; input is gathered
 * until a line ends, control bytes are dropped, an overlong line is cut and counted.
 */
#ifndef HAL_LINUX_CONSOLE_SERIAL_H
#define HAL_LINUX_CONSOLE_SERIAL_H

#include <stddef.h>
#include <stdint.h>

#include "hal_console.h"

#ifdef __cplusplus
extern "C" {
#endif

/* tunable: output waiting for the line; at 115200 baud about 0.35 s of text */
#define CONSOLE_SERIAL_OUT_BYTES 4096

struct console_serial_stats {
	uint64_t lines_out, lines_dropped, lines_in, lines_cut, bytes_ignored, write_errors;
	uint64_t read_errors; /* the line hung up or a read failed (the console stays usable for output) */
};

struct console_serial {
	int fd;
	char out[CONSOLE_SERIAL_OUT_BYTES]; /* a ring: [head, head + len) */
	size_t head, len;
	char in[HAL_CONSOLE_LINE_MAX + 1];
	size_t in_len;
	int in_cut;          /* the line being read was too long: drop until its end */
	int last_cr;         /* the previous byte was CR (CR LF is one end of line) */
	char rx[256];        /* read from the tty, not yet looked at: [rx_pos, rx_len) */
	size_t rx_pos, rx_len;
	struct console_serial_stats stats;
};

/* device: e.g. /dev/ttyS0; baud 9600..921600.  0, or -errno with err (256 bytes). */
int console_serial_open(struct console_serial *c, const char *device, int baud, char *err);
void console_serial_close(struct console_serial *c);

/* The hal_console ops (console->priv = c). */
extern const struct hal_console_ops console_serial_ops;

#ifdef __cplusplus
}
#endif
#endif
