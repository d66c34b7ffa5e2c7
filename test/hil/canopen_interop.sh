#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# CANopen interop with a stack nobody here wrote: the Python canopen package (PyPI, pinned in
# build/venv-canopen by tools/deps.sh) as an independent CiA 301/402 peer, both ways, on vcan0 and
# watched by candump (can-utils).
#   A. Our master, their drive: divebuddy-drives --nodes 11 (hal/linux/canopen_master.c) boots,
#      configures by SDO and enables test/hil/py/cia402_node.py, a canopen LocalNode on the
#      object dictionary of config/divebuddy-drive.eds; it holds it in Operation Enabled for 3 s.
#   B. Their master, our drive: test/hil/py/master402.py (canopen's RemoteNode and BaseNode402,
#      knowing nothing but the EDS) brings up node 11 of divebuddy-sim --emulate-drives
#      (sim/cia402_drive.cpp): NMT, SDO identity, PDOs by canopen's pdo API, SYNC, Operation
#      Enabled, a position ramp followed, a clean stop.
# Checks: each side's own verdict, what the peer saw (the Python node's summary, the emulator's
# statusword), and the wire in candump's logs (kept as artefacts, canopen_interop.{a,b}.candump.log,
# with every program's output and JSON).
. tools/hil/testlib.sh
hil_need candump
py=build/venv-canopen/bin/python
sim=$HIL_BUILD/bin/divebuddy-sim drives=$HIL_BUILD/bin/divebuddy-drives
[ -x "$sim" ] && [ -x "$drives" ] || hil_fail "divebuddy-sim or divebuddy-drives not built in $HIL_BUILD/bin"
[ -x "$py" ] || hil_skip "no $py: make deps creates it (tools/deps.sh)"
art=$HIL_ARTEFACTS/canopen_interop
export PYTHONDONTWRITEBYTECODE=1 # the repository is read-only in the guest; natively, keep it clean
"$py" -c 'import canopen, can.interfaces.socketcan' > "$art.import.log" 2>&1 ||
  hil_fail "$py cannot import canopen here: $(cat "$art.import.log")"
# python-can's periodic frames (heartbeat, SYNC, RPDO) go through the kernel's broadcast manager;
# nothing in the guest would load it on demand.
modprobe -q can-bcm 2> /dev/null
tmp=$(mktemp -d /tmp/hil-interop.XXXXXX) || hil_fail "mktemp"
pids=
trap 'kill $pids 2> /dev/null; rm -rf "$tmp"' EXIT
# candump_start LOG: a candump of vcan0 into LOG (in memory: the artefacts share is 9p, slow under
# emulation, and a candump blocked writing drops frames), listening; its pid in $dumppid
candump_start() {
  candump -L -d -r 8388608 vcan0 > "$1" 2> "$1.err" &
  dumppid=$!
  pids="$pids $dumppid"
  hil_wait 20 hil_can_listening vcan0 || hil_fail "candump never started listening on vcan0"
}
has() { grep -q " vcan0 $1" "$2"; } # has ID#DATA-REGEX LOG
# Under QEMU's emulation a process may stall for a few hundred ms: supervision and protocol
# timeouts of a second or more there (the real ones are the unit tests' and a native run's).
slow= scale=1
[ "$HIL_MODE" = qemu ] && slow="--heartbeat-timeout-ms 1000 --pdo-timeout-ms 1000" scale=10

# ---- A. divebuddy's master, canopen's drive -------------------------------------------------
log=$tmp/a.candump.log
candump_start "$log"
"$py" test/hil/py/cia402_node.py --can vcan0 --node 11 --for 100 --json "$art.node.json" > "$art.node.log" 2>&1 &
nodepid=$!
pids="$pids $nodepid"
hil_wait 60 grep -q 'pre-operational$' "$art.node.log" ||
  hil_fail "the canopen drive did not start: $(cat "$art.node.log")"
# shellcheck disable=SC2086
"$drives" --can vcan0 --nodes 11 --enable --hold 3 --timeout 20 $slow --json "$art.drives.json" \
  > "$art.drives.log" 2>&1 ||
  hil_fail "divebuddy-drives did not bring up the canopen drive: $(cat "$art.drives.log") -- the drive: $(cat "$art.node.log")"
cat "$art.drives.log"
# Held Operation Enabled for 3 s.  (Its last line per node shows the state of the last TPDO
# within 50 ms of the Shutdown it sends at the end: under emulation often still Operation Enabled.)
grep -q '^divebuddy-drives: all enabled and held$' "$art.drives.log" ||
  hil_fail "the canopen drive did not hold Operation Enabled for 3 s"
grep -q '^  node  11 (leg 0): ready  ' "$art.drives.log" || hil_fail "node 11 not reported ready by divebuddy-drives"
# divebuddy-drives disables at the end (controlword Shutdown): wait for the drive to get there, as
# under emulation it may be behind the bus, then stop it.
node_says() { tail -n 1 "$art.node.log" | grep -q "$1"; }
hil_wait 30 node_says 'READY TO SWITCH ON$' ||
  hil_fail "the canopen drive did not end in Ready to switch on: $(tail -n 5 "$art.node.log")"
