"""Linear systems as the design functions take them: ``upright.ss`` and the reading of
python-control and scipy systems.

Neither python-control nor scipy is a dependency: a system is read by its attributes (``A``,
``B``, ``C``, ``D``, ``dt``), and the packages are imported only when an object of theirs has to
be converted (a transfer function to state space) or built (the result of ``c2d`` on one of
their systems).

Timebases, as each package spells them:

- python-control: ``dt == 0`` continuous, ``dt is None`` unspecified (either), ``dt is True`` or
  ``dt > 0`` discrete.
- scipy: ``lti`` objects (``dt is None``) are continuous, ``dlti`` objects (``dt`` set) discrete.
- ``upright.ss`` and any other object with ``A, B, C, D``: ``dt`` None or 0 continuous, ``True``
  or ``> 0`` discrete; without a ``dt`` attribute, unspecified.
- plain tuples: ``(A, B, C, D)`` unspecified (scipy's ``cont2discrete`` reads it as continuous),
  ``(A, B, C, D, dt)`` as ``upright.ss``.
"""

from __future__ import annotations

import numbers
from typing import Any, NamedTuple, Optional, Tuple, Union

import numpy as np

CONTINUOUS = "continuous"
DISCRETE = "discrete"


class StateSpace(NamedTuple):
    """A state-space model ``x' = A x + B u``, ``y = C x + D u`` (float64 arrays).

    ``dt``: ``None`` continuous time, a positive sample time (seconds) or ``True`` (discrete,
    period unspecified). A tuple, so ``A, B, C, D, dt = sys`` unpacks it.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: Union[None, float, bool] = None

    @property
    def isdtime(self) -> bool:
        """Whether the model is discrete-time."""
        return self.dt is not None and self.dt is not False and self.dt != 0


def _as_matrix(name: str, value: Any) -> np.ndarray:
    m = np.asarray(value, dtype=float)
    if m.ndim == 0:
        m = m.reshape(1, 1)
    if m.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array, got shape {m.shape}")
    return m


def _check_dt(dt: Any) -> Union[None, float, bool]:
    if dt is None or dt is True:
        return dt
    if isinstance(dt, bool) or not isinstance(dt, numbers.Real):
        raise TypeError(f"dt must be None, True or a positive number, got {dt!r}")
    value = float(dt)
    if value == 0:
        return None
    if not (value > 0 and np.isfinite(value)):
        raise ValueError(f"dt must be positive and finite (or None: continuous), got {dt!r}")
    return value


def ss(
    A: Any,
    B: Any = None,
    C: Any = None,
    D: Any = None,
    dt: Union[None, float, bool] = None,
) -> StateSpace:
    """A state-space model: ``ss(A, B, C=None, D=None, dt=None)``, or ``ss(sys)`` for a
    python-control or scipy system (a transfer function is converted to state space).

    ``C`` defaults to the identity (every state measured) and ``D`` to zeros. ``dt=None`` is
    continuous time, a positive ``dt`` (seconds) or ``True`` discrete. Shapes are checked.

    >>> sys = upright.ss([[0, 1], [0, 0]], [[0], [1]])
    >>> sys.C.shape, sys.dt
    ((2, 2), None)
    """
    if B is None:
        if C is not None or D is not None:
            raise TypeError("ss(sys) takes one system; ss(A, B, C, D, dt) takes matrices")
        a, b, c, d, kind, sys_dt = unpack(A, "ss")
        return StateSpace(a, b, c, d, sys_dt if kind == DISCRETE else None)
    a = _as_matrix("A", A)
    n = a.shape[0]
    if a.shape != (n, n) or n == 0:
        raise ValueError(f"A must be square with at least one state, got shape {a.shape}")
    b = _as_matrix("B", B)
    if b.shape[0] != n or b.shape[1] == 0:
        raise ValueError(f"B has shape {b.shape}, expected ({n}, inputs >= 1) (rows = states of A)")
    m = b.shape[1]
    c = np.eye(n) if C is None else _as_matrix("C", C)
    if c.shape[1] != n:
        raise ValueError(f"C has shape {c.shape}, expected (outputs, {n}) (columns = states of A)")
    p = c.shape[0]
    d = np.zeros((p, m)) if D is None else _as_matrix("D", D)
    if d.shape != (p, m):
        raise ValueError(f"D has shape {d.shape}, expected ({p}, {m}) (outputs of C x inputs of B)")
    return StateSpace(a, b, c, d, _check_dt(dt))


def _origin(obj: Any) -> str:
    """``"control"``, ``"scipy"`` or ``""``: whose object this is, by its class's module."""
    module = type(obj).__module__ or ""
    root = module.split(".", 1)[0]
    return root if root in ("control", "scipy") else ""


