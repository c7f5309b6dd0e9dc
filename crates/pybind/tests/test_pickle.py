"""Filters, safety layers and design results pickle and copy (#16): a copy continues bit for bit
(gate counters, rate limiter, watchdog and latched trips included)."""

import copy
import pickle

import numpy as np

import upright
from conftest import DOGGO_A, DOGGO_B, DOGGO_QT, DOGGO_RT

DT = 0.005
C = np.hstack([np.eye(5), np.zeros((5, 1))])


def _copies(obj):
    return [pickle.loads(pickle.dumps(obj)), copy.deepcopy(obj), copy.copy(obj)]


def _feed(kf, rng, steps, spikes=True):
    reports = []
    for k in range(steps):
        kf.predict(rng.standard_normal(2) * 0.1)
        y = rng.standard_normal(5) * 0.03
        if spikes and k % 7 == 3:
            y[1] += 5.0  # an outlier the gate rejects
        if k % 11 == 5:
            y[2] = np.nan  # a missing channel
        reports.append(kf.update(y))
    return reports


def test_a_kalman_filter_continues_bit_for_bit_after_pickle_and_copy():
    Ad, Bd = upright.c2d(DOGGO_A, DOGGO_B, DT)
    for steady in (False, True):
        if steady:
            kf = upright.Kalman.steady_state(Ad, Bd, C, DOGGO_QT, DOGGO_RT, np.zeros(6), gate="channel")
        else:
            kf = upright.Kalman(Ad, Bd, C, DOGGO_QT, DOGGO_RT, np.zeros(6), np.eye(6), gate="channel", resync_after=2)
        _feed(kf, np.random.default_rng(1), 40)
        kf.x = kf.x + 0.01
        assert kf.rejections.sum() > 0
        copies = _copies(kf)
        runs = [_feed(f, np.random.default_rng(2), 40) for f in [kf] + copies]
        for f, run in zip(copies, runs[1:]):
            assert run == runs[0]
            assert np.array_equal(f.x, kf.x) and np.array_equal(f.P, kf.P)
            assert np.array_equal(f.rejections, kf.rejections)
            assert f.gate == kf.gate and f.steady == kf.steady


def test_a_safety_layer_continues_bit_for_bit_after_pickle_and_copy():
    layer = upright.Safety([(-1.0, 1.0), (-2.0, 2.0)], 3, rate=0.1, tilt=(0, 0.5), max_stale_cycles=3)
    rng = np.random.default_rng(3)
    for _ in range(20):
        layer.check(rng.uniform(-0.3, 0.3, 3), rng.uniform(-3, 3, 2), fresh=[True, True, bool(rng.random() < 0.7)])
    layer.estop()
    layer.rearm()
    copies = _copies(layer)

    def run(s):
        r = np.random.default_rng(4)
        out = []
        for k in range(30):
            y = r.uniform(-0.6, 0.6, 3)
            o, enable, status = s.check(y, r.uniform(-3, 3, 2), fresh=[True, k % 5 != 0, True])
            out.append((o.tolist(), enable, status))
            if k == 15:
                s.rearm()
        return out

    runs = [run(s) for s in [layer] + copies]
    assert any(not enable for _, enable, _ in runs[0])  # the tilt tripped along the way
    for r in runs[1:]:
        assert r == runs[0]


def test_design_results_pickle():
    A, B = [[0, 1], [0, 0]], [[0], [1]]
    g = upright.check_gain(A, B, [[1, 2]], dt=0.1)
    for c in _copies(g):
        assert repr(c) == repr(g) and np.array_equal(c.poles, g.poles) and c.dt == 0.1
        assert np.array_equal(c.discrete_model[0], g.discrete_model[0])
    gains = upright.kalman_gain(np.diag([1.0, 0.9]), [[1.0, 0.0]], np.eye(1), [[0.5]], G=[[1.0], [0.5]])
    for c in _copies(gains):
        assert np.array_equal(c.filter_gain, gains.filter_gain) and np.array_equal(c.p_post, gains.p_post)
