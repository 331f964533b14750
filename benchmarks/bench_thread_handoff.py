"""What sharing a launch between threads costs on this machine, with no work to share.

A per-particle kernel that does next to nothing, over the droplet's 2196 particles, launched through
meniscus.parallel.Launcher on one thread and on two (every launch shared: one share handed to the
helper thread and waited for), and a bare round trip between two Python threads through
threading.Event for comparison (what a helper that sleeps until woken costs at least).
A kernel is worth sharing only when half its one-thread time exceeds the difference.
Run: .venv/bin/python -m benchmarks.bench_thread_handoff [launches]
"""

from __future__ import annotations

import json
import sys
import threading
import time

import warp as wp

from meniscus.parallel import Launcher, chunk_item
from meniscus.warp_start import init_warp


@wp.kernel
def touch(a: wp.array(dtype=float), chunks: int, chunk: int):
    i = chunk_item(wp.tid(), chunk, chunks)
    a[i] = a[i] + 1.0


def launch_us(threads: int, launches: int, n: int = 2196) -> float:
    a = wp.zeros(n, dtype=float, device="cpu")
    launch = Launcher("cpu", threads)
    launch.choose = False  # every launch shared: the hand-off is what is measured
    for _ in range(100):
        launch(touch, n, [a])
    t0 = time.perf_counter()
    for _ in range(launches):
        launch(touch, n, [a])
    return (time.perf_counter() - t0) / launches * 1e6


def event_round_trip_us(trips: int) -> float:
    ping, pong = threading.Event(), threading.Event()

    def echo() -> None:
        for _ in range(trips):
            ping.wait()
            ping.clear()
            pong.set()

    worker = threading.Thread(target=echo)
    worker.start()
    t0 = time.perf_counter()
    for _ in range(trips):
        ping.set()
        pong.wait()
        pong.clear()
    worker.join()
    return (time.perf_counter() - t0) / trips * 1e6


def main(launches: int = 5000) -> dict:
    init_warp()
    return {"launch_us_1_thread": round(launch_us(1, launches), 1), "launch_us_2_threads": round(launch_us(2, launches), 1),
            "python_event_round_trip_us": round(event_round_trip_us(launches), 1)}


if __name__ == "__main__":
    print(json.dumps(main(*(int(a) for a in sys.argv[1:2])), indent=1))
