"""The design functions as users call them: arrays, python-control or scipy systems, or
``upright.ss`` models, with python-control's argument orders and return conventions.

Each function reads its system (``_systems``), checks the timebase, and calls the array form in
the Rust extension (``upright._upright``), where the numerics are. An array call goes straight
through.
"""

from __future__ import annotations

from typing import Any, Optional, Tuple

import numpy as np

from . import _upright
from ._systems import CONTINUOUS, DISCRETE, is_system, rebuild, require, unpack

_Triple = Tuple[np.ndarray, np.ndarray, np.ndarray]


def _system_form(args: Tuple[Any, ...], kwargs: dict) -> bool:
    """Whether a call names a system first (positionally or as ``sys=``)."""
    return "sys" in kwargs or (len(args) > 0 and is_system(args[0]))


def _named(fn: Any, name: str) -> Any:
    # Python's own argument errors then say "dlqr() missing ...", not the helper's name.
    fn.__name__ = fn.__qualname__ = name
    return fn


def _regulator(name: str, array_fn: Any, want: str, cross: str) -> Any:
    """A wrapper ``name(A, B, Q, R[, cross])`` / ``name(sys, Q, R[, cross])`` over ``array_fn``."""

    def with_system(sys: Any, Q: Any, R: Any, cross_weight: Any = None) -> Any:
        a, b, _, _, kind, dt = unpack(sys, name)
        require(kind, dt, want, name)
        return array_fn(a, b, Q, R, cross_weight)

    def with_arrays(A: Any, B: Any, Q: Any, R: Any, cross_weight: Any = None) -> Any:
        return array_fn(A, B, Q, R, cross_weight)

    system_call = _named(with_system, name)
    array_call = _named(with_arrays, name)

    def call(*args: Any, **kwargs: Any) -> Any:
        if cross in kwargs:
            kwargs["cross_weight"] = kwargs.pop(cross)
        if _system_form(args, kwargs):
            return system_call(*args, **kwargs)
        return array_call(*args, **kwargs)

    return call


_dlqr = _regulator("dlqr", _upright.dlqr, DISCRETE, "N")
_lqr = _regulator("lqr", _upright.lqr, CONTINUOUS, "N")
_dare = _regulator("dare", _upright.dare, DISCRETE, "S")
_care = _regulator("care", _upright.care, CONTINUOUS, "S")


def dlqr(*args: Any, **kwargs: Any) -> _Triple:
    """Discrete-time LQR: ``K, S, E = dlqr(A, B, Q, R[, N])`` or ``dlqr(sys, Q, R[, N])``.

    Minimizes ``sum x'Qx + u'Ru + 2x'Nu`` for ``x[k+1] = A x[k] + B u[k]`` with ``u = -K x``:
    ``K = (R + B'SB)^-1 (B'SA + N')``, ``S`` the stabilizing DARE solution, ``E`` the
    eigenvalues of ``A - B K``; python-control's convention. ``sys``: a discrete-time
    ``control.StateSpace``, ``scipy.signal.dlti``, ``upright.ss(..., dt=...)`` or
    ``(A, B, C, D[, dt])`` tuple; a continuous-time system is a ``ValueError``.

    >>> K, S, E = upright.dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(K[0, 0]), 12)   # 1/phi
    0.61803398875
    """
    if len(args) == 4 and not kwargs and not is_system(args[0]):
        return _upright.dlqr(*args)
    return _dlqr(*args, **kwargs)


def lqr(*args: Any, **kwargs: Any) -> _Triple:
    """Continuous-time LQR: ``K, S, E = lqr(A, B, Q, R[, N])`` or ``lqr(sys, Q, R[, N])``.

    Minimizes ``integral x'Qx + u'Ru + 2x'Nu`` for ``dx/dt = A x + B u`` with ``u = -K x``:
    ``K = R^-1 (B'S + N')``; python-control's convention. A discrete-time system is a
    ``ValueError``.

    >>> K, S, E = upright.lqr([[0, 1], [0, 0]], [[0], [1]], np.eye(2), [[1]])
    >>> bool(np.allclose(K, [[1, 3 ** 0.5]]))
    True
    """
    if len(args) == 4 and not kwargs and not is_system(args[0]):
        return _upright.lqr(*args)
    return _lqr(*args, **kwargs)


