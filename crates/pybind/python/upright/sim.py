"""upright.sim: the simulated robots (``upright-sim``: rapier3d physics built from the URDFs,
actuator models, sensor streams and unmodeled effects), stepped or rolled out from Python.

``Robot(path)`` builds any fixed-base robot from its files (a robot TOML naming its URDF, e.g.
``upright.sim.Robot("robots/cartpole.toml")``), with the sensors, actuators and states the file
declares; commands are its model inputs, ``linearize(discrete=True)`` the sampled model its
controller is designed on.
``Bbot(**effects)`` and ``Doggo(**effects)`` take the effects as keyword arguments
(``deadband=``, ``backlash=``, ``sensor_noise=``, ``seed=``, ``control_hz=``,
``initial_pitch=``, ...); ``step(command)`` returns the sensors at the next control instant,
``rollout(controller, seconds)`` runs a closed loop (a callable ``sensors -> command`` or a
gain ``K`` for ``u = -K x`` on ``state``), ``linearize()`` gives ``(A, B)`` about upright and
``push(impulse)`` shoves the body.

A rollout stops at a fall (the true tilt past the safety layer's limit: ``run["fell"]``,
``run["fall_time"]``); its ``command`` is what reached the motors, ``requested`` what the
controller asked for. Ctrl-C stops it (the ``KeyboardInterrupt`` carries the rows so far as
``.rollout``). ``reset(state=None, seed=None)`` starts again, ``state`` can be assigned, and
robots pickle and ``copy.deepcopy`` (rebuilt from their arguments and history, bit for bit), so
``multiprocessing`` and branching a run from a checkpoint work. ``sweep(grid(K=..., seed=...),
seconds)`` runs many rollouts in parallel (threads with the interpreter detached, or any
executor: processes, Ray) and stacks them into arrays.

Example
-------
>>> import numpy as np, upright
>>> bot = upright.sim.Bbot(initial_pitch=0.05)
>>> Ad, Bd = bot.linearize(discrete=True)
>>> K, S, E = upright.dlqr(Ad, Bd, np.diag([1, 100, 0.1, 1, 0]), [[1e-4]])
>>> run = bot.rollout(K, 2.0)
>>> bool(np.max(np.abs(run["state"][:, 1])) < 0.1)
True
"""

from typing import Any, Dict, List, Tuple, Union

from ._upright import sim as _sim

Robot = _sim.Robot
Bbot = _sim.Bbot
Doggo = _sim.Doggo

from ._sweep import Sweep, grid, sweep  # noqa: E402  (after the classes it builds)

__all__ = ["Robot", "Bbot", "Doggo", "sweep", "grid", "Sweep"]


def _rebuild(kind: str, args: Union[Dict[str, Any], Tuple[str, Dict[str, Any]]], history: List[tuple]) -> Any:
    """Unpickles a robot (its ``__reduce__``): builds it again from its construction arguments
    and replays what was done to it since, which gives the same run bit for bit."""
    if kind == "Robot":
        path, scenario = args  # type: ignore[misc]
        robot = Robot(path, **scenario)
    else:
        robot = {"Bbot": Bbot, "Doggo": Doggo}[kind](**args)
    robot._replay(history)
    return robot
