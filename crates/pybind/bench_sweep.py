#!/usr/bin/env python3
"""Benchmark: ``upright.sim.sweep`` throughput, rollout-seconds of sim time per wall second,
serially and on a thread pool of every core (gain rollouts run with the interpreter detached).

32 Bbot rollouts of 10 s (800 control periods each) under a dlqr gain, sensor noise and a push,
and 8 Doggo rollouts of 5 s. Prints a markdown table. Run with the wheel installed
(``crates/pybind/test.sh`` builds one into ``target/pybind-venv``):
``target/pybind-venv/bin/python crates/pybind/bench_sweep.py``.
"""

import os
import time

import numpy as np

import upright


def _cases():
    bot = upright.sim.Bbot()
    Ad, Bd = bot.linearize(discrete=True)
    K = upright.dlqr(Ad, Bd, np.diag([1, 100, 0.1, 1, 0]), [[1e-4]])[0]
    bbot = upright.sim.grid(K=[K], seed=range(32), sensor_noise=[0.002], push=[(2.0, 0.1)])
    dog = upright.sim.Doggo()
    Ad, Bd = dog.linearize(discrete=True)
    Kd = upright.dlqr(Ad, Bd, np.diag([1000.0, 1, 1, 1, 1, 1]), np.diag([100.0, 100.0]))[0]
    doggo = upright.sim.grid(robot=["Doggo"], K=[Kd], seed=range(8), initial_pitch=[0.01])
    return [("Bbot, 32 x 10 s", bbot, 10.0), ("Doggo, 8 x 5 s", doggo, 5.0)]


def main():
    cores = os.cpu_count() or 1
    print(f"| sweep | serial (rollout-s / wall-s) | {cores} threads | speed-up |")
    print("|---|---|---|---|")
    for name, cases, seconds in _cases():
        rates = []
        for executor in ("serial", None):
            start = time.perf_counter()
            out = upright.sim.sweep(cases, seconds, executor=executor)
            wall = time.perf_counter() - start
            rates.append(len(cases) * seconds / wall)
            assert not out["fell"].any()
        print(f"| {name} | {rates[0]:.0f} | {rates[1]:.0f} | {rates[1] / rates[0]:.2f}x |")


if __name__ == "__main__":
    main()
