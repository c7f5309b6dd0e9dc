"""upright.Mpc against an independent QP solver (OSQP) on random feasible problems (seeded).

Reference: the same problem written as a sparse QP over ``z = [x_1..x_N, u_0..u_{N-1}]`` with the
dynamics as equalities and the boxes as bounds, solved by OSQP to 1e-11 (its polishing step
fails on these problems, so its ADMM tolerance is what it reaches; at 1e-9 it stops measurably
short of the optimum on Doggo, whose P is ~1e9, and upright's plan has the lower cost). Both
solvers run to tight tolerances; the plans must agree to 1e-5 of the plan's scale, upright's plan
may not cost more than OSQP's, and upright's first input never leaves ``[u_min, u_max]``, whatever
its iteration budget.

OSQP is a test requirement (crates/pybind/test.sh installs it): if it is missing this module
fails at import, it is not skipped.
"""

import numpy as np
import osqp
import pytest
import scipy.linalg
import scipy.sparse as sp

import upright

SEED = 20261224
DRAWS = 40
TIGHT = dict(max_iterations=50_000, eps_abs=1e-10, eps_rel=1e-10, rho_updates=20)


def osqp_plan(A, B, Q, R, P, x0, u_min, u_max, N, x_min=None, x_max=None, eps=1e-11):
    """The MPC problem's plan ``(U, X)`` from OSQP, or raises when OSQP does not solve it."""
    n, m = B.shape
    x_min = np.full(n, -np.inf) if x_min is None else x_min
    x_max = np.full(n, np.inf) if x_max is None else x_max
    # Cost: the MPC's, scaled to unit size (the minimizer is the same; OSQP converges better on
    # Doggo's P ~ 1e9); x_0's term is a constant.
    H = sp.block_diag([sp.kron(sp.eye(N - 1), Q), P, sp.kron(sp.eye(N), R)], format="csc")
    H = H / abs(H).max()
    # Dynamics: x_{k+1} - A x_k - B u_k = 0, with x_1 - B u_0 = A x0.
    Ax = sp.kron(sp.eye(N), -sp.eye(n)) + sp.kron(sp.eye(N, k=-1), A)
    Bu = sp.kron(sp.eye(N), B)
    Aeq = sp.hstack([Ax, Bu])
    beq = np.hstack([-A @ x0, np.zeros((N - 1) * n)])
    Aineq = sp.eye(N * (n + m))
    lo = np.hstack([np.tile(x_min, N), np.tile(u_min, N)])
    hi = np.hstack([np.tile(x_max, N), np.tile(u_max, N)])
    solver = osqp.OSQP()
    solver.setup(
        H,
        np.zeros(N * (n + m)),
        sp.vstack([Aeq, Aineq], format="csc"),
        np.hstack([beq, lo]),
        np.hstack([beq, hi]),
        eps_abs=eps,
        eps_rel=eps,
        max_iter=200_000,
        polishing=True,
        verbose=False,
    )
    result = solver.solve()
    assert result.info.status == "solved", result.info.status
    z = result.x
    return z[N * n :].reshape(N, m), z[: N * n].reshape(N, n)


def plan_cost(A, B, Q, R, P, x0, U):
    """The MPC cost of the inputs ``U`` rolled out from ``x0``."""
    x, total = x0, 0.0
    for k, u in enumerate(U):
        if k > 0:
            total += x @ Q @ x
        total += u @ R @ u
        x = A @ x + B @ u
    return total + x @ P @ x


def _draw(rng):
    """A random stabilizable plant with positive definite weights, and a start state.

    The plant is a perturbed identity, as a sampled robot is (its open-loop growth per step is a
    few percent to tens of percent, not the factor 2 a dense random matrix has: over 25 steps
    that would be 1e7, which makes the QP too ill-conditioned for OSQP's own infeasibility test).
    """
    n = int(rng.integers(2, 7))
    m = int(rng.integers(1, 3))
    A = np.eye(n) + 0.12 * rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    L = rng.standard_normal((n, n))
    Q = L @ L.T + 0.1 * np.eye(n)
    R = np.diag(0.5 + rng.random(m))
    x0 = 2.0 * rng.standard_normal(n)
    return A, B, Q, R, x0


def _feasible_state_bound(A, B, K, x0, u_lim, N, j):
    """A bound on state j that a known input-feasible plan (the clipped LQR) satisfies."""
    x, widest = x0, 0.0
    for _ in range(N):
        u = np.clip(-K @ x, -u_lim, u_lim)
        x = A @ x + B @ u
        widest = max(widest, abs(x[j]))
    return widest


