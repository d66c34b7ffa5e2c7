#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
#
# The tracker evaluation (`make eval`, docs/evaluation.md): render every config/eval/*.ini
# sequence (skipped when the render in OUT_DIR/sequences is up to date), run every tracker
# divebuddy-eval knows on every sequence, score them, and write OUT_DIR/results.jsonl
# ({"name":"tracker.accuracy.<tracker>.<sequence>","value":...,"unit":"fraction"}, .iou,
# .false_positive_rate, .fps), summary.md, summary.csv and the figures (accuracy.png,
# false_positives.png, error_<sequence>.png).
#
#   tools/run-eval.sh BUILD_DIR OUT_DIR
#
# EVAL_JOBS (default: the number of cores) trackers run at once, one core each.
set -euo pipefail

if [[ $# -ne 2 ]]; then
	echo "usage: $0 BUILD_DIR OUT_DIR" >&2
	exit 2
fi
build=$1
out=$2
eval_bin=$build/bin/divebuddy-eval
if [[ ! -x $eval_bin ]]; then
	echo "$0: $eval_bin is missing: build it first (make $eval_bin)" >&2
	exit 1
fi
cd "$(dirname "$0")/.."
shopt -s nullglob
specs=(config/eval/*.ini)
if [[ ${#specs[@]} -eq 0 ]]; then
	echo "$0: no sequence specs in config/eval/" >&2
	exit 1
fi
jobs=${EVAL_JOBS:-$(nproc 2>/dev/null || echo 2)}
mkdir -p "$out"
start=$(date +%s)
"$eval_bin" run --out "$out" --cache "$out/sequences" --jobs "$jobs" "${specs[@]}"
end=$(date +%s)
echo "  EVAL    ${#specs[@]} sequences x $("$eval_bin" trackers | wc -l) trackers in $((end - start)) s -> $out/summary.md"