def dare(*args: Any, **kwargs: Any) -> _Triple:
    """Discrete algebraic Riccati equation: ``X, L, G = dare(A, B, Q, R[, S])`` (as
    ``control.dare``; ``S`` the cross weight), or ``dare(sys, Q, R[, S])``.

    >>> X, L, G = upright.dare([[2.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(X[0, 0]), 12)   # 2 + sqrt(5)
    4.2360679775
    """
    return _dare(*args, **kwargs)


def care(*args: Any, **kwargs: Any) -> _Triple:
    """Continuous algebraic Riccati equation: ``X, L, G = care(A, B, Q, R[, S])`` (as
    ``control.care``; ``S`` the cross weight), or ``care(sys, Q, R[, S])``.

    >>> X, L, G = upright.care([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(X[0, 0]), 12)   # 1 + sqrt(2)
    2.414213562373
    """
    return _care(*args, **kwargs)


def _kalman_sys(sys: Any, Qn: Any, Rn: Any, G: Any = None) -> Any:
    a, _, c, _, kind, dt = unpack(sys, "kalman_gain")
    require(kind, dt, DISCRETE, "kalman_gain")
    return _upright.kalman_gain(a, c, Qn, Rn, G)


def _kalman_arrays(A: Any, C: Any, Qn: Any, Rn: Any, G: Any = None) -> Any:
    return _upright.kalman_gain(A, C, Qn, Rn, G)


_kalman_sys = _named(_kalman_sys, "kalman_gain")
_kalman_arrays = _named(_kalman_arrays, "kalman_gain")


def kalman_gain(*args: Any, **kwargs: Any) -> "_upright.KalmanGains":
    """Steady-state Kalman gains: ``kalman_gain(A, C, Qn, Rn, G=None)`` or
    ``kalman_gain(sys, Qn, Rn, G=None)`` (``A`` and ``C`` of a discrete-time system).

    Model ``x[k+1] = A x[k] + G w``, ``w ~ N(0, Qn)`` per step (``G = I`` when omitted, also
    with a system: pass ``G=sys.B`` for python-control's ``dlqe(sys, ...)`` model),
    ``y = C x + v``, ``v ~ N(0, Rn)``. Returns a ``KalmanGains`` with ``filter_gain`` (M),
    ``predictor_gain`` (A M, what ``control.dlqe`` calls ``L``), ``p_prior`` and ``p_post``.

    >>> g = upright.kalman_gain([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(g.filter_gain[0, 0]), 12)   # 1/phi
    0.61803398875
    """
    if _system_form(args, kwargs):
        return _kalman_sys(*args, **kwargs)
    return _kalman_arrays(*args, **kwargs)


def _dlqe_sys(sys: Any, QN: Any, RN: Any, NN: Any = None) -> _Triple:
    a, b, c, _, kind, dt = unpack(sys, "dlqe")
    require(kind, dt, DISCRETE, "dlqe")
    return _upright.dlqe(a, b, c, QN, RN, NN)


def _dlqe_arrays(A: Any, G: Any, C: Any, QN: Any, RN: Any, NN: Any = None) -> _Triple:
    return _upright.dlqe(A, G, C, QN, RN, NN)


_dlqe_sys = _named(_dlqe_sys, "dlqe")
_dlqe_arrays = _named(_dlqe_arrays, "dlqe")


def dlqe(*args: Any, **kwargs: Any) -> _Triple:
    """Discrete-time Kalman estimator, python-control's convention:
    ``L, P, E = dlqe(A, G, C, QN, RN[, NN])`` or ``dlqe(sys, QN, RN[, NN])`` (``G = sys.B``).

    For ``x[k+1] = A x + B u + G w``, ``y = C x + v``, ``E{ww'} = QN``, ``E{vv'} = RN``,
    ``E{wv'} = NN``: ``L`` is the predictor gain of ``x[k+1] = A x + B u + L (y - C x)``
    (``kalman_gain(...).predictor_gain``; the filter gain ``M`` is ``filter_gain``), ``P`` the
    prior covariance and ``E`` the eigenvalues of ``A - L C``.

    >>> L, P, E = upright.dlqe([[1.0]], [[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(L[0, 0]), 12)   # 1/phi
    0.61803398875
    """
    if _system_form(args, kwargs):
        return _dlqe_sys(*args, **kwargs)
    return _dlqe_arrays(*args, **kwargs)