def _active_state_bound(A, B, Q, R, P, K, x0, u_lim, N, j):
    """A symmetric bound on state j that cuts into the input-bounded optimum's excursion and
    that OSQP finds feasible, or else one 10 % looser than a known feasible plan (the clipped
    LQR), which is feasible but usually inactive. Returns ``(x_min, x_max, bound)``."""
    n = A.shape[0]
    _, X = osqp_plan(A, B, Q, R, P, x0, -u_lim, u_lim, N)
    reach = np.abs(X[:, j]).max()
    candidates = [f * reach for f in (0.7, 0.85, 0.95)]
    candidates.append(1.1 * _feasible_state_bound(A, B, K, x0, u_lim, N, j))
    for bound in candidates:
        x_max = np.full(n, np.inf)
        x_max[j] = bound
        try:
            osqp_plan(A, B, Q, R, P, x0, -u_lim, u_lim, N, -x_max, x_max)
        except AssertionError:
            continue  # OSQP calls it infeasible: try a looser bound
        return -x_max, x_max, bound
    raise AssertionError("no feasible state bound, not even the clipped LQR's")


@pytest.mark.parametrize("with_state_bounds", [False, True])
def test_plan_matches_osqp_on_random_feasible_problems(with_state_bounds):
    rng = np.random.default_rng(SEED + with_state_bounds)
    active = state_active = 0
    for draw in range(DRAWS):
        A, B, Q, R, x0 = _draw(rng)
        n, m = B.shape
        N = int(rng.integers(5, 25))
        K, P, _ = upright.dlqr(A, B, Q, R)
        # Limits at 40-90 % of the LQR's first move: the input bound is usually active.
        u_lim = np.maximum(np.abs(K @ x0) * rng.uniform(0.4, 0.9, m), 0.05)
        x_min = x_max = None
        if with_state_bounds:
            j = int(rng.integers(n))
            x_min, x_max, widest = _active_state_bound(A, B, Q, R, P, K, x0, u_lim, N, j)
        mpc = upright.Mpc(A, B, Q, R, -u_lim, u_lim, horizon=N, x_min=x_min, x_max=x_max, **TIGHT)
        u, info = mpc.solve(x0)
        assert info["converged"], (draw, info)
        active += not info["unconstrained"]
        U_ref, X_ref = osqp_plan(A, B, Q, R, P, x0, -u_lim, u_lim, N, x_min, x_max)
        scale = max(1.0, np.abs(U_ref).max())
        assert np.abs(mpc.inputs - U_ref).max() <= 1e-5 * scale, draw
        mine = plan_cost(A, B, Q, R, P, x0, mpc.inputs)
        theirs = plan_cost(A, B, Q, R, P, x0, np.clip(U_ref, -u_lim, u_lim))
        assert mine <= theirs * (1 + 1e-7), (draw, mine, theirs)
        assert np.abs(mpc.states - X_ref).max() <= 1e-5 * max(1.0, np.abs(X_ref).max()), draw
        assert np.all(np.abs(u) <= u_lim), draw
        if with_state_bounds:
            assert np.all(mpc.states <= x_max + 1e-7) and np.all(mpc.states >= x_min - 1e-7), draw
            state_active += np.abs(mpc.states[:, j]).max() >= widest - 1e-6
    assert active >= DRAWS // 2, "most draws must have an active bound"
    if with_state_bounds:
        assert state_active >= DRAWS // 5, f"only {state_active} draws with the state bound active"


def test_the_command_never_leaves_the_box_whatever_the_budget():
    rng = np.random.default_rng(SEED + 7)
    for budget in (1, 2, 3, 10, 100):
        for _ in range(20):
            A, B, Q, R, x0 = _draw(rng)
            m = B.shape[1]
            u_lim = rng.uniform(0.01, 0.5, m)
            mpc = upright.Mpc(A, B, Q, R, -u_lim, u_lim, horizon=15, max_iterations=budget)
            for _ in range(5):
                u, info = mpc.solve(10.0 * x0)
                assert np.all(u <= u_lim) and np.all(u >= -u_lim), (budget, u, u_lim)
                assert info["iterations"] <= budget


