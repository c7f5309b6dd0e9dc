#!/usr/bin/env python3
"""MPC time per step: upright's core solver beside TinyMPC and OSQP on the same problems.

Problems: Doggo-sized (6 states, 2 inputs; the report's model sampled at its 200 Hz, its LQR
weights, |u| <= 0.5 N·m = the ODrives' 20 A) and Bbot-sized (5 states, 1 input; the simulation's
linearization at its 80 Hz, its LQR weights, |PWM| <= 885), each at horizon 20 and 50 (inputs;
TinyMPC counts knot points, so it gets N + 1). Every solver solves the same sequence of 1000
states, warm-started from its previous solution: a closed loop of the saturated LQR on the
linear model, pushed every 250 steps by 90 % of the largest push it recovers from (the inputs
saturate after every push).

Timing: each solver's own solve, measured in its own process: upright's fixed-size core (the
loop's instantiation) by `cargo run --release --example mpc_bench` (std::time::Instant around
`Mpc::solve`), upright from Python (`upright.Mpc.solve`, conversions included), TinyMPC's
compiled solve (`TinyMPC._solver.solve()`, the pybind call) and OSQP's internal `solve_time`
(on the cost divided by its largest entry: on Doggo's raw cost, P ~ 1e9, OSQP spends its 4000
iterations without converging). Medians are given over all solves and over the constrained
ones (a bound active in the optimal plan; the others are the LQR, which upright returns
without iterating).
Each runs the sequence twice and the second pass is timed. All use 1e-4 tolerances and a
50-iteration budget (upright's default; OSQP: 4000, without polishing). "budget" is upright's time when every
solve spends the whole budget (tolerances out of reach): the bounded worst case.

Agreement: each solver's first input against OSQP at 1e-11 tolerance, as a fraction of the
input limit (TinyMPC solves with its own terminal cost, the infinite-horizon cost of the
penalized problem, so it differs by design).

Usage: python scripts/bench_mpc.py  (a Python with upright, numpy, scipy, osqp and tinympc;
see BENCHMARKS.md for the venv), run from anywhere in the repository.
"""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import osqp
import scipy.sparse as sp
import tinympc

import upright

try:
    from importlib.metadata import version as _version

    TINYMPC_VERSION = _version("tinympc")
except Exception:  # noqa: BLE001 (only the label)
    TINYMPC_VERSION = "?"

REPO = Path(__file__).resolve().parent.parent
STEPS = 1000
PUSH_EVERY = 250
BUDGET = 50
TOL = 1e-4

DOGGO_A = np.array(
    [
        [0, 0, 0, 1, 0, 0],
        [0, 0, 0, 0, 1, 0],
        [0, 0, 0, 0, 0, 1],
        [125, 125, -33, 0, 0, 0],
        [125, 125, -33, 0, 0, 0],
        [64, 64, 0, 0, 0, 0],
    ],
    dtype=float,
)
DOGGO_B = np.array([[0, 0], [0, 0], [0, 0], [41, 39], [39, 41], [22, 22]], dtype=float)


def doggo():
    A, B = upright.c2d(DOGGO_A, DOGGO_B, 0.005)
    Q = np.diag([1000.0, 1, 1, 1, 1, 1])
    R = 100.0 * np.eye(2)
    # Pushes along the joint rates.
    return "doggo", A, B, Q, R, 0.5 * np.ones(2), np.array([0, 0, 0, 1.0, 1.0, 0.3])


def bbot():
    A, B = upright.sim.Bbot().linearize(discrete=True)
    Q = np.diag([1.0, 100.0, 0.1, 1.0, 0.0])
    R = np.diag([1e-4])
    # Pushes on the pitch rate.
    return "bbot", A, B, Q, R, np.array([885.0]), np.array([0, 0, 0, 1.0, 0])


def recovers(A, B, K, u_max, x0):
    """Whether the saturated LQR brings x0 back to within half its size in 4 push periods (a
    saturated unstable loop that does not recover diverges)."""
    x = x0.copy()
    for _ in range(4 * PUSH_EVERY):
        x = A @ x + B @ np.clip(-K @ x, -u_max, u_max)
    return bool(np.all(np.isfinite(x)) and np.linalg.norm(x) < 0.5 * np.linalg.norm(x0))


