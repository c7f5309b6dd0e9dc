"""Filters, safety layers, MPCs and design results pickle and copy (#16): a copy continues bit
for bit (gate counters, rate limiter, watchdog and latched trips, the MPC's warm start, penalty
and last command included)."""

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


def _mpc_run(mpc, Ad, Bd, x, steps):
    out = []
    for _ in range(steps):
        u, info = mpc.solve(x)
        out.append((u.copy(), info, mpc.inputs.copy(), mpc.states.copy()))
        x = Ad @ x + Bd @ u
    return out, x


def test_an_mpc_continues_bit_for_bit_after_pickle_and_copy():
    Ad, Bd = upright.c2d(DOGGO_A, DOGGO_B, DT)
    Q, R = np.diag([1000.0, 1, 1, 1, 1, 1]), np.diag([100.0, 100.0])
    for du_max in (None, 0.5):
        mpc = upright.Mpc(Ad, Bd, Q, R, -3.0, 3.0, horizon=20, x_max=[0.5] * 6, du_max=du_max)
        x = np.array([0.05, -0.04, 0.03, 0.2, -0.1, 0.3])
        _, x = _mpc_run(mpc, Ad, Bd, x, 7)
        mpc.reset()
        first, x = _mpc_run(mpc, Ad, Bd, x, 5)
        assert any(not info["unconstrained"] for _, info, _, _ in first), "the bounds bind"
        copies = _copies(mpc)
        ours, _ = _mpc_run(mpc, Ad, Bd, x, 6)
        # The state carried matters: a new MPC's solves from the same states differ.
        cold, _ = _mpc_run(upright.Mpc(Ad, Bd, Q, R, -3.0, 3.0, horizon=20, x_max=[0.5] * 6, du_max=du_max), Ad, Bd, x, 6)
        assert not all(np.array_equal(a[0], b[0]) for a, b in zip(ours, cold))
        for other in copies:
            assert repr(other) == repr(mpc)
            theirs, _ = _mpc_run(other, Ad, Bd, x, 6)
            for (u, info, U, X), (v, jnfo, V, Y) in zip(ours, theirs):
                assert np.array_equal(u, v) and info == jnfo
                assert np.array_equal(U, V) and np.array_equal(X, Y)
