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

# hil_setup PROGRAM...: the usual start of a test that runs the repository's programs.  Fails
# unless each is built; sets bin ($HIL_BUILD/bin), dir (a fresh folder in /tmp, removed at exit),
# pids (add each background process: killed at exit) and a ($HIL_ARTEFACTS/$HIL_TEST, the prefix
# of this test's artefacts).
hil_setup() {
  bin=$HIL_BUILD/bin
  for p in "$@"; do
    [ -x "$bin/$p" ] || hil_fail "$p not built in $bin"
  done
  dir=$(mktemp -d "/tmp/hil-$HIL_TEST.XXXXXX") || hil_fail "mktemp"
  pids=
  trap 'kill $pids 2> /dev/null; rm -rf "$dir"' EXIT
  a=$HIL_ARTEFACTS/$HIL_TEST
}

# hil_vivid_node: load vivid with one video capture node (node_types bit 0; already loaded with
# other options is fine: the node is found by its name) and set node to its /dev path.
hil_vivid_node() {
  modprobe vivid n_devs=1 node_types=0x1 || hil_fail "modprobe vivid failed"
  node=
  hil_wait 20 _hil_find_vivid || hil_fail "no vivid video capture node in /sys/class/video4linux: $(ls /sys/class/video4linux 2>&1)"
  _hil_find_vivid
  hil_wait 20 test -c "$node" || hil_fail "$node is not a character device"
}
_hil_find_vivid() {
  for _d in /sys/class/video4linux/video*; do
    [ -r "$_d/name" ] || continue
    case $(cat "$_d/name") in vivid-*-vid-cap) node=/dev/${_d##*/}; return 0 ;; esac
  done
  return 1
}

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

# hil_candump_stop PID LOG: stop a background candump once it has written what it received.
# Under emulation candump can fall seconds behind the bus; stopping it at once would cut the log
# (it exits without the backlog).  So: wait until LOG has stopped growing for a second (at most
# 30 s), then SIGINT, which makes candump flush and exit.
hil_candump_stop() {
  last=-1 same=0 i=0
  while [ "$i" -lt 300 ] && [ "$same" -lt 10 ]; do
    size=$(wc -c < "$2")
    if [ "$size" -eq "$last" ]; then same=$((same + 1)); else same=0; fi
    last=$size
    sleep 0.1
    i=$((i + 1))
  done
  kill -INT "$1" 2> /dev/null
  wait "$1" 2> /dev/null
  return 0
}

# hil_board_config DIR: the control stack's configuration for a linux-board run against the
# simulator's devices in DIR (divebuddy-sim --emulate-drives vcan0 --emulate-devices DIR):
# DIR/hardware.ini (config/hardware.ini with the drives on vcan0, the IMU and console on DIR's
# ptys, the depth sensor and OLED on sim:DIR/i2c.sock, GPIO off (no gpio-sim in the guest),
# the GPS off (gps_loss.sh turns it on with its own gpsd); the hull barometer off as shipped),
# DIR/control.ini and a signing key DIR/key.
# Under QEMU an emulated CPU misses loop periods and a process may go unscheduled for a few
# hundred ms, so there: the sustained-overrun failsafe lifted to its maximum, and the drives',
# IMU's and depth sensor's supervision at 1-2 s (the real bounds are tested in the simulator's
# fault scenarios and the unit tests; a test should fail if those failsafes fire anyway).
hil_board_config() {
  awk -v d="$1" -v m="$HIL_MODE" '
    /^\[/ { sec = $1 }
    sec == "[can]" && $1 == "interface" { $0 = "interface = vcan0" }
    sec == "[imu]" && $1 == "device" { $0 = "device = " d "/imu" }
    (sec == "[depth]" || sec == "[oled]") && $1 == "bus" { $0 = "bus = sim:" d "/i2c.sock" }
    sec == "[console]" && $1 == "device" { $0 = "device = " d "/console" }
    (sec == "[gpio]" || sec == "[gps]") && $1 == "enabled" { $0 = "enabled = false" }
    sec == "[can]" && $1 == "heartbeat_timeout_ms" && m == "qemu" { $0 = "heartbeat_timeout_ms = 1000" }
    sec == "[can]" && $1 == "pdo_timeout_ms" && m == "qemu" { $0 = "pdo_timeout_ms = 1000" }
    { print }' config/hardware.ini > "$1/hardware.ini" || return 1
  awk -v m="$HIL_MODE" '/^\[/ { sec = $1 }
    sec == "[loop]" && $1 == "overrun_limit" && m == "qemu" { $0 = "overrun_limit = 100000" }
    sec == "[failsafe]" && $1 == "imu_timeout_s" && m == "qemu" { $0 = "imu_timeout_s = 1" }
    sec == "[failsafe]" && $1 == "depth_timeout_s" && m == "qemu" { $0 = "depth_timeout_s = 2" }
    { print }' config/control.ini > "$1/control.ini" || return 1
  "$HIL_BUILD/bin/divebuddy-keygen" "$1/key" > /dev/null
}

# hil_i2c_stub CHIP: i2c-stub with a chip at CHIP (e.g. 0x76) behind i2c-dev; sets $bus to its
# adapter number (/dev/i2c-$bus).  Skips when i2c-stub is loaded already without that chip (a
# native run where someone else's stub is in place), fails when it does not come up.
hil_i2c_stub() {
  if [ -d /sys/module/i2c_stub ]; then
    grep -qi "$1\|$(printf '%d' "$1")" /sys/module/i2c_stub/parameters/chip_addr 2> /dev/null ||
      hil_skip "i2c-stub is loaded already without a chip at $1"
  else
    modprobe i2c-stub chip_addr="$1" || hil_fail "modprobe i2c-stub chip_addr=$1 failed"
  fi
  modprobe i2c-dev || hil_fail "modprobe i2c-dev failed"
  bus=
  hil_wait 20 _hil_stub_bus || hil_fail "no adapter named 'SMBus stub driver' in /sys/bus/i2c/devices"
  _hil_stub_bus
  hil_wait 20 test -c "/dev/i2c-$bus" || hil_fail "/dev/i2c-$bus did not appear (i2c-dev)"
}
_hil_stub_bus() {
  for a in /sys/bus/i2c/devices/i2c-*; do
    [ "$(cat "$a/name" 2> /dev/null)" = "SMBus stub driver" ] && bus=${a##*/i2c-} && return 0
  done
  return 1
}
