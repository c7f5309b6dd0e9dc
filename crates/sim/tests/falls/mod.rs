//! Fall times of the simulated robots with their motors off, shared by the tests that check them.
//! Every robot is its files (robots/*.toml and their URDFs) in the generic simulation.

#![allow(dead_code)]

use upright_robot::RobotConfig;
use upright_sim::RobotSim;

/// Tilt at rest at t = 0 (rad).
pub const START: f64 = 0.05;
/// Tilt whose crossing ends the fall (rad).
pub const END: f64 = 0.5;
/// Control rate of the falls: one physics step per control period, 1 ms.
const HZ: f64 = 1000.0;
/// Longest fall looked for (s).
const LIMIT_S: f64 = 3.0;

/// The time at which `angle` (called once per control instant, after each `advance`) first
/// reaches `END` in magnitude, interpolated between instants.
fn crossing(mut advance: impl FnMut() -> (f64, f64), start: (f64, f64)) -> f64 {
    let mut last = start;
    loop {
        let now = advance();
        if now.1.abs() >= END {
            return last.0 + (now.0 - last.0) * (END - last.1.abs()) / (now.1.abs() - last.1.abs());
        }
        assert!(now.0 < LIMIT_S, "no fall to {END} rad within {LIMIT_S} s");
        last = now;
    }
}

/// The robot file `robots/<file>`.
fn robot(file: &str) -> RobotConfig {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(file);
    RobotConfig::from_path(&path).expect("the robot file reads")
}

/// `config`'s simulation at `HZ` from `START` at rest on the state `tilt` (the others zero),
/// every command disabled: the time for `angle` of the state to reach `END` (s).
fn fall(mut config: RobotConfig, tilt: usize, angle: impl Fn(&[f64]) -> f64) -> f64 {
    config.set_rate_hz(HZ);
    config.sim.push_at_s = None;
    let mut sim = RobotSim::new(&config).expect("the robot builds");
    let mut x = vec![0.0; config.states.len()];
    x[tilt] = START;
    sim.plant_mut().set_state(&x);
    let off = vec![0.0; sim.actuators()];
    let start = (0.0, angle(&sim.plant().state()));
    crossing(
        || {
            sim.advance(&off, false).expect("stays finite");
            (sim.time(), angle(&sim.plant().state()))
        },
        start,
    )
}

/// Bbot (robots/bbot.toml) from `START` pitch at rest to `END`, every command disabled (s).
pub fn bbot_fall_time() -> f64 {
    fall(robot("bbot.toml"), 1, |x| x[1])
}

/// Which angle of Doggo ends its fall.
#[derive(Clone, Copy, Debug)]
pub enum DoggoAngle {
    /// The leg's tilt at the foot (the shank from vertical, φ − θ1 − θ2): it reaches `END`
    /// before the knee meets its joint stop.
    Leg,
    /// The body angle φ: it reaches `END` only after the knee has hit its −2 rad stop.
    Body,
}

/// Doggo (robots/doggo.toml) pinned at the feet, the body tilted by `START` at rest (the knee
/// and hip at their standing angles), every command disabled: the time for `angle` to reach
/// `END` (s). State [θ1 θ2 φ θ̇1 θ̇2 φ̇].
pub fn doggo_fall_time(angle: DoggoAngle) -> f64 {
    fall(robot("doggo.toml"), 2, move |x| match angle {
        DoggoAngle::Leg => x[2] - x[0] - x[1],
        DoggoAngle::Body => x[2],
    })
}

/// A robot that is files only (`robots/<file>`): its growth rate (1/s) from the sampled
/// linearization at the file's loop rate, and its fall time with every motor off from `START`
/// at rest on the tilt channel's state to `END` (s).
pub fn file_robot_figures(file: &str) -> (f64, f64) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(file);
    let config = upright_robot::RobotConfig::from_path(&path).expect("the robot file reads");
    let tilt = config
        .sensors
        .iter()
        .find(|s| Some(&s.name) == config.safety.tilt_channel.as_ref())
        .and_then(|s| s.state)
        .expect("a tilt channel on a state");
    let mut sim = upright_sim::RobotSim::new(&config).expect("the robot builds");
    let model = sim.linearize();
    let growth = model
        .ad
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm().ln() / model.dt)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut x = vec![0.0; config.states.len()];
    x[tilt] = START;
    sim.plant_mut().set_state(&x);
    let off = vec![0.0; sim.actuators()];
    let start = (0.0, START);
    let fall = crossing(
        || {
            sim.advance(&off, false).expect("stays finite");
            (sim.time(), sim.plant().state()[tilt])
        },
        start,
    );
    (growth, fall)
}
