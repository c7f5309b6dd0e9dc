"""MuJoCo's time per 1 ms step on upright's URDF files, the scenes the `physics` criterion bench
steps (crates/sim/benches/physics.rs), for scripts/bench_sim_vs_mujoco.sh to print beside it.

- Bbot: the URDF with a free joint on the body and a ground plane, settled on its wheels; the
  servos enabled at zero PWM are the back-EMF damping k_t*k_e/R on each wheel joint.
- Doggo: the URDF (feet pinned by its `foot` hinge) with gravity off, as `Mount::Stand` lies it
  on its side so that it does not fall during a long run.

- The reaction wheel and the cart-pole (robots that are files only): their URDF as it is, from
  the zero configuration (upright, at rest), motors at zero: they stay up a while, then fall and
  swing, as upright's copy of the scene does.

All at MuJoCo's defaults otherwise (Euler, Newton solver, pyramidal cones). Two figures each:
`mj_step(m, d, nstep)` in batches (MuJoCo's C loop alone), and one `mj_step` call per step from
Python (what a Python control loop pays). Prints `name median_us` lines.

    python mujoco_step.py ROBOTS_DIR [--batches 200] [--batch 1000]
"""

import argparse
import math
import pathlib
import statistics
import sys
import time

import mujoco

DT = 1e-3
# XM430-W210 datasheet, as upright_sim::Xm430Params: 3.0 N·m stall at 12 V, 77 rpm no load.
STALL_NM, RATED_V, NO_LOAD = 3.0, 12.0, 77.0 * 2.0 * math.pi / 60.0
BACK_EMF_DAMPING = (STALL_NM / RATED_V) * (RATED_V / NO_LOAD)


def bbot(robots):
    spec = mujoco.MjSpec.from_file(str(robots / "bbot.urdf"))
    spec.body("body").add_freejoint()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[50, 50, 0.1])
    for name in ("wheel_left_joint", "wheel_right_joint"):
        spec.joint(name).damping = BACK_EMF_DAMPING
    spec.option.timestep = DT
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[2] = 0.04  # the axle one wheel radius up
    mujoco.mj_step(model, data, nstep=500)  # settle onto the wheels, as upright does
    return model, data


def doggo(robots):
    spec = mujoco.MjSpec.from_file(str(robots / "doggo.urdf"))
    spec.option.timestep = DT
    spec.option.gravity = [0.0, 0.0, 0.0]
    model = spec.compile()
    return model, mujoco.MjData(model)


def file_robot(name):
    def build(robots):
        spec = mujoco.MjSpec.from_file(str(robots / f"{name}.urdf"))
        spec.option.timestep = DT
        model = spec.compile()
        return model, mujoco.MjData(model)

    return build


def median_us(step, batches, batch):
    """Median over `batches` of the time per step (µs) of `step(batch)`."""
    step(batch)  # warm up
    samples = []
    for _ in range(batches):
        t0 = time.perf_counter_ns()
        step(batch)
        samples.append((time.perf_counter_ns() - t0) / batch / 1000.0)
    return statistics.median(samples)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", type=pathlib.Path)
    parser.add_argument("--batches", type=int, default=200)
    parser.add_argument("--batch", type=int, default=1000)
    args = parser.parse_args(argv)
    print(f"mujoco {mujoco.__version__}")
    scenes = (
        ("bbot", bbot),
        ("doggo", doggo),
        ("reaction_wheel", file_robot("reaction_wheel")),
        ("cartpole", file_robot("cartpole")),
    )
    for name, build in scenes:
        model, data = build(args.robots)

        def c_loop(n, model=model, data=data):
            mujoco.mj_step(model, data, nstep=n)

        def python_loop(n, model=model, data=data):
            for _ in range(n):
                mujoco.mj_step(model, data)

        c = median_us(c_loop, args.batches, args.batch)
        py = median_us(python_loop, args.batches, args.batch)
        print(f"{name}.mj_step_nstep {c:.2f}")
        print(f"{name}.mj_step_python {py:.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
