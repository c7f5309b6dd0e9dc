"""Type stubs of upright's compiled module ``upright._upright`` (re-exported by ``upright``).

Array arguments accept anything ``numpy.asarray`` reads as real numbers (float or integer arrays,
nested lists, scalars for 1x1); results are new float64 (or complex128) arrays.
"""

import types
from typing import Any, List, Literal, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
from typing_extensions import final
import numpy.typing as npt

_ArrayLike = npt.ArrayLike
_F64 = npt.NDArray[np.float64]
_C128 = npt.NDArray[np.complex128]
_Gate = Union[None, Literal["off", "channel", "joint"], Tuple[Literal["channel", "joint"], float]]
_Window = Tuple[float, float]

__version__: str
CHI2_1DOF_999: float
"""99.9 % quantile of chi-square with 1 degree of freedom (default per-channel gate)."""
MAX_OUTPUTS: int
"""Most output channels a ``Kalman`` filter can have (64)."""
MAX_SENSORS: int
"""Most sensor channels a ``Safety`` layer can watch (64)."""
MAX_ACTUATORS: int
"""Most actuators a ``Safety`` layer can drive (16)."""

log: types.ModuleType
"""``upright.log`` (re-exported by ``upright/log.py``)."""
sim: types.ModuleType
"""``upright.sim``."""
sysid: types.ModuleType
"""``upright.sysid``."""

def _panic_guard_selftest(detached: bool) -> None:
    """Raises a Rust panic inside the guard (tests that it becomes ``UprightError``)."""

class UprightError(Exception):
    """Base class of every error upright raises for a well-formed problem it cannot solve."""

class NotStabilizableError(UprightError):
    """An unstable mode no input can reach (PBH test).

    For ``kalman_gain``: a boundary mode the process noise ``Qn`` does not excite.
    """

    mode: complex

class NotDetectableError(UprightError):
    """A boundary mode ``Q`` does not weight (LQR), or an unstable mode no sensor sees (Kalman)."""

    mode: complex

class NoConvergenceError(UprightError):
    """The iteration found no stabilizing solution."""

    iterations: int
    margin: float

class NotPositiveSemidefiniteError(UprightError):
    """``Q`` (or ``Qn``) has a negative eigenvalue."""

    min_eigenvalue: float

class NotPositiveDefiniteError(UprightError):
    """``R`` (or ``Rn``, or an innovation covariance) is not positive definite."""

class SimulationDivergedError(UprightError):
    """``upright.sim``: the physics produced a non-finite state at sim time ``.time`` (s)."""

    time: float

class NotPersistentlyExcitingError(UprightError):
    """``upright.sysid``: the input does not excite the model; ``.regressor`` names the term."""

    regressor: str

def dlqr(
    A: _ArrayLike, B: _ArrayLike, Q: _ArrayLike, R: _ArrayLike, N: Optional[_ArrayLike] = None
) -> Tuple[_F64, _F64, _C128]:
    """Discrete-time LQR, array form: ``K, S, E = dlqr(A, B, Q, R, N=None)`` (as ``control.dlqr``).

    ``u[k] = -K x[k]`` minimizes ``sum x'Qx + u'Ru + 2x'Nu`` for ``x[k+1] = A x[k] + B u[k]``;
    ``K = (R + B'SB)^-1 (B'SA + N')``; ``S`` is the stabilizing DARE solution; ``E`` the
    eigenvalues of ``A - B K``. ``upright.dlqr`` also takes systems.

    Raises ``ValueError`` (shapes, NaN, asymmetric Q or R), ``NotStabilizableError``,
    ``NotDetectableError``, ``NoConvergenceError``, ``NotPositiveSemidefiniteError`` (Q),
    ``NotPositiveDefiniteError`` (R).

    >>> K, S, E = upright.dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(K[0, 0]), 12)   # 1/phi
    0.61803398875
    """

def lqr(
    A: _ArrayLike, B: _ArrayLike, Q: _ArrayLike, R: _ArrayLike, N: Optional[_ArrayLike] = None
) -> Tuple[_F64, _F64, _C128]:
    """Continuous-time LQR, array form: ``K, S, E = lqr(A, B, Q, R, N=None)`` (as ``control.lqr``).

    ``u = -K x`` minimizes ``integral x'Qx + u'Ru + 2x'Nu`` for ``dx/dt = A x + B u``;
    ``K = R^-1 (B'S + N')``; ``S`` the stabilizing CARE solution; ``E`` the eigenvalues of
    ``A - B K``.

    >>> K, S, E = upright.lqr([[0, 1], [0, 0]], [[0], [1]], np.eye(2), [[1]])
    >>> bool(np.allclose(K, [[1, 3 ** 0.5]]))
    True
    """

