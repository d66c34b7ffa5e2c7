#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# make bench: run every benchmark and write one JSON line per figure to RESULTS:
#   {"name": "...", "value": N, "unit": "...", "baseline": N, "ratio": N}
# (baseline and ratio only where a baseline was measured in the same run).  Goals live in
# docs/performance.md; nothing here passes or fails on a number.
# Usage: tools/run-bench.sh BUILD_DIR RESULTS
set -euo pipefail
build=${1:?usage: tools/run-bench.sh BUILD_DIR RESULTS} results=${2:?}
mkdir -p "$(dirname "$results")"
: > "$results"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Google Benchmark programs: each benchmark's mean CPU time per iteration.
for b in "$build"/bench/*; do
  [[ -x "$b" ]] || continue
  [[ $(basename "$b") == control_callgrind ]] && continue # runs under callgrind in bench-rt.sh
  [[ $(basename "$b") == *_figures ]] && continue         # below
  "$b" --benchmark_format=json --benchmark_min_time=0.5 > "$tmp/out.json" 2> "$tmp/err" || {
    echo "bench: $(basename "$b") failed:"; cat "$tmp/err"; exit 1; }
  python3 - "$tmp/out.json" "$(basename "$b")" >> "$results" <<'PY'
import json, sys
names = {"BM_PhysicsStep": "sim.physics_step_us", "BM_ControlTick": "control.tick_us",
         "BM_MavParseSignedHeartbeat": "link.signed_heartbeat_roundtrip_us",
         "BM_Render720x480": "sim.render_720x480_us", "BM_Render1024x768": "sim.render_1024x768_us",
         "BM_Render720x480Turning": "sim.render_720x480_turning_us",
         "BM_GaitLegsTickSwim": "control.gait_legs_swim_us", "BM_GaitLegsTickWalk": "control.gait_legs_walk_us",
         "BM_BlackboxLogSnapshot": "control.blackbox_log_snapshot_us",
         "BM_BlackboxLogRawSnapshot": "control.blackbox_log_raw_us",
         "BM_BlackboxLogMode": "control.blackbox_log_mode_us",
         "BM_BlackboxLogRingFull": "control.blackbox_log_ring_full_us",
         "BM_FourierTagDecode": "vision.fourier_tag_decode_us"}
for r in json.load(open(sys.argv[1]))["benchmarks"]:
    if r.get("error_occurred"):
        sys.exit("bench %s: %s" % (r["name"], r.get("error_message")))
    scale = {"ns": 1e-3, "us": 1.0, "ms": 1e3}[r["time_unit"]]
    name = names.get(r["name"], "%s.%s" % (sys.argv[2], r["name"]))
    print(json.dumps({"name": name, "value": round(r["cpu_time"] * scale, 4), "unit": "us"}))
    if r["name"] == "BM_FourierTagDecode":  # goal >= 1000 (docs/vision.md)
        print(json.dumps({"name": "vision.fourier_tag_decodes_per_s",
                          "value": round(1e6 / (r["cpu_time"] * scale), 1), "unit": "1/s"}))
PY
done

# Figure programs (test/bench/*_figures.cpp): each measures what Google Benchmark cannot express
# (rates against a baseline in the same run, detection ranges) and prints the JSON lines itself.
for b in "$build"/bench/*_figures; do
  [[ -x "$b" ]] || continue
  "$b" --out-dir "$(dirname "$results")" >> "$results" 2> "$tmp/err" || {
    echo "bench: $(basename "$b") failed:"; cat "$tmp/err"; exit 1; }
done

# Real-time factors of whole runs in lockstep with the real control and vision stacks:
# simulated seconds per wall-clock second.  sim.rtf_physics: the first dive, no camera (goal
# >= 20); sim.rtf_camera: the pool-diver run with one 720x480 camera at 15 fps (goal >= 4).
rtf() { # NAME SCENARIO [sim options]
  local name=$1 scenario=$2; shift 2
  local summary
  summary=$("$build/bin/divebuddy-sim" --launch --scenario "$scenario" --speed 0 --quiet \
            --run-dir "$tmp/$name" "$@" | grep '^\[sim\] summary') || {
    echo "bench: $name: divebuddy-sim failed"; exit 1; }
  python3 - "$name" "$summary" >> "$results" <<'PY'
import re, sys
m = re.search(r"([0-9.]+) s simulated in ([0-9.]+) s", sys.argv[2])
sim, wall = float(m.group(1)), float(m.group(2))
print('{"name": "%s", "value": %.2f, "unit": "x real time"}' % (sys.argv[1], sim / wall))
PY
}
rtf sim.rtf_physics config/scenarios/first-dive.ini
rtf sim.rtf_camera config/scenarios/pool-diver.ini

# The scripted dive through HIL (test/hil/hil_dive.sh, in QEMU here): the CAN bus load from
# candump's timestamps during the dive, hil.can_bus_load as measured (goal <= 0.70) and per SYNC
# cycle at the configured 250 Hz (under emulation the master's SYNC comes slower than 250 Hz, so
# the measured figure reads low); hil.dive_depth_error_m, the RMS depth difference between that
# dive and the sim-backend (lockstep) dive of the same scenario.  canopen_boot's load, the six
# drives enabled and held at rest, for comparison.
if tools/hil/run --build "$build" test/hil/canopen_boot.sh test/hil/hil_dive.sh > "$tmp/hil.log" 2>&1 ||
  [[ -s $build/hil/artefacts/hil_dive.compare ]]; then
  art=$build/hil/artefacts
  if [[ -s $art/hil_dive.load ]]; then
    read -r sync_hz load load_250 < "$art/hil_dive.load"
    printf '{"name": "hil.can_bus_load", "value": %s, "unit": "of 1 Mbit/s", "sync_hz": %s, "during": "hil_dive"}\n' "$load" "$sync_hz" >> "$results"
    printf '{"name": "hil.can_bus_load_per_cycle", "value": %s, "unit": "of 1 Mbit/s at 250 Hz SYNC", "during": "hil_dive"}\n' "$load_250" >> "$results"
  fi
  if [[ -s $art/canopen_boot.load ]]; then
    read -r sync_hz load load_250 < "$art/canopen_boot.load"
    printf '{"name": "hil.can_bus_load_at_rest_per_cycle", "value": %s, "unit": "of 1 Mbit/s at 250 Hz SYNC", "sync_hz": %s}\n' "$load_250" "$sync_hz" >> "$results"
  fi
  if [[ -s $art/hil_dive.compare ]]; then
    read -r rms max secs _ _ _ _ < "$art/hil_dive.compare"
    printf '{"name": "hil.dive_depth_error_m", "value": %s, "unit": "m RMS", "max_m": %s, "over_s": %s}\n' "$rms" "$max" "$secs" >> "$results"
  fi
  grep -q 'FAILED' "$tmp/hil.log" && { echo "bench: a HIL test failed (figures from what it measured):"; grep 'FAIL\|TIMEOUT' "$tmp/hil.log" | head; }
else
  echo "bench: the HIL run failed (no hil.* figures):"; tail -20 "$tmp/hil.log"
fi

# The control loop in real time against cyclictest in the same run, with and without a MAVLink
# flood, and its instructions per tick under callgrind (about 80 s; see the script).
tools/bench-rt.sh "$build" "$results"
cat "$results"
