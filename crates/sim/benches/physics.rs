//! Physics steps per second of each robot file (Bbot, Doggo, the reaction wheel, the cart-pole)
//! in the generic simulation at 1 ms steps (target: ≥ 20,000/s on one core).
//!
//! Each iteration is one 1 kHz control period = one physics step, sensors and effects included.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
/// A robot file, at 1 kHz from its zero state (upright, at rest), motors on at zero command (on
/// top of any holding current): it stays up for a while, then falls (and a pendulum swings on
/// its free pivot), as MuJoCo's copy of the scene does (`mujoco_step.py`).
fn file_robot(c: &mut Criterion, name: &str) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(format!("{name}.toml"));
    let mut config = upright_robot::RobotConfig::from_path(&path).expect("the robot file reads");
    config.set_rate_hz(1000.0);
    config.sim.initial_pitch = 0.0;
    config.sim.push_impulse = None;
    let mut sim = upright_sim::RobotSim::new(&config).expect("the robot builds");
    let command = vec![0.0; sim.actuators()];
    let mut group = c.benchmark_group("physics");
    group.throughput(Throughput::Elements(1));
    group.bench_function(format!("{name}_step_1ms"), |b| {
        b.iter(|| sim.advance(&command, true).expect("stays finite"))
    });
    group.finish();
}

fn bbot(c: &mut Criterion) {
    file_robot(c, "bbot");
}

fn doggo(c: &mut Criterion) {
    file_robot(c, "doggo");
}

fn reaction_wheel(c: &mut Criterion) {
    file_robot(c, "reaction_wheel");
}

fn cartpole(c: &mut Criterion) {
    file_robot(c, "cartpole");
}

criterion_group!(benches, bbot, doggo, reaction_wheel, cartpole);
criterion_main!(benches);
