#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# Run the HIL tests inside the prepared environment: the QEMU guest (from its /init) or the host
# itself (native mode).  POSIX sh: dash in the guest, as on a Debian host.
#
# Usage: sh tools/hil/suite.sh RUN_CONF      (written by tools/hil/run; cwd = repository root)
#
# It brings up vcan0..vcan<HIL_VCAN-1>, then runs each test of HIL_TESTS under a timeout and
# writes, per test, RESULTS/<name>.log (its output) and RESULTS/<name>.result
# ("<name> PASS|FAIL|SKIP|TIMEOUT <exit code> <seconds>").  A test is a POSIX sh script; exit 0
# passes, 77 skips (the automake convention), anything else fails.  RESULTS/env.sh is the test
# environment, for an interactive shell.  Lines starting "hil: " are progress for the host.
set -u
conf=${1:?usage: suite.sh RUN_CONF}
. "$conf"

now_cs() { # time since boot in centiseconds (/proc/uptime has two decimals)
  read -r up _ < /proc/uptime
  echo "${up%.*}${up#*.}"
}
fmt_cs() { printf '%d.%02d' $(($1 / 100)) $(($1 % 100)); }

suite_t0=$(now_cs)
echo "$suite_t0" > "$HIL_RESULTS/suite.start"

# ---- environment: vcan interfaces ------------------------------------------------------------
created=""
setup_vcan() {
  # The loopback interface: the QEMU guest boots with it down, and the control stack's MAVLink
  # and the simulator's sockets run over 127.0.0.1 (a no-op natively).
  ip link set lo up 2>/dev/null
  # Modules may be built in, or loaded already: only the interfaces below decide.
  modprobe -q can-raw 2>/dev/null
  modprobe -q vcan 2>/dev/null
  i=0
  while [ "$i" -lt "$HIL_VCAN" ]; do
    dev=vcan$i
    if ! ip link show "$dev" > /dev/null 2>&1; then
      ip link add dev "$dev" type vcan || return 1
      created="$created $dev"
    elif ! ip -d link show "$dev" | grep -qw vcan; then
      echo "$dev exists and is not a vcan interface"
      return 1
    fi
    ip link set up "$dev" || return 1
    i=$((i + 1))
  done
  ip -br link show type vcan
}
teardown() {
  # Only native mode leaves anything behind: the guest powers off.  With a shell to follow
  # (--shell), tools/hil/run deletes them afterwards, from this list.
  echo "$created" > "$HIL_RESULTS/vcan.created"
  [ "$HIL_SHELL" = 1 ] && return
  for dev in $created; do ip link delete "$dev"; done
}

if ! setup_vcan > "$HIL_RESULTS/setup.log" 2>&1; then
  echo "hil: SETUP FAILED: could not bring up vcan0..vcan$((HIL_VCAN - 1)):"
  sed 's/^/hil:   /' "$HIL_RESULTS/setup.log"
  echo "setup" > "$HIL_RESULTS/suite.failed"
  teardown
  exit 1
fi

# ---- the tests' environment ------------------------------------------------------------------
export HIL_MODE HIL_BUILD HIL_ARTEFACTS HIL_VCAN HIL_HOST
export HIL_BIN="$HIL_BUILD/hil-bin"
export DIVEBUDDY_ROOT="$HIL_REPO"
export DIVEBUDDY_BIN="$HIL_BUILD_ABS/bin"
{
  for v in HIL_MODE HIL_BUILD HIL_ARTEFACTS HIL_VCAN HIL_HOST HIL_BIN DIVEBUDDY_ROOT DIVEBUDDY_BIN; do
    eval "val=\$$v"
    printf "export %s='%s'\n" "$v" "$val"
  done
} > "$HIL_RESULTS/env.sh"

# ---- the tests -------------------------------------------------------------------------------
npass=0 nfail=0 nskip=0
for t in $HIL_TESTS; do
  name=$(basename "$t")
  name=${name%.*}
  log=$HIL_RESULTS/$name.log
  echo "hil: RUN     $name"
  t0=$(now_cs)
  # A test that needs longer says so in a "# hil-timeout: SECONDS" line (the larger one counts).
  tmo=$(sed -n 's/^# hil-timeout: *\([0-9][0-9]*\).*/\1/p' "$t" | head -n 1)
  [ -n "$tmo" ] && [ "$tmo" -gt "$HIL_TEST_TIMEOUT" ] || tmo=$HIL_TEST_TIMEOUT
  # coreutils timeout: its own process group, so a test's leftover children die with it too.
  HIL_TEST=$name timeout -k 5 "$tmo" sh "$t" > "$log" 2>&1 < /dev/null
  rc=$?
  dur=$(fmt_cs $(($(now_cs) - t0)))
  case $rc in
    0) status=PASS npass=$((npass + 1)) ;;
    77) status=SKIP nskip=$((nskip + 1)) ;;
    124 | 137) status=TIMEOUT nfail=$((nfail + 1)) ;;
    *) status=FAIL nfail=$((nfail + 1)) ;;
  esac
  echo "$name $status $rc $dur" > "$HIL_RESULTS/$name.result"
  echo "hil: $(printf '%-7s' "$status") $name ($dur s, exit $rc)"
done

suite_t1=$(now_cs)
echo "$suite_t1" > "$HIL_RESULTS/suite.end"
echo "hil: suite: $npass passed, $nfail failed, $nskip skipped in $(fmt_cs $((suite_t1 - suite_t0))) s"
teardown
[ "$nfail" -eq 0 ]
