"""Systems in, systems out (#16): the design functions take python-control and scipy systems,
``upright.ss`` models and tuples as well as arrays, with python-control's cross weights and
return conventions; ``c2d`` matches ``scipy.signal.cont2discrete`` for every method."""

import subprocess
import sys

import control
import numpy as np
import pytest
import scipy.linalg
import scipy.signal

import upright


def _random_problem(rng, n, m, discrete):
    """A random stabilizable problem with a cross weight the weights allow
    (``Q - N R^-1 N'`` positive definite)."""
    A = rng.standard_normal((n, n))
    if discrete:
        A *= 1.2 / max(abs(np.linalg.eigvals(A)))
    B = rng.standard_normal((n, m))
    L = rng.standard_normal((n, n))
    R = np.eye(m) + 0.5 * np.diag(rng.random(m))
    N = 0.5 * rng.standard_normal((n, m))
    Q = L @ L.T + 0.1 * np.eye(n) + N @ np.linalg.solve(R, N.T)
    return A, B, (Q + Q.T) / 2, R, N


def _same_poles(e, ref, tol):
    """The same eigenvalues, in any order (through the characteristic polynomial)."""
    return np.allclose(np.poly(e), np.poly(ref), rtol=0, atol=tol * max(1.0, np.max(np.abs(np.poly(ref)))))


def _rel(x, ref):
    return np.linalg.norm(x - ref) / max(np.linalg.norm(ref), 1e-300)


def test_dlqr_with_N_matches_control_on_100_random_systems():
    rng = np.random.default_rng(1600)
    worst = 0.0
    for trial in range(100):
        n, m = 1 + trial % 6, 1 + trial % 3
        A, B, Q, R, N = _random_problem(rng, n, m, discrete=True)
        K, S, E = upright.dlqr(A, B, Q, R, N)
        Kc, Sc, Ec = control.dlqr(A, B, Q, R, N)
        worst = max(worst, _rel(K, Kc), _rel(S, Sc))
        assert _same_poles(E, Ec, 1e-8)
        # Keyword form too.
        K2, _, _ = upright.dlqr(A, B, Q, R, N=N)
        assert np.array_equal(K, K2)
    assert worst < 1e-8, worst


def test_lqr_with_N_matches_control_on_100_random_systems():
    rng = np.random.default_rng(1601)
    worst = 0.0
    for trial in range(100):
        n, m = 1 + trial % 6, 1 + trial % 3
        A, B, Q, R, N = _random_problem(rng, n, m, discrete=False)
        K, S, E = upright.lqr(A, B, Q, R, N)
        Kc, Sc, Ec = control.lqr(A, B, Q, R, N)
        worst = max(worst, _rel(K, Kc), _rel(S, Sc))
        assert _same_poles(E, Ec, 1e-7)
    assert worst < 1e-8, worst


def test_dare_and_care_take_S_as_control():
    rng = np.random.default_rng(1602)
    A, B, Q, R, N = _random_problem(rng, 4, 2, discrete=True)
    X, L, G = upright.dare(A, B, Q, R, N)
    Xc, Lc, Gc = control.dare(A, B, Q, R, N)
    assert _rel(X, Xc) < 1e-9 and _rel(G, Gc) < 1e-9
    A, B, Q, R, N = _random_problem(rng, 4, 2, discrete=False)
    X, L, G = upright.care(A, B, Q, R, S=N)
    Xc, Lc, Gc = control.care(A, B, Q, R, N)
    assert _rel(X, Xc) < 1e-9 and _rel(G, Gc) < 1e-9


def test_cross_weight_too_large_is_named():
    with pytest.raises(upright.NotPositiveSemidefiniteError, match=r"Q - N R\^-1 N'") as info:
        upright.dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]], [[2.0]])
    assert info.value.min_eigenvalue == pytest.approx(-3.0)
    with pytest.raises(ValueError, match=r"N has shape \(1, 2\), expected \(1, 1\)"):
        upright.dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]], [[1.0, 2.0]])


def _systems(A, B, C, D, dt):
    """The same model as python-control, scipy, upright.ss and a tuple."""
    return {
        "control": control.ss(A, B, C, D, dt),
        "scipy": scipy.signal.StateSpace(A, B, C, D, dt=dt) if dt else scipy.signal.StateSpace(A, B, C, D),
        "upright": upright.ss(A, B, C, D, dt=dt or None),
        "tuple": (A, B, C, D, dt) if dt else (A, B, C, D),
    }