def closed_loop_states(A, B, K, u_max, direction):
    """The states of the saturated LQR on the linear model, pushed every PUSH_EVERY steps
    (alternating sign) by the largest multiple of `direction` it still recovers from (found by
    bisection), so the pushes saturate the inputs without losing the robot."""
    lo, hi = 0.0, 1.0
    while recovers(A, B, K, u_max, hi * direction):
        lo, hi = hi, 2 * hi
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if recovers(A, B, K, u_max, mid * direction) else (lo, mid)
    push = 0.9 * lo * direction
    x = np.zeros(A.shape[0])
    states = []
    for k in range(STEPS):
        if k % PUSH_EVERY == 0:
            x = x + push * (1 if (k // PUSH_EVERY) % 2 == 0 else -1)
        states.append(x.copy())
        u = np.clip(-K @ x, -u_max, u_max)
        x = A @ x + B @ u
    return np.array(states), float(np.abs(K @ push).max() / u_max.max())


def osqp_problem(A, B, Q, R, P, u_max, N, eps, max_iter, normalize):
    """OSQP on the sparse QP over [x_1..x_N, u_0..u_{N-1}]; `normalize` divides the cost by its
    largest entry (needed for OSQP to reach 1e-11 on Doggo, whose P is ~1e9; the timed runs
    leave the cost as it is, to OSQP's own scaling)."""
    n, m = B.shape
    H = sp.block_diag([sp.kron(sp.eye(N - 1), Q), P, sp.kron(sp.eye(N), R)], format="csc")
    scale = abs(H).max() if normalize else 1.0
    Aeq = sp.hstack([sp.kron(sp.eye(N), -sp.eye(n)) + sp.kron(sp.eye(N, k=-1), A), sp.kron(sp.eye(N), B)])
    lo = np.hstack([np.zeros(N * n), np.full(N * n, -np.inf), np.tile(-u_max, N)])
    hi = np.hstack([np.zeros(N * n), np.full(N * n, np.inf), np.tile(u_max, N)])
    solver = osqp.OSQP()
    solver.setup(
        H / scale,
        np.zeros(N * (n + m)),
        sp.vstack([Aeq, sp.eye(N * (n + m))], format="csc"),
        lo,
        hi,
        eps_abs=eps,
        eps_rel=eps,
        max_iter=max_iter,
        polishing=False,
        warm_starting=True,
        verbose=False,
    )

    def solve(x0):
        lo[:n] = -A @ x0
        hi[:n] = -A @ x0
        solver.update(l=lo, u=hi)
        r = solver.solve()
        plan = r.x[N * n :].reshape(N, m)
        return plan[0], r.info.solve_time * 1e9, r.info.iter, float(np.max(np.abs(plan) / u_max))

    return solve


def run_osqp(A, B, Q, R, P, u_max, N, states, eps=TOL, max_iter=4000, normalize=True, full=False):
    solve = osqp_problem(A, B, Q, R, P, u_max, N, eps, max_iter, normalize)
    for x in states:
        solve(x)
    out = [solve(x) for x in states]
    columns = [np.array([o[i] for o in out]) for i in range(4)]
    return columns if full else columns[:3]


class _CStdoutToDevnull:
    """TinyMPC's C++ solve prints a line per converged solve to the C stdout; it goes to
    /dev/null so the table stays readable (the write is still inside its measured time)."""

    def __enter__(self):
        sys.stdout.flush()
        self.saved = os.dup(1)
        self.null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self.null, 1)

    def __exit__(self, *exc):
        os.dup2(self.saved, 1)
        os.close(self.null)
        os.close(self.saved)


def run_tinympc(A, B, Q, R, u_max, N, states):
    with _CStdoutToDevnull():
        return _run_tinympc(A, B, Q, R, u_max, N, states)


def _run_tinympc(A, B, Q, R, u_max, N, states):
    prob = tinympc.TinyMPC()
    prob.setup(
        A, B, Q, R, N + 1, rho=1.0, u_min=-u_max, u_max=u_max,
        abs_pri_tol=TOL, abs_dua_tol=TOL, max_iter=BUDGET,
    )
    for x in states:
        prob.set_x0(x)
        prob._solver.solve()
    u, t, it = [], [], []
    for x in states:
        prob.set_x0(x)
        start = time.perf_counter_ns()
        prob._solver.solve()
        t.append(time.perf_counter_ns() - start)
        sol = prob._solver.solution
        u.append(np.array(sol.u[:, 0]))
        it.append(sol.iter)
    return np.array(u), np.array(t, dtype=float), np.array(it)


def run_upright_python(A, B, Q, R, P, u_max, N, states):
    mpc = upright.Mpc(A, B, Q, R, -u_max, u_max, horizon=N, P=P, max_iterations=BUDGET, eps_abs=TOL, eps_rel=TOL)
    for x in states:
        mpc.solve(x)
    mpc.reset()
    u, t, it = [], [], []
    for x in states:
        start = time.perf_counter_ns()
        ui, info = mpc.solve(x)
        t.append(time.perf_counter_ns() - start)
        u.append(ui)
        it.append(info["iterations"])
    return np.array(u), np.array(t, dtype=float), np.array(it)


def run_upright_native(problems):
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "problems.json")
        with open(path, "w") as f:
            json.dump(problems, f)
        env = dict(os.environ)
        env.setdefault("CARGO_TARGET_DIR", str(REPO / "target" / "h-core"))
        out = subprocess.run(
            ["cargo", "run", "--quiet", "--release", "-p", "upright-core", "--example", "mpc_bench", "--", path],
            cwd=REPO, env=env, check=True, capture_output=True, text=True,
        ).stdout
    return {r["name"]: r for r in json.loads(out)}


