"""Simulation you can drive (#16): reset and a settable state, the initial state honoured in
full, a fall ends a rollout with its time, the logged command is what reached the motors,
Ctrl-C stops a gain rollout without losing its rows, and robots pickle and deep-copy into
bit-identical continuations."""

import copy
import os
import pickle
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import upright

ROBOTS = Path(__file__).resolve().parents[3] / "robots"
REACTION_WHEEL = ROBOTS / "reaction_wheel.toml"


def _bbot_gain(bot):
    Ad, Bd = bot.linearize(discrete=True)
    return upright.dlqr(Ad, Bd, np.diag([1, 100, 0.1, 1, 0]), [[1e-4]])[0]


def _doggo_gain(dog):
    Ad, Bd = dog.linearize(discrete=True)
    return upright.dlqr(Ad, Bd, np.diag([1000.0, 1, 1, 1, 1, 1]), np.diag([100.0, 100.0]))[0]


def _same_run(a, b):
    for key in ("t", "sensors", "fresh", "command", "requested", "state"):
        assert np.array_equal(a[key], b[key]), key


def test_reset_starts_the_run_again_bit_for_bit():
    bot = upright.sim.Bbot(initial_pitch=0.05, seed=4, sensor_noise=0.002)
    K = _bbot_gain(bot)
    first = bot.rollout(K, 1.0)
    bot.reset()
    assert bot.time == 0.0
    # The reset robot has not been linearized; its run equals a fresh robot's run.
    fresh = upright.sim.Bbot(initial_pitch=0.05, seed=4, sensor_noise=0.002)
    _same_run(bot.rollout(K, 1.0), fresh.rollout(K, 1.0))
    assert first["state"].shape == (80, 5)
    # A new seed is the constructor's seed.
    bot.reset(seed=9)
    other = upright.sim.Bbot(initial_pitch=0.05, seed=9, sensor_noise=0.002)
    _same_run(bot.rollout(K, 0.5), other.rollout(K, 0.5))


def test_state_can_be_assigned_and_reset_to():
    bot = upright.sim.Bbot()
    x = np.array([0.1, 0.05, 0.2, -0.3, 1.0])
    bot.state = x
    np.testing.assert_allclose(bot.state, x, rtol=0, atol=1e-6)  # the physics is in f32
    bot.step([0.0, 0.0])
    bot.reset(state=[0.0, 0.02, 0.0, 0.0, 0.0])
    assert bot.time == 0.0
    np.testing.assert_allclose(bot.state, [0.0, 0.02, 0.0, 0.0, 0.0], rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match=r"state has shape \(3,\), expected \(5,\)"):
        bot.state = [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match=r"state\[1\] is not finite"):
        bot.state = [0.0, float("nan"), 0.0, 0.0, 0.0]


def test_doggo_initial_state_is_honoured_in_full():
    # Positions and rates: the state reads back as given (the physics is in f32) before any step.
    wanted = [0.01, 0.02, 0.03, 0.1, 0.2, 0.3]
    dog = upright.sim.Doggo(initial=wanted)
    np.testing.assert_allclose(dog.state, wanted, rtol=1e-6, atol=1e-6)
    # The rates reach the physics: one period later each angle is ahead of the same start at
    # rest by about its rate times the period.
    still = upright.sim.Doggo(initial=wanted[:3] + [0.0, 0.0, 0.0])
    dog.step([0.0, 0.0])
    still.step([0.0, 0.0])
    ahead = (dog.state[:3] - still.state[:3]) / dog.dt
    np.testing.assert_allclose(ahead, wanted[3:], rtol=0.05)
    # The same run bit for bit as a robot reset to that state, and as a pickled copy of it.
    K = _doggo_gain(upright.sim.Doggo())
    started = upright.sim.Doggo(initial=wanted, seed=3).rollout(K, 0.5)
    reset = upright.sim.Doggo(seed=3)
    reset.reset(state=wanted)
    _same_run(started, reset.rollout(K, 0.5))
    copied = pickle.loads(pickle.dumps(upright.sim.Doggo(initial=wanted, seed=3)))
    _same_run(started, copied.rollout(K, 0.5))
    # Assigning a state with rates is honoured too, mid-run.
    dog.state = wanted
    np.testing.assert_allclose(dog.state, wanted, rtol=1e-6, atol=1e-6)


def test_a_fall_ends_the_rollout_with_its_time():
    bot = upright.sim.Bbot(initial_pitch=0.05)
    run = bot.rollout(np.zeros((1, 5)), 5.0)
    assert run["fell"] is True
    n = len(run["t"])
    assert 0 < n < 400
    # It stopped at the first instant past the 0.6 rad tilt limit, without commanding it.
    assert run["fall_time"] == pytest.approx(n * bot.dt)
    assert abs(run["fall_state"][1]) > 0.6
    assert np.all(np.abs(run["state"][:, 1]) <= 0.6)
    assert bot.time == pytest.approx(run["fall_time"])
    np.testing.assert_array_equal(bot.state, run["fall_state"])
    # The same fall, driven by a callable.
    other = upright.sim.Bbot(initial_pitch=0.05)
    by_callable = other.rollout(lambda s: [0.0, 0.0], 5.0)
    assert by_callable["fell"] and by_callable["fall_time"] == run["fall_time"]
    # stop_on_fall=False runs on; a balanced run does not fall.
    on = upright.sim.Bbot(initial_pitch=0.05).rollout(np.zeros((1, 5)), 5.0, stop_on_fall=False)
    assert len(on["t"]) == 400 and on["fell"] is False and on["fall_time"] is None
    bot = upright.sim.Bbot(initial_pitch=0.05)
    balanced = bot.rollout(_bbot_gain(bot), 2.0)
    assert balanced["fell"] is False and len(balanced["t"]) == 160