@pytest.mark.parametrize("kind", ["control", "scipy", "upright", "tuple"])
def test_every_design_function_takes_systems(kind):
    rng = np.random.default_rng(1603)
    A, B, Q, R, N = _random_problem(rng, 4, 2, discrete=True)
    C = rng.standard_normal((2, 4))
    D = np.zeros((2, 2))
    sysd = _systems(A, B, C, D, 0.01)[kind]
    for got, want in [
        (upright.dlqr(sysd, Q, R), upright.dlqr(A, B, Q, R)),
        (upright.dlqr(sysd, Q, R, N), upright.dlqr(A, B, Q, R, N)),
        (upright.dare(sysd, Q, R), upright.dare(A, B, Q, R)),
        (upright.dlqe(sysd, np.eye(2), np.eye(2)), upright.dlqe(A, B, C, np.eye(2), np.eye(2))),
    ]:
        for g, w in zip(got, want):
            assert np.array_equal(g, w)
    g = upright.kalman_gain(sysd, np.eye(4), np.eye(2))
    assert np.array_equal(g.filter_gain, upright.kalman_gain(A, C, np.eye(4), np.eye(2)).filter_gain)
    K = upright.dlqr(A, B, Q, R)[0]
    check = upright.check_gain(sysd, K, Q, R)
    assert check.domain == "discrete" and check.cost_ratio == pytest.approx(1.0, abs=1e-9)

    Ac, Bc, Qc, Rc, Nc = _random_problem(rng, 4, 2, discrete=False)
    sysc = _systems(Ac, Bc, C, D, 0)[kind]
    for got, want in [
        (upright.lqr(sysc, Qc, Rc), upright.lqr(Ac, Bc, Qc, Rc)),
        (upright.lqr(sysc, Qc, Rc, N=Nc), upright.lqr(Ac, Bc, Qc, Rc, Nc)),
        (upright.care(sysc, Qc, Rc), upright.care(Ac, Bc, Qc, Rc)),
    ]:
        for g, w in zip(got, want):
            assert np.array_equal(g, w)
    assert upright.check_gain(sysc, upright.lqr(Ac, Bc, Qc, Rc)[0], Qc, Rc).domain == "continuous"

    # A tuple has no timebase to check; the others refuse the wrong one, saying so.
    if kind != "tuple":
        with pytest.raises(ValueError, match="dlqr needs a discrete-time system, got a continuous-time one"):
            upright.dlqr(sysc, Q, R)
        with pytest.raises(ValueError, match="lqr needs a continuous-time system, got a discrete-time one"):
            upright.lqr(sysd, Q, R)
        with pytest.raises(ValueError, match="kalman_gain needs a discrete-time system"):
            upright.kalman_gain(sysc, np.eye(4), np.eye(2))
        with pytest.raises(ValueError, match="c2d needs a continuous-time system"):
            upright.c2d(sysd, 0.01)


def test_control_and_scipy_systems_give_their_packages_numbers():
    rng = np.random.default_rng(1604)
    A, B, Q, R, N = _random_problem(rng, 5, 2, discrete=True)
    C = rng.standard_normal((3, 5))
    sysd = control.ss(A, B, C, np.zeros((3, 2)), 0.02)
    K, S, E = upright.dlqr(sysd, Q, R, N)
    Kc, Sc, Ec = control.dlqr(sysd, Q, R, N)
    assert _rel(K, Kc) < 1e-8 and _rel(S, Sc) < 1e-8 and _same_poles(E, Ec, 1e-8)
    QN, RN = np.diag([1.0, 2.0]), np.diag([0.5, 1.0, 2.0])
    L, P, E = upright.dlqe(sysd, QN, RN)
    Lc, Pc, Ec = control.dlqe(sysd, QN, RN)
    assert _rel(L, Lc) < 1e-8 and _rel(P, Pc) < 1e-8
    assert _same_poles(E, Ec, 1e-8)
    # A transfer function (python-control LTI, not state space) is converted.
    tf = control.tf([1.0], [1.0, 0.5, 0.2], 0.1)
    K, _, _ = upright.dlqr(tf, np.eye(2), [[1.0]])
    assert np.allclose(K, control.dlqr(control.ss(tf), np.eye(2), [[1.0]])[0], rtol=1e-9)


