"""MuJoCo's figures for upright's robots, from the same URDF files: an independent engine.

For Bbot, Doggo and the two robots that are files only with the motors off (free joints, no drive, no damping) it prints, one
`name value` pair a line on stdout (read by crates/sim/tests/mujoco_comparison.rs):

- the open-loop unstable eigenvalue about upright (1/s): the largest real part of log(z)/dt over
  the eigenvalues z of MuJoCo's own discrete-time linearization (mjd_transitionFD, centred
  differences) at the upright equilibrium;
- the fall time (s) from a small tilt at rest to a large one, linearly interpolated between
  physics steps (for Doggo the leg's tilt at the foot; the body angle's fall, which ends
  against the joint stops, is printed as `doggo.body_fall_time`).

What the URDF lacks for the scenario is added as upright's simulation adds it: Bbot gets a
floating base (a free joint) and a ground plane under its sphere wheels, and settles onto them
before anything is measured; Doggo's URDF already pins the feet to its `world` link (the sim's
`Mount::PinnedFoot`, a fixed root). Bbot is also linearized with the servos' back-EMF damping
k_t*k_e/R on each wheel (passed by the caller), the torque-on, zero-PWM case.

    python compare.py ROBOTS_DIR [--wheel-damping NMS_PER_RAD] [--dt S]
"""

import argparse
import math
import pathlib
import sys

import mujoco
import numpy as np

START = 0.05
END = 0.5
SETTLE_S = 0.5


def bbot_model(urdf, dt, wheel_damping=0.0):
    """Bbot on a ground plane with a floating base; `wheel_damping` on both wheel joints."""
    spec = mujoco.MjSpec.from_file(str(urdf))
    spec.body("body").add_freejoint()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[50, 50, 0.1])
    for name in ("wheel_left_joint", "wheel_right_joint"):
        spec.joint(name).damping = wheel_damping
    spec.option.timestep = dt
    return spec.compile()


def doggo_model(urdf, dt):
    """Doggo as its URDF has it: the feet pinned to the world by the `foot` hinge."""
    spec = mujoco.MjSpec.from_file(str(urdf))
    spec.option.timestep = dt
    return spec.compile()


def pitch(data, body):
    """Tilt of a body's z axis toward +x (rad), as upright's `pitch_of`."""
    z = data.xmat[body].reshape(3, 3)[:, 2]
    return math.atan2(z[0], z[2])


def settled_bbot(model):
    """Bbot upright at rest on its wheels after the soft contacts took the weight."""
    data = mujoco.MjData(model)
    mujoco.mj_resetData(model, data)
    # The axle one wheel radius above the ground: the free joint's origin is on the axle.
    data.qpos[2] = model.geom_size[model.body_geomadr[model.body("wheel_left").id]][0]
    for _ in range(round(SETTLE_S / model.opt.timestep)):
        mujoco.mj_step(model, data)
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    return data


def tilt_bbot(model, data, angle):
    """Rotates the body about the axle (its frame origin) by `angle` about y, at rest."""
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.array([0.0, 1.0, 0.0]), angle)
    data.qpos[3:7] = quat
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)


def unstable_eigenvalue(model, data):
    """Largest growth rate (1/s) of MuJoCo's discrete linearization at `data`'s state."""
    nx = 2 * model.nv + model.na
    a = np.zeros((nx, nx))
    mujoco.mjd_transitionFD(model, data, 1e-6, True, a, None, None, None)
    z = np.linalg.eigvals(a)
    return float(np.max(np.log(z.astype(complex)).real) / model.opt.timestep)


def fall_time(model, data, angle, limit_s=3.0):
    """Time (s) for `angle(data)` to go from its value now to END in magnitude, interpolated."""
    t, last = 0.0, float(angle(data))
    while t < limit_s:
        mujoco.mj_step(model, data)
        now = float(angle(data))
        if abs(now) >= END:
            return t + model.opt.timestep * (END - abs(last)) / (abs(now) - abs(last))
        t, last = t + model.opt.timestep, now
    raise RuntimeError(f"did not reach {END} rad in {limit_s} s")


