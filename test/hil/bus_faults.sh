#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# CAN bus-level faults against the unmodified control stack on its linux board (the devices as in
# linux_board.sh, a robot at rest behind them).  While it swims:
#   - drive FL sends frames with a wrong length, drive ML TPDOs with impossible speed, current
#     and temperature, and drive MR's socket 64 random frames on identifiers no node uses (a
#     foreign device; a random NMT, EMCY or boot-up would be a real one to act on) (divebuddy-sim
#     --drive-faults corrupt / out_of_range / garbage): each is rejected and counted by the
#     CANopen master, no failsafe fires and the drives stay enabled;
#   - then the bus goes off (a CAN_ERR_BUSOFF error frame, sent with can-utils' cansend as a
#     controller's driver would report it): the master stops sending (from its next tick), every
#     drive counts as failed,
#     and the control stack takes the failsafe that fits, drives_lost (stop all: the hull's
#     buoyancy brings it up);
#   - then the controller restarts (CAN_ERR_RESTARTED): the master's SYNC comes back.
# The master's counters come from divebuddy-control's exit summary; the wire from candump (kept:
# bus_faults.candump.log, error frames included).
. tools/hil/testlib.sh
hil_need candump cansend awk chrt
hil_setup divebuddy-sim divebuddy-control divebuddy-keygen divebuddy-cmd
hil_board_config "$dir" || hil_fail "cannot write the configuration"

log=$dir/candump.log
chrt -f 60 candump -L -d -r 8388608 vcan0,0:0,#FFFFFFFF > "$log" &
dumppid=$!
pids="$pids $dumppid"
hil_wait 20 hil_can_listening vcan0 || hil_fail "candump never started listening on vcan0"
"$bin/divebuddy-sim" --emulate-drives vcan0 --emulate-devices "$dir" --for 90 \
  --drive-faults '8 corrupt 0,9 out_of_range 1,10 garbage 4' > "$a.sim.log" 2>&1 &
simpid=$!
pids="$pids $simpid"
hil_wait 20 grep -q 'devices in' "$a.sim.log" || hil_fail "the simulator's devices did not come up: $(cat "$a.sim.log")"
"$bin/divebuddy-control" --config "$dir/control.ini" --backend linux --hardware "$dir/hardware.ini" \
  --key "$dir/key" --rt-priority 0 --udp-port 127.0.0.1:14660 --udp-peer 127.0.0.1:14661 --run-for 36 \
  > "$a.control.log" 2>&1 &
ctlpid=$!
pids="$pids $ctlpid"

# Swim through the bad frames (8-10 s into the emulation; the commands go on for 15 s or more).
"$bin/divebuddy-cmd" --key "$dir/key" wait 3 arm depth 0.5 surge 0.6 expect 'mode SWIM' 6 wait 12 \
  > "$a.cmd.log" 2>&1 || hil_fail "the robot did not arm and swim: $(cat "$a.cmd.log")"
grep -q 'drive 4 garbage' "$a.sim.log" || hil_fail "the bad frames were not sent while it swam: $(tail -5 "$a.sim.log")"
# Only the warnings of what this rig lacks may show, and pilot_input once the commands end.
before=$(grep '^\[control\].*failsafe' "$a.sim.log" |
  grep -v 'failsafe \(hull_sensor\|battery_sensor\): warn$\|failsafe pilot_input: neutral$')
[ -z "$before" ] || hil_fail "bad frames raised a failsafe: $before"

# Bus-off, with a listener for the control stack's answer already up, and the controller's restart
# two seconds later.
"$bin/divebuddy-cmd" --key "$dir/key" wait 1 expect 'failsafe drives_lost: stop all' 8 > "$a.cmd2.log" 2>&1 &
cmdpid=$!
hil_wait 20 grep -q -- '-> wait 1' "$a.cmd2.log" || hil_fail "divebuddy-cmd did not start listening"
cansend vcan0 20000040#0000000000000000 || hil_fail "cansend could not send the bus-off error frame"
wait "$cmdpid" ||
  hil_fail "bus-off did not raise drives_lost: $(tail -3 "$a.cmd2.log"; grep '^\[control\]' "$a.sim.log" | tail -5)"
sleep 2
cansend vcan0 20000100#0000000000000000 || hil_fail "cansend could not send the restarted error frame"
sleep 2
wait "$ctlpid"
ctl_rc=$?
kill -INT "$simpid"; wait "$simpid" 2> /dev/null
hil_candump_stop "$dumppid" "$log"
cp "$log" "$a.candump.log"
cat "$a.cmd.log" "$a.cmd2.log"
grep '^\[control\]\|^divebuddy-sim:' "$a.sim.log"
cat "$a.control.log"
[ "$ctl_rc" -eq 0 ] || hil_fail "divebuddy-control exited $ctl_rc"
! grep -q DROPCOUNT "$log" || hil_fail "candump dropped frames: $(grep DROPCOUNT "$log" | tail -1)"

# The master's counters (divebuddy-control's summary line "can vcan0: ...").
line=$(grep 'divebuddy-control: can vcan0:' "$a.control.log") || hil_fail "no CAN summary from divebuddy-control"
count() { echo "$line" | sed -n "s/.* \([0-9][0-9]*\) $1.*/\1/p"; }
for what in 'bad length' 'out of range' 'unknown id'; do
  n=$(count "$what")
  [ "${n:-0}" -ge 1 ] || hil_fail "the master counted no '$what' frame: $line"
done
hil_expect_eq "bus-off events" 1 "$(count 'bus-off')"
# The wire: the drives answered every SYNC through the bad frames (still Operation Enabled, 0x..37),
# nothing went out while the bus was off, and the SYNC came back after the restart.
# The master reads the error frame at its next tick, behind whatever was queued before it (and
# under emulation a process may wait a few hundred ms for a CPU): a SYNC already due may still go
# out in the first 500 ms, none after that.
awk '
  { t = substr($1, 2, length($1) - 2) + 0 }
  $3 ~ /^20000040#/ { off = 1; t_off = t; next }
  $3 ~ /^20000100#/ { on = 1; off = 0; next }
  { split($3, f, "#") }
  off && f[1] == "080" && t > t_off + 0.5 { during++ }
  on && f[1] == "080" { after++ }
  END { if (!t_off) { print "no bus-off error frame in the log"; exit 1 }
        if (during) { print during " SYNCs sent while bus-off"; exit 1 }
        if (after < 10) { print "only " after + 0 " SYNCs after the restart"; exit 1 } }' "$log" > "$dir/wire" ||
  hil_fail "on the wire: $(cat "$dir/wire")"
# Each drive's last status before the bus-off (its last TPDO1: under emulation the simulator may
# have been off the CPU for tens of ms just then) says Operation Enabled.
sed -n '/ 20000040#/q; p' "$log" > "$dir/before-bus-off.log"
for node in 11 12 15; do
  last=$(grep " vcan0 $(printf '%03X' $((0x180 + node)))#" "$dir/before-bus-off.log" | tail -n 1)
  case $last in *"#37"*) ;; *) hil_fail "node $node was not Operation Enabled before the bus-off: last status '$last'" ;; esac
done
echo "ok: corrupted, out-of-range and random frames rejected and counted without a failsafe; bus-off raised drives_lost, the master fell silent and resumed after the restart"
