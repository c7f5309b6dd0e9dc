"""The built-in robots' keywords that map onto their robot files (#12): each acts on the
simulation of the file as it says (rates, mount, friction, physics step)."""

import numpy as np

import upright


def test_mocap_hz_is_the_rate_of_the_files_own_rate_sensor():
    # phi is the one sensor doggo.toml samples at its own rate (rate_hz); at 200 Hz control a
    # 50 Hz MoCap is fresh every 4th period and the encoders every period.
    dog = upright.sim.Doggo(mocap_hz=50)
    fresh = np.array([(dog.step([0.0, 0.0]), dog.fresh.copy())[1] for _ in range(12)])
    assert fresh[:, 0].tolist() == [False, False, False, True] * 3
    assert fresh[:, 1:].all()


def test_the_stand_has_no_gravity_and_the_pinned_leg_is_held():
    # On the stand nothing moves the leg without a command; pinned, the physics' own holding
    # currents keep it at rest (to single precision, which the 52 1/s mode grows by e^1.3 in
    # these 25 ms) and without them (disabled) it falls.
    stand = upright.sim.Doggo(mount="stand", initial=[0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
    for _ in range(100):
        stand.step([0.0, 0.0])
    np.testing.assert_allclose(stand.state, [0.0, 0.0, 0.05, 0.0, 0.0, 0.0], atol=1e-6)
    pinned = upright.sim.Doggo()
    for _ in range(5):
        pinned.step([0.0, 0.0])
    assert np.max(np.abs(pinned.state)) < 1e-5
    off = upright.sim.Doggo(initial_pitch=0.005).rollout(lambda s: [0.0, 0.0], 1.0, stop_on_fall=False)
    assert abs(off["state"][-1, 2]) > 0.3


def test_friction_acts_on_each_actuators_joint():
    # A constant knee current on the stand: viscous friction on the knee slows it, and is on
    # record on the knee joint.
    def knee_rate(**kw):
        dog = upright.sim.Doggo(mount="stand", **kw)
        for _ in range(40):
            dog.step([1.0, 0.0])
        return dog.state[3], dog.effects

    free, none = knee_rate()
    braked, effects = knee_rate(friction=[{"viscous": 0.05}, None])
    assert none == [] and [(e["kind"], e["target"]) for e in effects] == [("coulomb_friction", "knee")]
    assert 0 < braked < 0.9 * free


def test_a_finer_physics_step_runs_the_same_robot():
    coarse = upright.sim.Bbot(initial_pitch=0.05)
    fine = upright.sim.Bbot(initial_pitch=0.05, max_physics_dt=2.5e-4)
    Ad, Bd = coarse.linearize(discrete=True)
    K = upright.dlqr(Ad, Bd, np.diag([1, 100, 0.1, 1, 0]), [[1e-4]])[0]
    a, b = coarse.rollout(K, 1.0), fine.rollout(K, 1.0)
    assert not a["fell"] and not b["fell"]
    # Four times the substeps, the same closed loop to a few percent of the tilt.
    assert np.max(np.abs(a["state"][:, 1] - b["state"][:, 1])) < 0.05 * 0.05
    assert not np.array_equal(a["state"], b["state"])
