#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The control loop's real-time figures (tools/run-bench.sh calls this; see docs/performance.md):
#
#   cyclictest.latency_p99_us        cyclictest's wake-up latency, same period, priority and CPU
#   control.latency_p99_us           divebuddy-control --backend host: wake-up latency (now - deadline)
#   control.latency_p99_ratio        the two, measured in this run (goal <= 1.1)
#   cyclictest.flood_latency_p99_us  cyclictest while divebuddy-flood sends 50,000 signed MAVLink
#                                    datagrams/s to a socket that, like the control stack's, reads none
#   control.flood_latency_p99_us     divebuddy-control under the same flood (it reads <= 16 per tick)
#   control.flood_latency_p99_ratio  the two (goal <= 1.1): the baseline is cyclictest under the
#                                    same flood, so the ratio is what the loop adds, not what the
#                                    flood costs the kernel
#   control.flood_rate_pps           the flood rate achieved
#   control.instructions_per_tick    callgrind, on the fake board (no system calls), armed and
#                                    swimming with the sensors at the robot's rates: instructions
#                                    per tick for gait + control + safety (goal <= 5,000), that is
#                                    control_tick without the MAVLink jobs (link_rx: parsing and
#                                    signature checks; heartbeat, attitude, depth, loop_stats:
#                                    telemetry packing and signing) and the display and black-box
#                                    copies
#   control.instructions_per_tick_all  all of control_tick, those jobs included
#   control.instructions_per_tick.JOB  each job's own share (inclusive), per tick
#
# cyclictest and the control stack alternate in ROUNDS runs of 1 s each (ABBA order, so slow
# drifts of this noisy VM hit both alike).  Each latency figure is the median over the rounds of
# that round's p99 (nearest rank of its 1 us histogram), computed the same way for both sides:
# on this VM a hypervisor stall of tens of ms now and then fills a whole round's 1 % tail, and
# whichever side it happens to hit decides a pooled p99 (identical cyclictest runs differ by
# 5x); the median over rounds is the p99 of a typical second.  The pooled p99 over all rounds is
# reported too (*_pooled_us, and its ratio), so nothing is hidden.
# As root both run SCHED_FIFO at PRIO with locked memory; otherwise at normal priority, and the
# script says so.  Nothing passes or fails on a number.
#
# Usage: tools/bench-rt.sh BUILD_DIR RESULTS   (appends JSON lines to RESULTS)
# Environment: BENCH_RT_SECONDS (per figure, default 20), BENCH_RT_ROUNDS (default 20),
#              BENCH_RT_PRIO (default 80), BENCH_RT_CPU (default: the last CPU),
#              BENCH_FLOOD_RATE (default 50000), BENCH_CALLGRIND_TICKS (default 20000)
set -euo pipefail
build=${1:?usage: tools/bench-rt.sh BUILD_DIR RESULTS} results=${2:?}
secs=${BENCH_RT_SECONDS:-20} rounds=${BENCH_RT_ROUNDS:-20}
prio=${BENCH_RT_PRIO:-80} rate=${BENCH_FLOOD_RATE:-50000} ticks=${BENCH_CALLGRIND_TICKS:-20000}
ncpu=$(nproc)
cpu=${BENCH_RT_CPU:-$((ncpu - 1))}
flood_cpu=0
[[ $ncpu -gt 1 && $cpu -eq 0 ]] && flood_cpu=1
control=$build/bin/divebuddy-control flood=$build/bin/divebuddy-flood
tmp=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$tmp"; }
trap cleanup EXIT
log() { echo "bench-rt: $*" >&2; }

mlock=-m
if [[ $EUID -ne 0 ]]; then
  log "not root: cyclictest and divebuddy-control run at normal priority without locked memory" \
      "(the ratio still compares like with like; the absolute figures are not real-time ones)"
  prio=0 mlock=
fi
round_s=$(python3 -c "print(max(1, round($secs / $rounds)))")
have_cyclictest=1
command -v cyclictest > /dev/null || { have_cyclictest=0; log "cyclictest (rt-tests) not installed: no latency figures"; }

"$build/bin/divebuddy-keygen" "$tmp/key" > /dev/null
port=$(python3 -c 'import socket; s=socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')

