#!/usr/bin/env python3
"""Benchmark: Gymnasium environment steps per second, upright.gym's Bbot and Doggo against
gymnasium's classic-control ``CartPole-v1``, in the same run (random actions, resets on
termination or truncation). Prints a markdown table. Run with the wheel and gymnasium installed:
``target/pybind-venv/bin/python crates/pybind/bench_gym.py``.
"""

import time

import gymnasium

import upright.gym  # noqa: F401  (registers upright/Bbot-v0, upright/Doggo-v0)

STEPS = 5000


def rate(env_id):
    env = gymnasium.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(STEPS):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return STEPS / (time.perf_counter() - start)


def main():
    print("| environment | steps / s |")
    print("|---|---|")
    for env_id in ("CartPole-v1", "upright/Bbot-v0", "upright/Doggo-v0"):
        print(f"| {env_id} | {rate(env_id):,.0f} |")


if __name__ == "__main__":
    main()
