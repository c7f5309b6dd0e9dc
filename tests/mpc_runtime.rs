//! Issue #14: `[controller] kind = "mpc"` in a robot file runs the core's constrained MPC in
//! place of the LQR gain, through the same loop as `upright run`.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use upright::app::file_controller::{file_controller, FileController};
use upright::app::{run_inproc, LoadedRobot, RunSettings};
use upright::runner::LoopController;
use upright_core::SensorFrame;
use upright_sim::RobotSim;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The reaction wheel with `controller` appended, in a scratch folder beside its URDF.
fn wheel_with(name: &str, controller: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("upright-mpc-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(
        root().join("robots/reaction_wheel.urdf"),
        dir.join("reaction_wheel.urdf"),
    )
    .unwrap();
    let text = std::fs::read_to_string(root().join("robots/reaction_wheel.toml")).unwrap();
    let path = dir.join("reaction_wheel.toml");
    std::fs::write(&path, format!("{text}\n{controller}\n")).unwrap();
    path
}

fn load(path: &Path) -> Result<LoadedRobot, String> {
    LoadedRobot::from_path(path, &RunSettings::default()).map_err(|e| e.to_string())
}

#[test]
fn the_mpc_balances_the_reaction_wheel_through_its_push_within_its_limit() {
    let path = wheel_with("run", "[controller]\nkind = \"mpc\"\nhorizon = 50");
    let settings = RunSettings {
        log_dir: path.parent().unwrap().join("logs"),
        ..RunSettings::default()
    };
    let robot = LoadedRobot::from_path(&path, &settings).unwrap();
    let s = run_inproc(&robot, &settings, &AtomicBool::new(false)).unwrap();
    println!(
        "MPC: peak after the push {:.4} rad, last second {:.5} rad",
        s.balance.peak_after_push, s.balance.tail_peak
    );
    assert!(s.recovered && s.tripped_cycles == 0);
    assert!(s.balance.tail_peak < 0.005);
}

#[test]
fn far_from_upright_the_mpc_plans_within_the_limit_where_the_lqr_would_clip() {
    let robot = load(&wheel_with(
        "plan",
        "[controller]\nkind = \"mpc\"\nhorizon = 50",
    ))
    .unwrap();
    let limit = robot.config.actuators[0].limit;
    let mut sim = RobotSim::new(&robot.config).unwrap();
    let (mut c, design) = file_controller::<4, 1>(&robot, &mut sim).unwrap();
    assert!(matches!(c, FileController::Mpc(_)));
    // A tilt the LQR answers with far more current than the drive has.
    let x = [0.3, 0.0, 0.0, 0.0];
    let lqr: f64 = -(0..4).map(|j| design.lqr.k[(0, j)] * x[j]).sum::<f64>();
    assert!(lqr.abs() > 2.0 * limit, "{lqr} vs {limit}");
    let mut frame = SensorFrame::<4>::default();
    for (i, s) in robot.config.sensors.iter().enumerate() {
        frame.values[i] = x[s.state.unwrap()];
    }
    frame.fresh = [true; 4];
    for _ in 0..20 {
        let out = c.cycle(&frame).unwrap();
        assert!(
            out.requested[0].abs() <= limit + 1e-9,
            "{:?}",
            out.requested
        );
        assert!(out.requested[0].signum() == lqr.signum());
    }
    let FileController::Mpc(m) = &c else {
        unreachable!()
    };
    assert!(!m.report().unconstrained, "the bound was active");
    assert_eq!(m.fallbacks(), 0, "every solve converged");
}

#[test]
fn bad_mpc_settings_are_refused_naming_the_key() {
    let e = load(&wheel_with(
        "horizon",
        "[controller]\nkind = \"mpc\"\nhorizon = 0",
    ))
    .unwrap_err();
    assert!(e.contains("controller.horizon"), "{e}");
    let e = load(&wheel_with("kind", "[controller]\nkind = \"pid\"")).unwrap_err();
    assert!(
        e.contains("pid") && e.contains("reaction_wheel.toml"),
        "{e}"
    );
}
