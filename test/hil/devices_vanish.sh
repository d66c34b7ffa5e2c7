#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# Every device vanishes at once while the control stack swims on its linux board: the simulator
# playing them is killed (SIGKILL), so the six drives fall silent on vcan0, the IMU's and the
# console's ptys hang up and the I2C host's socket closes under the MS5837 and the OLED.  The
# control stack must neither crash nor stall: it keeps its loop (it stops when its --run-for
# ends, exit 0) and takes the failsafe that fits, the drives lost: stop all, mode FAULT (the hull's
# buoyancy brings it up).  Its answers come over MAVLink (the console is gone).
. tools/hil/testlib.sh
hil_setup divebuddy-sim divebuddy-control divebuddy-keygen divebuddy-cmd
hil_board_config "$dir" || hil_fail "cannot write the configuration"
"$bin/divebuddy-sim" --emulate-drives vcan0 --emulate-devices "$dir" --for 60 > "$a.sim.log" 2>&1 &
simpid=$!
pids="$pids $simpid"
hil_wait 20 grep -q 'devices in' "$a.sim.log" || hil_fail "the simulator's devices did not come up: $(cat "$a.sim.log")"
"$bin/divebuddy-control" --config "$dir/control.ini" --backend linux --hardware "$dir/hardware.ini" --key "$dir/key" \
  --rt-priority 0 --udp-port 127.0.0.1:14660 --udp-peer 127.0.0.1:14661 --run-for 24 \
  --stats-json "$a.stats.json" > "$a.control.log" 2>&1 &
ctlpid=$!
pids="$pids $ctlpid"
"$bin/divebuddy-cmd" --key "$dir/key" wait 3 arm depth 0.5 surge 0.6 expect 'mode SWIM' 6 wait 1 > "$a.cmd.log" 2>&1 ||
  hil_fail "the robot did not arm and swim: $(cat "$a.cmd.log")"
"$bin/divebuddy-cmd" --key "$dir/key" surge 0.6 wait 1 expect 'failsafe drives_lost: stop all' 8 \
  expect 'mode FAULT' 2 > "$a.cmd2.log" 2>&1 &
cmdpid=$!
hil_wait 20 grep -q -- '-> wait 1' "$a.cmd2.log" || hil_fail "divebuddy-cmd did not start listening"
kill -KILL "$simpid"
wait "$simpid" 2> /dev/null
wait "$cmdpid"
cmd_rc=$?
wait "$ctlpid"
ctl_rc=$?
cat "$a.cmd.log" "$a.cmd2.log" "$a.control.log"
[ "$cmd_rc" -eq 0 ] || hil_fail "the control stack did not answer the vanished devices with their failsafes"
[ "$ctl_rc" -eq 0 ] || hil_fail "divebuddy-control exited $ctl_rc after its devices vanished"
grep -q 'stopped after' "$a.control.log" || hil_fail "divebuddy-control did not stop as --run-for said"
# It kept its loop: ticks went on to the end (22 s and more of its 24 s even under emulation's
# missed periods: ticks + missed periods cover the run).
awk -F'[:,]' '{ for (i = 1; i <= NF; i++) { if ($i ~ /"ticks"/) t = $(i + 1); if ($i ~ /"missed_periods"/) m = $(i + 1) } }
  END { exit !(t + m >= 22000) }' "$a.stats.json" || hil_fail "the loop stalled: $(head -c 200 "$a.stats.json")"
echo "ok: every device vanished at once; the control stack kept its loop and stopped all on the lost drives"
