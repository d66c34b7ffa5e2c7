#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# Bus-level faults against the unmodified control stack on its linux board (the devices as in
# linux_board.sh): while it swims, 4 KB of garbage on the IMU's serial line (resynchronised,
# counted: no failsafe), then drive FR stops its heartbeat on the CAN bus (the drive failsafe:
# that leg stopped, surface on five), then the IMU stalls (the IMU failsafe: surface without
# attitude hold).  Each is answered on the serial console and over MAVLink.
. tools/hil/testlib.sh
hil_setup divebuddy-sim divebuddy-control divebuddy-keygen divebuddy-cmd
hil_board_config "$dir" || hil_fail "cannot write the configuration"
cp "$dir/hardware.ini" "$HIL_ARTEFACTS/linux_board_faults.hardware.ini"

sim_log=$HIL_ARTEFACTS/linux_board_faults.sim.log
"$bin/divebuddy-sim" --emulate-drives vcan0 --emulate-devices "$dir" --for 60 \
  --drive-faults '10 imu_garbage,13 heartbeat_stop 3,19 imu_stall' > "$sim_log" 2>&1 &
simpid=$!
pids="$pids $simpid"
hil_wait 20 grep -q 'devices in' "$sim_log" || hil_fail "the simulator's devices did not come up: $(cat "$sim_log")"
"$bin/divebuddy-control" --config "$dir/control.ini" --backend linux --hardware "$dir/hardware.ini" \
  --key "$dir/key" --rt-priority 0 --udp-port 127.0.0.1:14660 --udp-peer 127.0.0.1:14661 --run-for 26 \
  > "$HIL_ARTEFACTS/linux_board_faults.control.log" 2>&1 &
ctlpid=$!
pids="$pids $ctlpid"
"$bin/divebuddy-cmd" --key "$dir/key" wait 3 arm depth 0.5 surge 0.6 expect 'mode SWIM' 6 \
  expect 'failsafe drive: surface' 14 expect 'leg FR stopped: drive failed' 2 \
  expect 'failsafe imu: surface' 12 disarm > "$HIL_ARTEFACTS/linux_board_faults.cmd.log" 2>&1
cmd_rc=$?
wait "$ctlpid" || hil_fail "divebuddy-control failed: $(cat "$HIL_ARTEFACTS/linux_board_faults.control.log")"
kill -INT "$simpid"; wait "$simpid" 2> /dev/null
cat "$HIL_ARTEFACTS/linux_board_faults.cmd.log"
grep '^\[control\]\|^divebuddy-sim:' "$sim_log"
[ "$cmd_rc" -eq 0 ] || hil_fail "the faults were not answered as expected (divebuddy-cmd exit $cmd_rc)"
# The garbage came 3 s before the heartbeat stop: nothing may have fired between them.
sed -n '/imu_garbage/,/drive 3 heartbeat_stop/p' "$sim_log" | grep -q 'failsafe' &&
  hil_fail "garbage on the IMU's line raised a failsafe: $(sed -n '/imu_garbage/,/heartbeat_stop/p' "$sim_log" | grep failsafe)"
! grep -q 'failsafe \(depth_sensor\|overrun\)' "$sim_log" || hil_fail "an unrelated failsafe fired: $(grep failsafe "$sim_log")"
echo "ok: IMU garbage survived, a lost drive heartbeat stopped FR and surfaced, a stalled IMU raised the IMU failsafe"
