#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The HIL environment's I2C bus: i2c-stub loads with a chip at 0x76 (the MS5837's address), i2c-dev
# gives its adapter a /dev/i2c-N node, and SMBus byte and word writes read back through it; an
# address with no chip is refused.  i2c_ms5837.sh runs the MS5837 driver on it.
. tools/hil/testlib.sh
hil_need modprobe i2cset i2cget
chip=0x76

if [ -d /sys/module/i2c_stub ]; then
  # Natively it may be loaded already, with other chips: then it cannot be ours.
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
hil_wait 20 find_bus || hil_fail "no adapter named 'SMBus stub driver' in /sys/bus/i2c/devices"
find_bus
hil_wait 20 test -c "/dev/i2c-$bus" || hil_fail "/dev/i2c-$bus did not appear (i2c-dev)"
echo "i2c-stub is bus $bus, /dev/i2c-$bus"

i2cset -y "$bus" $chip 0x1e 0x5a b || hil_fail "byte write to $chip failed"
hil_expect_eq "byte read back from register 0x1e" 0x5a "$(i2cget -y "$bus" $chip 0x1e b)"
i2cset -y "$bus" $chip 0xa2 0x1234 w || hil_fail "word write to $chip failed"
hil_expect_eq "word read back from register 0xa2" 0x1234 "$(i2cget -y "$bus" $chip 0xa2 w)"
if i2cget -y "$bus" 0x77 0x00 b > /dev/null 2>&1; then
  hil_fail "a read from 0x77, where there is no chip, succeeded"
fi
echo "ok: chip $chip on /dev/i2c-$bus reads back bytes and words; 0x77 is absent"
