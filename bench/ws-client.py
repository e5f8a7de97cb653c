#!/usr/bin/env python3
"""A dashboard viewer without a browser, for bench/dashboard-bench.sh: connects to the run's
WebSocket, reads every message until the server closes, prints how many it got and bytes.
Needs the `websockets` package (pip). Usage: ws-client.py ws://127.0.0.1:8099/ws"""
import asyncio
import sys
import time

import websockets


async def main(url):
    t0 = None
    for _ in range(200):
        try:
            ws = await websockets.connect(url, max_size=None)
            break
        except OSError:
            await asyncio.sleep(0.05)
    else:
        raise SystemExit(f"cannot connect to {url}")
    n = nbytes = 0
    try:
        async for m in ws:
            t0 = t0 or time.monotonic()
            n += 1
            nbytes += len(m)
    except websockets.ConnectionClosed:
        pass
    dt = time.monotonic() - (t0 or time.monotonic())
    print(f"dashboard client: {n} messages, {nbytes / 1e6:.1f} MB in {dt:.1f} s ({n / max(dt, 1e-9):.1f} msg/s)")


asyncio.run(main(sys.argv[1]))
