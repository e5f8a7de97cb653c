#!/usr/bin/env bash
# HIL loop figures for BENCHMARKS.md: realtime over a pseudo-terminal (1 kHz physics, 500 Hz
# frames, 60 s) in both protocols, lockstep speed, frame sizes and link utilisation.
# Not run by CI. Usage: bash bench/hil-bench.sh [DURATION_S [RUNS]]
# BIN=path/to/sim-host runs that binary instead of building this tree (e.g. an older
# build, for a before/after in the same session). Each case is run RUNS times (default 1);
# the load average is printed before each run, since this VM is shared.
set -euo pipefail
cd "$(dirname "$0")/.."
dur=${1:-60}
runs=${2:-1}
if [ -z "${BIN:-}" ]; then
  cargo build -q --release -p sim-host
fi
bin=${BIN:-target/release/sim-host}
echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'), $(uname -r), $(rustc --version)"
echo "binary: $bin, date: $(date -u +%Y-%m-%dT%H:%MZ)"
for run in $(seq "$runs"); do
echo "run $run/$runs, load: $(cut -d' ' -f1-3 /proc/loadavg)"
for p in postcard mavlink; do
  $bin demo --protocol "$p" --duration-s "$dur" --after-impact-s "$dur" --quiet --json > "/tmp/hil-rt-$p.json"
  python3 - "$p" "/tmp/hil-rt-$p.json" <<'PY'
import json, sys
p, f = sys.argv[1], sys.argv[2]
j = json.load(open(f))
jt, lt = j["period_jitter_us"], j["latency_us"]
print(f"realtime {p}: {j['steps']} ticks, {j['realtime_priority']} {j.get('realtime_tuning', '')}; tick lateness p50 {jt['p50']:.0f} p99 {jt['p99']:.0f} "
      f"p99.9 {jt['p999']:.0f} max {jt['max']:.0f} us; missed deadlines {j['missed_deadlines']}, late ticks {j['late_ticks']}; "
      f"|wall - sim| at the end {abs(j['wall_time_s'] - j['sim_time_s']) * 1e3:.3f} ms; "
      f"latency p50 {lt['p50']:.0f} p99 {lt['p99']:.0f} p99.9 {lt['p999']:.0f} max {lt['max']:.0f} us; "
      f"frames {j['frames_sent']}, answered {j['commands_received']}, dropped {j['dropped']}, crc {j['crc_errors']}")
PY
done
for p in postcard mavlink; do
  $bin demo --protocol "$p" --mode lockstep --duration-s "$dur" --after-impact-s "$dur" --quiet --json > "/tmp/hil-ls-$p.json"
  python3 - "$p" "/tmp/hil-ls-$p.json" <<'PY'
import json, sys
p, f = sys.argv[1], sys.argv[2]
j = json.load(open(f))
n, d = j["frames_sent"], j["sim_time_s"]
out_b, in_b = j["bytes_sent"] / n, j["bytes_received"] / max(1, j["commands_received"])
baud = 921600
rt_add_us = (out_b + in_b) * 10 / baud * 1e6
print(f"lockstep {p}: {d:.0f} s simulated in {j['wall_time_s']:.3f} s wall = {j['realtime_factor']:.1f}x real time; "
      f"latency p50 {j['latency_us']['p50']:.0f} p99 {j['latency_us']['p99']:.0f} us")
print(f"  bytes per frame host->board {out_b:.1f} (incl. heartbeats/truth), board->host {in_b:.1f}; at 500 Hz on {baud} baud: "
      f"{100 * j['bytes_sent'] * 10 / baud / d:.1f} % and {100 * j['bytes_received'] * 10 / baud / d:.1f} %; "
      f"a real link adds {rt_add_us:.0f} us per round trip; highest lockstep frame rate on it "
      f"{1e6 / (rt_add_us + j['latency_us']['p50']):.0f} Hz (wire time + measured p50 turnaround)")
PY
done
done
