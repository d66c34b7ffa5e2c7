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
log=$HIL_ARTEFACTS/canopen_boot.candump.log
pids=
trap 'kill $pids 2> /dev/null' EXIT

# A large receive buffer: under emulation candump falls behind bursts (-d reports any drop).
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
! grep -q DROPPED "$log" || hil_fail "candump dropped frames: $(grep DROPPED "$log" | head -3)"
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
# timestamps: every frame between the first SYNC after the last SDO frame (0x580/0x600 + id: the
# configuration is over) and the last SYNC, at its worst-case length on a 1 Mbit/s bus,
# 47 + 8n + floor((33 + 8n) / 4) bits with stuffing (docs/hardware.md).  This is the figure
# hil.can_bus_load (goal <= 0.70).
awk '
  { t[NR] = substr($1, 2, length($1) - 2) + 0; split($3, f, "#"); n = length(f[2]) / 2
    b[NR] = 47 + 8 * n + int((33 + 8 * n) / 4); sync[NR] = f[1] == "080"
    if (f[1] ~ /^(58|59|60|61)/) last_sdo = t[NR] }
  END { for (i = 1; i <= NR; i++) if (sync[i] && t[i] > last_sdo) { if (s0 == "") s0 = t[i]; s1 = t[i]; ns++ }
        if (ns < 10) exit 1
        for (i = 1; i <= NR; i++) if (t[i] >= s0 && t[i] < s1) bits += b[i]
        # The load as measured, and per SYNC cycle at the configured 250 Hz (under emulation the
        # master cannot keep 1 kHz, so its SYNC comes slower and the raw load reads low).
        printf "%.1f %.4f %.4f\n", (ns - 1) / (s1 - s0), bits / (s1 - s0) / 1e6, bits / (ns - 1) * 250 / 1e6 }' \
  "$log" > "$HIL_ARTEFACTS/canopen_boot.load" ||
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
