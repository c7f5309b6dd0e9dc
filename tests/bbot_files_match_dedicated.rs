//! Issue #12: Bbot from its files (the generic simulation of robots/bbot.toml and bbot.urdf, the
//! file's controller on its sampled model: what every simulated Bbot run now is) against the
//! dedicated Bbot simulation it replaced (upright-sim's `Bbot`, its continuous model,
//! `build_regulator`), same file, same seed, in lockstep with the file's start tilt and push.
//! Each figure the Bbot tests assert must agree within noise.
//!
//! Measured side by side: peak after the push 0.0737 / 0.0736 rad at 1 kHz, 0.0806 / 0.0804 at
//! 80 Hz; the CoM 5 mm forward leaves the wheel 5.221 / 5.221 rad off its start, and with the
//! integrator 0.0009 / 0.0009; with the demo's 60 PWM deadband compensated at 60.1 the wheel
//! ends 0.00947 / 0.00939 rad from zero.

use nalgebra::{U5, U6};
use std::path::PathBuf;
use upright::app::file_controller::file_controller;
use upright::app::{LoadedRobot, RunSettings};
use upright::config::RobotConfig;
use upright::robot::bbot_sim::bbot_sim;
use upright::robot::controller_builder::build_regulator;
use upright::robot::{BalanceStats, BbotScenario};
use upright::runner::LoopController;
use upright_core::{Hardware, SensorFrame};
use upright_sim::RobotSim;

/// What one run did.
#[derive(Clone, Copy, Debug)]
struct Figures {
    stats: BalanceStats,
    /// Wheel angle relative to the body at the end (rad; it starts at 0).
    wheel: f64,
    tripped: u64,
    rejected: u64,
}

fn path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/bbot.toml")
}

/// Runs `hardware` under `controller` for the file's duration; `wheel` reads the true wheel
/// angle at the end.
fn run<H, C>(
    config: &RobotConfig,
    hardware: &mut H,
    controller: &mut C,
    wheel: impl Fn(&H) -> f64,
) -> Figures
where
    H: Hardware<5, 2>,
    H::Error: std::fmt::Debug,
    C: LoopController<5, 2>,
{
    let rate = *config.loop_.rate_hz.get_ref();
    let cycles = (config.loop_.duration_s * rate).round() as u64;
    let push = config.sim.push_at_s.map(|t| (t * rate).round() as u64);
    let tail = cycles.saturating_sub(rate as u64);
    let mut frame = SensorFrame::<5>::default();
    let mut stats = BalanceStats::default();
    let (mut tripped, mut rejected) = (0, 0);
    for cycle in 0..cycles {
        hardware.read(&mut frame).expect("read");
        stats.add(cycle, frame.values[0], push, tail);
        let out = controller.cycle(&frame).expect("cycle");
        tripped += u64::from(out.trip.is_some());
        rejected += u64::from(out.rejected);
        hardware.write(&out.command).expect("write");
    }
    Figures {
        stats,
        wheel: wheel(hardware),
        tripped,
        rejected,
    }
}

fn dedicated(text: &str) -> Figures {
    let config = RobotConfig::from_str_at(text, &path()).expect("config");
    let (bot, a, b) = bbot_sim(&config).expect("sim");
    let cycles = (config.loop_.duration_s * config.loop_.rate_hz.get_ref()).round() as u64;
    let mut hardware = BbotScenario::new(bot, &config, cycles);
    let wheel = |h: &BbotScenario| h.bot().plant().planar_state().wheel_angle;
    if config.estimator.reading_offset.is_some() {
        let (mut c, _) = build_regulator::<U6, 2, 5>(&config, &a, &b).expect("design");
        return run(&config, &mut hardware, &mut c, wheel);
    }
    let (mut c, _) = build_regulator::<U5, 2, 5>(&config, &a, &b).expect("design");
    run(&config, &mut hardware, &mut c, wheel)
}

fn from_files(text: &str) -> Figures {
    // Another name: the file then runs as a robot that is files only.
    let text = text.replacen("name = \"bbot\"", "name = \"bbot_files\"", 1);
    let robot = LoadedRobot::from_text(&text, &path(), &RunSettings::default()).expect("config");
    let mut sim = RobotSim::new(&robot.config).expect("sim");
    let (mut c, _) = file_controller::<5, 2>(&robot, &mut sim).expect("design");
    run(&robot.config, &mut sim, &mut c, |s: &RobotSim| {
        s.plant().state()[0]
    })
}

/// Both paths on `text`, each figure within `rel` (or `abs` for values near zero).
fn agree(what: &str, text: &str, rel: f64, abs: f64) {
    let (d, f) = (dedicated(text), from_files(text));
    eprintln!("{what}:\n  dedicated  {d:?}\n  from files {f:?}");
    let close = |x: f64, y: f64| (x - y).abs() <= (rel * y.abs()).max(abs);
    assert!(
        close(f.stats.peak_after_push, d.stats.peak_after_push),
        "{what}: peak after the push"
    );
    assert!(
        close(f.stats.pitch_rms(), d.stats.pitch_rms()),
        "{what}: RMS"
    );
    assert!(close(f.wheel, d.wheel), "{what}: wheel angle");
    assert_eq!(f.stats.settled(), d.stats.settled(), "{what}: settled");
    assert_eq!(f.tripped, d.tripped, "{what}: tripped cycles");
    assert_eq!(f.rejected, d.rejected, "{what}: rejections");
}

fn bbot() -> String {
    std::fs::read_to_string(path()).expect("bbot.toml")
}

#[test]
fn the_nominal_run_and_the_gate_runs_at_80_and_200_hz_agree() {
    agree("1 kHz", &bbot(), 0.01, 1e-3);
    for rate in [80.0, 200.0] {
        let text = bbot()
            .replace("rate_hz = 1000.0", &format!("rate_hz = {rate:.1}"))
            .replace("duration_s = 10.0", "duration_s = 6.0");
        agree(&format!("{rate} Hz"), &text, 0.02, 1e-3);
    }
}

#[test]
fn an_offset_centre_of_mass_with_and_without_the_integrator_agrees() {
    let shifted = bbot().replace("[sim]\n", "[sim]\ncom_offset = [5e-3, 0.0, 0.0]\n");
    agree("5 mm", &shifted, 0.01, 1e-3);
    let integral = shifted.replace(
        "r_diag = [1e-4]\n",
        "r_diag = [1e-4]\nintegral = { state = 0, weight = 10.0, limit = 100.0 }\n",
    );
    agree("5 mm, integral", &integral, 0.01, 1e-3);
}

#[test]
fn the_demos_compensated_deadband_agrees_at_one_width() {
    // Compensated at the width identification finds, the demo's figure moved with that width
    // (60.1 on the dedicated path's log, 60.2 on the files' log: 0.0085 against 0.0094 rad),
    // not with the path; the demo now compensates the whole count, 60 on both (0.0075 both).
    let text = bbot()
        .replace("[sim]\n", "[sim]\nundeclared_deadband = 60.0\n")
        .replace(
            "limit = 885.0",
            "limit = 885.0\ndeadband_compensation = 60.1",
        );
    agree("deadband compensated at 60.1", &text, 0.02, 1e-4);
}
