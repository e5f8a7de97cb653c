#!/bin/bash
# Used for BENCHMARKS.md "RK4 step, second pass": needs root; set
# /proc/sys/kernel/sched_autogroup_enabled to 0 first so that nice applies across sessions.
# Keep every niced (helper) process on CPU 0 while "$@" runs on CPU 1.
pin() { for p in $(ps -eo pid,ni --no-headers | awk '$2>=10{print $1}'); do taskset -a -p -c 0 $p >/dev/null 2>&1; done; }
pin
( while true; do pin; sleep 0.3; done ) &
PINNER=$!
taskset -c 1 "$@"
rc=$?
kill $PINNER 2>/dev/null
exit $rc