def bbot_figures(urdf, dt, wheel_damping):
    model = bbot_model(urdf, dt)
    body = model.body("body").id
    data = settled_bbot(model)
    eig = unstable_eigenvalue(model, data)
    tilt_bbot(model, data, START)
    fall = fall_time(model, data, lambda d: pitch(d, body))
    damped = bbot_model(urdf, dt, wheel_damping)
    eig_damped = unstable_eigenvalue(damped, settled_bbot(damped))
    return {
        "eigenvalue_free": eig,
        "eigenvalue_back_emf": eig_damped,
        "fall_time": fall,
    }


def tilted_doggo(model):
    """The whole leg and body tilted at the foot by START, at rest (theta = 0), motors off."""
    data = mujoco.MjData(model)
    data.qpos[model.joint("foot").qposadr[0]] = START
    mujoco.mj_forward(model, data)
    return data


def doggo_figures(urdf, dt):
    """Doggo's growth rate and two falls: the leg's tilt at the foot, and the body angle phi.

    The growth rate is taken in the standing posture (zero joint angles, the knee bent by the
    URDF's joint origins) held by the constant generalized forces that keep it at rest
    (mj_inverse at zero acceleration: the motors' holding torques, upright's
    `RobotSim::holding_commands`); the knee's is printed as `doggo.holding_torque_knee` (N m).

    The falls are with the motors off. The leg buckles faster than the body tips: the knee
    reaches its stop while phi is still small, so phi's fall to 0.5 rad mostly happens against
    the joint stops, whose impact the URDF does not describe (MuJoCo's default limit is a 20 ms
    spring the knee overshoots). The leg's tilt at the foot reaches 0.5 rad before any stop:
    the fall that the URDF alone determines.
    """
    model = doggo_model(urdf, dt)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    data.qacc[:] = 0.0
    mujoco.mj_inverse(model, data)
    hold = data.qfrc_inverse.copy()
    data.qfrc_applied[:] = hold
    mujoco.mj_forward(model, data)
    eig = unstable_eigenvalue(model, data)
    knee = model.joint("knee").dofadr[0]
    foot = model.joint("foot").qposadr[0]
    leg = fall_time(model, tilted_doggo(model), lambda d: d.qpos[foot])
    body = model.body("body").id
    phi = fall_time(model, tilted_doggo(model), lambda d: pitch(d, body))
    return {
        "eigenvalue_free": eig,
        "holding_torque_knee": float(hold[knee]),
        "fall_time": leg,
        "body_fall_time": phi,
    }


def file_robot_figures(urdf, tilt_joint, dt):
    """A fixed-base robot that is files only (robots/reaction_wheel.*, robots/cartpole.*), as its
    URDF has it (the root link welded to the world), every joint free: the growth rate about the
    zero configuration and the fall of `tilt_joint` from START to END."""
    spec = mujoco.MjSpec.from_file(str(urdf))
    spec.option.timestep = dt
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    eig = unstable_eigenvalue(model, data)
    tilt = model.joint(tilt_joint).qposadr[0]
    data.qpos[tilt] = START
    mujoco.mj_forward(model, data)
    fall = fall_time(model, data, lambda d: d.qpos[tilt])
    return {"eigenvalue_free": eig, "fall_time": fall}


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", type=pathlib.Path, help="the directory of bbot.urdf, doggo.urdf")
    parser.add_argument("--wheel-damping", type=float, default=0.0)
    parser.add_argument("--dt", type=float, default=1e-4, help="MuJoCo's time step (s)")
    args = parser.parse_args(argv)
    print(f"mujoco {mujoco.__version__}")
    print(f"dt {args.dt!r}")
    print(f"fall {START!r} {END!r}")
    robots = {
        "bbot": bbot_figures(args.robots / "bbot.urdf", args.dt, args.wheel_damping),
        "doggo": doggo_figures(args.robots / "doggo.urdf", args.dt),
        "reaction_wheel": file_robot_figures(args.robots / "reaction_wheel.urdf", "pivot", args.dt),
        "cartpole": file_robot_figures(args.robots / "cartpole.urdf", "pole", args.dt),
    }
    for robot, figures in robots.items():
        for name, value in figures.items():
            print(f"{robot}.{name} {value!r}")


if __name__ == "__main__":
    main(sys.argv[1:])