ct() { # OUT: one cyclictest run of round_s seconds
  cyclictest $mlock -p "$prio" -i 1000 -a "$cpu" -t 1 -D "$round_s" -q -h 10000 > "$1" 2> "$1.err" || {
    log "cyclictest failed:"; cat "$1.err" >&2; exit 1; }
}
ctl() { # OUT: one divebuddy-control run of round_s seconds
  "$control" --backend host --key "$tmp/key" --udp-port "127.0.0.1:$port" --udp-peer 127.0.0.1:9 \
    --rt-priority "$prio" --cpu "$cpu" --run-for "$round_s" --stats-json "$1" --quiet 2> "$1.err" || {
    log "divebuddy-control failed:"; cat "$1.err" >&2; exit 1; }
}
sink() { # a socket on the port with the control stack's receive buffer that reads nothing
  python3 -c '
import socket, sys, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 32768)
s.bind(("127.0.0.1", int(sys.argv[1])))
time.sleep(3600)' "$port" &
  sink_pid=$!
  pids+=("$sink_pid")
  sleep 0.2
}

p99() { # NAME FILES...: "MEDIAN POOLED": the median over the files (rounds) of each one's p99, and
        # the p99 of their pooled histograms; cyclictest histograms or --stats-json files, in us
  python3 - "$@" <<'PY'
import json, math, re, statistics, sys

def histogram(path):
    hist, over = {}, 0
    text = open(path).read()
    if text.lstrip().startswith("{"):
        h = json.loads(text)["wake_latency_us_histogram"]
        over = h["overflow"]
        for v, c in h["counts"]:
            hist[v] = hist.get(v, 0) + c
    else:
        for line in text.splitlines():
            m = re.match(r"# Histogram Overflows: (\d+)", line)
            if m:
                over += int(m.group(1))
            elif line and not line.startswith("#"):
                v, c = line.split()[:2]
                if int(c):
                    hist[int(v)] = hist.get(int(v), 0) + int(c)
    return hist, over

def p99(hist, over):
    n = sum(hist.values()) + over
    if n == 0:
        sys.exit("bench-rt: %s: no samples" % sys.argv[1])
    rank, seen = math.ceil(0.99 * n), 0
    for v in sorted(hist):
        seen += hist[v]
        if seen >= rank:
            return v
    return 10000  # in the overflow: at least 10 ms

rounds, pooled, pooled_over = [], {}, 0
for path in sys.argv[2:]:
    if path.endswith(".err"):
        continue
    h, o = histogram(path)
    rounds.append(p99(h, o))
    for v, c in h.items():
        pooled[v] = pooled.get(v, 0) + c
    pooled_over += o
print(statistics.median(rounds), p99(pooled, pooled_over))
PY
}

emit() { # NAME VALUE UNIT [BASELINE]: with a baseline, also NAME-without-_us + _ratio
  python3 - "$@" >> "$results" <<'PY'
import json, sys
name, value, unit = sys.argv[1], float(sys.argv[2]), sys.argv[3]
r = {"name": name, "value": value, "unit": unit}
if len(sys.argv) > 4:
    b = float(sys.argv[4])
    ratio = round(value / b, 3) if b > 0 else None
    r.update(baseline=b, ratio=ratio)
    print(json.dumps(r))
    r = {"name": name[:-3] + "_ratio", "value": ratio, "unit": "x cyclictest", "baseline": b, "ratio": ratio}
print(json.dumps(r))
PY
}