def dare(
    A: _ArrayLike, B: _ArrayLike, Q: _ArrayLike, R: _ArrayLike, S: Optional[_ArrayLike] = None
) -> Tuple[_F64, _C128, _F64]:
    """Discrete algebraic Riccati equation: ``X, L, G = dare(A, B, Q, R, S=None)`` (as
    ``control.dare``; ``S`` the cross weight).

    ``X`` is the stabilizing solution of ``X = A'XA - A'XB (R + B'XB)^-1 B'XA + Q``, ``L`` the
    closed-loop eigenvalues, ``G = (R + B'XB)^-1 B'XA`` the gain.

    >>> X, L, G = upright.dare([[2.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(X[0, 0]), 12)   # 2 + sqrt(5)
    4.2360679775
    """

def care(
    A: _ArrayLike, B: _ArrayLike, Q: _ArrayLike, R: _ArrayLike, S: Optional[_ArrayLike] = None
) -> Tuple[_F64, _C128, _F64]:
    """Continuous algebraic Riccati equation: ``X, L, G = care(A, B, Q, R, S=None)`` (as
    ``control.care``; ``S`` the cross weight).

    ``X`` is the stabilizing solution of ``A'X + XA - XBR^-1B'X + Q = 0``, ``L`` the closed-loop
    eigenvalues, ``G = R^-1 B'X``.

    >>> X, L, G = upright.care([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(X[0, 0]), 12)   # 1 + sqrt(2)
    2.414213562373
    """

_Method = Literal[
    "zoh", "foh", "tustin", "bilinear", "euler", "forward_diff", "backward_diff", "gbt", "impulse", "exp_euler"
]

def c2d(
    A: _ArrayLike,
    B: _ArrayLike,
    dt: float,
    method: Union[_Method, str] = "zoh",
    C: Optional[_ArrayLike] = None,
    D: Optional[_ArrayLike] = None,
    alpha: Optional[float] = None,
) -> Tuple[_F64, ...]:
    """Discretizes ``dx/dt = A x + B u`` (``y = C x + D u``) at sample time ``dt``, array form:
    ``Ad, Bd = c2d(A, B, dt)``, or ``Ad, Bd, Cd, Dd`` when ``C`` or ``D`` is given.

    The methods and formulas of ``scipy.signal.cont2discrete``: ``"zoh"``, ``"foh"``,
    ``"tustin"``/``"bilinear"``, ``"euler"``/``"forward_diff"`` (``(I + A dt, B dt)``),
    ``"backward_diff"``, ``"gbt"`` (with ``alpha``), ``"impulse"``; and ``"exp_euler"``
    (``(expm(A dt), B dt)``, Doggo's filter). ``upright.c2d`` also takes systems.

    >>> Ad, Bd = upright.c2d([[0, 1], [0, 0]], [[0], [1]], 0.1)
    >>> bool(np.allclose(Bd, [[0.005], [0.1]]))
    True
    """

