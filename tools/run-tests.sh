#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# make test: run every GoogleTest binary of build/<target>/test/ and print one summary.
# Usage: tools/run-tests.sh BUILD_DIR [--hil]
#   --hil: also the hardware-in-the-loop suite (tools/hil/run, natively or in QEMU), as one more line.
set -uo pipefail
build=${1:?usage: tools/run-tests.sh BUILD_DIR [--hil]}
hil=${2:-}
export DIVEBUDDY_BIN="$PWD/$build/bin"
export DIVEBUDDY_ROOT="$PWD"
logdir="$build/test/logs"
mkdir -p "$logdir"
passed=0 failed=0 broken=()
start=$(date +%s)
for t in "$build"/test/*_tests; do
  [[ -x "$t" ]] || continue
  name=$(basename "$t")
  log="$logdir/$name.log"
  t0=$(date +%s)
  "$t" --gtest_color=no > "$log" 2>&1
  rc=$?
  p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -1)
  f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -1)
  p=${p:-0} f=${f:-0}
  if [[ $rc -ne 0 && $f -eq 0 ]]; then
    f=1 # crashed or exited without a GoogleTest summary
    broken+=("$name (exit $rc)")
  fi
  passed=$((passed + p)) failed=$((failed + f))
  printf '  %-24s %4d passed %4d failed  %3ds  (log: %s)\n' "$name" "$p" "$f" $(( $(date +%s) - t0 )) "$log"
  if [[ $f -ne 0 ]]; then
    grep -E '^\[  FAILED  \] [A-Za-z]|Failure$|Expected|Which is|error' "$log" | head -40 | sed 's/^/      /'
  fi
done
if [[ $hil == --hil ]]; then
  log="$logdir/hil.log"
  t0=$(date +%s)
  tools/hil/run --build "$build" < /dev/null > "$log" 2>&1
  rc=$?
  p=$(sed -n 's/^hil: \([0-9]*\) passed, \([0-9]*\) failed.*/\1/p' "$log" | tail -1)
  f=$(sed -n 's/^hil: \([0-9]*\) passed, \([0-9]*\) failed.*/\2/p' "$log" | tail -1)
  p=${p:-0} f=${f:-0}
  if [[ $rc -ne 0 && $f -eq 0 ]]; then
    f=1
    broken+=("hil (exit $rc)")
  fi
  passed=$((passed + p)) failed=$((failed + f))
  mode=$(sed -n 's/^hil: \(native\|qemu\) mode,.*/\1/p' "$log" | tail -1)
  printf '  %-24s %4d passed %4d failed  %3ds  (log: %s)\n' "hil${mode:+ ($mode)}" "$p" "$f" $(( $(date +%s) - t0 )) "$log"
  if [[ $f -ne 0 ]]; then
    # The runner's report (one line per test, the failures' output tails, the console's), or
    # the end of whatever it printed when it stopped before reporting.
    if grep -q '^$' "$log"; then
      sed -n '/^$/,$p' "$log" | sed '1d' | head -60 | sed 's/^/    /'
    else
      tail -n 20 "$log" | sed 's/^/    /'
    fi
  fi
fi
for b in "${broken[@]}"; do echo "  BROKEN: $b: see its log"; done
echo "tests: $(( $(date +%s) - start ))s"
echo "$passed passed, $failed failed"
[[ $failed -eq 0 && $passed -gt 0 ]]
