"""``upright.sim.sweep``: many rollouts (gains, seeds, effects, robot variants) run in parallel
and stacked into arrays.

A gain rollout runs with the interpreter detached (in 50 ms slices), so the default executor, a
thread pool with one thread per core, runs that many robots at once. Any object with
``map(fn, iterable)`` can take its place: a ``concurrent.futures`` executor (threads or
processes), a ``multiprocessing.Pool``, or ``ray.util.multiprocessing.Pool`` for a Ray cluster;
cases and robots pickle (a robot is rebuilt from its arguments and history), so the same sweep
runs unchanged on each.
"""

from __future__ import annotations

import itertools
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence

import numpy as np

#: The keys of a case that are not robot keyword arguments.
_CASE_KEYS = ("robot", "K", "controller", "push", "seconds")
#: Per-row arrays of a rollout, stacked as (cases, rows, ...).
_ROW_KEYS = ("sensors", "fresh", "command", "requested", "state")


def grid(**axes: Iterable[Any]) -> List[Dict[str, Any]]:
    """The Cartesian product of ``axes`` as a list of cases, last axis fastest.

    >>> [c["seed"] for c in upright.sim.grid(robot=["Bbot"], seed=range(3))]
    [0, 1, 2]
    """
    names = list(axes)
    values = [list(v) for v in axes.values()]
    return [dict(zip(names, combo)) for combo in itertools.product(*values)]


def _build(case: Mapping[str, Any]) -> Any:
    """The robot of a case: a robot object (a copy: the case's is left as it is), ``"Bbot"``,
    ``"Doggo"`` or a robot file's path, with the case's other keys as keyword arguments."""
    import copy

    from . import sim

    robot = case.get("robot", "Bbot")
    kwargs = {k: v for k, v in case.items() if k not in _CASE_KEYS}
    if isinstance(robot, sim.Robot):
        if kwargs:
            raise ValueError(f"sweep: a case with a robot object cannot set {sorted(kwargs)}")
        return copy.deepcopy(robot)
    if robot == "Bbot":
        return sim.Bbot(**kwargs)
    if robot == "Doggo":
        return sim.Doggo(**kwargs)
    if isinstance(robot, (str, os.PathLike)):
        return sim.Robot(robot, **kwargs)
    raise TypeError(f"sweep: a case's robot is 'Bbot', 'Doggo', a robot file's path or a robot, got {robot!r}")


def run_case(case: Mapping[str, Any], seconds: float, stop_on_fall: bool = True) -> Dict[str, Any]:
    """Runs one case: builds its robot, applies its ``push`` (``(time s, impulse N s)``:
    the loop runs to ``time``, pushes, and runs on) and rolls out its gain ``K`` (or picklable
    ``controller``) for ``seconds`` (or the case's own ``seconds``). For workers: module level,
    so that process pools can pickle it."""
    robot = _build(case)
    controller = case.get("controller", case.get("K"))
    if controller is None:
        raise ValueError("sweep: every case needs a gain 'K' or a 'controller'")
    seconds = float(case.get("seconds", seconds))
    push = case.get("push")
    if push is None:
        return robot.rollout(controller, seconds, stop_on_fall=stop_on_fall)
    at, impulse = push
    first = robot.rollout(controller, min(float(at), seconds), stop_on_fall=stop_on_fall)
    if first["fell"]:
        return first
    robot.push(float(impulse))
    rest = robot.rollout(controller, seconds - len(first["t"]) * robot.dt, stop_on_fall=stop_on_fall)
    joined = {k: np.concatenate([first[k], rest[k]]) for k in ("t",) + _ROW_KEYS}
    joined.update(fell=rest["fell"], fall_time=rest["fall_time"], fall_state=rest["fall_state"])
    return joined


def _run_star(job: tuple) -> Dict[str, Any]:
    return run_case(*job)


def _on_threads(jobs: List[tuple], workers: int) -> List[Dict[str, Any]]:
    """The jobs on a thread pool. Ctrl-C (or any exception) cancels the jobs not yet started and
    is raised at once; the rollouts already running end on their own, in the background."""
    pool = ThreadPoolExecutor(max_workers=workers)
    try:
        runs = list(pool.map(_run_star, jobs))
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return runs