def test_kalman_gain_with_G_and_dlqe_match_control_on_100_random_systems():
    rng = np.random.default_rng(1605)
    worst, compared = 0.0, 0
    for trial in range(100):
        n, w, p = 1 + trial % 6, 1 + trial % 3, 1 + trial % 2
        A = rng.standard_normal((n, n))
        A *= 1.1 / max(abs(np.linalg.eigvals(A)))
        G = rng.standard_normal((n, w))
        C = rng.standard_normal((p, n))
        Lq = rng.standard_normal((w, w))
        QN = Lq @ Lq.T + 0.1 * np.eye(w)
        QN = (QN + QN.T) / 2
        RN = np.eye(p) + np.diag(rng.random(p))
        # python-control checks G QN G' for symmetry exactly: hand it the symmetrized product
        # (the same model) so that rounding does not stop it.
        W = G @ QN @ G.T
        try:
            Lc, Pc, Ec = control.dlqe(A, np.eye(n), C, (W + W.T) / 2, RN)
            compared += 1
        except Exception:
            # Not stabilizable through G (w < n): upright must refuse too.
            with pytest.raises(upright.UprightError):
                upright.dlqe(A, G, C, QN, RN)
            continue
        L, P, E = upright.dlqe(A, G, C, QN, RN)
        g = upright.kalman_gain(A, C, QN, RN, G=G)
        worst = max(worst, _rel(L, Lc), _rel(P, Pc), _rel(g.predictor_gain, Lc), _rel(g.p_prior, Pc))
        assert np.allclose(g.predictor_gain, A @ g.filter_gain, rtol=1e-12, atol=1e-14)
        assert _same_poles(E, Ec, 1e-7)
    assert worst < 1e-8, worst
    assert compared >= 80, compared


def test_dlqe_cross_covariance_matches_scipy():
    rng = np.random.default_rng(1606)
    n, w, p = 4, 2, 2
    A = rng.standard_normal((n, n))
    A *= 1.1 / max(abs(np.linalg.eigvals(A)))
    G, C = rng.standard_normal((n, w)), rng.standard_normal((p, n))
    QN, RN = np.eye(w), 2.0 * np.eye(p)
    NN = 0.3 * rng.standard_normal((w, p))
    L, P, E = upright.dlqe(A, G, C, QN, RN, NN)
    Pref = scipy.linalg.solve_discrete_are(A.T, C.T, G @ QN @ G.T, RN, s=G @ NN)
    Lref = (A @ Pref @ C.T + G @ NN) @ np.linalg.inv(C @ Pref @ C.T + RN)
    assert _rel(P, Pref) < 1e-9 and _rel(L, Lref) < 1e-9
    assert _same_poles(E, np.linalg.eigvals(A - L @ C), 1e-9)


C2D_METHODS = [
    ("zoh", None),
    ("foh", None),
    ("tustin", None),
    ("bilinear", None),
    ("euler", None),
    ("forward_diff", None),
    ("backward_diff", None),
    ("gbt", 0.3),
    ("impulse", None),
]


@pytest.mark.parametrize("method,alpha", C2D_METHODS)
def test_c2d_matches_cont2discrete_on_random_systems(method, alpha):
    rng = np.random.default_rng(1607)
    worst = 0.0
    for trial in range(30):
        n, m, p = 1 + trial % 6, 1 + trial % 3, 1 + trial % 2
        A, B = rng.standard_normal((n, n)), rng.standard_normal((n, m))
        C = rng.standard_normal((p, n))
        D = np.zeros((p, m)) if method == "impulse" else rng.standard_normal((p, m))
        for dt in (1e-3, 0.05, 0.3):
            ref = scipy.signal.cont2discrete((A, B, C, D), dt, method=method, alpha=alpha)
            got = upright.c2d(A, B, dt, method, C=C, D=D, alpha=alpha)
            for g, r in zip(got, ref[:4]):
                worst = max(worst, np.max(np.abs(g - r)) / max(1.0, np.max(np.abs(r))))
            # The tuple form returns scipy's 5-tuple.
            tup = upright.c2d((A, B, C, D), dt, method=method, alpha=alpha)
            assert len(tup) == 5 and tup[4] == dt
            assert all(np.array_equal(a, b) for a, b in zip(tup[:4], got))
    assert worst < 1e-12, worst


@pytest.mark.parametrize("method", ["zoh", "foh", "tustin", "euler", "backward_diff"])
def test_c2d_returns_the_kind_of_system_it_was_given(method):
    rng = np.random.default_rng(1608)
    A, B = rng.standard_normal((3, 3)), rng.standard_normal((3, 2))
    C, D = rng.standard_normal((2, 3)), rng.standard_normal((2, 2))
    dt = 0.05
    ref = control.sample_system(control.ss(A, B, C, D), dt, method=method)
    out = upright.c2d(control.ss(A, B, C, D), dt, method)
    assert isinstance(out, control.StateSpace) and out.dt == dt
    for name in "ABCD":
        assert np.allclose(getattr(out, name), getattr(ref, name), rtol=1e-12, atol=1e-13)
    out = upright.c2d(scipy.signal.StateSpace(A, B, C, D), dt, method=method)
    assert isinstance(out, scipy.signal.dlti) and out.dt == dt
    assert np.allclose(out.A, ref.A, rtol=1e-12, atol=1e-13)
    out = upright.c2d(upright.ss(A, B, C, D), dt, method)
    assert isinstance(out, upright.StateSpace) and out.dt == dt and out.isdtime
    assert np.allclose(out.D, ref.D, rtol=1e-12, atol=1e-13)
    # Transfer functions come back as transfer functions.
    tf = control.tf([1.0, 2.0], [1.0, 3.0, 2.0])
    assert isinstance(upright.c2d(tf, dt, method), control.TransferFunction)
    stf = scipy.signal.TransferFunction([1.0, 2.0], [1.0, 3.0, 2.0])
    assert isinstance(upright.c2d(stf, dt, method), scipy.signal.TransferFunction)