if [[ $have_cyclictest -eq 1 ]]; then
  log "latency: $rounds x (${round_s} s cyclictest, ${round_s} s divebuddy-control), period 1000 us, priority $prio, CPU $cpu"
  for i in $(seq "$rounds"); do # ABBA: neither side always runs first
    if (( i % 2 )); then ct "$tmp/ct.$i"; ctl "$tmp/ctl.$i.json"; else ctl "$tmp/ctl.$i.json"; ct "$tmp/ct.$i"; fi
  done
  read -r ct_p99 ct_pool < <(p99 cyclictest "$tmp"/ct.[0-9]*)
  read -r ctl_p99 ctl_pool < <(p99 control "$tmp"/ctl.[0-9]*.json)
  emit cyclictest.latency_p99_us "$ct_p99" us
  emit control.latency_p99_us "$ctl_p99" us "$ct_p99"
  emit cyclictest.latency_p99_pooled_us "$ct_pool" us
  emit control.latency_p99_pooled_us "$ctl_pool" us "$ct_pool"

  log "flood: $rate signed datagrams/s to 127.0.0.1:$port from CPU $flood_cpu, same rounds"
  total=$(python3 -c "print(2 * $rounds * $round_s + $rounds * 2 + 5)")
  taskset -c "$flood_cpu" "$flood" --to "127.0.0.1:$port" --rate "$rate" --key "$tmp/key" \
    --duration "$total" --json > "$tmp/flood.json" &
  flood_pid=$!
  pids+=("$flood_pid")
  sleep 0.3
  for i in $(seq "$rounds"); do
    (( i % 2 )) || ctl "$tmp/fctl.$i.json"
    sink; ct "$tmp/fct.$i"; kill "$sink_pid"; wait "$sink_pid" 2>/dev/null || true
    (( i % 2 )) && ctl "$tmp/fctl.$i.json"
  done
  kill -INT "$flood_pid" 2>/dev/null || true; wait "$flood_pid" || true
  read -r fct_p99 fct_pool < <(p99 cyclictest-flood "$tmp"/fct.[0-9]*)
  read -r fctl_p99 fctl_pool < <(p99 control-flood "$tmp"/fctl.[0-9]*.json)
  emit cyclictest.flood_latency_p99_us "$fct_p99" us
  emit control.flood_latency_p99_us "$fctl_p99" us "$fct_p99"
  emit cyclictest.flood_latency_p99_pooled_us "$fct_pool" us
  emit control.flood_latency_p99_pooled_us "$fctl_pool" us "$fct_pool"
  python3 - "$tmp/flood.json" "$tmp"/fctl.[0-9]*.json >> "$results" <<'PY'
import json, sys
f = json.load(open(sys.argv[1]))
print(json.dumps({"name": "control.flood_rate_pps", "value": round(f["rate"]), "unit": "datagrams/s"}))
rx = dr = 0
for p in sys.argv[2:]:
    u = json.load(open(p)).get("udp", {})
    rx += u.get("rx_datagrams", 0); dr += u.get("rx_dropped", 0)
sys.stderr.write("bench-rt: under flood the control stack read %d datagrams and the kernel dropped %d\n" % (rx, dr))
PY
fi

if command -v valgrind > /dev/null; then
  log "callgrind: control_tick over $ticks ticks on the fake board, armed and swimming"
  valgrind --tool=callgrind --toggle-collect=control_tick --callgrind-out-file="$tmp/cg.out" \
    "$build/bench/control_callgrind" --ticks "$ticks" > "$tmp/cg.stdout" 2> "$tmp/cg.err" || {
    log "control_callgrind failed:"; cat "$tmp/cg.stdout" "$tmp/cg.err" >&2; exit 1; }
  callgrind_annotate --inclusive=yes --threshold=100 "$tmp/cg.out" > "$tmp/cg.txt" 2> /dev/null || {
    log "callgrind_annotate failed"; exit 1; }
  python3 - "$tmp/cg.out" "$tmp/cg.txt" "$ticks" >> "$results" <<'PY'
import json, re, sys
out, ann, ticks = open(sys.argv[1]).read(), open(sys.argv[2]).read(), int(sys.argv[3])
total = int(re.search(r"^totals: *(\d+)", out, re.M).group(1))
# Inclusive cost of each job function (called through the job table, so never inlined away).
jobs = {m.group(2): int(m.group(1).replace(",", ""))
        for m in re.finditer(r"^\s*([\d,]+) .*firmware/control\.c:job_([a-z_]+) \[", ann, re.M)}
link = ["link_rx"]
telemetry = ["heartbeat", "attitude", "depth_telemetry", "loop_stats", "display", "blackbox"]
missing = [j for j in link + telemetry + ["gait", "legs", "safety", "sensors"] if j not in jobs]
if missing:
    sys.exit("bench-rt: callgrind: no cost for job(s) %s" % ", ".join(missing))
core = total - sum(jobs.get(j, 0) for j in link + telemetry)
per = lambda v: round(v / ticks)
print(json.dumps({"name": "control.instructions_per_tick", "value": per(core), "unit": "instructions"}))
print(json.dumps({"name": "control.instructions_per_tick_all", "value": per(total), "unit": "instructions"}))
for j in sorted(jobs):
    print(json.dumps({"name": "control.instructions_per_tick.%s" % j, "value": per(jobs[j]), "unit": "instructions"}))
PY
else
  log "valgrind not installed: no control.instructions_per_tick"
fi
