#!/usr/bin/env python3
"""Where do the VM's multi-millisecond stalls come from? (issue 3, p99.9 tick lateness)

Spins on one CPU for DURATION seconds reading the monotonic clock and records every gap longer
than THRESHOLD_US. For each gap it also reads this thread's involuntary context switches
(another task of this guest took the CPU) and, over the whole run, the CPU's steal time from
/proc/stat (time the hypervisor ran something else while this guest CPU wanted to run).
A gap with no involuntary switch is time the guest kernel did not give to anyone in the guest:
interrupts, or the host descheduling the vCPU (steal).

Usage: taskset -c 1 python3 bench/stall-probe.py [DURATION_S [THRESHOLD_US [fifo]]]
With `fifo` the probe runs under SCHED_FIFO (as the physics thread does), so no ordinary guest
task can take the CPU; it then spins in 0.5 s bursts with 0.1 s sleeps between them, under the
kernel's real-time throttling budget (0.95 s per 1 s), and only the bursts are measured.
Prints one summary line and a histogram; not run by CI.
"""
import os
import sys
import time

dur_s = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
thr_ns = int(float(sys.argv[2]) * 1e3) if len(sys.argv) > 2 else 500_000
fifo = len(sys.argv) > 3 and sys.argv[3] == "fifo"
if fifo:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
cpu = sorted(os.sched_getaffinity(0))[0] if len(os.sched_getaffinity(0)) == 1 else None
hz = os.sysconf("SC_CLK_TCK")


def cpu_fields(cpu):
    name = "cpu" if cpu is None else f"cpu{cpu}"
    with open("/proc/stat") as f:
        for line in f:
            p = line.split()
            if p[0] == name:
                return [int(x) for x in p[1:]]
    raise SystemExit(f"no {name} in /proc/stat")


def invol():
    with open("/proc/thread-self/status") as f:
        for line in f:
            if line.startswith("nonvoluntary_ctxt_switches"):
                return int(line.split()[1])
    return 0


def interrupts(cpu):
    col = 0 if cpu is None else cpu
    total = 0
    with open("/proc/interrupts") as f:
        next(f)
        for line in f:
            p = line.split()
            if len(p) > col + 1 and p[col + 1].isdigit():
                total += int(p[col + 1])
    return total


s0, i0, c0 = cpu_fields(cpu), invol(), interrupts(cpu)
clock = time.monotonic_ns
t_end = clock() + int(dur_s * 1e9)
gaps = []  # (gap_ns, preempted_by_guest_task)
spun_ns = 0
n_inv = invol()
while clock() < t_end:
    last = clock()
    burst_end = min(t_end, last + 500_000_000) if fifo else t_end
    t0 = last
    while last < burst_end:
        now = clock()
        if now - last > thr_ns:
            k = invol()
            gaps.append((now - last, k != n_inv))
            n_inv = k
            now = clock()
        last = now
    spun_ns += last - t0
    if fifo and last < t_end:
        time.sleep(0.1)
        n_inv = invol()
s1, i1, c1 = cpu_fields(cpu), invol(), interrupts(cpu)
steal_ms = (s1[7] - s0[7]) * 1000 / hz
stall_ms = sum(g for g, _ in gaps) / 1e6
by_task = [g for g, p in gaps if p]
print(
    f"cpu {cpu if cpu is not None else 'any'}{' SCHED_FIFO' if fifo else ''}, {spun_ns / 1e9:.1f} s spun of {dur_s:.0f} s, load {open('/proc/loadavg').read().split()[0]}: "
    f"{len(gaps)} gaps > {thr_ns / 1e3:.0f} us totalling {stall_ms:.1f} ms (max {max((g for g, _ in gaps), default=0) / 1e6:.2f} ms); "
    f"{len(by_task)} of them with an involuntary switch ({sum(by_task) / 1e6:.1f} ms); "
    f"steal on this cpu {steal_ms:.0f} ms (/proc/stat, {1000 / hz:.0f} ms ticks); "
    f"interrupts on this cpu {c1 - c0}; involuntary switches {i1 - i0}"
)
edges = [0.5, 1, 2, 5, 10, 20, 50, 1e9]
for lo, hi in zip(edges, edges[1:]):
    n = sum(1 for g, _ in gaps if lo * 1e6 <= g < hi * 1e6)
    if n:
        print(f"  {lo:>4} - {hi if hi < 1e9 else 'inf':>4} ms: {n}")
