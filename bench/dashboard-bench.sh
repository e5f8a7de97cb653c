#!/usr/bin/env bash
# Does the live dashboard slow the physics thread? (issue 6: "never slowing the physics thread")
# Runs the realtime postcard demo for DUR seconds without and with `--dashboard` and a viewer
# connected (bench/ws-client.py, a WebSocket client reading every message; a browser draws more
# but receives the same stream), alternating, RUNS times, and prints tick lateness and the CPU's
# steal time over each run. Not run by CI.
# Usage: BIN=target/release/sim-host PY=/path/to/python-with-websockets bash bench/dashboard-bench.sh [DUR [RUNS]]
set -euo pipefail
cd "$(dirname "$0")/.."
dur=${1:-60}
runs=${2:-2}
bin=${BIN:-target/release/sim-host}
py=${PY:-python3}
steal() { awk '$1=="cpu1"{print $9}' /proc/stat; }
report() {
  python3 - "$1" "$2" "$3" <<'PY'
import json, sys
label, f, steal_ticks = sys.argv[1], sys.argv[2], int(sys.argv[3])
j = json.load(open(f))
jt = j["period_jitter_us"]
print(f"{label}: tick lateness p50 {jt['p50']:.0f} p99 {jt['p99']:.0f} p99.9 {jt['p999']:.0f} max {jt['max']:.0f} us; "
      f"late ticks {j['late_ticks']}, missed {j['missed_deadlines']}; latency p99 {j['latency_us']['p99']:.0f} us; "
      f"CPU 1 steal during the run {steal_ticks * 10} ms")
PY
}
echo "binary: $bin, $(date -u +%Y-%m-%dT%H:%MZ)"
for r in $(seq "$runs"); do
  echo "run $r/$runs, load: $(cut -d' ' -f1-3 /proc/loadavg)"
  s0=$(steal)
  $bin demo --duration-s "$dur" --after-impact-s "$dur" --quiet --json > /tmp/dash-off.json
  report "  no dashboard  " /tmp/dash-off.json $(( $(steal) - s0 ))
  s0=$(steal)
  $bin demo --duration-s "$dur" --after-impact-s "$dur" --quiet --json --dashboard 127.0.0.1:8099 > /tmp/dash-on.json &
  demo=$!
  $py bench/ws-client.py ws://127.0.0.1:8099/ws &
  client=$!
  wait $demo
  wait $client || true
  report "  dashboard + viewer" /tmp/dash-on.json $(( $(steal) - s0 ))
done
