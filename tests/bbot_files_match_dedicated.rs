//! Issue #12: Bbot from its files (the generic simulation of robots/bbot.toml and bbot.urdf, the
//! file's controller on its sampled model: what every Bbot run now is) against the figures of
//! the dedicated Bbot simulation it replaced (upright-sim's `Bbot`, its continuous model,
//! `build_regulator`; since removed), same file, same seed, in lockstep with the file's start
//! tilt and push. The dedicated figures below were recorded from that path (commit 952bfd3,
//! the last with it); each figure the Bbot tests assert must stay within noise of them, so a
//! drift of the files' model (URDF, motor model, contacts, sampling) fails here.
//!
//! Measured side by side when recorded (dedicated / files): peak after the push 0.07368 /
//! 0.07357 rad at 1 kHz, 0.08057 / 0.08044 at 80 Hz; the CoM 5 mm forward leaves the wheel
//! 5.2212 / 5.2209 rad off its start, and with the integrator 0.00090 / 0.00088; with the demo's
//! 60 PWM deadband compensated at 60.1 the wheel ends 0.00947 / 0.00939 rad from zero.

use std::path::PathBuf;
use upright::app::file_controller::file_controller;
use upright::app::{LoadedRobot, RunSettings};
use upright::robot::BalanceStats;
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

/// What the dedicated path did on the same file (recorded, see the module's doc).
#[derive(Clone, Copy, Debug)]
struct Recorded {
    /// Pitch RMS over the run (rad).
    rms: f64,
    /// Largest |pitch| after the push (rad).
    peak_after_push: f64,
    /// Wheel angle relative to the body at the end (rad).
    wheel: f64,
    /// Whether the last second stayed within 0.02 rad.
    settled: bool,
    tripped: u64,
    rejected: u64,
}

const AT_1_KHZ: Recorded = Recorded {
    rms: 0.0139288,
    peak_after_push: 0.0736798,
    wheel: 0.00818775,
    settled: true,
    tripped: 0,
    rejected: 3,
};
const AT_80_HZ: Recorded = Recorded {
    rms: 0.0203142,
    peak_after_push: 0.0805688,
    wheel: 0.297869,
    settled: true,
    tripped: 0,
    rejected: 3,
};
const AT_200_HZ: Recorded = Recorded {
    rms: 0.0187338,
    peak_after_push: 0.0758285,
    wheel: 0.261486,
    settled: true,
    tripped: 0,
    rejected: 3,
};
/// The CoM 5 mm forward: the robot leans about 0.05 rad to balance it, so its last second is
/// not within the 0.02 rad of "settled".
const COM_5_MM: Recorded = Recorded {
    rms: 0.055204,
    peak_after_push: 0.126577,
    wheel: 5.22119,
    settled: false,
    tripped: 0,
    rejected: 1,
};
const COM_5_MM_INTEGRAL: Recorded = Recorded {
    rms: 0.0570863,
    peak_after_push: 0.166625,
    wheel: 0.000902262,
    settled: false,
    tripped: 0,
    rejected: 1,
};
const DEADBAND_COMPENSATED: Recorded = Recorded {
    rms: 0.0143506,
    peak_after_push: 0.0758197,
    wheel: 0.00946913,
    settled: true,
    tripped: 0,
    rejected: 3,
};

fn path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots/bbot.toml")
}

/// Runs the simulation of `text`'s files under the file's controller for the file's duration.
fn from_files(text: &str) -> Figures {
    let robot = LoadedRobot::from_text(text, &path(), &RunSettings::default()).expect("config");
    let mut sim = RobotSim::new(&robot.config).expect("sim");
    let (mut controller, _) = file_controller::<5, 2>(&robot, &mut sim).expect("design");
    let config = &robot.config;
    let rate = *config.loop_.rate_hz.get_ref();
    let cycles = (config.loop_.duration_s * rate).round() as u64;
    let push = config.sim.push_at_s.map(|t| (t * rate).round() as u64);
    let tail = cycles.saturating_sub(rate as u64);
    let mut frame = SensorFrame::<5>::default();
    let mut stats = BalanceStats::default();
    let (mut tripped, mut rejected) = (0, 0);
    for cycle in 0..cycles {
        Hardware::<5, 2>::read(&mut sim, &mut frame).expect("read");
        stats.add(cycle, frame.values[0], push, tail);
        let out = controller.cycle(&frame).expect("cycle");
        tripped += u64::from(out.trip.is_some());
        rejected += u64::from(out.rejected);
        Hardware::<5, 2>::write(&mut sim, &out.command).expect("write");
    }
    Figures {
        stats,
        wheel: sim.plant().state()[0],
        tripped,
        rejected,
    }
}

/// The files' run of `text` against the dedicated path's `d`, each figure within `rel` (or
/// `abs` for values near zero).
fn agree(what: &str, text: &str, d: Recorded, rel: f64, abs: f64) {
    let f = from_files(text);
    eprintln!("{what}:\n  dedicated  {d:?}\n  from files {f:?}");
    let close = |x: f64, y: f64| (x - y).abs() <= (rel * y.abs()).max(abs);
    assert!(
        close(f.stats.peak_after_push, d.peak_after_push),
        "{what}: peak after the push"
    );
    assert!(close(f.stats.pitch_rms(), d.rms), "{what}: RMS");
    assert!(close(f.wheel, d.wheel), "{what}: wheel angle");
    assert_eq!(f.stats.settled(), d.settled, "{what}: settled");
    assert_eq!(f.tripped, d.tripped, "{what}: tripped cycles");
    assert_eq!(f.rejected, d.rejected, "{what}: rejections");
}

fn bbot() -> String {
    std::fs::read_to_string(path()).expect("bbot.toml")
}

#[test]
fn the_nominal_run_and_the_gate_runs_at_80_and_200_hz_agree() {
    agree("1 kHz", &bbot(), AT_1_KHZ, 0.01, 1e-3);
    for (rate, recorded) in [(80.0, AT_80_HZ), (200.0, AT_200_HZ)] {
        let text = bbot()
            .replace("rate_hz = 1000.0", &format!("rate_hz = {rate:.1}"))
            .replace("duration_s = 10.0", "duration_s = 6.0");
        agree(&format!("{rate} Hz"), &text, recorded, 0.02, 1e-3);
    }
}

#[test]
fn an_offset_centre_of_mass_with_and_without_the_integrator_agrees() {
    let shifted = bbot().replace("[sim]\n", "[sim]\ncom_offset = [5e-3, 0.0, 0.0]\n");
    agree("5 mm", &shifted, COM_5_MM, 0.01, 1e-3);
    let integral = shifted.replace(
        "r_diag = [1e-4]\n",
        "r_diag = [1e-4]\nintegral = { state = 0, weight = 10.0, limit = 100.0 }\n",
    );
    agree("5 mm, integral", &integral, COM_5_MM_INTEGRAL, 0.01, 1e-3);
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
    agree(
        "deadband compensated at 60.1",
        &text,
        DEADBAND_COMPENSATED,
        0.02,
        1e-4,
    );
}
