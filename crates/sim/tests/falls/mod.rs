//! Fall times of the simulated robots with their motors off, shared by the tests that check them.

#![allow(dead_code)]

use upright_core::CommandFrame;
use upright_sim::{Bbot, BbotConfig, Doggo, DoggoConfig, DoggoState};

/// Tilt at rest at t = 0 (rad).
pub const START: f64 = 0.05;
/// Tilt whose crossing ends the fall (rad).
pub const END: f64 = 0.5;
/// Control rate of the falls: one physics step per control period, 1 ms.
const HZ: f64 = 1000.0;
/// Longest fall looked for (s).
const LIMIT_S: f64 = 3.0;

const OFF: CommandFrame<2> = CommandFrame {
    values: [0.0; 2],
    enable: false,
};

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

/// Bbot from `START` pitch at rest to `END`, every command disabled (s).
pub fn bbot_fall_time() -> f64 {
    let config = BbotConfig {
        control_hz: HZ,
        initial_pitch: START,
        ..BbotConfig::default()
    };
    let mut bot = Bbot::bbot(&config).expect("default Bbot builds");
    let start = (0.0, bot.plant().planar_state().pitch);
    crossing(
        || {
            bot.advance(&OFF).expect("stays finite");
            (bot.time(), bot.plant().planar_state().pitch)
        },
        start,
    )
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

/// Doggo pinned at the feet, the straight leg and body tilted by `START` at rest, every
/// command disabled: the time for `angle` to reach `END` (s).
pub fn doggo_fall_time(angle: DoggoAngle) -> f64 {
    let config = DoggoConfig {
        control_hz: HZ,
        initial: DoggoState {
            phi: START,
            ..DoggoState::default()
        },
        ..DoggoConfig::default()
    };
    let mut bot = Doggo::doggo(&config).expect("default Doggo builds");
    let read = move |s: DoggoState| match angle {
        DoggoAngle::Leg => s.phi - s.theta[0] - s.theta[1],
        DoggoAngle::Body => s.phi,
    };
    let start = (0.0, read(bot.plant().state()));
    crossing(
        || {
            bot.advance(&OFF).expect("stays finite");
            (bot.time(), read(bot.plant().state()))
        },
        start,
    )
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