kill -TERM "$nodepid"
wait "$nodepid" || hil_fail "the canopen drive failed: $(cat "$art.node.log")"
grep 'summary' "$art.node.log"
# What the drive saw: the master's configuration (hal/linux/canopen_master.c's PDO maps and
# heartbeat, CSP), the state machine walked up and, at the end, switched off again.
"$py" - "$art.node.json" << 'EOF' || hil_fail "the canopen drive's view: see above"
import json, sys
s = json.load(open(sys.argv[1]))
c = s["configured"]
want = {
    "heartbeat_ms": 50, "mode": 8,
    "rpdo": [{"cob_id": 0x20B, "enabled": True, "type": 1, "map": ["607A0020", "60B10020"]},
             {"cob_id": 0x30B, "enabled": True, "type": 255, "map": ["60400010", "60720010"]}],
    "tpdo": [{"cob_id": 0x18B, "enabled": True, "type": 1, "map": ["60410010", "60640020", "60780010"]},
             {"cob_id": 0x28B, "enabled": True, "type": 1, "map": ["606C0020", "20100010"]}],
}
bad = ["%s: expected %s, got %s" % (k, v, c.get(k)) for k, v in want.items() if c.get(k) != v]
walk = ["SWITCH ON DISABLED", "READY TO SWITCH ON", "SWITCHED ON", "OPERATION ENABLED"]
if s["states"][:4] != walk:
    bad.append("states %s, expected to begin %s" % (s["states"], walk))
if s["state"] != "READY TO SWITCH ON":
    bad.append("ended in %s, expected READY TO SWITCH ON (the master disables at the end)" % s["state"])
n = s["counters"]
if n["bootups"] != 2 or n["syncs"] < 10 or n["rpdos"] < 10 or n["rpdo_bad_length"] or n["emcys"]:
    bad.append("counters %s: expected 2 boot-ups, >= 10 SYNCs and RPDOs, no bad RPDO, no EMCY" % n)
for b in bad:
    print("FAIL: " + b)
sys.exit(1 if bad else 0)
EOF
hil_candump_stop "$dumppid" "$log"
cp "$log" "$art.a.candump.log"
! grep -q DROPCOUNT "$log" || hil_fail "candump dropped frames: $(grep DROPCOUNT "$log" | tail -1)"
hil_expect_eq "boot-ups of node 11 (power-on, after NMT reset communication)" 2 "$(grep -c ' vcan0 70B#00$' "$log")"
has '000#8200$' "$log" || hil_fail "no NMT reset communication (000#8200) from divebuddy-drives"
has '000#010B$' "$log" || hil_fail "no NMT start of node 11"
has '60B#2F6060000800' "$log" || hil_fail "no SDO download of 0x6060 = 8 (CSP) to node 11"
has '58B#60606000' "$log" || hil_fail "the canopen drive did not confirm 0x6060"
has '30B#0F00' "$log" || hil_fail "no controlword Enable operation (RPDO2 0x30B 0F00)"
# TPDO1 = statusword, position, current: 0x1237 is Operation Enabled (bit 12: following)
has '18B#3712' "$log" || hil_fail "no TPDO1 from the canopen drive with statusword 0x1237 (Operation Enabled)"
syncs=$(grep -c ' vcan0 080#$' "$log")
[ "$syncs" -ge 20 ] || hil_fail "only $syncs SYNCs from divebuddy-drives"
echo "A: divebuddy-drives brought up the canopen drive: Operation Enabled, held; $syncs SYNCs"

# ---- B. canopen's master, divebuddy's drive -------------------------------------------------
log=$tmp/b.candump.log
candump_start "$log"
"$sim" --emulate-drives vcan0 --for 100 > "$art.sim.log" 2>&1 &
simpid=$!
pids="$pids $simpid"
hil_wait 20 grep -q 'CiA 402 drives on vcan0' "$art.sim.log" ||
  hil_fail "the drive emulators did not start: $(cat "$art.sim.log")"
"$py" test/hil/py/master402.py --can vcan0 --node 11 --slow "$scale" --json "$art.master.json" \
  > "$art.master.log" 2>&1 || hil_fail "canopen's master did not bring up node 11: $(cat "$art.master.log")"
cat "$art.master.log"
grep -q '^master402: ok: ' "$art.master.log" || hil_fail "master402 exited 0 without its ok line"
kill "$simpid" 2> /dev/null
wait "$simpid" 2> /dev/null
hil_candump_stop "$dumppid" "$log"
cp "$log" "$art.b.candump.log"
! grep -q DROPCOUNT "$log" || hil_fail "candump dropped frames: $(grep DROPCOUNT "$log" | tail -1)"
has '000#820B$' "$log" || hil_fail "no NMT reset communication to node 11 (000#820B) from canopen"
hil_expect_eq "boot-ups of node 11 (power-on, after NMT reset communication)" 2 "$(grep -c ' vcan0 70B#00$' "$log")"
for w in 1000 1018 1008 6502; do # SDO upload requests (0x40) of the identity and the drive modes
  has "60B#40$(echo "$w" | cut -c3-4)$(echo "$w" | cut -c1-2)" "$log" || hil_fail "no SDO upload of 0x$w from canopen"
done
has '000#010B$' "$log" || hil_fail "no NMT start of node 11"
has '70B#05$' "$log" || hil_fail "no heartbeat from node 11 saying Operational"
# TPDO1 as canopen mapped it (statusword, position): Operation Enabled, then Switch on disabled
has '18B#3712' "$log" || hil_fail "our drive never sent statusword 0x1237 (Operation Enabled) in TPDO1"
[ "$(grep ' vcan0 18B#' "$log" | tail -1 | cut -d'#' -f2 | cut -c1-4)" = 4002 ] ||
  hil_fail "our drive's last TPDO1 is not Switch on disabled (0x0240): $(grep ' vcan0 18B#' "$log" | tail -1)"
has '000#800B$' "$log" || hil_fail "no NMT pre-operational at the end"
! has '08B#' "$log" || hil_fail "our drive sent an EMCY: $(grep ' vcan0 08B#' "$log" | head -3)"
echo "B: canopen's master brought up divebuddy's drive: $(grep -c ' vcan0 18B#' "$log") TPDO1s, $(grep -c ' vcan0 080#$' "$log") SYNCs"
echo "ok: CANopen interop with the Python canopen package, both ways"