def test_unconstrained_is_the_lqr_gain():
    rng = np.random.default_rng(SEED + 11)
    for _ in range(20):
        A, B, Q, R, x0 = _draw(rng)
        mpc = upright.Mpc(A, B, Q, R, -np.inf, np.inf, horizon=30)
        u, info = mpc.solve(x0)
        K, _, _ = upright.dlqr(A, B, Q, R)
        assert info["unconstrained"] and info["iterations"] == 0
        np.testing.assert_allclose(u, -K @ x0, rtol=1e-9, atol=1e-9)


def test_doggo_sized_problem_matches_osqp():
    from conftest import DOGGO_A, DOGGO_B

    Ad, Bd = upright.c2d(DOGGO_A, DOGGO_B, 0.005)
    Q = np.diag([1000.0, 1, 1, 1, 1, 1])
    R = 100.0 * np.eye(2)
    K, P, _ = upright.dlqr(Ad, Bd, Q, R)
    x0 = np.array([0.01, -0.005, 0.005, 0.0, 0.0, 0.0])
    for N in (20, 50):
        mpc = upright.Mpc(Ad, Bd, Q, R, -0.5, 0.5, horizon=N, **TIGHT)
        u, info = mpc.solve(x0)
        assert info["converged"] and not info["unconstrained"]
        U_ref, _ = osqp_plan(Ad, Bd, Q, R, P, x0, -0.5 * np.ones(2), 0.5 * np.ones(2), N)
        assert np.abs(mpc.inputs - U_ref).max() <= 1e-5, N


def test_warm_start_needs_fewer_iterations_in_closed_loop():
    from conftest import DOGGO_A, DOGGO_B

    Ad, Bd = upright.c2d(DOGGO_A, DOGGO_B, 0.005)
    Q = np.diag([1000.0, 1, 1, 1, 1, 1])
    R = 100.0 * np.eye(2)
    totals = {}
    for warm in (True, False):
        mpc = upright.Mpc(Ad, Bd, Q, R, -0.5, 0.5, horizon=20, warm_start=warm)
        x = np.array([0.006, -0.003, 0.003, 0.0, 0.0, 0.0])
        totals[warm] = 0
        for _ in range(200):
            u, info = mpc.solve(x)
            totals[warm] += info["iterations"]
            x = Ad @ x + Bd @ u
    assert totals[False] > 0
    assert totals[True] < 0.7 * totals[False], totals


