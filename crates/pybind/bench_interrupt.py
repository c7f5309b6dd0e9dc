#!/usr/bin/env python3
"""Benchmark: how long Ctrl-C takes to stop a long gain rollout (SIGINT sent from a thread once
the rollout runs, to the KeyboardInterrupt in the caller), Doggo and Bbot, 20 trials each.
Run with the wheel installed: ``target/pybind-venv/bin/python crates/pybind/bench_interrupt.py``.
"""

import os
import signal
import statistics
import threading
import time

import numpy as np

import upright


def latency(make, K):
    robot = make()
    sent = []

    def watch():
        while True:
            try:
                robot.time
            except RuntimeError:  # borrowed: the rollout runs
                break
            time.sleep(0.001)
        time.sleep(0.02)
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=watch, daemon=True).start()
    try:
        robot.rollout(K, 3600.0, stop_on_fall=False)
    except KeyboardInterrupt:
        return time.perf_counter() - sent[0]
    raise AssertionError("not interrupted")


def main():
    dog = upright.sim.Doggo()
    Ad, Bd = dog.linearize(discrete=True)
    Kd = upright.dlqr(Ad, Bd, np.diag([1000.0, 1, 1, 1, 1, 1]), np.diag([100.0, 100.0]))[0]
    bot = upright.sim.Bbot()
    Ad, Bd = bot.linearize(discrete=True)
    Kb = upright.dlqr(Ad, Bd, np.diag([1, 100, 0.1, 1, 0]), [[1e-4]])[0]
    print("| robot | median (ms) | max (ms) |")
    print("|---|---|---|")
    for name, make, K in (("Doggo", upright.sim.Doggo, Kd), ("Bbot", upright.sim.Bbot, Kb)):
        t = [latency(make, K) * 1e3 for _ in range(20)]
        print(f"| {name} | {statistics.median(t):.1f} | {max(t):.1f} |")


if __name__ == "__main__":
    main()
