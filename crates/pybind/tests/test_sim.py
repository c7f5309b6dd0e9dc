"""upright.sim: the simulated Bbot and Doggo driven from Python.

The balance tests design the gain the way a user would, with ``upright.dlqr`` on the sim's own
``linearize()``, then roll out the closed loop and push the robot.
"""

import numpy as np
import pytest

import upright
import upright.sim

BBOT_Q = np.diag([1.0, 100.0, 0.1, 1.0, 0.0])
BBOT_R = np.array([[1e-4]])
DOGGO_Q = np.diag([1000.0, 1, 1, 1, 1, 1])
DOGGO_R = np.diag([100.0, 100.0])


def bbot_gain(bot):
    Ad, Bd = bot.linearize(discrete=True)
    K, _, E = upright.dlqr(Ad, Bd, BBOT_Q, BBOT_R)
    assert np.max(np.abs(E)) < 1
    return K


def doggo_gain(dog):
    Ad, Bd = dog.linearize(discrete=True)
    K, _, E = upright.dlqr(Ad, Bd, DOGGO_Q, DOGGO_R)
    assert np.max(np.abs(E)) < 1
    return K


# --- Bbot -------------------------------------------------------------------------------------


def test_bbot_linearization_is_an_unstable_wheeled_pendulum():
    bot = upright.sim.Bbot()
    A, B = bot.linearize()
    assert A.shape == (5, 5) and B.shape == (5, 1)
    assert bot.state_names == ["wheel_angle", "pitch", "wheel_rate", "pitch_rate", "voltage"]
    np.testing.assert_array_equal(A[:2, 2:4], np.eye(2))
    # Gravity tips the pitch over: one real eigenvalue in the right half plane.
    assert np.max(np.linalg.eigvals(A).real) > 1.0
    # Only the voltage state is driven by PWM directly.
    assert B[4, 0] > 0 and np.all(B[:4, 0] == 0)
    # discrete=True is the exact ZOH of the same model (probed on an identical fresh robot: the
    # contact solver's warm start makes a second probe of the same robot differ slightly).
    Ad, Bd = upright.sim.Bbot().linearize(discrete=True)
    Ad_ref, Bd_ref = upright.c2d(A, B, bot.dt)
    np.testing.assert_allclose(Ad, Ad_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(Bd, Bd_ref, rtol=1e-9, atol=1e-12)


def test_bbot_balances_under_dlqr_and_recovers_from_a_push():
    bot = upright.sim.Bbot(initial_pitch=0.05)
    K = bbot_gain(bot)
    # linearize() put the robot back where it was.
    assert bot.state[1] == pytest.approx(0.05, abs=1e-6)
    settle = bot.rollout(K, 2.0)
    assert settle["t"].shape == (160,) and settle["state"].shape == (160, 5)
    pitch = settle["state"][:, 1]
    assert pitch[0] == pytest.approx(0.05, abs=1e-6)
    assert np.max(np.abs(pitch)) <= 0.0501
    assert abs(pitch[-1]) < 0.005
    # The IMU pitch channel agrees with the true pitch (no sensor effects).
    np.testing.assert_allclose(settle["sensors"][:, 0], pitch, atol=1e-9)

    bot.push(0.2)  # N·s forward, 0.15 m/s on the 1.3 kg robot
    after = bot.rollout(K, 4.0)
    pitch = after["state"][:, 1]
    assert 0.05 < np.max(np.abs(pitch)) < 0.2, np.max(np.abs(pitch))
    assert abs(pitch[-1]) < 0.01
    assert abs(after["state"][-1, 2]) < 0.2  # wheels stopped
    assert after["t"][0] == pytest.approx(2.0)
    # The requested command is the gain's: u = -K x on both wheels; what reached the servos is
    # that within 100 % PWM (no input effects here).
    np.testing.assert_allclose(after["requested"][:, 0], -(after["state"] @ K.T)[:, 0], rtol=1e-12)
    np.testing.assert_array_equal(after["requested"][:, 0], after["requested"][:, 1])
    np.testing.assert_array_equal(after["command"], np.clip(after["requested"], -885.0, 885.0))


def test_a_callable_controller_gives_the_same_loop_as_the_gain():
    K = bbot_gain(upright.sim.Bbot())
    a = upright.sim.Bbot(initial_pitch=0.03)
    b = upright.sim.Bbot(initial_pitch=0.03)
    seen = []

    def controller(sensors):
        seen.append(sensors.copy())
        return -K @ b.state

    ra = a.rollout(K, 1.0)
    rb = b.rollout(controller, 1.0)
    assert len(seen) == 80 and seen[0].shape == (5,)
    np.testing.assert_allclose(ra["state"], rb["state"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ra["sensors"], rb["sensors"], rtol=1e-9, atol=1e-12)


def test_bbot_falls_without_control():
    bot = upright.sim.Bbot(initial_pitch=0.05)
    run = bot.rollout(lambda sensors: [0.0, 0.0], 1.0)
    assert np.max(np.abs(run["state"][:, 1])) > 0.5


def test_step_advances_one_control_period_and_returns_the_sensors():
    bot = upright.sim.Bbot(control_hz=200)
    assert bot.dt == pytest.approx(0.005) and bot.time == 0.0
    y = bot.step(np.array([0, 0]))  # integer array accepted
    assert y.shape == (5,) and y.dtype == np.float64
    assert bot.time == pytest.approx(0.005)
    np.testing.assert_array_equal(bot.sensors, y)
    assert bot.fresh.dtype == bool and bot.fresh.all()
    bot.step(100.0)  # one PWM for both wheels
    bot.step([50, -50], enable=False)
    assert bot.sensor_names[0] == "pitch" and bot.actuator_names == ["pwm_left", "pwm_right"]


def test_effects_are_recorded_and_act():
    bot = upright.sim.Bbot(deadband=20.0, backlash=[None, 5.0], sensor_noise=[0.01, None, None, None, None], seed=3)
    kinds = [(e["kind"], e["target"]) for e in bot.effects]
    assert kinds == [
        ("deadband", "pwm_left"),
        ("deadband", "pwm_right"),
        ("backlash", "pwm_right"),
        ("noise", "pitch"),
    ]
    assert bot.effects[0]["parameters"] == {"width": 20.0} and bot.effects[0]["declared"] is False
    assert upright.sim.Bbot(deadband=1.0, declared=True).effects[0]["declared"] is True
    # A command inside the deadband does nothing; the noise reaches the pitch channel only.
    quiet = upright.sim.Bbot(deadband=200.0)
    for _ in range(10):
        quiet.step([150.0, 150.0])
    assert abs(quiet.state[2]) < 1e-6
    y = bot.step([0.0, 0.0])
    assert abs(y[0] - bot.state[1]) > 1e-5


def test_the_seed_makes_noise_reproducible():
    def noisy(seed):
        bot = upright.sim.Bbot(sensor_noise=0.01, seed=seed)
        return np.array([bot.step([0.0, 0.0]) for _ in range(5)])

    np.testing.assert_array_equal(noisy(7), noisy(7))
    assert not np.allclose(noisy(7), noisy(8))


# --- Doggo ------------------------------------------------------------------------------------


def test_doggo_linearization_shape_and_open_loop_instability():
    dog = upright.sim.Doggo()
    A, B = dog.linearize()
    assert A.shape == (6, 6) and B.shape == (6, 2)
    np.testing.assert_array_equal(A[:3, 3:], np.eye(3))
    assert np.max(np.linalg.eigvals(A).real) > 1.0
    assert np.linalg.matrix_rank(B[3:], 1e-9) == 2
    Ad, Bd = dog.linearize(discrete=True)
    assert Ad.shape == (6, 6) and Bd.shape == (6, 2)
    assert np.max(np.abs(np.linalg.eigvals(Ad))) > 1.0
    # Open loop, it falls from 5 mrad.
    dog = upright.sim.Doggo(initial_pitch=0.005)
    run = dog.rollout(lambda sensors: np.zeros(2), 1.0)
    assert np.max(np.abs(run["state"][:, 2])) > 0.3


def test_doggo_balances_under_dlqr():
    dog = upright.sim.Doggo(initial_pitch=0.005)
    K = doggo_gain(dog)
    run = dog.rollout(K, 3.0)
    assert run["state"].shape == (600, 6) and run["command"].shape == (600, 2)
    assert np.max(np.abs(run["state"][:, 2])) < 0.15
    assert np.max(np.abs(run["state"][-1])) < 1e-3


def test_doggo_push_tips_the_body_forward():
    a, b = upright.sim.Doggo(), upright.sim.Doggo()
    b.push(0.05)
    a.step([0.0, 0.0])
    b.step([0.0, 0.0])
    # Unpushed it stays at rest, held by the knee's holding current to f32 round-off.
    assert a.state[5] == pytest.approx(0.0, abs=1e-7)
    assert b.state[5] > 1e-4


def test_doggo_report_conditions():
    kinds = {(e["kind"], e["target"]) for e in upright.sim.Doggo(report_conditions=True).effects}
    assert ("deadband", "current_knee") in kinds and ("deadband", "current_hip") in kinds
    assert len(kinds) == 5


# --- bad input --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, error, text",
    [
        ({"unknown": 1}, TypeError, "unexpected keyword argument 'unknown'"),
        ({"deadband": "wide"}, TypeError, "deadband"),
        ({"deadband": [1.0, 2.0, 3.0]}, ValueError, "expected 2"),
        ({"deadband": float("nan")}, ValueError, "not finite"),
        ({"deadband": -1.0}, ValueError, "deadband"),
        ({"control_hz": 0}, ValueError, "control_hz"),
        ({"seed": -1}, ValueError, "seed"),
        ({"seed": 1.5}, TypeError, "seed"),
        ({"delay": 0.5}, TypeError, "delay"),
        ({"spikes": (0.1,)}, ValueError, "spikes"),
        ({"com_offset": (0.0, 0.0)}, ValueError, "com_offset"),
        ({"friction": {"coulomb": 0.1, "stiction": 1}}, ValueError, "stiction"),
        ({"declared": "yes"}, TypeError, "declared"),
    ],
)
def test_bad_keywords(kwargs, error, text):
    with pytest.raises(error, match=text):
        upright.sim.Bbot(**kwargs)


def test_bad_doggo_keywords():
    with pytest.raises(ValueError, match="mount"):
        upright.sim.Doggo(mount="table")
    with pytest.raises(ValueError, match="initial"):
        upright.sim.Doggo(initial=[0.0, 0.0])
    with pytest.raises(TypeError, match="report_conditions"):
        upright.sim.Doggo(report_conditions="yes")
    with pytest.raises(TypeError, match="unexpected keyword argument 'initial_phi'"):
        upright.sim.Doggo(initial_phi=0.1)


def test_bad_commands_and_rollouts():
    bot = upright.sim.Bbot()
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        bot.step([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="not finite"):
        bot.step([float("nan"), 0.0])
    with pytest.raises(TypeError):
        bot.step(["a", "b"])
    with pytest.raises(ValueError, match="K has shape"):
        bot.rollout(np.zeros((1, 4)), 1.0)
    with pytest.raises(ValueError, match="seconds"):
        bot.rollout(np.zeros((1, 5)), float("nan"))
    with pytest.raises(ValueError, match="returned 3 values"):
        bot.rollout(lambda s: [0.0, 0.0, 0.0], 0.1)
    with pytest.raises(ValueError, match="not finite"):
        bot.rollout(lambda s: [float("inf"), 0.0], 0.1)
    with pytest.raises(ZeroDivisionError):
        bot.rollout(lambda s: 1 / 0, 0.1)
    with pytest.raises(TypeError, match="callable"):
        bot.rollout("K", 0.1)
    with pytest.raises(ValueError, match="impulse"):
        bot.push(float("nan"))
    dog = upright.sim.Doggo()
    with pytest.raises(ValueError, match="expected 2 entries"):
        dog.step([0.0])
    with pytest.raises(ValueError, match="K has shape"):
        dog.rollout(np.zeros((1, 6)), 0.1)
    # Nothing above advanced the robots by more than the successful steps.
    assert bot.time == 0.0 and dog.time == 0.0
