"""Type stubs of the design functions as ``upright`` exports them: arrays or systems.

A system is a python-control ``StateSpace`` (or any ``LTI``), a ``scipy.signal`` ``lti`` /
``dlti``, an ``upright.ss(...)`` model or a tuple ``(A, B, C, D[, dt])``; its timebase is
checked (a continuous-time system given to ``dlqr`` is a ``ValueError``, and vice versa).
"""

from typing import Any, Literal, Optional, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

from ._upright import GainCheck, KalmanGains

_ArrayLike = npt.ArrayLike
_F64 = npt.NDArray[np.float64]
_C128 = npt.NDArray[np.complex128]
_System = Any
_Method = Union[
    Literal["zoh", "foh", "tustin", "bilinear", "euler", "forward_diff", "backward_diff", "gbt", "impulse", "exp_euler"],
    str,
]

@overload
def dlqr(A: _ArrayLike, B: _ArrayLike, Q: _ArrayLike, R: _ArrayLike, N: Optional[_ArrayLike] = None) -> Tuple[_F64, _F64, _C128]:
    """Discrete-time LQR: ``K, S, E = dlqr(A, B, Q, R[, N])`` or ``dlqr(sys, Q, R[, N])``.

    >>> K, S, E = upright.dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(K[0, 0]), 12)   # 1/phi
    0.61803398875
    """

@overload
def dlqr(sys: _System, Q: _ArrayLike, R: _ArrayLike, N: Optional[_ArrayLike] = None) -> Tuple[_F64, _F64, _C128]: ...
@overload
def lqr(A: _ArrayLike, B: _ArrayLike, Q: _ArrayLike, R: _ArrayLike, N: Optional[_ArrayLike] = None) -> Tuple[_F64, _F64, _C128]:
    """Continuous-time LQR: ``K, S, E = lqr(A, B, Q, R[, N])`` or ``lqr(sys, Q, R[, N])``."""

@overload
def lqr(sys: _System, Q: _ArrayLike, R: _ArrayLike, N: Optional[_ArrayLike] = None) -> Tuple[_F64, _F64, _C128]: ...
@overload
def dare(A: _ArrayLike, B: _ArrayLike, Q: _ArrayLike, R: _ArrayLike, S: Optional[_ArrayLike] = None) -> Tuple[_F64, _C128, _F64]:
    """``X, L, G = dare(A, B, Q, R[, S])`` or ``dare(sys, Q, R[, S])``, as ``control.dare``."""

@overload
def dare(sys: _System, Q: _ArrayLike, R: _ArrayLike, S: Optional[_ArrayLike] = None) -> Tuple[_F64, _C128, _F64]: ...
@overload
def care(A: _ArrayLike, B: _ArrayLike, Q: _ArrayLike, R: _ArrayLike, S: Optional[_ArrayLike] = None) -> Tuple[_F64, _C128, _F64]:
    """``X, L, G = care(A, B, Q, R[, S])`` or ``care(sys, Q, R[, S])``, as ``control.care``."""

@overload
def care(sys: _System, Q: _ArrayLike, R: _ArrayLike, S: Optional[_ArrayLike] = None) -> Tuple[_F64, _C128, _F64]: ...
@overload
def kalman_gain(A: _ArrayLike, C: _ArrayLike, Qn: _ArrayLike, Rn: _ArrayLike, G: Optional[_ArrayLike] = None) -> KalmanGains:
    """Steady-state Kalman gains: ``kalman_gain(A, C, Qn, Rn, G=None)`` or
    ``kalman_gain(sys, Qn, Rn, G=None)``."""

@overload
def kalman_gain(sys: _System, Qn: _ArrayLike, Rn: _ArrayLike, G: Optional[_ArrayLike] = None) -> KalmanGains: ...
@overload
def dlqe(
    A: _ArrayLike, G: _ArrayLike, C: _ArrayLike, QN: _ArrayLike, RN: _ArrayLike, NN: Optional[_ArrayLike] = None
) -> Tuple[_F64, _F64, _C128]:
    """``L, P, E = dlqe(A, G, C, QN, RN[, NN])`` or ``dlqe(sys, QN, RN[, NN])``, as
    ``control.dlqe`` (``L`` the predictor gain)."""

@overload
def dlqe(sys: _System, QN: _ArrayLike, RN: _ArrayLike, NN: Optional[_ArrayLike] = None) -> Tuple[_F64, _F64, _C128]: ...
@overload
def c2d(
    A: _ArrayLike,
    B: _ArrayLike,
    dt: float,
    method: _Method = "zoh",
    C: Optional[_ArrayLike] = None,
    D: Optional[_ArrayLike] = None,
    alpha: Optional[float] = None,
) -> Tuple[_F64, ...]:
    """``Ad, Bd = c2d(A, B, dt, method)`` (with ``Cd, Dd`` when ``C``/``D`` are given), or
    ``c2d(sys, dt, method)``: a discrete system of the kind given.

    >>> Ad, Bd = upright.c2d([[0, 1], [0, 0]], [[0], [1]], 0.1)
    >>> bool(np.allclose(Bd, [[0.005], [0.1]]))
    True
    """

@overload
def c2d(sys: _System, dt: float, method: _Method = "zoh", alpha: Optional[float] = None) -> Any: ...
@overload
def check_gain(
    A: _ArrayLike,
    B: _ArrayLike,
    K: _ArrayLike,
    Q: Optional[_ArrayLike] = None,
    R: Optional[_ArrayLike] = None,
    dt: Optional[float] = None,
    discrete: bool = False,
) -> GainCheck:
    """Checks a gain against the LQR problem of ``(A, B)`` or of a system."""

@overload
def check_gain(
    sys: _System,
    K: _ArrayLike,
    Q: Optional[_ArrayLike] = None,
    R: Optional[_ArrayLike] = None,
    dt: Optional[float] = None,
    discrete: Optional[bool] = None,
) -> GainCheck: ...
