"""Type stubs of ``upright.sim``: the simulated robots.

``Robot(path, *, seed=None, initial_pitch=None, push_at_s=None, push_impulse=None)`` builds a
fixed-base robot from its files (robots/README.md); the keywords override the file's ``[sim]``
scenario (``push_impulse=0``: no push).

Keyword arguments of ``Bbot`` / ``Doggo`` (all optional; every effect is off unless named). A
number applies to every channel of its kind; a sequence gives one value per channel, ``None``
turning the effect off there.

- Run: ``control_hz`` (Bbot 80, Doggo 200), ``max_physics_dt`` (1e-3 s), ``seed`` (0),
  ``initial_pitch`` (rad), ``declared`` (False: effects are injected unannounced).
- Per actuator: ``deadband`` (width), ``saturation`` (limit), ``backlash`` (width), ``delay``
  (whole control samples), ``lag`` (time constant, s), in command units (PWM or A).
- Per sensor channel: ``sensor_noise`` (std), ``sensor_bias``, ``quantization`` (step),
  ``spikes`` ((probability, magnitude)), ``transport`` ((latency s, loss probability)).
- Plant: ``friction`` per wheel / motor (Coulomb level N·m, or ``{"coulomb", "viscous",
  "smoothing"}``; smoothing defaults to 0.1 rad/s), ``com_offset`` ((x, y, z) m of the body).
- Doggo only: ``mocap_hz`` (100), ``mount`` ('pinned' or 'stand'), ``initial`` (6-vector state;
  entries the simulation cannot start from are a ``ValueError`` naming them),
  ``report_conditions`` (True: start from the report's MoCap latency/loss, encoder spikes and
  0.0241 A deadband).
"""

import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base, final

__all__ = ["Robot", "Bbot", "Doggo", "sweep", "grid", "Sweep"]

_F64 = npt.NDArray[np.float64]
_Bool = npt.NDArray[np.bool_]
_Controller = Union[Callable[[_F64], npt.ArrayLike], npt.ArrayLike]

class EffectRecord(TypedDict):
    kind: str
    target: str
    parameters: Dict[str, float]
    declared: bool

class Rollout(TypedDict):
    t: _F64
    """(N,) sim time of each control instant (s)."""
    sensors: _F64
    """(N, sensors) the sensor frame at each instant (5 for Bbot and Doggo)."""
    fresh: _Bool
    """(N, sensors) which channels were fresh."""
    command: _F64
    """(N, actuators) what reached the motors from instant k to k + 1 (after the input
    effects and the drives' limits: 100 % PWM, the ODrive's 40 A)."""
    requested: _F64
    """(N, actuators) what the controller asked for from instant k to k + 1."""
    state: _F64
    """(N, n) the true state at each instant."""
    fell: bool
    """Whether the rollout ended at a fall (the true tilt past the safety layer's limit)."""
    fall_time: Optional[float]
    """Sim time of the fall (s), the instant after the last row; None without one."""
    fall_state: Optional[_F64]
    """(n,) the true state at the fall; None without one."""