def test_c2d_bad_methods_and_alpha():
    with pytest.raises(ValueError, match="unknown discretization method 'trapezoid'|\"trapezoid\""):
        upright.c2d([[0.0]], [[1.0]], 0.1, "trapezoid")
    with pytest.raises(ValueError, match="needs alpha"):
        upright.c2d([[0.0]], [[1.0]], 0.1, "gbt")
    with pytest.raises(ValueError, match="outside"):
        upright.c2d([[0.0]], [[1.0]], 0.1, "gbt", alpha=1.5)
    with pytest.raises(ValueError, match="strictly proper"):
        upright.c2d([[0.0]], [[1.0]], 0.1, "impulse", C=[[1.0]], D=[[1.0]])
    with pytest.raises(ValueError, match="singular"):
        upright.c2d([[1.0]], [[1.0]], 1.0, "backward_diff")


def test_ss_checks_shapes_and_defaults():
    s = upright.ss([[0, 1], [0, 0]], [[0], [1]])
    assert np.array_equal(s.C, np.eye(2)) and s.D.shape == (2, 1) and s.dt is None
    A, B, C, D, dt = upright.ss([[1.0]], [[1.0]], dt=0.1)
    assert dt == 0.1
    with pytest.raises(ValueError, match=r"B has shape \(3, 1\)"):
        upright.ss(np.eye(2), np.ones((3, 1)))
    with pytest.raises(ValueError, match="dt must be positive"):
        upright.ss([[1.0]], [[1.0]], dt=-1.0)
    # ss(sys) converts python-control and scipy systems, keeping the timebase.
    s = upright.ss(control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]], 0.5))
    assert s.dt == 0.5
    s = upright.ss(scipy.signal.TransferFunction([1.0], [1.0, 1.0]))
    assert s.dt is None and s.A.shape == (1, 1)


def test_neither_control_nor_scipy_is_imported_for_arrays():
    code = (
        "import sys, numpy as np, upright\n"
        "upright.dlqr(0.5 * np.eye(2), np.ones((2, 1)), np.eye(2), [[1.0]])\n"
        "s = upright.c2d(upright.ss([[0, 1], [0, 0]], [[0], [1]]), 0.1, 'foh')\n"
        "upright.dlqr(s, np.eye(2), [[1.0]], [[0.1], [0.0]])\n"
        "upright.dlqe(s, [[1.0]], np.eye(2))\n"
        "print(sorted(m for m in ('control', 'scipy') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


@pytest.mark.parametrize("kind", ["control", "scipy", "upright", "tuple"])
def test_a_kalman_filter_from_a_system_is_the_arrays_filter(kind):
    rng = np.random.default_rng(1609)
    A = 0.9 * np.eye(3) + 0.05 * rng.standard_normal((3, 3))
    B, C = rng.standard_normal((3, 1)), rng.standard_normal((2, 3))
    sys = _systems(A, B, C, np.zeros((2, 1)), 0.01)[kind]
    Q, R, x0 = 1e-3 * np.eye(3), 1e-2 * np.eye(2), np.zeros(3)
    pairs = [
        (upright.Kalman.from_system(sys, Q, R, x0, np.eye(3)), upright.Kalman(A, B, C, Q, R, x0, np.eye(3))),
        (upright.Kalman.from_system(sys, Q, R, x0, gate="channel"), upright.Kalman.steady_state(A, B, C, Q, R, x0, gate="channel")),
    ]
    for got, want in pairs:
        for k in range(20):
            u, y = [0.1 * k], rng.standard_normal(2)
            got.predict(u), want.predict(u)
            assert got.update(y) == want.update(y)
        assert np.array_equal(got.x, want.x) and np.array_equal(got.P, want.P)
    if kind != "tuple":
        continuous = _systems(A, B, C, np.zeros((2, 1)), 0)[kind]
        with pytest.raises(ValueError, match="Kalman.from_system needs a discrete-time system"):
            upright.Kalman.from_system(continuous, Q, R, x0)
    with pytest.raises(ValueError, match="D is not zero"):
        upright.Kalman.from_system(upright.ss(A, B, C, np.ones((2, 1)), dt=0.01), Q, R, x0)
