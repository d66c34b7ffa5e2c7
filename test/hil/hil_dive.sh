#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The scripted dive flown through HIL: config/scenarios/first-dive.ini's robot in the simulator's
# ODE physics, played in real time behind its emulated devices (divebuddy-sim --scenario
# --emulate-drives vcan0 --emulate-devices: six CiA 402 drives on vcan0, the MIP IMU and console
# on ptys, the MS5837 and OLED over I2C), the unmodified control stack on its linux board, and the
# vision stack flying config/missions/first-dive.mission (dive to 2 m, hold, swim forward, surface)
# against it over signed MAVLink on UDP.  Then the same scenario on the sim backend (lockstep),
# and the two dives compared from their ground-truth logs (tools/hil/dive_compare.awk): the HIL
# dive must match within 0.5 m RMS, reach the mission's 2 m and surface.  Under QEMU's emulation
# the control stack's loop misses periods and its SYNCs come irregularly, and the HIL dive
# descends slower than the lockstep one (RMS 0.30 m measured on a loaded 2-core machine); the
# figure itself is hil.dive_depth_error_m in make bench.  The CAN bus
# load during the dive is measured from candump's timestamps (tools/hil/can_load.awk).
# Artefacts: hil_dive.candump.log, hil_dive.truth.csv, hil_dive.ref.truth.csv, hil_dive.compare,
# hil_dive.load and the programs' logs.
# hil-timeout: 240
. tools/hil/testlib.sh
hil_need candump awk chrt
hil_setup divebuddy-sim divebuddy-control divebuddy-vision divebuddy-keygen
scenario=config/scenarios/first-dive.ini mission=config/missions/first-dive.mission

hil_board_config "$dir" || hil_fail "cannot write the configuration"
# candump above everything else in real-time priority, writing to memory (the artefacts share is
# 9p, slow under emulation): a starved or blocked candump drops frames, and the load reads low.
log=$dir/candump.log
chrt -f 60 candump -L -d -r 8388608 vcan0 > "$log" &
dumppid=$!
pids="$pids $dumppid"
hil_wait 20 hil_can_listening vcan0 || hil_fail "candump never started listening on vcan0"
# The simulated hardware above the control stack (the drives, the IMU and the sensors are
# processors of their own on the robot), the control stack at its usual SCHED_FIFO.
chrt -f 55 "$bin/divebuddy-sim" --scenario "$scenario" --emulate-drives vcan0 --emulate-devices "$dir" --run-dir "$dir/hil" \
  --for 110 > "$a.sim.log" 2>&1 &
simpid=$!
pids="$pids $simpid"
hil_wait 20 grep -q 'devices in' "$a.sim.log" || hil_fail "the simulator's devices did not come up: $(cat "$a.sim.log")"

"$bin/divebuddy-control" --config "$dir/control.ini" --backend linux --hardware "$dir/hardware.ini" --key "$dir/key" \
  --rt-priority 50 --udp-port 127.0.0.1:14670 --udp-peer 127.0.0.1:14671 --run-for 100 \
  --stats-json "$a.stats.json" > "$a.control.log" 2>&1 &
ctlpid=$!
pids="$pids $ctlpid"
# The mission starts once the control stack has its sensors (it arms only with all six drives
# enabled, which the mission's arm step waits for).
hil_wait 40 grep -q '^\[control\].*sensors ready' "$a.sim.log" ||
  hil_fail "the control stack never reported its sensors ready: $(tail -20 "$a.sim.log") $(cat "$a.control.log")"
"$bin/divebuddy-vision" --mission "$mission" --target 127.0.0.1:14670 --port 14671 --key "$dir/key" \
  > "$a.vision.log" 2>&1
