#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The HIL environment's I2C bus: i2c-stub loads with a chip at 0x76 (the MS5837's address), i2c-dev
# gives its adapter a /dev/i2c-N node, and SMBus byte and word writes read back through it; an
# address with no chip is refused.  i2c_ms5837.sh runs the MS5837 driver on it.
. tools/hil/testlib.sh
hil_need modprobe i2cset i2cget
chip=0x76

hil_i2c_stub $chip
echo "i2c-stub is bus $bus, /dev/i2c-$bus"

i2cset -y "$bus" $chip 0x1e 0x5a b || hil_fail "byte write to $chip failed"
hil_expect_eq "byte read back from register 0x1e" 0x5a "$(i2cget -y "$bus" $chip 0x1e b)"
i2cset -y "$bus" $chip 0xa2 0x1234 w || hil_fail "word write to $chip failed"
hil_expect_eq "word read back from register 0xa2" 0x1234 "$(i2cget -y "$bus" $chip 0xa2 w)"
if i2cget -y "$bus" 0x77 0x00 b > /dev/null 2>&1; then
  hil_fail "a read from 0x77, where there is no chip, succeeded"
fi
echo "ok: chip $chip on /dev/i2c-$bus reads back bytes and words; 0x77 is absent"