def test_bad_input_raises_typed_errors():
    A, B, Q, R = np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.0], [1.0]]), np.eye(2), np.eye(1)
    mpc = upright.Mpc(A, B, Q, R, -1, 1, horizon=5)
    with pytest.raises(ValueError, match="x0"):
        mpc.solve([np.nan, 0.0])
    with pytest.raises(ValueError, match="x0"):
        mpc.solve([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="input 0"):
        upright.Mpc(A, B, Q, R, 1, -1, horizon=5)
    with pytest.raises(ValueError, match="input 0"):
        upright.Mpc(A, B, Q, R, np.nan, 1, horizon=5)
    with pytest.raises(ValueError, match="horizon"):
        upright.Mpc(A, B, Q, R, -1, 1, horizon=0)
    with pytest.raises(ValueError, match="relaxation"):
        upright.Mpc(A, B, Q, R, -1, 1, relaxation=2.5)
    with pytest.raises(ValueError, match="R"):
        upright.Mpc(A, B, Q, np.eye(2), -1, 1)
    with pytest.raises(ValueError, match="u_max"):
        upright.Mpc(A, B, Q, R, -1, [1, 2, 3])
    with pytest.raises(upright.NotPositiveDefiniteError):
        upright.Mpc(A, B, Q, -100 * np.eye(1), -1, 1, P=np.eye(2))


def osqp_rate_plan(A, B, Q, R, P, x0, u_prev, u_lim, du, N, eps=1e-11):
    """The rate-limited problem's inputs from OSQP: the same QP as ``osqp_plan`` with the rows
    ``u_k - u_{k-1}`` (``u_{-1} = u_prev``) bounded by ``±du``."""
    n, m = B.shape
    H = sp.block_diag([sp.kron(sp.eye(N - 1), Q), P, sp.kron(sp.eye(N), R)], format="csc")
    H = H / abs(H).max()
    Ax = sp.kron(sp.eye(N), -sp.eye(n)) + sp.kron(sp.eye(N, k=-1), A)
    Aeq = sp.hstack([Ax, sp.kron(sp.eye(N), B)])
    beq = np.hstack([-A @ x0, np.zeros((N - 1) * n)])
    # Differences: D u with D = I - shift, the first row against u_prev.
    D = sp.hstack([sp.csc_matrix((N * m, N * n)), sp.kron(sp.eye(N) - sp.eye(N, k=-1), sp.eye(m))])
    first = np.hstack([u_prev, np.zeros((N - 1) * m)])
    box = sp.hstack([sp.csc_matrix((N * m, N * n)), sp.eye(N * m)])
    solver = osqp.OSQP()
    solver.setup(
        H,
        np.zeros(N * (n + m)),
        sp.vstack([Aeq, D, box], format="csc"),
        np.hstack([beq, first - np.tile(du, N), -np.tile(u_lim, N)]),
        np.hstack([beq, first + np.tile(du, N), np.tile(u_lim, N)]),
        eps_abs=eps,
        eps_rel=eps,
        max_iter=200_000,
        polishing=True,
        verbose=False,
    )
    result = solver.solve()
    assert result.info.status == "solved", result.info.status
    return result.x[N * n :].reshape(N, m)


def test_rate_limited_plan_matches_osqp_on_random_feasible_problems():
    """Input-rate limits active: same plan as OSQP's, every step within ``du_max`` and the box."""
    rng = np.random.default_rng(SEED + 23)
    binding = 0
    for draw in range(DRAWS):
        A, B, Q, R, x0 = _draw(rng)
        n, m = B.shape
        N = int(rng.integers(5, 25))
        K, P, _ = upright.dlqr(A, B, Q, R)
        u_lim = np.maximum(np.abs(K @ x0) * rng.uniform(0.6, 1.2, m), 0.05)
        u_prev = rng.uniform(-0.5, 0.5, m) * u_lim
        # A rate limit at 20-60 % of the LQR's first move away from u_prev: usually active,
        # and feasible (the box holds u_prev, so standing still is always allowed).
        du = np.maximum(np.abs(-K @ x0 - u_prev) * rng.uniform(0.2, 0.6, m), 0.02)
        mpc = upright.Mpc(A, B, Q, R, -u_lim, u_lim, horizon=N, du_max=du, **TIGHT)
        u, info = mpc.solve(x0, u_prev=u_prev)
        assert info["converged"], (draw, info)
        U_ref = osqp_rate_plan(A, B, Q, R, P, x0, u_prev, u_lim, du, N)
        scale = max(1.0, np.abs(U_ref).max())
        assert np.abs(mpc.inputs - U_ref).max() <= 1e-5 * scale, draw
        np.testing.assert_allclose(u, mpc.inputs[0], atol=1e-5 * scale)
        steps = np.abs(np.diff(np.vstack([u_prev, mpc.inputs]), axis=0))
        assert np.all(steps <= du * (1 + 1e-6) + 1e-9), draw
        assert np.all(np.abs(u - u_prev) <= du + 1e-12) and np.all(np.abs(u) <= u_lim), draw
        binding += bool(np.any(steps >= du * (1 - 1e-6)))
    assert binding >= DRAWS // 2, f"the rate limit bound in only {binding} draws"


def test_rate_limited_command_never_leaves_its_window_whatever_the_budget():
    rng = np.random.default_rng(SEED + 29)
    for budget in (1, 3, 30):
        A, B, Q, R, x0 = _draw(rng)
        m = B.shape[1]
        u_lim, du = np.full(m, 0.5), np.full(m, 0.05)
        mpc = upright.Mpc(A, B, Q, R, -u_lim, u_lim, horizon=15, du_max=du, max_iterations=budget)
        x, u_prev = 5.0 * x0, np.zeros(m)
        for _ in range(40):
            u, info = mpc.solve(x)  # u_prev: the last command, by default
            assert np.all(np.abs(u - u_prev) <= du + 1e-12) and np.all(np.abs(u) <= u_lim)
            x, u_prev = A @ x + B @ u, u


def test_unconstrained_rate_limited_is_still_the_lqr():
    rng = np.random.default_rng(SEED + 31)
    A, B, Q, R, x0 = _draw(rng)
    mpc = upright.Mpc(A, B, Q, R, -np.inf, np.inf, horizon=30, du_max=np.inf)
    u, info = mpc.solve(x0, u_prev=np.ones(B.shape[1]))
    K, _, _ = upright.dlqr(A, B, Q, R)
    assert info["unconstrained"] and info["iterations"] == 0
    np.testing.assert_allclose(u, -K @ x0, rtol=1e-9, atol=1e-9)
    with pytest.raises(ValueError, match="rate"):
        upright.Mpc(A, B, Q, R, -1, 1, du_max=0.0)