vision_rc=$?
kill -INT "$ctlpid" 2> /dev/null
wait "$ctlpid"
ctl_rc=$?
kill -INT "$simpid" 2> /dev/null
wait "$simpid"
sim_rc=$?
hil_candump_stop "$dumppid" "$log"
cp "$log" "$a.candump.log"
cp "$dir/hil/truth.csv" "$a.truth.csv" 2> /dev/null || hil_fail "the HIL run left no truth log"
grep '^\[control\]\|^divebuddy-sim:' "$a.sim.log"
cat "$a.vision.log"
[ "$vision_rc" -eq 0 ] || hil_fail "the mission failed through HIL (divebuddy-vision exit $vision_rc): $(tail -5 "$a.vision.log")"
[ "$ctl_rc" -eq 0 ] || hil_fail "divebuddy-control exited $ctl_rc: $(tail -20 "$a.control.log")"
[ "$sim_rc" -eq 0 ] || hil_fail "divebuddy-sim exited $sim_rc: $(tail -5 "$a.sim.log")"

# Only the warnings of what this rig lacks (the hull barometer, a battery monitor) may show.
acted=$(grep '^\[control\].*failsafe' "$a.sim.log" | grep -v 'failsafe \(hull_sensor\|battery_sensor\): warn$')
[ -z "$acted" ] || hil_fail "a failsafe fired during the HIL dive: $acted"
lag=$(sed -n 's/.*max lag \([0-9]*\) ms.*/\1/p' "$a.sim.log")
echo "physics max lag behind the wall clock: ${lag:-?} ms"

# The same scenario and mission on the sim backend, in lockstep: flown on the host before the
# guest booted (hil_dive.host; in lockstep under emulation it would take over a minute).
ref=$HIL_HOST/hil_dive
[ -s "$ref/truth.csv" ] || hil_fail "no reference dive from the host ($ref): $(tail -5 "$ref/sim.log" 2> /dev/null)"
grep -q '^\[sim\] PASS' "$ref/sim.log" || hil_fail "the sim-backend reference dive did not pass: $(tail -12 "$ref/sim.log")"
cp "$ref/truth.csv" "$a.ref.truth.csv"
awk -F, -f tools/hil/dive_compare.awk "$a.ref.truth.csv" "$a.truth.csv" > "$a.compare" ||
  hil_fail "the truth logs do not compare (a run never passed 0.5 m, or their rates differ)"
read -r rms max secs ref_max hil_max ref_t0 hil_t0 < "$a.compare"
echo "HIL vs sim-backend depth over $secs s from 0.5 m down: RMS $rms m, max $max m; max depth $hil_max m (sim $ref_max m); dive began at $hil_t0 s (sim $ref_t0 s)"
awk -v m="$hil_max" 'BEGIN { exit !(m >= 1.8 && m <= 3.0) }' || hil_fail "the HIL dive reached $hil_max m, not the mission's 2 m"
awk -v s="$secs" 'BEGIN { exit !(s >= 15) }' || hil_fail "only $secs s of the two dives overlap"
awk -v r="$rms" 'BEGIN { exit !(r <= 0.5) }' || hil_fail "the HIL dive strayed from the sim-backend dive: RMS $rms m > 0.5 m"
final=$(tail -1 "$a.truth.csv" | cut -d, -f4)
awk -v z="$final" 'BEGIN { exit !(-z <= 0.3) }' || hil_fail "the HIL robot ended at $(awk -v z="$final" 'BEGIN { print -z }') m, not at the surface"

# The bus during the dive.
awk -f tools/hil/can_load.awk "$log" > "$a.load" || hil_fail "candump logged fewer than 10 SYNCs during the dive"
read -r sync_hz load load_250 < "$a.load"
! grep -q DROPCOUNT "$log" || hil_fail "candump dropped frames, the load cannot be measured: $(grep DROPCOUNT "$log" | tail -1)"
echo "CAN during the dive: SYNC $sync_hz Hz, load $load of 1 Mbit/s as measured, $load_250 per cycle at 250 Hz"
awk -v l="$load_250" 'BEGIN { exit !(l > 0.3 && l < 0.7) }' || hil_fail "bus load per cycle $load_250 outside 0.3..0.7"
echo "ok: the scripted dive flown through HIL (CAN, serial, I2C, UDP) matched the sim-backend dive (RMS $rms m)"
