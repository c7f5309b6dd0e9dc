"""``upright.sim.Robot(path)``: robots that exist only as files (a TOML naming its URDF).

The truth each test holds the simulation to is independent of it: the growth rate of the upright
equilibrium from the rigid-body mechanics of the URDF's numbers (robots/README.md), the ZOH
relation between the continuous and the sampled model, and balance under a discrete LQR designed
on the sampled model with ``upright.dlqr``.
"""

from pathlib import Path

import numpy as np
import pytest

import upright

ROBOTS = Path(__file__).resolve().parents[3] / "robots"
CARTPOLE = ROBOTS / "cartpole.toml"
REACTION_WHEEL = ROBOTS / "reaction_wheel.toml"
G = 9.81


def cartpole_growth_rate():
    """Cart M = 0.60 kg free on its rail, pole m = 0.15 kg with its centre of mass l = 0.25 m up
    (I_c = 0.003125 kg m^2): lambda^2 = m l g (M + m) / ((M + m)(I_c + m l^2) - m^2 l^2)."""
    cart, m, l, ic = 0.60, 0.15, 0.25, 0.003125
    return np.sqrt(m * l * G * (cart + m) / ((cart + m) * (ic + m * l * l) - (m * l) ** 2))


def reaction_wheel_growth_rate():
    """Pendulum 0.40 kg, centre of mass 0.172 m up (I_c = 0.00141 kg m^2), wheel 0.20 kg at
    0.20 m spinning freely: lambda^2 = (m_p l_p + m_w l_w) g / (I_c + m_p l_p^2 + m_w l_w^2)."""
    torque = (0.40 * 0.172 + 0.20 * 0.20) * G
    inertia = 0.00141 + 0.40 * 0.172**2 + 0.20 * 0.20**2
    return np.sqrt(torque / inertia)


# name: (file, analytic growth rate 1/s, tilt state index, the file's [lqr] q_diag and r_diag,
# the file's [sim] initial_pitch)
ROBOT_FILES = {
    "cartpole": (CARTPOLE, cartpole_growth_rate(), 1, [10.0, 100.0, 1.0, 1.0], [1.0], 0.05),
    "reaction_wheel": (
        REACTION_WHEEL,
        reaction_wheel_growth_rate(),
        0,
        [100.0, 1e-4, 1.0, 1e-3],
        [0.01],
        0.05,
    ),
}


@pytest.mark.parametrize("name", sorted(ROBOT_FILES))
def test_the_sampled_model_grows_at_the_rigid_body_rate(name):
    path, analytic, _, _, _, _ = ROBOT_FILES[name]
    robot = upright.sim.Robot(path)
    ad, bd = robot.linearize(discrete=True)
    assert ad.shape == (4, 4) and bd.shape == (4, 1)
    rate = np.log(np.max(np.abs(np.linalg.eigvals(ad)))) / robot.dt
    assert rate == pytest.approx(analytic, rel=0.005)
    # The robot is where it was: linearizing does not move it.
    assert robot.time == 0.0


@pytest.mark.parametrize("name", sorted(ROBOT_FILES))
def test_the_continuous_model_is_the_sampled_ones_zoh_counterpart(name):
    path, analytic, _, _, _, _ = ROBOT_FILES[name]
    robot = upright.sim.Robot(path)
    a, b = robot.linearize()
    ad, bd = robot.linearize(discrete=True)
    assert np.max(np.linalg.eigvals(a).real) == pytest.approx(analytic, rel=0.005)
    ad2, bd2 = upright.c2d(a, b, robot.dt)
    np.testing.assert_allclose(ad2, ad, atol=1e-9)
    np.testing.assert_allclose(bd2, bd, atol=1e-9 * max(1.0, np.max(np.abs(bd))))
    # Positions integrate velocities: the kinematic rows are exact.
    assert a[0, 2] == pytest.approx(1.0, abs=1e-6) and a[1, 3] == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("name", sorted(ROBOT_FILES))
