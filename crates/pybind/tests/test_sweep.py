"""``upright.sim.sweep`` (#16): 64 rollouts give the same arrays serially, on threads, through a
``ProcessPoolExecutor`` and through a ``multiprocessing.Pool``; falls are stacked with NaN; a
per-case table."""

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import upright

ARRAYS = ("t", "steps", "fell", "sensors", "fresh", "command", "requested", "state")


def _gains():
    bot = upright.sim.Bbot()
    Ad, Bd = bot.linearize(discrete=True)
    return [
        upright.dlqr(Ad, Bd, np.diag([1, q, 0.1, 1, 0]), [[r]])[0]
        for q in (30.0, 100.0, 300.0, 1000.0)
        for r in (1e-4, 1e-3)
    ]


def _cases():
    # 8 gains x 8 seeds with sensor noise and a push: 64 rollouts that differ.
    return upright.sim.grid(K=_gains(), seed=range(8), sensor_noise=[0.002], initial_pitch=[0.05], push=[(0.5, 0.1)])


def _same(a, b):
    for key in ARRAYS:
        assert np.array_equal(a[key], b[key], equal_nan=a[key].dtype.kind == "f"), key
    np.testing.assert_array_equal(a["fall_time"], b["fall_time"])


def test_sweep_gives_the_same_arrays_serially_on_threads_and_in_processes():
    cases = _cases()
    assert len(cases) == 64
    serial = upright.sim.sweep(cases, 1.5, executor="serial")
    assert serial["state"].shape == (64, 120, 5) and serial["command"].shape == (64, 120, 2)
    # The cases really differ (seeds, gains), and none fell.
    assert not serial["fell"].any()
    assert len({serial["sensors"][i, -1, 0] for i in range(64)}) == 64
    assert len({serial["state"][i, -1, 1] for i in range(64)}) == 8  # a gain acts on the true state
    _same(serial, upright.sim.sweep(cases, 1.5))
    _same(serial, upright.sim.sweep(cases, 1.5, max_workers=3))
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=spawn) as pool:
        _same(serial, upright.sim.sweep(cases, 1.5, executor=pool))
    with spawn.Pool(2) as pool:
        _same(serial, upright.sim.sweep(cases, 1.5, executor=pool))


def test_each_case_is_the_rollout_it_names():
    K = _gains()[1]
    out = upright.sim.sweep([{"K": K, "seed": 3, "sensor_noise": 0.002, "initial_pitch": 0.05}], 1.0)
    alone = upright.sim.Bbot(seed=3, sensor_noise=0.002, initial_pitch=0.05).rollout(K, 1.0)
    for key in ("sensors", "command", "state"):
        np.testing.assert_array_equal(out[key][0], alone[key])


def test_falls_are_padded_and_robot_variants_run():
    K = _gains()[1]
    dog = upright.sim.Doggo(initial_pitch=0.005)
    Ad, Bd = dog.linearize(discrete=True)
    Kd = upright.dlqr(Ad, Bd, np.diag([1000.0, 1, 1, 1, 1, 1]), np.diag([100.0, 100.0]))[0]
    out = upright.sim.sweep(
        [{"K": K, "initial_pitch": 0.05}, {"K": np.zeros((1, 5)), "initial_pitch": 0.05}],
        5.0,
        executor="serial",
    )
    assert out["fell"].tolist() == [False, True]
    n = out["steps"][1]
    assert n < 400 and out["fall_time"][1] == pytest.approx(n * 0.0125)
    assert np.isnan(out["state"][1, n:]).all() and not out["fresh"][1, n:].any()
    # A robot object is copied (the original stays at t = 0) and a robot file runs by its path.
    dogs = upright.sim.sweep([{"robot": dog, "K": Kd}, {"robot": "Doggo", "K": Kd, "initial_pitch": 0.005}], 0.5)
    assert dog.time == 0.0 and dogs["state"].shape == (2, 100, 6)
    # dog was linearized before the sweep copied it: its copy replays that, the fresh one not.
    assert not dogs["fell"].any()
    with pytest.raises(ValueError, match="differ in size"):
        upright.sim.sweep([{"K": K}, {"robot": dog, "K": Kd}], 0.1)


def test_a_table_per_case():
    import pandas  # noqa: F401  (Sweep.frame() needs it; in test.sh's requirements)

    out = upright.sim.sweep(upright.sim.grid(K=_gains()[:2], seed=[0, 1], initial_pitch=[0.05]), 0.5)
    table = out.frame()
    assert len(table) == 4 and list(table["seed"]) == [0, 1, 0, 1]
    assert table["K"][0] == "array(1, 5)" and not table["fell"].any()
    assert (table["max_abs_state_1"] >= 0.05 - 1e-6).all()


def test_bad_sweeps():
    with pytest.raises(ValueError, match="no cases"):
        upright.sim.sweep([], 1.0)
    with pytest.raises(ValueError, match="needs a gain"):
        upright.sim.sweep([{"seed": 1}], 1.0)
    with pytest.raises(TypeError, match="executor"):
        upright.sim.sweep([{"K": np.zeros((1, 5))}], 1.0, executor=3)


def test_the_same_sweep_runs_on_ray():
    # ray and pandas are in test.sh's requirements: missing, these tests fail, never skip.
    import ray
    from ray.util.multiprocessing import Pool

    cases = _cases()
    assert len(cases) == 64
    serial = upright.sim.sweep(cases, 1.0, executor="serial")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        with Pool(2) as pool:
            _same(serial, upright.sim.sweep(cases, 1.0, executor=pool))
    finally:
        ray.shutdown()


@pytest.mark.skipif(not hasattr(__import__("signal"), "SIGINT"), reason="needs SIGINT")
def test_ctrl_c_cancels_a_threaded_sweep(sigint_raises):
    import os
    import signal
    import threading

    calls = []
    lock = threading.Lock()

    def controller(sensors):
        with lock:
            calls.append(1)
            if len(calls) == 1:
                os.kill(os.getpid(), signal.SIGINT)
        return [0.0, 0.0]

    cases = [{"controller": controller, "initial_pitch": 0.0} for _ in range(100)]
    with pytest.raises(KeyboardInterrupt):
        upright.sim.sweep(cases, 1.0, max_workers=2, stop_on_fall=False)
    # The cases not started were cancelled: far fewer than the 100 x 80 periods ran.
    assert len(calls) < 100 * 80