def is_system(obj: Any) -> bool:
    """Whether ``obj`` is a system rather than a matrix: an object with state-space attributes,
    a python-control or scipy LTI object, or a tuple ``(A, B, C, D[, dt])`` of 2-D matrices."""
    if isinstance(obj, np.ndarray):
        return False
    if hasattr(obj, "A") and hasattr(obj, "B"):
        return True
    if _origin(obj) and (hasattr(obj, "to_ss") or hasattr(obj, "dt")):
        return True
    if isinstance(obj, (tuple, list)) and len(obj) in (4, 5):
        # A matrix written as nested lists has 1-D rows; a system tuple holds 2-D matrices.
        return all(np.ndim(x) == 2 for x in obj[:2])
    return False


def _state_space_of(obj: Any) -> Any:
    """``obj`` itself if it has state-space attributes, else its state-space form."""
    if hasattr(obj, "A"):
        return obj
    origin = _origin(obj)
    if origin == "scipy" and hasattr(obj, "to_ss"):
        return obj.to_ss()
    if origin == "control":
        import control  # type: ignore  # only for python-control's own objects

        return control.ss(obj)
    raise TypeError(f"cannot read {type(obj).__name__} as a state-space system")


def _timebase(obj: Any, origin: str) -> Tuple[Optional[str], Union[None, float, bool]]:
    """``(kind, dt)``: kind is CONTINUOUS, DISCRETE or None (unspecified)."""
    if not hasattr(obj, "dt"):
        return None, None
    dt = obj.dt
    if origin == "control" and dt is None:
        return None, None
    if dt is None or dt is False or (not isinstance(dt, bool) and dt == 0):
        return CONTINUOUS, None
    return DISCRETE, (True if dt is True else float(dt))


Unpacked = Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Optional[str], Union[None, float, bool]]


def unpack(obj: Any, caller: str) -> Unpacked:
    """``(A, B, C, D, kind, dt)`` of a system; kind is CONTINUOUS, DISCRETE or None."""
    if isinstance(obj, (tuple, list)) and not hasattr(obj, "A"):
        if len(obj) == 4:
            a, b, c, d = obj
            kind, dt = None, None
        elif len(obj) == 5:
            a, b, c, d, raw = obj
            dt = _check_dt(raw)
            kind = CONTINUOUS if dt is None else DISCRETE
        else:
            raise TypeError(f"{caller}: a system tuple is (A, B, C, D) or (A, B, C, D, dt), got {len(obj)} entries")
        sys = ss(a, b, c, d)
        return sys.A, sys.B, sys.C, sys.D, kind, dt
    origin = _origin(obj)
    space = _state_space_of(obj)
    kind, dt = _timebase(space, origin)
    a = _as_matrix("A", space.A)
    b = _as_matrix("B", space.B)
    c = _as_matrix("C", space.C) if getattr(space, "C", None) is not None else np.eye(a.shape[0])
    d = (
        _as_matrix("D", space.D)
        if getattr(space, "D", None) is not None
        else np.zeros((c.shape[0], b.shape[1]))
    )
    return a, b, c, d, kind, dt


def require(kind: Optional[str], dt: Any, want: str, caller: str) -> None:
    """Raises ``ValueError`` when a system's timebase is known and is not ``want``."""
    if kind is None or kind == want:
        return
    if want == DISCRETE:
        raise ValueError(
            f"{caller} needs a discrete-time system, got a continuous-time one: discretize it "
            f"first (upright.c2d(sys, dt)) or use the continuous-time function"
        )
    raise ValueError(
        f"{caller} needs a continuous-time system, got a discrete-time one (dt = {dt}): use the "
        f"discrete-time function"
    )


def rebuild(like: Any, a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, dt: float) -> Any:
    """A discrete system of the same kind as ``like`` (python-control, scipy, a tuple or
    ``upright.StateSpace``) holding the sampled matrices."""
    origin = _origin(like)
    if origin == "control":
        import control  # type: ignore

        kwargs = {}
        for label in ("inputs", "outputs", "states"):
            names = getattr(like, label[:-1] + "_labels", None)
            if names is not None and hasattr(like, "A"):
                kwargs[label] = list(names)
        out = control.ss(a, b, c, d, dt, **kwargs)
        return out if hasattr(like, "A") else control.tf(out)
    if origin == "scipy":
        from scipy import signal  # type: ignore

        out = signal.StateSpace(a, b, c, d, dt=dt)
        name = type(like).__name__
        if name.startswith("TransferFunction"):
            return out.to_tf()
        if name.startswith("ZerosPolesGain"):
            return out.to_zpk()
        return out
    if isinstance(like, tuple) and not isinstance(like, StateSpace):
        return (a, b, c, d, dt)
    return StateSpace(a, b, c, d, dt)