def _stack(runs: Sequence[Mapping[str, Any]], key: str) -> np.ndarray:
    """``(cases, rows, ...)``, shorter runs (a fall) padded with NaN (False for ``fresh``)."""
    rows = max(len(r["t"]) for r in runs)
    first = np.asarray(runs[0][key])
    widths = {np.shape(r[key])[1:] for r in runs}
    if len(widths) > 1:
        raise ValueError(
            f"sweep: the cases' robots differ in size ({key} rows {sorted(widths)}): sweep each robot separately"
        )
    fill: Any = False if first.dtype == bool else np.nan
    out = np.full((len(runs), rows) + first.shape[1:], fill, dtype=first.dtype)
    for i, r in enumerate(runs):
        out[i, : len(r["t"])] = r[key]
    return out


class Sweep(dict):
    """The stacked result of ``sweep``: a dict of arrays, and ``frame()`` for a per-case table.

    ``cases`` (the list given), ``t`` (rows,) of the longest run, ``steps`` (cases,) rows each
    run has, ``fell`` (cases,), ``fall_time`` (cases,) (NaN without a fall), and ``sensors``,
    ``fresh``, ``command``, ``requested``, ``state`` stacked as (cases, rows, ...) with rows
    after a fall NaN (``fresh`` False).
    """

    def frame(self) -> Any:
        """A ``pandas.DataFrame`` with a row per case: its keys (arrays summarized by shape),
        ``steps``, ``fell``, ``fall_time`` and the largest |state| of each state entry."""
        import pandas as pd  # type: ignore  # only when a table is asked for

        rows = []
        for i, case in enumerate(self["cases"]):
            row = {
                k: (v if np.ndim(v) == 0 or isinstance(v, str) else f"array{np.shape(v)}")
                for k, v in case.items()
            }
            row.update(steps=int(self["steps"][i]), fell=bool(self["fell"][i]), fall_time=self["fall_time"][i])
            peak = np.nanmax(np.abs(self["state"][i]), axis=0) if self["steps"][i] else []
            for j, v in enumerate(peak):
                row[f"max_abs_state_{j}"] = float(v)
            rows.append(row)
        return pd.DataFrame(rows)


def sweep(
    cases: Sequence[Mapping[str, Any]],
    seconds: float,
    *,
    executor: Any = None,
    max_workers: Optional[int] = None,
    stop_on_fall: bool = True,
) -> Sweep:
    """Runs ``cases`` (dicts, e.g. from ``grid``) for ``seconds`` each, in parallel, and stacks
    the rollouts.

    A case names its ``robot`` (``"Bbot"`` (default), ``"Doggo"``, a robot file's path, or a
    robot object, copied), its gain ``K`` (or a picklable ``controller``), optionally a
    ``push`` ``(time, impulse)`` and its own ``seconds``; every other key is a keyword argument
    of the robot (``seed``, effects such as ``sensor_noise``, ``initial_pitch``, ...).

    ``executor``: ``None`` runs on a thread pool of ``max_workers`` (default: every core)
    threads, which run gain rollouts truly in parallel; ``"serial"`` runs in this thread; or any
    object with ``map(fn, iterable)`` (``concurrent.futures.ProcessPoolExecutor``,
    ``multiprocessing.Pool``, ``ray.util.multiprocessing.Pool``). The result is the same arrays
    whichever runs it.

    >>> bot = upright.sim.Bbot()
    >>> Ad, Bd = bot.linearize(discrete=True)
    >>> K = upright.dlqr(Ad, Bd, np.diag([1, 100, 0.1, 1, 0]), [[1e-4]])[0]
    >>> out = upright.sim.sweep(upright.sim.grid(K=[K], initial_pitch=[0.05, 0.7]), 1.0)
    >>> out["state"].shape, out["fell"].tolist()
    ((2, 80, 5), [False, True])
    """
    cases = [dict(c) for c in cases]
    if not cases:
        raise ValueError("sweep: no cases")
    jobs = [(c, float(seconds), bool(stop_on_fall)) for c in cases]
    if executor == "serial":
        runs = [_run_star(j) for j in jobs]
    elif executor is None:
        runs = _on_threads(jobs, max_workers or os.cpu_count() or 1)
    elif hasattr(executor, "map"):
        runs = list(executor.map(_run_star, jobs))
    else:
        raise TypeError(f"sweep: executor must be None, 'serial' or have map(fn, iterable), got {executor!r}")
    longest = max(runs, key=lambda r: len(r["t"]))
    out = Sweep(
        cases=cases,
        t=np.asarray(longest["t"]),
        steps=np.array([len(r["t"]) for r in runs]),
        fell=np.array([bool(r["fell"]) for r in runs]),
        fall_time=np.array([np.nan if r["fall_time"] is None else r["fall_time"] for r in runs]),
    )
    for key in _ROW_KEYS:
        out[key] = _stack(runs, key)
    return out