@final
class GainCheck:
    """The verdict of ``check_gain`` on a gain ``K`` (feedback ``u = -K x``).

    >>> g = upright.check_gain([[0, 1], [0, 0]], [[0], [1]], [[-1, -2]])
    >>> g.stable, g.stable_with_opposite_sign   # printed for u = +K x
    (False, True)
    """

    stable: bool
    """Whether ``A - B K`` is stable."""
    stable_with_opposite_sign: bool
    """Whether ``A + B K`` is stable (the gain was printed for ``u = +K x``)."""
    stability: float
    """Spectral radius (discrete) or spectral abscissa (continuous) of ``A - B K``."""
    cost_ratio: Optional[float]
    """``trace(P_K) / trace(P*)``: 1 for the optimal gain; ``None`` when unstable."""
    distance_to_optimal: Optional[float]
    """``||K - K*||_F / ||K*||_F``; ``None`` when the optimum is unavailable."""
    optimal_error: Optional[str]
    """Why the optimum is unavailable, if it is."""
    domain: Literal["continuous", "discrete"]
    dt: Optional[float]
    @property
    def poles(self) -> _C128:
        """Eigenvalues of ``A - B K``."""
    @property
    def cost(self) -> Optional[_F64]:
        """The cost matrix ``P_K`` of the given gain, ``None`` when unstable."""
    @property
    def optimal_gain(self) -> Optional[_F64]:
        """The optimal gain ``K*`` of the same problem."""
    @property
    def optimal_cost(self) -> Optional[_F64]:
        """The Riccati solution ``P*``."""
    def _repr_html_(self) -> str:
        """The verdict as an HTML table (shown by Jupyter)."""
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickling and copying: ``check_gain`` run again on the same arguments."""
    @property
    def discrete_model(self) -> Optional[Tuple[_F64, _F64]]:
        """``(Ad, Bd)`` when the check discretized the model (``dt`` given)."""

def check_gain(
    A: _ArrayLike,
    B: _ArrayLike,
    K: _ArrayLike,
    Q: Optional[_ArrayLike] = None,
    R: Optional[_ArrayLike] = None,
    dt: Optional[float] = None,
    discrete: bool = False,
) -> GainCheck:
    """Checks a given gain ``K`` against the LQR problem ``(A, B, Q, R)``.

    By default ``(A, B)`` and ``K`` are continuous-time. With ``dt``, ``(A, B)`` is the continuous
    model, discretized by exact ZOH at ``dt`` first, and ``K`` is checked as a discrete gain at
    that rate. With ``discrete=True``, ``(A, B)`` is already discrete (``dt`` is only recorded).
    ``Q``, ``R`` default to identities.

    >>> g = upright.check_gain([[0, 1], [0, 0]], [[0], [1]], [[1, 3 ** 0.5]])
    >>> g.stable, round(g.cost_ratio, 9)
    (True, 1.0)
    """

@final
class KalmanGains:
    """Steady-state gains of ``x[k+1] = A x[k] + w``, ``y = C x + v`` (see ``kalman_gain``).

    >>> g = upright.kalman_gain([[1.0, 0.1], [0.0, 1.0]], [[1.0, 0.0]], np.eye(2), [[1.0]])
    >>> bool(np.allclose(g.predictor_gain, [[1.0, 0.1], [0.0, 1.0]] @ g.filter_gain))
    True
    """

    @property
    def filter_gain(self) -> _F64:
        """``M = P C' (C P C' + Rn)^-1`` (MATLAB's ``M``): ``x[k|k] = x[k|k-1] + M (y - C x[k|k-1])``."""
    @property
    def predictor_gain(self) -> _F64:
        """``L = A M`` (what ``control.dlqe`` returns)."""
    @property
    def p_prior(self) -> _F64:
        """Prior covariance, the filter DARE solution."""
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickling and copying: ``kalman_gain`` solved again on the same matrices."""
    @property
    def p_post(self) -> _F64:
        """Posterior covariance ``(I - M C) P_prior``."""

def kalman_gain(
    A: _ArrayLike, C: _ArrayLike, Qn: _ArrayLike, Rn: _ArrayLike, G: Optional[_ArrayLike] = None
) -> KalmanGains:
    """Steady-state Kalman gains for ``x[k+1] = A x + G w``, ``w ~ N(0, Qn)`` per step (``G = I``
    when omitted), ``y = C x + v``, ``v ~ N(0, Rn)``.

    Raises ``NotDetectableError`` when an unstable mode is invisible to ``C``.

    >>> g = upright.kalman_gain([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(g.filter_gain[0, 0]), 12)   # 1/phi
    0.61803398875
    """

def dlqe(
    A: _ArrayLike,
    G: _ArrayLike,
    C: _ArrayLike,
    QN: _ArrayLike,
    RN: _ArrayLike,
    NN: Optional[_ArrayLike] = None,
) -> Tuple[_F64, _F64, _C128]:
    """Discrete Kalman estimator, python-control's convention: ``L, P, E = dlqe(A, G, C, QN, RN)``.

    ``L`` is the predictor gain (``kalman_gain(A, C, QN, RN, G).predictor_gain``), ``P`` the prior
    covariance, ``E`` the eigenvalues of ``A - L C``; ``NN = E{w v'}`` (optional) gives
    ``L = (A P C' + G NN)(C P C' + RN)^-1``.

    >>> L, P, E = upright.dlqe([[1.0]], [[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(L[0, 0]), 12)   # 1/phi
    0.61803398875
    """

class UpdateReport(TypedDict):
    used: int
    rejected: int
    missing: int

@final
class Kalman:
    """A discrete Kalman filter ``x[k+1] = A x + B u + w``, ``y = C x + v``, stepped from Python.

    ``gate``: ``None``/``"off"``; ``"channel"`` (reject channel ``i`` when its normalized
    innovation squared exceeds ``CHI2_1DOF_999``); ``"joint"`` (reject the whole update when
    ``nu' S^-1 nu`` exceeds the 99.9 % chi-square quantile, up to 12 outputs); or
    ``("channel" | "joint", threshold)``. A channel rejected ``resync_after`` times in a row is
    accepted again.

    >>> kf = upright.Kalman([[1.0]], [[0.0]], [[1.0]], [[1e-4]], [[1e-2]], [0.0], [[1.0]], gate="channel")
    >>> kf.predict([0.0])
    >>> kf.update([0.1])
    {'used': 1, 'rejected': 0, 'missing': 0}
    >>> kf.update([float("nan")])
    {'used': 0, 'rejected': 0, 'missing': 1}
    """

    def __new__(
        cls,
        A: _ArrayLike,
        B: _ArrayLike,
        C: _ArrayLike,
        Q: _ArrayLike,
        R: _ArrayLike,
        x0: _ArrayLike,
        P0: _ArrayLike,
        gate: _Gate = None,
        resync_after: int = 3,
    ) -> "Kalman":
        """A full-covariance filter (Joseph-form update) starting at ``x0`` with covariance ``P0``."""
    @staticmethod
    def steady_state(
        A: _ArrayLike,
        B: _ArrayLike,
        C: _ArrayLike,
        Q: _ArrayLike,
        R: _ArrayLike,
        x0: _ArrayLike,
        gate: _Gate = None,
        resync_after: int = 3,
    ) -> "Kalman":
        """A filter on the fixed steady-state gain ``kalman_gain(A, C, Q, R).filter_gain``."""
    @staticmethod
    def from_system(
        sys: Any,
        Q: _ArrayLike,
        R: _ArrayLike,
        x0: _ArrayLike,
        P0: Optional[_ArrayLike] = None,
        gate: _Gate = None,
        resync_after: int = 3,
    ) -> "Kalman":
        """A filter for a discrete-time system (python-control, scipy ``dlti``, ``upright.ss``,
        a tuple): ``Kalman(A, B, C, ...)`` with ``P0``, ``Kalman.steady_state`` without; a
        continuous-time system or a nonzero ``D`` is a ``ValueError``.

        >>> kf = upright.Kalman.from_system(upright.ss([[1.0]], [[0.0]], [[1.0]], dt=0.01), [[1e-4]], [[1e-2]], [0.0])
        >>> kf.steady
        True
        """
    def __copy__(self) -> "Kalman": ...
    def __deepcopy__(self, memo: Any) -> "Kalman":
        """A copy in the same state; nothing is shared."""
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickling: built again from the construction arguments, then the history since
        (predictions, updates, state assignments) replayed: the same filter bit for bit, gate
        counters included; a filter that ran long pickles long."""
    def _replay(self, history: List[Tuple[Any, ...]]) -> None: ...
    def predict(self, u: Optional[_ArrayLike] = None) -> None:
        """Time update with the applied input (``None``: zero input)."""
    def update(self, y: _ArrayLike, mask: Optional[Sequence[bool]] = None) -> UpdateReport:
        """Measurement update. NaN in ``y`` marks a missing value; ``mask[i]`` is ``True`` where
        channel ``i`` is fresh and ``False`` where it is missing."""
    @property
    def x(self) -> _F64:
        """The current estimate (a copy); assignable."""
    @x.setter
    def x(self, value: _ArrayLike) -> None: ...
    @property
    def P(self) -> _F64:
        """The current covariance (the steady-state prior for a steady-state filter)."""
    @property
    def rejections(self) -> npt.NDArray[np.uint32]:
        """Per-channel count of measurements the gate rejected."""
    @property
    def gate(self) -> Optional[Tuple[str, float]]: ...
    @property
    def steady(self) -> bool: ...
    @property
    def dims(self) -> Tuple[int, int, int]:
        """``(states, inputs, outputs)``."""

class TripReason(TypedDict, total=False):
    kind: Literal[
        "estop",
        "non_finite_sensor",
        "non_finite_command",
        "sensor_out_of_window",
        "tilt",
        "command_timeout",
        "watchdog",
    ]
    channel: int
    actuator: int
    value: float
    angle: float
    missed_cycles: int
    stale_cycles: int

class SafetyStatus(TypedDict):
    tripped: Optional[TripReason]
    limited: list[bool]

@final
class Safety:
    """The safety layer: command windows, rate limits, sensor windows, tilt cutoff, watchdog.

    Trips latch until ``rearm()``. Up to ``MAX_SENSORS`` channels and ``MAX_ACTUATORS`` actuators.

    >>> s = upright.Safety(command=[(-1, 1)], sensors=2, tilt=(0, 0.5))
    >>> out, enable, status = s.check([0.1, 0.0], [3.0])
    >>> out.tolist(), enable, status["limited"]
    ([1.0], True, [True])
    >>> out, enable, status = s.check([0.7, 0.0], [0.2])
    >>> out.tolist(), enable, status["tripped"]
    ([0.0], False, {'kind': 'tilt', 'angle': 0.7})
    """

    def __new__(
        cls,
        command: Sequence[_Window],
        sensors: Union[int, Sequence[Optional[_Window]]],
        rate: Union[None, float, Sequence[float]] = None,
        tilt: Optional[Tuple[int, float]] = None,
        max_stale_cycles: Union[None, int, Sequence[int]] = None,
    ) -> "Safety": ...
    def check(
        self,
        sensors: _ArrayLike,
        command: _ArrayLike,
        fresh: Optional[Sequence[bool]] = None,
    ) -> Tuple[_F64, bool, SafetyStatus]:
        """Screens one command: returns ``(command_out, enable, status)``."""
    def estop(self) -> None: ...
    def rearm(self) -> None: ...
    def __copy__(self) -> "Safety": ...
    def __deepcopy__(self, memo: Any) -> "Safety":
        """A copy in the same state (rate limiter, watchdog counters, latched trip)."""
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickling: built again from the construction arguments, the checks, e-stops and
        re-arms since replayed: the same layer bit for bit."""
    def _replay(self, history: List[Tuple[Any, ...]]) -> None: ...
    @property
    def tripped(self) -> Optional[TripReason]: ...
    @property
    def n_sensors(self) -> int: ...
    @property
    def n_actuators(self) -> int: ...

# What one MPC solve did: "iterations" (int), "converged" (bool), "unconstrained" (bool: the LQR
# rollout met every bound, no iteration), "primal_residual", "dual_residual" (float) and
# "rho_updates" (int: penalty rescales). A plain dict at runtime.
_MpcInfo = dict[str, Union[int, float, bool]]

@final
class Mpc:
    """A constrained linear MPC for ``x[k+1] = A x + B u`` over ``horizon`` steps: minimizes
    ``sum(x'Qx + u'Ru) + x_N' P x_N`` with ``u_min <= u <= u_max`` and, optionally,
    ``x_min <= x[k] <= x_max`` (k = 1..N) and ``|u[k] - u[k-1]| <= du_max`` (``u[-1]`` the
    previous input, ``u_prev`` of ``solve``). ``P`` defaults to the DARE solution, so with no bound
    active the MPC is the LQR ``u = -K x``, exactly. Rate limits add the previous input to the
    state (``n + m`` states per stage); the problem is the same.

    The solver is the core's (the code the control loop runs): ADMM on the state-and-input form
    with Riccati factorizations cached at construction, warm-started from the previous plan, at
    most ``max_iterations`` iterations per solve; ``rho_updates > 0`` lets the penalty adapt to
    the residuals (as OSQP does) that many times per solve, each a refactorization. Bounds may be one number for all entries or one
    per entry; ``None`` or an infinite end is no bound. The returned ``u`` is always inside
    ``[u_min, u_max]``, converged or not.

    >>> mpc = upright.Mpc([[1, 0.1], [0, 1]], [[0.005], [0.1]], np.eye(2), [[0.1]], -0.5, 0.5)
    >>> u, info = mpc.solve([0.01, 0.0])     # small: the LQR, no iteration
    >>> info["unconstrained"], bool(np.allclose(u, -mpc.K @ [0.01, 0.0]))
    (True, True)
    >>> u, info = mpc.solve([1.0, 0.0])      # far: the input saturates
    >>> float(u[0]), info["converged"]
    (-0.5, True)
    >>> mpc.inputs.shape, mpc.states.shape
    ((20, 1), (20, 2))
    """

    def __new__(
        cls,
        A: _ArrayLike,
        B: _ArrayLike,
        Q: _ArrayLike,
        R: _ArrayLike,
        u_min: _ArrayLike,
        u_max: _ArrayLike,
        horizon: int = 20,
        P: Optional[_ArrayLike] = None,
        x_min: Optional[_ArrayLike] = None,
        x_max: Optional[_ArrayLike] = None,
        max_iterations: int = 50,
        eps_abs: float = 1e-4,
        eps_rel: float = 1e-4,
        rho: float = 1.0,
        rho_state: float = 1.0,
        relaxation: float = 1.6,
        rho_updates: int = 10,
        warm_start: bool = True,
        du_max: Optional[_ArrayLike] = None,
    ) -> "Mpc": ...
    def solve(
        self, x0: _ArrayLike, u_prev: Optional[_ArrayLike] = None
    ) -> Tuple[_F64, _MpcInfo]:
        """Plans from ``x0`` with ``u_prev`` the input applied last step (default: the last
        command this ``Mpc`` returned, 0 before the first); returns the first input and the
        solve's report. With ``du_max`` the input is within ``u_prev ± du_max``."""
    def reset(self) -> None:
        """Forgets the previous plan: the next solve starts cold."""
    @property
    def inputs(self) -> _F64:
        """The last plan's inputs ``u_0 .. u_{N-1}`` (N x m), consistent with ``states`` through
        the dynamics; they meet the bounds to the solve's ``primal_residual`` (the returned
        ``u`` meets them exactly)."""
    @property
    def states(self) -> _F64:
        """The last plan's states ``x_1 .. x_N`` (N x n)."""
    @property
    def P(self) -> _F64:
        """The terminal weight."""
    @property
    def K(self) -> Optional[_F64]:
        """The LQR gain of the DARE solution (``None`` when ``P`` was given)."""
    @property
    def horizon(self) -> int: ...
    @property
    def work_bound(self) -> int:
        """Multiply-adds of one solve at most (rollout plus the iteration budget)."""
    def __copy__(self) -> "Mpc": ...
    def __deepcopy__(self, memo: Any) -> "Mpc":
        """The same warm start, penalty and last command: the copy's next solve is the
        original's, bit for bit (so is a pickled one's)."""
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Rebuilt from the construction arguments, its solves and resets replayed."""
    def _replay(self, history: List[Tuple[Any, ...]]) -> None: ...

def mpc_solve(
    A: _ArrayLike,
    B: _ArrayLike,
    Q: _ArrayLike,
    R: _ArrayLike,
    P: Optional[_ArrayLike],
    x0: _ArrayLike,
    u_min: _ArrayLike,
    u_max: _ArrayLike,
    horizon: int,
    x_min: Optional[_ArrayLike] = None,
    x_max: Optional[_ArrayLike] = None,
    max_iterations: int = 50,
    eps_abs: float = 1e-4,
    eps_rel: float = 1e-4,
    rho: float = 1.0,
    rho_state: float = 1.0,
    relaxation: float = 1.6,
    rho_updates: int = 10,
    du_max: Optional[_ArrayLike] = None,
    u_prev: Optional[_ArrayLike] = None,
) -> Tuple[_F64, _F64, _F64, _MpcInfo]:
    """One cold MPC solve (see ``Mpc``): returns ``(u0, U, X, info)``, the first input, the
    planned inputs (N x m), the planned states ``x_1 .. x_N`` (N x n) and the report. ``P=None``
    uses the DARE solution.

    >>> u0, U, X, info = upright.mpc_solve([[1.0]], [[1.0]], [[1.0]], [[1.0]], None, [10.0], -1, 1, 5)
    >>> float(u0[0]), U.shape, bool(np.all(np.abs(U) <= 1 + info["primal_residual"]))
    (-1.0, (5, 1), True)
    """
