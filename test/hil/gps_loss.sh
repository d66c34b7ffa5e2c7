#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The surface GPS as on the robot, Debian's gpsd in the middle: the simulator's NMEA receiver on a
# pty (divebuddy-sim --emulate-devices DIR: DIR/gps), gpsd reading it, the control stack's libgps
# backend (hal/linux/gps_gpsd.c) on its linux board.  The control stack says the fix on its serial
# console ("gps: 3D fix LAT LON"); the receiver then falls silent (--drive-faults gps_lost): the
# fix goes stale and the console says "gps: no fix"; it talks again (gps_resume) and the fix is back.
. tools/hil/testlib.sh
hil_need gpsd
hil_setup divebuddy-sim divebuddy-control divebuddy-keygen
hil_board_config "$dir" || hil_fail "cannot write the configuration"
# The GPS on, at this test's gpsd (no /etc/hosts in the guest: not "localhost"; a port of its own,
# so that natively a host's gpsd on 2947 is not the one asked).
awk '/^\[/ { sec = $1 }
  sec == "[gps]" && $1 == "enabled" { $0 = "enabled = true" }
  sec == "[gps]" && $1 == "host" { $0 = "host = 127.0.0.1" }
  sec == "[gps]" && $1 == "port" { $0 = "port = 29470" }
  { print }' "$dir/hardware.ini" > "$dir/hw.ini" && mv "$dir/hw.ini" "$dir/hardware.ini"

"$bin/divebuddy-sim" --emulate-devices "$dir" --for 60 --drive-faults '9 gps_lost,16 gps_resume' > "$a.sim.log" 2>&1 &
simpid=$!
pids="$pids $simpid"
hil_wait 20 grep -q 'devices in' "$a.sim.log" || hil_fail "the simulator's devices did not come up: $(cat "$a.sim.log")"
gpsd -N -n -b -S 29470 -F "$dir/gpsd.sock" "$dir/gps" > "$a.gpsd.log" 2>&1 &
gpsdpid=$!
pids="$pids $gpsdpid"
hil_wait 20 sh -c "grep -q ':731E ' /proc/net/tcp" || hil_fail "gpsd is not listening on port 29470 (0x731E): $(cat "$a.gpsd.log")"
"$bin/divebuddy-control" --config "$dir/control.ini" --backend linux --hardware "$dir/hardware.ini" --key "$dir/key" \
  --rt-priority 0 --udp-port 127.0.0.1:14660 --udp-peer 127.0.0.1:14661 --run-for 22 > "$a.control.log" 2>&1 ||
  hil_fail "divebuddy-control failed: $(tail -20 "$a.control.log")"
kill -INT "$simpid"; wait "$simpid" 2> /dev/null
grep '^\[control\].*gps\|^divebuddy-sim:' "$a.sim.log"
# The console, in order: the fix, the loss after the receiver fell silent, the fix again.
awk '/divebuddy-sim: .* gps_lost/ { lost = 1 } /divebuddy-sim: .* gps_resume/ { back = 1 }
  /^\[control\].*gps: 3D fix 45\.50480 -73\.57720$/ { if (!lost) fix1 = 1; else if (back) fix2 = 1 }
  /^\[control\].*gps: no fix$/ { if (lost && !back) gone = 1 }
  END { if (!fix1) { print "no fix before the loss"; exit 1 }
        if (!gone) { print "the loss was not said"; exit 1 }
        if (!fix2) { print "no fix after the receiver talked again"; exit 1 } }' "$a.sim.log" > "$dir/verdict" ||
  hil_fail "$(cat "$dir/verdict"): $(grep '^\[control\]' "$a.sim.log" | tail -8)"
echo "ok: the GPS fix came through gpsd, its loss and its return were said on the console"
