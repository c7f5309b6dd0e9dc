//! Issue #15: a sensor that declares a latency in the robot file is fused against the cycle it
//! was sampled in. The reaction wheel with its pendulum encoder read at 100 Hz and delivered
//! 40 ms late (MoCap over a radio): the delayed-measurement filter recovers the push as if the
//! encoder were on time, the plain filter, which takes each late sample for the present, lets
//! the pendulum lean further.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use nalgebra::Dyn;
use upright::app::file_controller::{file_controller, FileController};
use upright::app::{run_inproc, LoadedRobot, RunSettings};
use upright::robot::build_controller_discrete;
use upright::runner::LoopController;
use upright_core::{Hardware, SensorFrame};
use upright_sim::RobotSim;

mod common_cli;
use common_cli::{root, Scratch};

/// A scratch folder holding the reaction wheel with its pendulum encoder at 100 Hz, `latency_s`
/// late, and its URDF beside it.
/// The folder goes when the first of the pair is dropped.
fn late_wheel(name: &str, latency_s: f64) -> (Scratch, PathBuf) {
    let dir = Scratch::new("delayed", name);
    std::fs::copy(
        root().join("robots/reaction_wheel.urdf"),
        dir.join("reaction_wheel.urdf"),
    )
    .unwrap();
    let text = std::fs::read_to_string(root().join("robots/reaction_wheel.toml")).unwrap();
    let from = "state = \"pendulum_angle\"\nnoise_variance = 1e-6\n";
    assert!(text.contains(from));
    let to = format!("{from}rate_hz = 100.0\nlatency_s = {latency_s}\n");
    let path = dir.join("reaction_wheel.toml");
    std::fs::write(&path, text.replacen(from, &to, 1)).unwrap();
    (dir, path)
}

fn load(path: &Path) -> LoadedRobot {
    LoadedRobot::from_path(path, &RunSettings::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// Largest true |pendulum angle| after the file's push over its 10 s run, under `controller`.
fn peak_after_push(robot: &LoadedRobot, controller: &mut impl LoopController<4, 1>) -> f64 {
    let config = &robot.config;
    let mut sim = RobotSim::new(config).unwrap();
    let rate = *config.loop_.rate_hz.get_ref();
    let push = (config.sim.push_at_s.unwrap() * rate) as usize;
    let mut frame = SensorFrame::<4>::default();
    let mut peak = 0.0_f64;
    for cycle in 0..(10.0 * rate) as usize {
        Hardware::<4, 1>::read(&mut sim, &mut frame).unwrap();
        let out = controller.cycle(&frame).unwrap();
        Hardware::<4, 1>::write(&mut sim, &out.command).unwrap();
        if cycle >= push {
            peak = peak.max(sim.plant().state()[0].abs());
        }
    }
    peak
}

#[test]
fn a_late_encoder_is_fused_at_the_cycle_it_was_sampled_in() {
    let on_time = {
        let (_dir, path) = late_wheel("on-time", 0.0);
        let robot = load(&path);
        let mut sim = RobotSim::new(&robot.config).unwrap();
        let (mut c, _) = file_controller::<4, 1>(&robot, &mut sim).unwrap();
        assert!(matches!(c, FileController::OnTime(_)));
        peak_after_push(&robot, &mut c)
    };
    let (_dir, path) = late_wheel("late", 0.04);
    let robot = load(&path);
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let (mut delayed, _) = file_controller::<4, 1>(&robot, &mut sim).unwrap();
    assert!(matches!(delayed, FileController::Delayed(_)));
    let with_delay = peak_after_push(&robot, &mut delayed);
    // The same design with the plain filter: each late sample taken for the present.
    let model = RobotSim::new(&robot.config).unwrap().linearize();
    let (mut plain, _) =
        build_controller_discrete::<Dyn, 1, 4>(&robot.config, model.ad, model.bd).unwrap();
    let without = peak_after_push(&robot, &mut plain);
    println!("peak after the push: on time {on_time:.4}, 40 ms late: delayed filter {with_delay:.4}, plain filter {without:.4} rad");
    assert!(
        (with_delay / on_time - 1.0).abs() < 0.05,
        "{with_delay} vs {on_time}"
    );
    assert!(without > 1.2 * with_delay, "{without} vs {with_delay}");
}

#[test]
fn the_run_uses_the_delayed_filter_and_balances() {
    let (_dir, path) = late_wheel("run", 0.04);
    let logs = path.parent().unwrap().join("logs");
    let settings = RunSettings {
        log_dir: logs,
        ..RunSettings::default()
    };
    let robot = LoadedRobot::from_path(&path, &settings).unwrap();
    let s = run_inproc(&robot, &settings, &AtomicBool::new(false)).unwrap();
    println!(
        "peak after the push {:.4} rad, last second {:.5} rad",
        s.balance.peak_after_push, s.balance.tail_peak
    );
    assert!(s.recovered);
    assert_eq!(s.tripped_cycles, 0);
    assert!(s.balance.tail_peak < 0.005);
}

#[test]
fn a_latency_beyond_the_filters_history_is_refused_naming_the_sensor() {
    // 0.2 s at 500 Hz is 100 cycles; the filter keeps 64.
    let (_dir, path) = late_wheel("too-late", 0.2);
    let robot = load(&path);
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let e = file_controller::<4, 1>(&robot, &mut sim)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        e.contains("sensors.pendulum_angle.latency_s") && e.contains("64 cycles"),
        "{e}"
    );
}
