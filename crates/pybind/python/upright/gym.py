"""upright.gym: the simulated robots as Gymnasium environments (needs ``gymnasium``).

Importing it registers ``upright/Bbot-v0`` and ``upright/Doggo-v0``; ``make("robots/x.toml")``
makes the environment of any robot file (``gymnasium.make`` takes the same keywords).

- Observation: the sensor frame at the control instant (``robot.sensor_names``), float64, in
  the sensors' units: Bbot ``[pitch rad, pitch_rate rad/s, yaw_rate rad/s,
  wheel_velocity_left rad/s, wheel_velocity_right rad/s]``; Doggo ``[phi rad, theta1 rad,
  theta2 rad, theta1_rate rad/s, theta2_rate rad/s]``; ``observation="state"`` gives the true
  state instead (``robot.state_names``).
- Action: the command of one control period, float64, bounded by what reaches the motors
  unclipped (``robot.command_limits``): Bbot ``[left, right]`` PWM in ±885 (±100 % duty), Doggo
  ``[knee, hip]`` current in ±40 A, a robot file its model inputs.
- Reward: 1 for every control period survived (as ``CartPole-v1``).
- Termination: a fall, the true tilt past the safety layer's limit (Bbot's pitch 0.6 rad,
  Doggo's phi 0.4 rad, a file's ``[safety] tilt_limit``). Truncation: ``time_limit`` seconds
  of sim time (default 10).
- ``reset(seed=s)``: the robot is rebuilt with its random streams seeded from ``s`` and an
  initial tilt drawn uniformly in ``±initial_tilt`` rad (default 0.05) from the environment's
  generator, so a seed gives the same episode.

Example
-------
>>> import numpy as np, upright.gym
>>> env = upright.gym.BalanceEnv("Bbot")
>>> obs, info = env.reset(seed=1)
>>> obs.shape, env.action_space.shape
((5,), (2,))
>>> obs, reward, terminated, truncated, info = env.step(np.zeros(2))
>>> reward, terminated, truncated
(1.0, False, False)
"""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Tuple, Union

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError:  # pragma: no cover - exercised only without gymnasium
    raise ImportError("upright.gym needs gymnasium: pip install gymnasium") from None

from . import sim

__all__ = ["BalanceEnv", "make"]


class BalanceEnv(gymnasium.Env):
    """A robot kept upright: ``BalanceEnv("Bbot" | "Doggo" | path, *, time_limit=10.0,
    initial_tilt=0.05, observation="sensors", **robot_kwargs)``; ``robot_kwargs`` are the
    robot's (effects for Bbot and Doggo, e.g. ``sensor_noise=0.002``)."""

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        robot: Union[str, "os.PathLike[str]"] = "Bbot",
        *,
        time_limit: float = 10.0,
        initial_tilt: float = 0.05,
        observation: str = "sensors",
        render_mode: Optional[str] = None,
        **robot_kwargs: Any,
    ) -> None:
        if observation not in ("sensors", "state"):
            raise ValueError(f"observation must be 'sensors' or 'state', got {observation!r}")
        if render_mode is not None:
            raise ValueError("upright.gym environments do not render")
        if not (time_limit > 0 and np.isfinite(time_limit)):
            raise ValueError(f"time_limit must be positive and finite, got {time_limit!r}")
        for key in ("seed", "initial_pitch"):
            if key in robot_kwargs:
                raise ValueError(f"{key} is set by reset(seed=...): do not pass it")
        self._kind = robot
        self._kwargs = robot_kwargs
        self._observation = observation
        self.time_limit = float(time_limit)
        self.initial_tilt = float(initial_tilt)
        self.render_mode = render_mode
        self.robot = self._build(seed=0, tilt=0.0)
        tilt = self.robot.tilt_limit
        if tilt is None:
            raise ValueError(f"{robot}: the robot names no [safety] tilt_channel and tilt_limit: nothing to balance")
        self._tilt_index, self.tilt_limit = tilt
        n = len(self.robot.sensors) if observation == "sensors" else len(self.robot.state)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)
        limits = np.asarray(self.robot.command_limits, dtype=np.float64)
        self.action_space = spaces.Box(-limits, limits, dtype=np.float64)
        #: Names of the observation's and the action's entries.
        self.observation_names = self.robot.sensor_names if observation == "sensors" else self.robot.state_names
        self.action_names = self.robot.actuator_names if robot in ("Bbot", "Doggo") else [
            f"input{i}" for i in range(len(limits))
        ]

    def _build(self, seed: int, tilt: float) -> Any:
        if self._kind == "Bbot":
            return sim.Bbot(seed=seed, initial_pitch=tilt, **self._kwargs)
        if self._kind == "Doggo":
            return sim.Doggo(seed=seed, initial_pitch=tilt, **self._kwargs)
        return sim.Robot(self._kind, seed=seed, initial_pitch=tilt, **self._kwargs)

    def _obs(self) -> np.ndarray:
        return np.asarray(self.robot.sensors if self._observation == "sensors" else self.robot.state)

    def _info(self) -> Dict[str, Any]:
        return {"time": self.robot.time, "state": self.robot.state}

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        """Starts an episode: the robot rebuilt with a seed and an initial tilt drawn from the
        environment's generator (``options={"initial_tilt": rad}`` sets the tilt instead)."""
        super().reset(seed=seed)
        robot_seed = int(self.np_random.integers(0, 2**63 - 1))
        if options and "initial_tilt" in options:
            tilt = float(options["initial_tilt"])
        else:
            tilt = float(self.np_random.uniform(-self.initial_tilt, self.initial_tilt))
        self.robot = self._build(seed=robot_seed, tilt=tilt)
        return self._obs(), self._info()

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        """One control period with ``action``; ``(observation, reward, terminated, truncated,
        info)``, info holding ``time`` and the true ``state``."""
        self.robot.step(np.asarray(action, dtype=np.float64))
        x = self.robot.state
        terminated = bool(abs(x[self._tilt_index]) > self.tilt_limit)
        truncated = bool(not terminated and self.robot.time >= self.time_limit - 0.5 * self.robot.dt)
        return self._obs(), 1.0, terminated, truncated, self._info()


def make(robot: Union[str, "os.PathLike[str]"], **kwargs: Any) -> BalanceEnv:
    """The environment of a robot: ``make("robots/reaction_wheel.toml")``, ``make("Bbot")``."""
    return BalanceEnv(robot, **kwargs)


def _register() -> None:
    for name in ("Bbot", "Doggo"):
        env_id = f"upright/{name}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="upright.gym:BalanceEnv", kwargs={"robot": name})


_register()