def test_dlqr_on_the_sampled_model_balances_ten_seconds_through_the_files_push(name):
    path, _, tilt, q, r, initial = ROBOT_FILES[name]
    robot = upright.sim.Robot(path)
    assert robot.state[tilt] == pytest.approx(initial)
    ad, bd = robot.linearize(discrete=True)
    k, _, poles = upright.dlqr(ad, bd, np.diag(q), np.diag(r))
    assert np.max(np.abs(poles)) < 1.0
    run = robot.rollout(k, 10.0)
    steps = round(10.0 / robot.dt)
    assert run["state"].shape == (steps, 4) and run["command"].shape == (steps, 1)
    assert run["sensors"].shape == (steps, 4) and run["fresh"].dtype == np.bool_
    angle = run["state"][:, tilt]
    rate = run["state"][:, tilt + 2]
    t = run["t"]
    # The file's push comes at 3 s: the tilt rate jumps there and nowhere near it before.
    at = np.searchsorted(t, 3.0)
    jump = np.abs(np.diff(rate))
    assert np.argmax(jump[at - 50 :]) + at - 50 in (at - 1, at, at + 1)
    peak = np.max(np.abs(angle[at:]))
    assert 0.005 < peak < 0.3, peak
    assert abs(robot.state[tilt]) < 0.005 and abs(robot.state[tilt + 2]) < 0.05
    assert robot.time == pytest.approx(10.0)