def _c2d_sys(sys: Any, dt: float, method: str = "zoh", alpha: Optional[float] = None) -> Any:
    a, b, c, d, kind, sys_dt = unpack(sys, "c2d")
    require(kind, sys_dt, CONTINUOUS, "c2d")
    ad, bd, cd, dd = _upright.c2d(a, b, dt, method, c, d, alpha)
    return rebuild(sys, ad, bd, cd, dd, float(dt))


def _c2d_arrays(
    A: Any,
    B: Any,
    dt: float,
    method: str = "zoh",
    C: Any = None,
    D: Any = None,
    alpha: Optional[float] = None,
) -> Any:
    return _upright.c2d(A, B, dt, method, C, D, alpha)


_c2d_sys = _named(_c2d_sys, "c2d")
_c2d_arrays = _named(_c2d_arrays, "c2d")


def c2d(*args: Any, **kwargs: Any) -> Any:
    """Discretizes a continuous model: ``Ad, Bd = c2d(A, B, dt, method="zoh")``,
    ``Ad, Bd, Cd, Dd = c2d(A, B, dt, method, C=C, D=D)``, or ``c2d(sys, dt, method="zoh")``,
    which returns a discrete system of the same kind (python-control, scipy, ``upright.ss``, or
    the tuple ``(Ad, Bd, Cd, Dd, dt)`` as ``scipy.signal.cont2discrete``).

    Methods, with ``scipy.signal.cont2discrete``'s formulas: ``"zoh"`` exact zero-order hold;
    ``"foh"`` triangle hold; ``"tustin"`` (or ``"bilinear"``); ``"euler"`` (or
    ``"forward_diff"``: ``I + A dt``, ``B dt``); ``"backward_diff"``; ``"gbt"`` with ``alpha``;
    ``"impulse"``; and ``"exp_euler"`` (``expm(A dt)``, ``B dt``; Doggo's filter). A
    discrete-time system is a ``ValueError``.

    >>> Ad, Bd = upright.c2d([[0, 1], [0, 0]], [[0], [1]], 0.1)
    >>> bool(np.allclose(Bd, [[0.005], [0.1]]))
    True
    """
    if _system_form(args, kwargs):
        return _c2d_sys(*args, **kwargs)
    return _c2d_arrays(*args, **kwargs)


def _check_sys(
    sys: Any,
    K: Any,
    Q: Any = None,
    R: Any = None,
    dt: Optional[float] = None,
    discrete: Optional[bool] = None,
) -> Any:
    a, b, _, _, kind, sys_dt = unpack(sys, "check_gain")
    if kind == DISCRETE:
        if dt is not None:
            raise ValueError("check_gain: dt is for a continuous model; this system is discrete")
        recorded = sys_dt if isinstance(sys_dt, float) else None
        return _upright.check_gain(a, b, K, Q, R, recorded, True)
    if kind == CONTINUOUS and discrete:
        raise ValueError("check_gain: discrete=True, but the system is continuous-time")
    return _upright.check_gain(a, b, K, Q, R, dt, bool(discrete))


_check_sys = _named(_check_sys, "check_gain")


def check_gain(*args: Any, **kwargs: Any) -> "_upright.GainCheck":
    """Checks a gain: ``check_gain(A, B, K, Q=None, R=None, dt=None, discrete=False)``, or
    ``check_gain(sys, K, Q=None, R=None, dt=None)`` where a discrete-time system is checked as
    discrete (and a continuous one with ``dt`` is discretized by ZOH first). See
    ``upright._upright.check_gain`` for the array form.

    >>> g = upright.check_gain([[0, 1], [0, 0]], [[0], [1]], [[1, 3 ** 0.5]])
    >>> g.stable, round(g.cost_ratio, 9)
    (True, 1.0)
    """
    if _system_form(args, kwargs):
        return _check_sys(*args, **kwargs)
    return _upright.check_gain(*args, **kwargs)
