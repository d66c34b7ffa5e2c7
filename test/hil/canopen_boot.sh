#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The six leg drives over real SocketCAN: the simulator plays them on vcan0 (divebuddy-sim
# --emulate-drives), the control stack's CANopen master (divebuddy-drives, the same code the
# control stack links) boots, configures by SDO and enables all six and holds them; candump
# watches the wire.  Checks: six boot-ups, every node ready and Operation Enabled, the SYNC rate,
# SDO traffic to each node, setpoints and actual positions both ways, and the bus load computed
# from candump's timestamps (kept with the log as artefacts: canopen_boot.candump.log and
# canopen_boot.load).  Then a drive that stops its heartbeat is reported lost.
. tools/hil/testlib.sh
hil_need candump awk
sim=$HIL_BUILD/bin/divebuddy-sim drives=$HIL_BUILD/bin/divebuddy-drives
[ -x "$sim" ] && [ -x "$drives" ] || hil_fail "divebuddy-sim or divebuddy-drives not built in $HIL_BUILD/bin"
tmp=$(mktemp -d /tmp/hil-canopen.XXXXXX) || hil_fail "mktemp"
log=$tmp/candump.log
pids=
trap 'kill $pids 2> /dev/null; rm -rf "$tmp"' EXIT

# A large receive buffer and a log in memory (the artefacts share is 9p, slow under emulation):
# a candump that falls behind drops frames (-d reports each drop) and the load reads low.
candump -L -d -r 8388608 vcan0 > "$log" 2> "$HIL_ARTEFACTS/canopen_boot.candump.err" &
dumppid=$!
pids="$pids $dumppid"
hil_wait 20 hil_can_listening vcan0 || hil_fail "candump never started listening on vcan0"
"$sim" --emulate-drives vcan0 --for 30 > "$HIL_ARTEFACTS/canopen_boot.sim.log" 2>&1 &
simpid=$!
pids="$pids $simpid"
hil_wait 20 grep -q 'CiA 402 drives on vcan0' "$HIL_ARTEFACTS/canopen_boot.sim.log" ||
  hil_fail "the drive emulators did not start: $(cat "$HIL_ARTEFACTS/canopen_boot.sim.log")"

# Under QEMU's emulation a process may stall for a few hundred ms: supervision timeouts of 1 s
# there (the protocol is the point; the real ones are the unit tests' and a native run's).
slow=
[ "$HIL_MODE" = qemu ] && slow="--heartbeat-timeout-ms 1000 --pdo-timeout-ms 1000"
# shellcheck disable=SC2086
"$drives" --can vcan0 --enable --hold 3 --timeout 10 $slow --json "$HIL_ARTEFACTS/canopen_boot.json" \
  > "$HIL_ARTEFACTS/canopen_boot.drives.log" 2>&1 ||
  hil_fail "divebuddy-drives did not bring all six up: $(cat "$HIL_ARTEFACTS/canopen_boot.drives.log")"
cat "$HIL_ARTEFACTS/canopen_boot.drives.log"
n=$(grep -c '^  node .*: ready ' "$HIL_ARTEFACTS/canopen_boot.drives.log")
hil_expect_eq "nodes configured and ready" 6 "$n"
grep -q '^divebuddy-drives: all enabled and held$' "$HIL_ARTEFACTS/canopen_boot.drives.log" ||
  hil_fail "not all six held Operation Enabled for 3 s"

# The wire, from candump's log: "(t) vcan0 ID#DATA".  The drives first, so the bus falls quiet
# and candump can finish writing what it has (hil_candump_stop).
kill "$simpid" 2> /dev/null; wait "$simpid" 2> /dev/null
hil_candump_stop "$dumppid" "$log"
cp "$log" "$HIL_ARTEFACTS/canopen_boot.candump.log"
! grep -q DROPCOUNT "$log" || hil_fail "candump dropped frames: $(grep DROPCOUNT "$log" | tail -1)"
# Each node boots twice: at power-on and after the master's NMT reset communication.
bootups=$(grep -c ' vcan0 70[B-F]#00$\| vcan0 710#00$' "$log")
hil_expect_eq "boot-up messages (0x70B..0x710, data 00: power-on and after the NMT reset)" 12 "$bootups"
grep -q ' vcan0 000#8200$' "$log" || hil_fail "no NMT reset communication (000#8200) from the master"
for node in 11 12 13 14 15 16; do # COB-IDs: NMT start 000#01nn, boot-up and heartbeat 700+n,
  # SDO request 600+n and answer 580+n, RPDO1 200+n, TPDO1 180+n
  nn=$(printf '%02X' "$node")
  grep -q " vcan0 000#01$nn\$" "$log" || hil_fail "no NMT start for node $node"
  for cob in 700 600 580 200 180; do
    id=$(printf '%03X' $((0x$cob + node)))
    grep -q " vcan0 $id#" "$log" || hil_fail "no frame with COB-ID 0x$id (0x$cob + node $node)"
  done
  grep -q " vcan0 $(printf '%03X' $((0x700 + node)))#00\$" "$log" || hil_fail "no boot-up from node $node"
done
# The SYNC (0x080) rate and the bus load once the drives are configured, from candump's
# timestamps (tools/hil/can_load.awk: each frame at its worst-case length with stuffing).  This
# is the figure hil.can_bus_load at rest; test/hil/hil_dive.sh measures it during a dive.
awk -f tools/hil/can_load.awk "$log" > "$HIL_ARTEFACTS/canopen_boot.load" ||
  hil_fail "candump logged fewer than 10 SYNCs after the configuration ($(wc -l < "$log") frames in all)"
read -r sync_hz load load_250 < "$HIL_ARTEFACTS/canopen_boot.load"
# The rates are the benchmark's business (hil.can_bus_load); here: a SYNC stream, and per cycle
# what the six drives' PDOs take (the computed worst case is 0.605 at 250 Hz).
awk -v h="$sync_hz" 'BEGIN { exit !(h >= 20) }' || hil_fail "SYNC at $sync_hz Hz: no cyclic traffic"
awk -v l="$load_250" 'BEGIN { exit !(l > 0.3 && l < 0.7) }' || hil_fail "bus load per cycle $load_250 (at 250 Hz): outside 0.3..0.7"
echo "SYNC $sync_hz Hz, bus load $load of 1 Mbit/s as measured, $load_250 per cycle at 250 Hz"

# A drive that stops its heartbeat: the master reports it lost within its timeout.
"$sim" --emulate-drives vcan0 --for 30 --drive-faults '1.5 heartbeat_stop 2' > "$HIL_ARTEFACTS/canopen_boot.sim2.log" 2>&1 &
simpid=$!
pids="$pids $simpid"
hil_wait 20 grep -q 'CiA 402 drives on vcan0' "$HIL_ARTEFACTS/canopen_boot.sim2.log" || hil_fail "emulators did not restart"
# shellcheck disable=SC2086
if "$drives" --can vcan0 --enable --hold 3 --timeout 10 $slow > "$HIL_ARTEFACTS/canopen_boot.drives2.log" 2>&1; then
  hil_fail "divebuddy-drives did not notice leg 2's heartbeat stop: $(cat "$HIL_ARTEFACTS/canopen_boot.drives2.log")"
fi
grep -q 'heartbeat losses 1' "$HIL_ARTEFACTS/canopen_boot.drives2.log" ||
  hil_fail "expected one heartbeat loss: $(cat "$HIL_ARTEFACTS/canopen_boot.drives2.log")"
echo "ok: six drives booted, configured and enabled over SocketCAN; a stopped heartbeat was caught"
