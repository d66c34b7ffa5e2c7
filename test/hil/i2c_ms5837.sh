#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The MS5837 driver through the kernel's own I2C path: i2c-stub with a chip at 0x76 behind
# i2c-dev, registers programmed through /dev/i2c-N, the driver's PROM read, CRC check, conversion
# commands and ADC reads as real SMBus transactions (hil-bin/i2c_ms5837 checks the numbers).  The
# moving readings of a real chip need the simulator's emulator instead (i2c_sock.h,
# linux_board.sh): i2c-stub is a static register file.
. tools/hil/testlib.sh
hil_need modprobe
chip=0x76
hil_i2c_stub $chip
"$HIL_BIN/i2c_ms5837" "/dev/i2c-$bus" || hil_fail "the MS5837 driver over i2c-dev did not read what the registers hold"
echo "ok: the MS5837 driver read its PROM, checked its CRC and converted over /dev/i2c-$bus; a bad PROM was refused"
