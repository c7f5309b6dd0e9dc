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


class Bbot(_sim._Builtin):
    """Bbot on its two XM430 wheels (PWM mode), an IMU and the wheel speeds: the robot file
    ``robots/bbot.toml`` (and ``bbot.urdf``, shipped in the package) at 80 Hz, simulated as any
    robot file is.

    Sensors: pitch, pitch_rate, yaw_rate, wheel_velocity_left, wheel_velocity_right. Commands:
    Goal PWM left, right (±885 = ±100 %), or one PWM for both. State: [wheel_angle, pitch,
    wheel_rate, pitch_rate, voltage]. Keyword arguments: ``control_hz`` (80),
    ``max_physics_dt`` (1e-3), ``seed``, ``initial_pitch``, ``declared`` (False), input effects
    ``deadband``, ``saturation``, ``backlash``, ``delay`` (samples), ``lag`` (s), sensor effects
    ``sensor_noise`` (std), ``sensor_bias``, ``quantization``, ``spikes`` ((probability,
    magnitude)), ``transport`` ((latency s, loss)), ``friction`` (N·m, or {coulomb, viscous,
    smoothing}), ``com_offset`` ((x, y, z) m). A number applies to every channel, a sequence
    gives one per channel (None = off).

    >>> bot = upright.sim.Bbot(initial_pitch=0.02, seed=1)
    >>> A, B = bot.linearize()
    >>> A.shape, B.shape
    ((5, 5), (5, 1))
    >>> bot.step([0.0, 0.0]).shape
    (5,)
    """

    def __new__(cls, **effects: Any) -> "Bbot":
        return super().__new__(cls, "Bbot", **effects)


class Doggo(_sim._Builtin):
    """Doggo balancing on its hind legs: the robot file ``robots/doggo.toml`` (the bent leg of
    ``doggo.urdf``, shipped in the package) pinned at the foot, ODrive current control at knee
    and hip (40 A, about the physics' own holding currents), body angle from motion capture.

    Sensors: phi (MoCap), theta1, theta2, theta1_rate, theta2_rate. Commands: knee and hip
    current (A). State: [theta1, theta2, phi, theta1_rate, theta2_rate, phi_rate]. Keyword
    arguments as ``Bbot`` (friction is per motor) plus ``mocap_hz`` (100), ``mount`` ('pinned'
    or 'stand'), ``initial`` (6-vector state), ``initial_pitch`` (phi at t = 0), and
    ``report_conditions=True`` (MoCap 50 ms late with 1.5 % loss, spiky encoder rates, the
    0.0241 A deadband) as the starting point.

    >>> dog = upright.sim.Doggo(initial_pitch=0.01)
    >>> Ad, Bd = dog.linearize(discrete=True)
    >>> Ad.shape, Bd.shape
    ((6, 6), (6, 2))
    >>> bool(max(abs(np.linalg.eigvals(Ad))) > 1)   # upright is unstable
    True
    """

    def __new__(cls, **effects: Any) -> "Doggo":
        return super().__new__(cls, "Doggo", **effects)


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
