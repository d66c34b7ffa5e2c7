# SPDX-License-Identifier: Apache-2.0
# Helpers for HIL tests (test/hil/*.sh), POSIX sh: `. tools/hil/testlib.sh` from the repository
# root, where tools/hil/suite.sh starts every test.  The environment it provides:
#   HIL_MODE       native | qemu
#   HIL_BUILD      the build folder, relative to the repository (programs: $HIL_BUILD/bin/...)
#   HIL_BIN        $HIL_BUILD/hil-bin, the HIL tests' own helper programs
#   HIL_ARTEFACTS  absolute folder for what a test keeps (build/<target>/hil/artefacts/)
#   HIL_VCAN       how many vcan interfaces are up (vcan0 ... vcan<HIL_VCAN-1>)
#   HIL_TEST       this test's name
#   DIVEBUDDY_ROOT, DIVEBUDDY_BIN   as for the unit and system tests

hil_fail() { # hil_fail MESSAGE...: report and end the test as failed
  echo "FAIL: $*" >&2
  exit 1
}

hil_skip() { # hil_skip REASON...: end the test as skipped (exit 77)
  echo "SKIP: $*"
  exit 77
}

hil_need() { # hil_need COMMAND...: skip unless every command exists
  for c in "$@"; do
    command -v "$c" > /dev/null 2>&1 || hil_skip "'$c' is not available here"
  done
}

# hil_wait SECONDS COMMAND...: run COMMAND every 50 ms until it succeeds; 1 if it never did.
# Under TCG everything is 10-50x slower than native: wait for a condition, never for a time.
hil_wait() {
  _hw_left=$(($1 * 20))
  shift
  while ! "$@" > /dev/null 2>&1; do
    _hw_left=$((_hw_left - 1))
    [ "$_hw_left" -gt 0 ] || return 1
    sleep 0.05
  done
}

# hil_expect_eq WHAT EXPECTED GOT: fail with both values unless they are equal.
hil_expect_eq() {
  [ "$2" = "$3" ] || hil_fail "$1: expected '$2', got '$3'"
}

# hil_can_listening IFACE: true once some CAN_RAW socket receives everything on IFACE (a candump
# started in the background is ready to see frames).
# The file lists each receiver as "  <iface> <can_id> <mask> ..." and an empty list as
# "  (<iface>: no entry)".
hil_can_listening() {
  grep -q "^ *$1 " /proc/net/can/rcvlist_all 2> /dev/null
}