def test_the_callable_controller_and_the_gain_give_the_same_loop():
    by_gain = upright.sim.Robot(CARTPOLE, push_impulse=0.0)
    ad, bd = by_gain.linearize(discrete=True)
    k, _, _ = upright.dlqr(ad, bd, np.diag([10.0, 100.0, 1.0, 1.0]), np.diag([1.0]))
    gain = by_gain.rollout(k, 1.0)
    by_call = upright.sim.Robot(CARTPOLE, push_impulse=0.0)
    call = by_call.rollout(lambda sensors: -k @ by_call.state, 1.0)
    # The same loop up to the rounding of -K x (nalgebra's sum order against numpy's).
    np.testing.assert_allclose(gain["state"], call["state"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(gain["command"], call["command"], rtol=0, atol=1e-9)


def test_step_names_and_frames_come_from_the_file():
    robot = upright.sim.Robot(CARTPOLE)
    assert robot.state_names == ["cart_position", "pole_angle", "cart_velocity", "pole_rate"]
    assert robot.sensor_names == ["cart_position", "pole_angle", "cart_velocity", "pole_rate"]
    assert robot.actuator_names == ["belt_current"]
    assert robot.dt == pytest.approx(1 / 200) and robot.effects == []
    assert robot.sensors.shape == (4,) and robot.fresh.shape == (4,)
    frame = robot.step([0.0])
    assert frame.shape == (4,) and robot.fresh.all()
    assert robot.time == pytest.approx(robot.dt)
    # Without control the pole falls away from upright, the way it leans.
    for _ in range(40):
        robot.step([0.0])
    assert robot.state[1] > 0.06
    # Torque off for a period is accepted too.
    robot.step([0.0], enable=False)
    assert isinstance(robot, upright.sim.Robot)
    assert "Robot('cartpole', t=" in repr(robot)


def test_commands_are_clipped_to_the_actuators_limit():
    robot = upright.sim.Robot(CARTPOLE, initial_pitch=0.0, push_impulse=0.0)
    big = robot.rollout(lambda s: [1e3], 0.05)["command"]
    assert np.all(big == 2.3)   # the XM430-W210's stall current, `limit` in the file


def test_push_acts_on_the_tilt_link_and_rest_stays_rest():
    still = upright.sim.Robot(REACTION_WHEEL, initial_pitch=0.0, push_impulse=0.0)
    for _ in range(10):
        still.step([0.0])
    assert np.max(np.abs(still.state)) < 1e-9
    pushed = upright.sim.Robot(REACTION_WHEEL, initial_pitch=0.0, push_impulse=0.0)
    pushed.push(0.1)
    pushed.step([0.0])
    # 0.1 N s at the pendulum's centre of mass: about 0.8 rad/s (robots/reaction_wheel.toml).
    assert 0.3 < abs(pushed.state[2]) < 2.0


def test_the_scenario_keywords_override_the_file():
    robot = upright.sim.Robot(CARTPOLE, initial_pitch=-0.02, seed=3)
    assert robot.state[1] == pytest.approx(-0.02)
    with pytest.raises(ValueError, match="initial_pitch"):
        upright.sim.Robot(CARTPOLE, initial_pitch=5.0)
    with pytest.raises(ValueError, match="push_impulse"):
        upright.sim.Robot(CARTPOLE, push_impulse=float("nan"))


def test_bad_commands_and_gains():
    robot = upright.sim.Robot(REACTION_WHEEL)
    with pytest.raises(ValueError, match=r"shape \(2,\), expected 1 entries, one per model input"):
        robot.step([0.0, 0.0])
    with pytest.raises(ValueError, match="not finite"):
        robot.step([float("nan")])
    with pytest.raises(ValueError, match="K has shape"):
        robot.rollout(np.zeros((2, 4)), 0.1)
    with pytest.raises(ValueError, match="returned 2 values"):
        robot.rollout(lambda s: [0.0, 0.0], 0.1)
    assert robot.time == 0.0


def _copy(tmp_path, source, edit):
    """A copy of robot file `source` in `tmp_path` with its URDF named by absolute path."""
    text = source.read_text()
    urdf = source.with_suffix(".urdf")
    text = text.replace(f'urdf = "{urdf.name}"', f'urdf = "{urdf.as_posix()}"')
    path = tmp_path / source.name
    path.write_text(edit(text))
    return path


def test_a_copied_file_runs_and_bad_files_raise_with_file_and_key(tmp_path):
    same = _copy(tmp_path, CARTPOLE, lambda t: t)
    assert upright.sim.Robot(same).state_names[1] == "pole_angle"
    unknown_key = _copy(tmp_path, CARTPOLE, lambda t: t.replace("seed = 1", "seed = 1\nsede = 2"))
    with pytest.raises(ValueError, match="sede") as e:
        upright.sim.Robot(unknown_key)
    assert "cartpole.toml" in str(e.value)
    no_joint = _copy(
        tmp_path, CARTPOLE, lambda t: t.replace('joint = "cart"\nmotor', 'joint = "carriage"\nmotor')
    )
    with pytest.raises(ValueError, match="carriage") as e:
        upright.sim.Robot(no_joint)
    assert "joint" in str(e.value) and "cartpole.toml" in str(e.value)
    out_of_range = _copy(tmp_path, CARTPOLE, lambda t: t.replace("rate_hz = 200.0", "rate_hz = -1.0"))
    with pytest.raises(ValueError, match="rate_hz") as e:
        upright.sim.Robot(out_of_range)
    assert "cartpole.toml:" in str(e.value)   # with its line
    with pytest.raises(FileNotFoundError, match="nothing.toml"):
        upright.sim.Robot(tmp_path / "nothing.toml")


def test_bbot_from_its_files_is_a_floating_base_on_two_wheels():
    # robots/bbot.toml names its URDF and states: the generic simulation builds the floating base
    # on its two wheels, with one unstable tilt mode (6.32 1/s with the servos' back-EMF).
    bot = upright.sim.Robot(ROBOTS / "bbot.toml")
    a, b = bot.linearize(discrete=True)
    assert a.shape == (5, 5) and b.shape == (5, 1)
    growth = np.log(np.abs(np.linalg.eigvals(a))).max() * 1000.0
    assert 6.0 < growth < 6.7, growth
