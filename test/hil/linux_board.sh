#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The unmodified control stack on its linux board, every device through its real Linux backend:
# the six drives over SocketCAN on vcan0, the MIP IMU on a serial line (a pty), the MS5837 depth
# sensor and the SSD1306 OLED on I2C (the simulator's chips behind its I2C host), the operator
# console on a serial line (a pty), MAVLink on UDP.  divebuddy-sim plays that hardware (a level
# robot at rest at the surface).  Checks: the drives boot and are configured by the control
# stack's CANopen master (candump), the IMU streams, the depth sensor converts, the control stack
# leaves BOOT for DISARMED ("sensors ready") on the serial console and draws on the OLED; then,
# commanded over signed MAVLink by divebuddy-cmd as the vision stack, it arms (all six drives to
# Operation Enabled over CAN), swims (setpoints moving on the wire), and when drive HL faults with
# an EMCY it stops that leg and surfaces on the other five.
. tools/hil/testlib.sh
hil_need candump awk
hil_setup divebuddy-sim divebuddy-control divebuddy-keygen

hil_board_config "$dir" || hil_fail "cannot write the configuration"
cp "$dir/hardware.ini" "$HIL_ARTEFACTS/linux_board.hardware.ini"

log=$HIL_ARTEFACTS/linux_board.candump.log
candump -L -d -r 8388608 vcan0 > "$log" &
dumppid=$!
pids="$pids $dumppid"
hil_wait 20 hil_can_listening vcan0 || hil_fail "candump never started listening on vcan0"
# Drive HL's EMCY (0x080 + 13) on its own, filtered by the kernel: a few frames, so this log is
# complete even when the full one falls behind on a loaded machine.
emcy_log=$HIL_ARTEFACTS/linux_board.emcy.log
candump -L vcan0,08D:7FF > "$emcy_log" &
emcypid=$!
pids="$pids $emcypid"
# Drive HL (leg 2) faults 14 s into the emulation, while the robot swims.
"$bin/divebuddy-sim" --emulate-drives vcan0 --emulate-devices "$dir" --for 60 --drive-faults '14 fault 2' \
  > "$HIL_ARTEFACTS/linux_board.sim.log" 2>&1 &
simpid=$!
pids="$pids $simpid"
hil_wait 20 grep -q 'devices in' "$HIL_ARTEFACTS/linux_board.sim.log" ||
  hil_fail "the simulator's devices did not come up: $(cat "$HIL_ARTEFACTS/linux_board.sim.log")"

"$bin/divebuddy-control" --config "$dir/control.ini" --backend linux --hardware "$dir/hardware.ini" --key "$dir/key" --rt-priority 0 \
  --udp-port 127.0.0.1:14660 --udp-peer 127.0.0.1:14661 \
  --run-for 24 --stats-json "$HIL_ARTEFACTS/linux_board.stats.json" > "$HIL_ARTEFACTS/linux_board.control.log" 2>&1 &
ctlpid=$!
pids="$pids $ctlpid"
# As the vision stack: wait for the drives, arm, a depth target and forward, then the fault.
"$bin/divebuddy-cmd" --key "$dir/key" wait 3 arm depth 0.5 surge 0.6 expect 'mode SWIM' 6 wait 2 \
  expect 'failsafe drive: surface' 10 expect 'leg HL stopped: drive failed' 3 disarm \
  > "$HIL_ARTEFACTS/linux_board.cmd.log" 2>&1
cmd_rc=$?
wait "$ctlpid" || hil_fail "divebuddy-control on the linux board failed: $(cat "$HIL_ARTEFACTS/linux_board.control.log")"
cat "$HIL_ARTEFACTS/linux_board.cmd.log"
[ "$cmd_rc" -eq 0 ] || hil_fail "the commanded dive did not go as expected (divebuddy-cmd exit $cmd_rc)"
kill -INT "$simpid"; wait "$simpid" 2> /dev/null
hil_candump_stop "$dumppid" "$log"
hil_candump_stop "$emcypid" "$emcy_log"
cat "$HIL_ARTEFACTS/linux_board.control.log"
grep '^\[control\]\|^divebuddy-sim:' "$HIL_ARTEFACTS/linux_board.sim.log"

# The control stack's own CANopen master on the wire.
grep -q ' vcan0 000#8200$' "$log" || hil_fail "the control stack sent no NMT reset communication"
for node in 11 12 13 14 15 16; do
  grep -q " vcan0 000#01$(printf '%02X' "$node")\$" "$log" || hil_fail "node $node was not started (NMT)"
  grep -q " vcan0 $(printf '%03X' $((0x180 + node)))#" "$log" || hil_fail "no TPDO1 from node $node"
done
grep -q ' vcan0 080#$' "$log" || hil_fail "no SYNC from the control stack"
# Armed: Operation Enabled statuswords (0x..37 in TPDO1's first byte) from every drive, and moving
# setpoints (RPDO1 targets of FL taking more than a few values while it swam).
for node in 11 12 13 14 15 16; do
  grep -q " vcan0 $(printf '%03X' $((0x180 + node)))#37" "$log" || hil_fail "node $node never reported Operation Enabled"
done
targets=$(grep ' vcan0 20B#' "$log" | cut -d'#' -f2 | cut -c1-8 | sort -u | wc -l)
[ "$targets" -gt 50 ] || hil_fail "FL's setpoint took only $targets values: the legs did not swim"
grep -q ' vcan0 08D#1023' "$emcy_log" || hil_fail "no EMCY 0x2310 (over-current) from drive HL (0x08D) on the wire: $(cat "$emcy_log")"
# Its sensors, and its mode on the serial console.
grep -q '^\[control\].*sensors ready' "$HIL_ARTEFACTS/linux_board.sim.log" ||
  hil_fail "the control stack never reported its sensors ready on the console"
sed -n '/leg HL stopped/,$p' "$HIL_ARTEFACTS/linux_board.sim.log" | grep -q '^\[control\].*mode \(SURFACE\|DISARMED\)' ||
  grep -q '^\[control\].*mode SURFACE (failsafe)' "$HIL_ARTEFACTS/linux_board.sim.log" ||
  hil_fail "the control stack did not surface after the drive fault (console)"
! grep -q 'failsafe \(imu\|depth_sensor\|overrun\)' "$HIL_ARTEFACTS/linux_board.sim.log" ||
  hil_fail "a sensor or loop failsafe fired: the run is not the one this test means: $(grep failsafe "$HIL_ARTEFACTS/linux_board.sim.log")"
packets=$(sed -n 's/.*imu packets \([0-9]*\).*/\1/p' "$HIL_ARTEFACTS/linux_board.sim.log")
[ "${packets:-0}" -ge 100 ] || hil_fail "the IMU streamed ${packets:-0} packets (8 s at 100 Hz)"
oled=$(sed -n 's/.*oled data bytes \([0-9]*\).*/\1/p' "$HIL_ARTEFACTS/linux_board.sim.log")
[ "${oled:-0}" -gt 1024 ] || hil_fail "nothing drawn on the OLED after its blank power-up frame (${oled:-0} bytes)"
cp "$dir/oled.png" "$HIL_ARTEFACTS/linux_board.oled.png" 2> /dev/null || hil_fail "no oled.png"
echo "ok: the control stack ran on its linux board (drives over SocketCAN, IMU and console on serial lines, depth and OLED on I2C), armed, swam and surfaced on five legs when HL faulted"