def test_the_logged_command_is_what_reached_the_motors():
    bot = upright.sim.Bbot(initial_pitch=0.2, saturation=100.0)
    run = bot.rollout(_bbot_gain(bot), 1.0)
    req, cmd = run["requested"], run["command"]
    assert np.max(np.abs(req)) > 100.0
    np.testing.assert_array_equal(cmd, np.clip(req, -100.0, 100.0))
    # Beyond 100 % PWM the servo's own limit holds.
    bot = upright.sim.Bbot()
    run = bot.rollout(lambda s: [2000.0, -2000.0], 0.1, stop_on_fall=False)
    assert np.all(run["requested"] == [2000.0, -2000.0])
    assert np.all(run["command"] == [885.0, -885.0])
    # Doggo's ODrive current limit (40 A) and a two-sample delay: the motors get the command
    # of two periods before.
    dog = upright.sim.Doggo(delay=2)
    u = [[1.0, -1.0], [2.0, 50.0], [3.0, 0.5], [4.0, 0.25]]
    it = iter(u)
    run = dog.rollout(lambda s: next(it), 4 * dog.dt, stop_on_fall=False)
    np.testing.assert_array_equal(run["requested"], u)
    np.testing.assert_array_equal(run["command"], [[0, 0], [0, 0], [1.0, -1.0], [2.0, 40.0]])


def _interrupt_once_running(robot):
    """Sends SIGINT once the rollout holds the robot (its attributes are then borrowed)."""

    def watch():
        while True:
            try:
                robot.time
            except RuntimeError:
                break
            time.sleep(0.001)
        os.kill(os.getpid(), signal.SIGINT)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return thread


@pytest.mark.skipif(os.name != "posix", reason="SIGINT from a thread needs POSIX")
def test_ctrl_c_stops_a_gain_rollout_and_keeps_its_rows(sigint_raises):
    dog = upright.sim.Doggo(initial_pitch=0.005)
    K = _doggo_gain(dog)
    seconds = 3600.0
    watcher = _interrupt_once_running(dog)
    with pytest.raises(KeyboardInterrupt) as info:
        dog.rollout(K, seconds, stop_on_fall=False)
    watcher.join()
    partial = info.value.rollout
    n = len(partial["t"])
    assert 0 < n < seconds / dog.dt
    # The robot is where the loop stopped, and the rows are the run up to there.
    assert dog.time == pytest.approx(n * dog.dt)
    assert partial["state"].shape == (n, 6) and partial["command"].shape == (n, 2)
    replay = upright.sim.Doggo(initial_pitch=0.005)
    replay.linearize(discrete=True)
    np.testing.assert_array_equal(replay.rollout(K, n * dog.dt)["state"], partial["state"])


@pytest.mark.parametrize("make", ["bbot", "doggo", "file"])
def test_pickle_and_deepcopy_continue_bit_for_bit(make):
    if make == "bbot":
        robot = upright.sim.Bbot(initial_pitch=0.05, seed=2, sensor_noise=0.003, delay=1)
        K = _bbot_gain(robot)
    elif make == "doggo":
        robot = upright.sim.Doggo(initial_pitch=0.01, report_conditions=True)
        K = _doggo_gain(robot)
    else:
        robot = upright.sim.Robot(str(REACTION_WHEEL))
        Ad, Bd = robot.linearize(discrete=True)
        K = upright.dlqr(Ad, Bd, np.eye(Ad.shape[0]), np.eye(Bd.shape[1]))[0]
    robot.rollout(K, 0.5)
    robot.push(0.02)
    robot.step(-(K @ robot.state))
    copies = [pickle.loads(pickle.dumps(robot)), copy.deepcopy(robot)]
    for c in copies:
        assert type(c) is type(robot) and c.time == robot.time
        np.testing.assert_array_equal(c.state, robot.state)
        np.testing.assert_array_equal(c.sensors, robot.sensors)
    runs = [r.rollout(K, 1.0) for r in [robot] + copies]
    for other in runs[1:]:
        _same_run(runs[0], other)


def test_a_copy_branches_from_a_checkpoint():
    bot = upright.sim.Bbot(initial_pitch=0.05)
    K = _bbot_gain(bot)
    bot.rollout(K, 0.5)
    checkpoint = copy.deepcopy(bot)
    pushed = bot.rollout(lambda s: -(K @ bot.state), 0.0)  # nothing: zero periods
    assert len(pushed["t"]) == 0
    bot.push(0.1)
    a = bot.rollout(K, 1.0)
    b = checkpoint.rollout(K, 1.0)
    assert not a["fell"] and not b["fell"] and checkpoint.time == bot.time
    assert np.max(np.abs(a["state"][:, 1] - b["state"][:, 1])) > 0.01
    # Going back to the checkpoint again gives the unpushed branch, bit for bit.
    _same_run(copy.deepcopy(checkpoint).rollout(K, 0.5), copy.deepcopy(checkpoint).rollout(K, 0.5))
