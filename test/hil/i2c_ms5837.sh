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
if [ -d /sys/module/i2c_stub ]; then
  grep -qi "$chip\|118" /sys/module/i2c_stub/parameters/chip_addr 2> /dev/null ||
    hil_skip "i2c-stub is loaded already without a chip at $chip"
else
  modprobe i2c-stub chip_addr=$chip || hil_fail "modprobe i2c-stub chip_addr=$chip failed"
fi
modprobe i2c-dev || hil_fail "modprobe i2c-dev failed"
find_bus() {
  for a in /sys/bus/i2c/devices/i2c-*; do
    [ "$(cat "$a/name" 2> /dev/null)" = "SMBus stub driver" ] && bus=${a##*/i2c-} && return 0
  done
  return 1
}
bus=
hil_wait 20 find_bus || hil_fail "no i2c-stub adapter"
find_bus
hil_wait 20 test -c "/dev/i2c-$bus" || hil_fail "/dev/i2c-$bus did not appear"
"$HIL_BIN/i2c_ms5837" "/dev/i2c-$bus" || hil_fail "the MS5837 driver over i2c-dev did not read what the registers hold"
echo "ok: the MS5837 driver read its PROM, checked its CRC and converted over /dev/i2c-$bus; a bad PROM was refused"
