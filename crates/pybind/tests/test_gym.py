"""upright.gym (#16): Gymnasium environments of the simulated robots pass gymnasium's env
checker, reset reproducibly from a seed, terminate on a fall and truncate at the time limit."""

from pathlib import Path

import numpy as np
import pytest

import gymnasium  # in test.sh's requirements: missing, these tests fail, never skip
from gymnasium.utils.env_checker import check_env

import upright
import upright.gym  # noqa: E402

REACTION_WHEEL = Path(__file__).resolve().parents[3] / "robots" / "reaction_wheel.toml"


@pytest.mark.parametrize("robot", ["Bbot", "Doggo", str(REACTION_WHEEL)])
def test_the_env_checker_passes(robot):
    env = upright.gym.make(robot)
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (len(env.robot.sensor_names),)
    assert np.all(env.action_space.high == env.robot.command_limits)


def test_registered_ids_make_the_built_in_robots():
    env = gymnasium.make("upright/Doggo-v0", time_limit=0.5)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (5,) and env.unwrapped.robot.dt == pytest.approx(0.005)
    assert env.action_space.high.tolist() == [40.0, 40.0]
    bbot = gymnasium.make("upright/Bbot-v0")
    assert bbot.action_space.high.tolist() == [885.0, 885.0]


def _episode(env, seed, policy, steps):
    obs, info = env.reset(seed=seed)
    seen = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        seen.append(obs)
        if terminated or truncated:
            break
    return np.array(seen), terminated, truncated, info


def test_a_seed_gives_the_same_episode():
    rng_policy = lambda obs, info: np.array([30.0, -30.0])
    a = _episode(upright.gym.BalanceEnv("Bbot", sensor_noise=0.003), 7, rng_policy, 50)
    b = _episode(upright.gym.BalanceEnv("Bbot", sensor_noise=0.003), 7, rng_policy, 50)
    c = _episode(upright.gym.BalanceEnv("Bbot", sensor_noise=0.003), 8, rng_policy, 50)
    assert np.array_equal(a[0], b[0])
    assert not np.array_equal(a[0], c[0])
    # The initial tilt is drawn within +-initial_tilt.
    env = upright.gym.BalanceEnv("Bbot", initial_tilt=0.02)
    for seed in range(5):
        _, info = env.reset(seed=seed)
        assert abs(info["state"][1]) <= 0.02


def test_a_fall_terminates_and_the_time_limit_truncates():
    env = upright.gym.BalanceEnv("Bbot", time_limit=1.0)
    env.reset(seed=0, options={"initial_tilt": 0.1})
    for k in range(1000):
        _, reward, terminated, truncated, info = env.step(np.zeros(2))
        assert reward == 1.0 and not truncated
        if terminated:
            break
    assert terminated and abs(info["state"][1]) > 0.6 and k < 80
    # Balanced by an LQR on the true state: truncated after 1 s (80 periods), never terminated.
    env = upright.gym.BalanceEnv("Bbot", time_limit=1.0, observation="state")
    Ad, Bd = env.robot.linearize(discrete=True)
    K = upright.dlqr(Ad, Bd, np.diag([1, 100, 0.1, 1, 0]), [[1e-4]])[0]
    seen, terminated, truncated, info = _episode(env, 1, lambda x, i: np.repeat(-(K @ x), 2), 1000)
    assert truncated and not terminated and len(seen) == 81
    assert info["time"] == pytest.approx(1.0)


def test_bad_environments():
    with pytest.raises(ValueError, match="observation"):
        upright.gym.BalanceEnv("Bbot", observation="pixels")
    with pytest.raises(ValueError, match="set by reset"):
        upright.gym.BalanceEnv("Bbot", seed=3)