@disjoint_base
class Robot:
    """A simulated robot run: a robot from its files, and the base class of ``Bbot`` and
    ``Doggo``.

    ``Robot(path)`` reads a robot TOML that names its URDF (fixed base) and runs its ``[sim]``
    scenario: the tilt ``initial_pitch`` on the tilt channel's state, and the push
    ``push_impulse`` at ``push_at_s``, which comes by itself during ``step``/``rollout``.
    Sensors, actuators and ``state_names`` are the file's. Commands are model inputs (one per
    ``lqr.r_diag`` entry), sent to each actuator as ``direction * scale * u[model_input]``
    clipped to its ``limit``. From the repository's root::

        rw = upright.sim.Robot("robots/reaction_wheel.toml")
        Ad, Bd = rw.linearize(discrete=True)       # (4, 4), (4, 1): the wheel current in A
        K, S, E = upright.dlqr(Ad, Bd, np.diag([100, 1e-4, 1, 1e-3]), [[0.01]])
        run = rw.rollout(K, 10.0)                  # balances through the push at 3 s

    A file that cannot be read raises ``OSError`` (``FileNotFoundError``); a wrong one
    ``ValueError`` naming the file, line and key.

    >>> bot = upright.sim.Bbot()
    >>> isinstance(bot, upright.sim.Robot)
    True
    """

    def __new__(
        cls,
        path: Union[str, "os.PathLike[str]"],
        *,
        seed: Optional[int] = None,
        initial_pitch: Optional[float] = None,
        push_at_s: Optional[float] = None,
        push_impulse: Optional[float] = None,
    ) -> "Robot": ...

    def step(self, command: npt.ArrayLike, enable: bool = True) -> _F64:
        """Applies ``command`` for one control period; returns the sensors at the next instant.

        Bbot takes one PWM for both wheels or ``[left, right]``; Doggo ``[knee, hip]`` in A;
        a robot file one value per model input.

        >>> bot = upright.sim.Bbot()
        >>> bot.step([0, 0]).shape, bot.time
        ((5,), 0.0125)
        """
    def rollout(self, controller: _Controller, seconds: float, *, stop_on_fall: bool = True) -> Rollout:
        """Closed loop for ``seconds`` from the current state: ``controller(sensors) -> command``
        or a gain ``K`` for ``u = -K x`` on ``state`` (Bbot 1×5 or 2×5, Doggo 2×6, a robot
        file model inputs × states).

        A fall ends it: at the first instant the true tilt is past the safety layer's limit
        (Bbot's pitch 0.6 rad, Doggo's phi 0.4 rad, a robot file's ``[safety] tilt_limit``),
        the loop stops without commanding it and ``fell``, ``fall_time``, ``fall_state`` say
        so (``stop_on_fall=False`` runs on). Ctrl-C stops it within 50 ms with
        ``KeyboardInterrupt``, whose ``.rollout`` holds the rows recorded so far.

        >>> bot = upright.sim.Bbot(initial_pitch=0.05)
        >>> run = bot.rollout(lambda sensors: [0.0, 0.0], 0.5)
        >>> run["state"].shape, bool(run["state"][-1, 1] > 0.05)   # falls forward
        ((40, 5), True)
        >>> run = upright.sim.Bbot(initial_pitch=0.05).rollout(lambda sensors: [0.0, 0.0], 5.0)
        >>> run["fell"], round(run["fall_time"], 4)
        (True, 0.5)
        """
    def reset(self, state: Optional[npt.ArrayLike] = None, seed: Optional[int] = None) -> None:
        """Starts again at time 0: the robot is rebuilt as constructed (with ``seed`` if given),
        then ``state`` (if given) assigned.

        >>> bot = upright.sim.Bbot(); _ = bot.step([0, 0])
        >>> bot.reset(state=[0, 0.1, 0, 0, 0]); bot.time, round(float(bot.state[1]), 6)
        (0.0, 0.1)
        """
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickling and ``copy.deepcopy``: rebuilt from the construction arguments, then the
        history since (steps, pushes, state assignments, linearizations) replayed, which gives
        the same run bit for bit; a copy takes as long as the history took to run."""
    def _replay(self, history: List[Tuple[Any, ...]]) -> None: ...
    def linearize(self, discrete: bool = False) -> Tuple[_F64, _F64]:
        """``(A, B)`` about upright at rest; ``discrete=True`` for the model sampled at ``dt``.

        A robot file's continuous model is the matrix logarithm of its sampled one
        (``c2d(A, B, dt)`` gives ``(Ad, Bd)`` back); ``ValueError`` if there is none.

        >>> A, B = upright.sim.Doggo().linearize()
        >>> A.shape, B.shape
        ((6, 6), (6, 2))
        """
    def push(self, impulse: float) -> None:
        """A horizontal impulse (N·s, +x = forward) on the body, felt by the next step (a robot
        file: on the link of the tilt channel's joint).

        >>> bot = upright.sim.Bbot()
        >>> bot.push(0.1); _ = bot.step([0, 0])
        >>> bool(bot.state[3] > 0)   # pitching forward
        True
        """
    @property
    def state(self) -> _F64:
        """True state in ``linearize()``'s coordinates (``state_names``). Assignable: time,
        effects and sensor streams go on, the sensors see it from the next step; an entry the
        physics cannot take is a ``ValueError`` naming it (the robot is then left as it was)."""
    @state.setter
    def state(self, x: npt.ArrayLike) -> None: ...
    @property
    def sensors(self) -> _F64:
        """The sensor frame at the current control instant."""
    @property
    def fresh(self) -> _Bool:
        """Which channels of ``sensors`` are fresh."""
    @property
    def time(self) -> float:
        """Sim time of the current control instant (s)."""
    @property
    def dt(self) -> float:
        """Control period (s)."""
    @property
    def command_limits(self) -> List[float]:
        """Largest |entry| of a ``step`` command the motors take unclipped (Bbot 885 PWM per
        wheel, Doggo 40 A, a robot file its actuators' limits in model-input units)."""
    @property
    def tilt_limit(self) -> Optional[Tuple[int, float]]:
        """``(state index, rad)`` of the fall check (the safety layer's tilt limit), or None."""
    @property
    def state_names(self) -> List[str]: ...
    @property
    def sensor_names(self) -> List[str]: ...
    @property
    def actuator_names(self) -> List[str]: ...
    @property
    def effects(self) -> List[EffectRecord]:
        """The effects that are on (identification ground truth)."""

@final
class Bbot(Robot):
    """Bbot on two XM430 wheels in PWM mode (±885 = ±100 % duty), IMU and wheel speeds.

    State ``[wheel_angle, pitch, wheel_rate, pitch_rate, voltage]``; model input: the PWM on
    both wheels.

    >>> bot = upright.sim.Bbot(initial_pitch=0.05, deadband=10.0)
    >>> Ad, Bd = bot.linearize(discrete=True)
    >>> K, S, E = upright.dlqr(Ad, Bd, np.diag([1, 100, 0.1, 1, 0]), [[1e-4]])
    >>> run = bot.rollout(K, 2.0)
    >>> bool(abs(run["state"][-1, 1]) < 0.01)
    True
    """

    def __new__(cls, **effects: Any) -> "Bbot": ...

@final
class Doggo(Robot):
    """Doggo balancing on its hind legs: foot pinned, ODrive current control at knee and hip.

    State ``[theta1, theta2, phi, theta1_rate, theta2_rate, phi_rate]``; inputs in A.

    >>> dog = upright.sim.Doggo(initial_pitch=0.005)
    >>> Ad, Bd = dog.linearize(discrete=True)
    >>> K, S, E = upright.dlqr(Ad, Bd, np.diag([1000, 1, 1, 1, 1, 1]), np.diag([100, 100]))
    >>> bool(np.max(np.abs(dog.rollout(K, 1.0)["state"][:, 2])) < 0.15)
    True
    """

    def __new__(cls, **effects: Any) -> "Doggo": ...

def _rebuild(kind: str, args: Any, history: List[Tuple[Any, ...]]) -> Robot:
    """Unpickles a robot (see ``Robot.__reduce__``)."""

class Sweep(Dict[str, Any]):
    """The stacked result of ``sweep``: ``cases``, ``t`` (rows,), ``steps``, ``fell``,
    ``fall_time`` (cases,), and ``sensors``, ``fresh``, ``command``, ``requested``, ``state``
    as (cases, rows, ...), NaN (``fresh`` False) after a fall."""

    def frame(self) -> Any:
        """A ``pandas.DataFrame``, one row per case (its keys, steps, fell, fall_time, peaks)."""

def grid(**axes: Any) -> List[Dict[str, Any]]:
    """The Cartesian product of the axes as a list of cases, last axis fastest.

    >>> [c["seed"] for c in upright.sim.grid(robot=["Bbot"], seed=range(3))]
    [0, 1, 2]
    """

def sweep(
    cases: Sequence[Mapping[str, Any]],
    seconds: float,
    *,
    executor: Any = None,
    max_workers: Optional[int] = None,
    stop_on_fall: bool = True,
) -> Sweep:
    """Runs the cases (``robot``: "Bbot", "Doggo", a robot file or a robot; ``K`` or a
    picklable ``controller``; optional ``push`` ``(time, impulse)`` and ``seconds``; other
    keys are the robot's keyword arguments) in parallel and stacks the rollouts. ``executor``:
    ``None`` a thread pool of ``max_workers`` threads (every core), ``"serial"``, or anything
    with ``map`` (``ProcessPoolExecutor``, ``multiprocessing.Pool``, Ray's ``Pool``).

    >>> bot = upright.sim.Bbot()
    >>> Ad, Bd = bot.linearize(discrete=True)
    >>> K = upright.dlqr(Ad, Bd, np.diag([1, 100, 0.1, 1, 0]), [[1e-4]])[0]
    >>> out = upright.sim.sweep(upright.sim.grid(K=[K], initial_pitch=[0.05, 0.7]), 1.0)
    >>> out["state"].shape, out["fell"].tolist()
    ((2, 80, 5), [False, True])
    """
