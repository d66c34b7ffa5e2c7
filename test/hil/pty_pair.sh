#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The HIL environment's serial lines: a pseudo-terminal pair carries every byte value both ways in
# raw mode at 115200 baud (the IMU and GPS HIL tests put a device emulator on the master side).
# The work is in pty_pair.c, built by the Makefile into $HIL_BIN.
. tools/hil/testlib.sh
[ -x "$HIL_BIN/pty_pair" ] || hil_fail "$HIL_BIN/pty_pair is not built (make hil builds it)"
[ -c /dev/ptmx ] || hil_fail "no /dev/ptmx"
"$HIL_BIN/pty_pair"
