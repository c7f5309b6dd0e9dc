"""upright: control design, estimation and safety for balancing robots.

The numerics run in upright's Rust core (``upright-core``, the same code the control loop runs);
this package takes and returns float64 numpy arrays. Conventions follow MATLAB, python-control
and Drake: feedback is ``u = -K x``.

Control design
    ``dlqr``, ``lqr`` -> ``(K, S, E)`` (cross weight ``N``); ``dare``, ``care`` -> ``(X, L, G)``;
    ``c2d`` (zoh, foh, tustin, euler, backward_diff, gbt, impulse); ``check_gain`` ->
    ``GainCheck``; ``Mpc``, ``mpc_solve`` (constrained linear MPC, the loop's solver). Each
    design function takes arrays, or a system: a ``control.StateSpace`` / ``control.LTI``, a
    ``scipy.signal`` ``lti`` / ``dlti``, ``ss(A, B, C, D, dt)`` or a tuple ``(A, B, C, D[, dt])``;
    its timebase is checked (``dlqr`` refuses a continuous-time system). Neither python-control
    nor scipy is needed: they are used when their objects are passed.
Estimation
    ``kalman_gain`` -> ``KalmanGains`` (``filter_gain`` M and ``predictor_gain`` A·M, kept
    apart; noise input ``G``); ``dlqe`` -> ``(L, P, E)`` as ``control.dlqe``; ``Kalman`` (full
    covariance or steady state, masks, innovation gating).
Safety
    ``Safety``: command windows, rate limits, sensor windows, tilt cutoff, watchdog, latched trips.
Simulation, identification, logs (submodules)
    ``upright.sim`` (``Bbot``, ``Doggo``: step, rollout, linearize, push), ``upright.sysid``
    (``identify`` -> ``Report``), ``upright.log`` (``read`` an MCAP log as numpy arrays).
Errors
    Bad input raises ``ValueError`` (shapes, NaN, asymmetric weights) or ``TypeError`` (complex or
    non-numeric data). A well-formed problem without an answer raises a subclass of
    ``UprightError``: ``NotStabilizableError``, ``NotDetectableError``, ``NoConvergenceError``,
    ``NotPositiveSemidefiniteError``, ``NotPositiveDefiniteError``,
    ``SimulationDivergedError`` (``upright.sim``), ``NotPersistentlyExcitingError``
    (``upright.sysid``).

Example
-------
>>> import numpy as np, upright
>>> Ad, Bd = upright.c2d([[0, 1], [0, 0]], [[0], [1]], 0.01)
>>> K, S, E = upright.dlqr(Ad, Bd, np.eye(2), [[1.0]])
>>> bool(np.all(abs(E) < 1))
True
"""

from ._upright import (
    CHI2_1DOF_999,
    MAX_ACTUATORS,
    MAX_OUTPUTS,
    MAX_SENSORS,
    GainCheck,
    Kalman,
    KalmanGains,
    Mpc,
    NoConvergenceError,
    NotDetectableError,
    NotPersistentlyExcitingError,
    NotPositiveDefiniteError,
    NotPositiveSemidefiniteError,
    NotStabilizableError,
    Safety,
    SimulationDivergedError,
    UprightError,
    __version__,
    mpc_solve,
)

# The design functions take arrays or systems (python-control, scipy, ``ss``); the numerics are in
# the extension, the reading of systems in ``_systems``.
from ._design import c2d, care, check_gain, dare, dlqe, dlqr, kalman_gain, lqr
from ._systems import StateSpace, ss

# The areas beyond control design: one Rust module each in crates/pybind/src, re-exported by a
# python/upright/<area>.py with its <area>.pyi stub. Imported here so `upright.sim` works after
# `import upright`.
from . import log, sim, sysid  # noqa: E402

__all__ = [
    "CHI2_1DOF_999",
    "MAX_ACTUATORS",
    "MAX_OUTPUTS",
    "MAX_SENSORS",
    "GainCheck",
    "Kalman",
    "KalmanGains",
    "Mpc",
    "NoConvergenceError",
    "NotDetectableError",
    "NotPersistentlyExcitingError",
    "NotPositiveDefiniteError",
    "NotPositiveSemidefiniteError",
    "NotStabilizableError",
    "Safety",
    "SimulationDivergedError",
    "StateSpace",
    "UprightError",
    "__version__",
    "c2d",
    "care",
    "check_gain",
    "dare",
    "dlqe",
    "dlqr",
    "kalman_gain",
    "lqr",
    "mpc_solve",
    "ss",
]