def row(label, t_ns, it, err, constrained):
    t = np.asarray(t_ns) / 1000.0
    it = np.asarray(it)
    return (
        f"| {label} | {np.median(t):.1f} | {np.median(t[constrained]):.1f} | {np.percentile(t, 99):.1f} "
        f"| {t.max():.1f} | {int(np.median(it[constrained]))} / {int(np.max(it))} | {err:.1e} |"
    )


def main():
    cases = []
    for make in (doggo, bbot):
        name, A, B, Q, R, u_max, push = make()
        K, P, _ = upright.dlqr(A, B, Q, R)
        states, overshoot = closed_loop_states(A, B, K, u_max, push)
        print(f"{name}: pushes 90 % of the largest the saturated LQR recovers from; the LQR asks "
              f"{overshoot:.1f}x the input limit right after one")
        for N in (20, 50):
            cases.append((f"{name}_N{N}", A, B, Q, R, P, u_max, N, states))
    problems = [
        {
            "name": c[0], "nx": c[1].shape[0], "nu": c[2].shape[1], "horizon": c[7],
            "A": c[1].ravel().tolist(), "B": c[2].ravel().tolist(), "Q": c[3].ravel().tolist(),
            "R": c[4].ravel().tolist(), "P": c[5].ravel().tolist(),
            "u_min": (-c[6]).tolist(), "u_max": c[6].tolist(), "x_min": None, "x_max": None,
            "max_iterations": BUDGET, "eps_abs": TOL, "eps_rel": TOL,
            "states": c[8].tolist(),
        }
        for c in cases
    ]
    native = run_upright_native(problems)
    print(f"{STEPS} warm-started solves per problem; times in µs; error = max |u0 - u0(OSQP 1e-11)| / u_max")
    for name, A, B, Q, R, P, u_max, N, states in cases:
        reference, _, _, reach = run_osqp(A, B, Q, R, P, u_max, N, states, eps=1e-11, max_iter=100_000, full=True)
        # A solve is constrained when the optimal plan touches an input bound somewhere.
        constrained = reach >= 1 - 1e-6
        err = lambda u: float(np.max(np.abs(np.asarray(u) - reference) / u_max))
        r = native[name]
        print(f"\n{name}: {A.shape[0]} states, {B.shape[1]} inputs, horizon {N}; a bound is "
              f"active in {int(constrained.sum())} of the {STEPS} solves; upright's work bound "
              f"{r['work_bound']} multiply-adds")
        print("| solver | median, all | median, constrained | p99 | worst | iterations median / max (constrained) | error |")
        print("|---|---|---|---|---|---|---|")
        print(row("upright core (Rust, fixed size)", r["times_ns"], r["iterations"], err(r["inputs"]), constrained))
        print(row(f"upright core, whole budget ({BUDGET} it.)", r["budget_times_ns"], r["budget_iterations"], float("nan"), constrained))
        u, t, it = run_upright_python(A, B, Q, R, P, u_max, N, states)
        print(row("upright.Mpc (from Python)", t, it, err(u), constrained))
        u, t, it = run_tinympc(A, B, Q, R, u_max, N, states)
        print(row(f"tinympc {TINYMPC_VERSION} (`_solver.solve()`)", t, it, err(u), constrained))
        u, t, it = run_osqp(A, B, Q, R, P, u_max, N, states)
        print(row(f"osqp {osqp.__version__} (`info.solve_time`)", t, it, err(u), constrained))


if __name__ == "__main__":
    sys.exit(main())
