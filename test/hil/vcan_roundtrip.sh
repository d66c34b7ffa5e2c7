#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The HIL environment's CAN: every vcan interface is up; frames sent with cansend on vcan0 reach
# candump exactly (id, length, data; standard, extended and empty frames); 20 frames from cangen on
# vcan1 all arrive, in order, and none leaks onto vcan0.  Both candump logs are kept as artefacts.
. tools/hil/testlib.sh
hil_need ip candump cansend cangen
[ "$HIL_VCAN" -ge 2 ] || hil_skip "needs vcan0 and vcan1 (HIL_VCAN=$HIL_VCAN)"

i=0
while [ "$i" -lt "$HIL_VCAN" ]; do
  ip -d link show "vcan$i" | grep -qw vcan || hil_fail "vcan$i is not a vcan interface"
  ip link show "vcan$i" | grep -q '[<,]UP[,>]' || hil_fail "vcan$i is not up: $(ip link show "vcan$i")"
  i=$((i + 1))
done

log0=$HIL_ARTEFACTS/vcan_roundtrip.vcan0.candump.log
log1=$HIL_ARTEFACTS/vcan_roundtrip.vcan1.candump.log
pids=
trap 'kill $pids 2> /dev/null' EXIT

# -L: the log-file format "(seconds) iface id#data"; -n: stop after that many frames; -T: or
# after that many ms without one, so that a lost frame ends in a report, not in a hang.
candump -L -n 3 -T 10000 vcan0 > "$log0" &
pid0=$!
pids="$pids $pid0"
hil_wait 20 hil_can_listening vcan0 || hil_fail "candump never started listening on vcan0"

cansend vcan0 123#DEADBEEF || hil_fail "cansend 123#DEADBEEF failed"
cansend vcan0 1ABCDEF0#0001020304050607 || hil_fail "cansend of an extended frame failed"
cansend vcan0 7FF# || hil_fail "cansend of an empty frame failed"
wait "$pid0" || hil_fail "candump on vcan0 failed"
[ "$(wc -l < "$log0")" -eq 3 ] || hil_fail "candump did not see 3 frames on vcan0; it logged: $(cat "$log0")"

expected='vcan0 123#DEADBEEF
vcan0 1ABCDEF0#0001020304050607
vcan0 7FF#'
got=$(sed 's/^([0-9.]*) //' "$log0")
hil_expect_eq "frames candump logged on vcan0" "$expected" "$got"

# cangen: fixed id 0x42A, 8 bytes, incrementing payload; candump must see every one, in order.
candump -L -n 20 -T 10000 vcan1 > "$log1" &
pid1=$!
pids="$pids $pid1"
candump -L vcan0 > "$HIL_ARTEFACTS/vcan_roundtrip.leak.log" &
pids="$pids $!"
hil_wait 20 hil_can_listening vcan1 || hil_fail "candump never started listening on vcan1"
hil_wait 20 hil_can_listening vcan0 || hil_fail "the second candump never started listening on vcan0"
cangen vcan1 -n 20 -g 1 -I 42A -L 8 -D i || hil_fail "cangen failed"
wait "$pid1" || hil_fail "candump on vcan1 failed"
[ "$(wc -l < "$log1")" -eq 20 ] || hil_fail "candump saw $(wc -l < "$log1") of 20 cangen frames on vcan1"
n=$(grep -c '^([0-9.]*) vcan1 42A#[0-9A-F]\{16\}$' "$log1")
hil_expect_eq "cangen frames with id 42A and 8 bytes on vcan1" 20 "$n"
# -D i increments the first data byte: 00, 01, ... 13.
first=$(sed -n '1s/.*#\(..\).*/\1/p;$s/.*#\(..\).*/\1/p' "$log1" | tr '\n' ' ')
hil_expect_eq "first data byte of the first and last frame" "00 13 " "$first"
leaked=$(wc -l < "$HIL_ARTEFACTS/vcan_roundtrip.leak.log")
hil_expect_eq "frames on vcan0 while cangen sent on vcan1" 0 "$leaked"
echo "ok: 3 exact frames on vcan0, 20 cangen frames on vcan1, none crossed over"
