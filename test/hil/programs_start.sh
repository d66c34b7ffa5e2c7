#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# The HIL environment reaches the repository: every program of the build folder starts (all its
# shared libraries resolve) and answers --help, a GoogleTest binary lists its tests, config/ is
# readable at its relative path, and the artefacts folder is writable.  In QEMU the repository
# is shared read-only: a test cannot change the sources it runs from.
. tools/hil/testlib.sh
n=0
for p in "$HIL_BUILD"/bin/*; do
  [ -x "$p" ] || continue
  read -r t0 _ < /proc/uptime
  out=$("$p" --help 2>&1) || hil_fail "$p --help exited $?: $(echo "$out" | tail -5)"
  read -r t1 _ < /proc/uptime
  echo "$out" | grep -qi usage || hil_fail "$p --help printed no usage: $(echo "$out" | head -3)"
  echo "ok: $p --help (started and ended between uptime $t0 and $t1 s)"
  n=$((n + 1))
done
[ "$n" -ge 2 ] || hil_fail "found $n programs in $HIL_BUILD/bin, expected the control stack and the simulator at least"

t=$HIL_BUILD/test/unit_tests
if [ -x "$t" ]; then
  count=$("$t" --gtest_list_tests | grep -c '^  ') || hil_fail "$t --gtest_list_tests failed"
  [ "$count" -gt 0 ] || hil_fail "$t lists no tests"
  echo "ok: $t lists $count tests"
fi

for f in config/aqua.ini config/control.ini; do
  [ -r "$f" ] && [ -s "$f" ] || hil_fail "$f is not readable from $(pwd)"
done
echo "ok: config/ readable"

echo "written by $HIL_TEST" > "$HIL_ARTEFACTS/programs_start.txt" || hil_fail "cannot write to $HIL_ARTEFACTS"
if [ "$HIL_MODE" = qemu ]; then
  if touch "$HIL_BUILD/bin/.hil-write-probe" 2> /dev/null; then
    rm -f "$HIL_BUILD/bin/.hil-write-probe"
    hil_fail "the build folder is writable from the guest; it must be shared read-only"
  fi
  echo "ok: the repository is read-only in the guest"
fi
echo "ok: $n programs start"
