"""Unpickling upright's filters, safety layers and MPCs: each is built again from its construction
arguments and replays its history (the Rust objects have no state that can be saved, but they
are deterministic, so the copy is the same bit for bit)."""

from typing import Any, Dict, List, Sequence

from . import _upright


def kalman(
    steady: bool,
    A: Any,
    B: Any,
    C: Any,
    Q: Any,
    R: Any,
    x0: Any,
    P0: Any,
    gate: Any,
    resync_after: int,
    history: List[tuple],
) -> "_upright.Kalman":
    """A ``Kalman`` (see ``Kalman.__reduce__``)."""
    if steady:
        kf = _upright.Kalman.steady_state(A, B, C, Q, R, x0, gate=gate, resync_after=resync_after)
    else:
        kf = _upright.Kalman(A, B, C, Q, R, x0, P0, gate=gate, resync_after=resync_after)
    kf._replay(history)
    return kf


def safety(args: Sequence[Any], history: List[tuple]) -> "_upright.Safety":
    """A ``Safety`` (see ``Safety.__reduce__``)."""
    layer = _upright.Safety(*args)
    layer._replay(history)
    return layer


def mpc(args: Sequence[Any], kwargs: Dict[str, Any], history: List[tuple]) -> "_upright.Mpc":
    """An ``Mpc`` (see ``Mpc.__reduce__``)."""
    controller = _upright.Mpc(*args, **kwargs)
    controller._replay(history)
    return controller
