//! The simulation against an independent engine: MuJoCo (PyPI `mujoco`) loads the same URDF
//! files (`tests/mujoco/compare.py`), and for each robot (Bbot, Doggo, the reaction wheel and the
//! cart-pole, each its robot file in the generic simulation) with the motors off its open-loop
//! unstable eigenvalue about upright and its fall time from 0.05 to 0.5 rad must agree with
//! upright's within 2 %. Bbot's eigenvalue is also compared with the servos' back-EMF damping on
//! the wheels (torque on, zero PWM). Doggo's eigenvalue is its standing posture's (the knee bent
//! by the URDF), held by the motors' holding torques, and the knee's holding torque is compared
//! too (MuJoCo's inverse dynamics at rest). Doggo's fall is its leg's tilt at the foot, which reaches
//! 0.5 rad before any joint stop; the body angle's fall, which ends against the knee's stop, is
//! printed beside MuJoCo's but not compared (see `compare.py`).
//!
//! The interpreter is `$UPRIGHT_MUJOCO_PYTHON`, else the venv `tests/mujoco/run.sh` makes
//! (`$UPRIGHT_MUJOCO_VENV`, default `target/venv-mujoco`), else `python3`. Without one that can
//! import `mujoco`, the test prints why and passes without running, unless
//! `UPRIGHT_REQUIRE_PEERS` is set (as `scripts/test.sh` does), when it fails.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use upright_sim::{FilePlant, LinearModel, RobotSim, Timing, Xm430Params};

mod falls;
mod support;
use falls::{bbot_fall_time, doggo_fall_time, file_robot_figures, DoggoAngle, END, START};

/// The agreement the issue asks of every figure.
const TOLERANCE: f64 = 0.02;

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// `$UPRIGHT_MUJOCO_PYTHON`, else the venv's python if it exists, else `python3`.
fn python() -> PathBuf {
    if let Some(python) = std::env::var_os("UPRIGHT_MUJOCO_PYTHON") {
        return python.into();
    }
    let venv = std::env::var_os("UPRIGHT_MUJOCO_VENV").map_or_else(
        || manifest_dir().join("../../target/venv-mujoco"),
        PathBuf::from,
    );
    let in_venv = venv.join("bin/python");
    if in_venv.exists() {
        in_venv
    } else {
        "python3".into()
    }
}

/// Whether `python` can import mujoco; prints why not.
fn mujoco_available(python: &Path) -> bool {
    match Command::new(python).args(["-c", "import mujoco"]).output() {
        Ok(output) if output.status.success() => true,
        Ok(output) => {
            eprintln!(
                "SKIPPED mujoco_comparison: {} cannot import mujoco ({}); run \
                 crates/sim/tests/mujoco/run.sh to install it",
                python.display(),
                String::from_utf8_lossy(&output.stderr).trim()
            );
            false
        }
        Err(error) => {
            eprintln!(
                "SKIPPED mujoco_comparison: no Python interpreter at {} ({error}); run \
                 crates/sim/tests/mujoco/run.sh",
                python.display()
            );
            false
        }
    }
}

/// MuJoCo's figures, by the names `compare.py` prints them under.
fn mujoco_figures(python: &Path, wheel_damping: f64) -> HashMap<String, String> {
    let output = Command::new(python)
        .arg(manifest_dir().join("tests/mujoco/compare.py"))
        .arg(manifest_dir().join("../../robots"))
        .args(["--wheel-damping", &wheel_damping.to_string()])
        .output()
        .expect("compare.py starts");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "compare.py failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    stdout
        .lines()
        .filter_map(|line| line.split_once(' '))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

fn figure(figures: &HashMap<String, String>, name: &str) -> f64 {
    let text = figures
        .get(name)
        .unwrap_or_else(|| panic!("compare.py printed no {name}"));
    text.parse()
        .unwrap_or_else(|_| panic!("compare.py's {name} is not a number: {text}"))
}

/// The largest real part among a model's eigenvalues (1/s).
fn unstable_eigenvalue(model: &LinearModel) -> f64 {
    model
        .a
        .complex_eigenvalues()
        .iter()
        .map(|e| e.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The knee's holding torque (N·m) the simulation of robots/doggo.toml finds at rest in the
/// standing posture (its drives' holding current and limit set aside).
fn doggo_holding_torque() -> f64 {
    let mut config = support::robot("doggo.toml");
    for a in &mut config.actuators {
        a.hold_current = 0.0;
        a.limit = 1e6;
    }
    let amps_per_nm = config.actuators[0].scale;
    let rate = *config.loop_.rate_hz.get_ref();
    let dt = Timing::new(rate, 1e-3).expect("timing").physics_dt;
    let mut plant = FilePlant::new(&config, dt).expect("Doggo's files build");
    support::holding_torque(&mut plant, amps_per_nm).0[0]
}

/// upright's figures, each with the name compare.py gives MuJoCo's.
fn upright_figures() -> Vec<(&'static str, &'static str, f64)> {
    let mut bbot = RobotSim::new(&support::robot("bbot.toml")).expect("Bbot's files build");
    // The wheels free (the mechanics alone), then with the servos' back-EMF damping.
    let free = unstable_eigenvalue(&bbot.mechanics());
    let damped = unstable_eigenvalue(&bbot.continuous_model());
    // In its standing posture, held by the motors' holding torques (compare.py's mj_inverse).
    let mut doggo = RobotSim::new(&support::robot("doggo.toml")).expect("Doggo's files build");
    let sampled = doggo.linearize();
    let doggo_free = sampled
        .ad
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm().ln() / sampled.dt)
        .fold(f64::NEG_INFINITY, f64::max);
    let (wheel_growth, wheel_fall) = file_robot_figures("reaction_wheel.toml");
    let (cart_growth, cart_fall) = file_robot_figures("cartpole.toml");
    let same = |name: &'static str, value: f64| (name, name, value);
    vec![
        same("reaction_wheel.eigenvalue_free", wheel_growth),
        same("reaction_wheel.fall_time", wheel_fall),
        same("cartpole.eigenvalue_free", cart_growth),
        same("cartpole.fall_time", cart_fall),
        same("bbot.eigenvalue_free", free),
        same("bbot.eigenvalue_back_emf", damped),
        same("bbot.fall_time", bbot_fall_time()),
        same("doggo.eigenvalue_free", doggo_free),
        same("doggo.holding_torque_knee", doggo_holding_torque()),
        same("doggo.fall_time", doggo_fall_time(DoggoAngle::Leg)),
    ]
}

#[test]
fn upright_agrees_with_mujoco_on_the_same_urdf() {
    let python = python();
    if !mujoco_available(&python) {
        // scripts/test.sh installs MuJoCo and sets this: there a skip would hide a failure.
        assert!(
            std::env::var_os("UPRIGHT_REQUIRE_PEERS").is_none(),
            "UPRIGHT_REQUIRE_PEERS is set but mujoco is not importable"
        );
        return;
    }
    let mujoco = mujoco_figures(&python, Xm430Params::default().electrical_damping());
    assert_eq!(
        mujoco.get("fall").map(String::as_str),
        Some(format!("{START} {END}").as_str()),
        "compare.py falls over another range"
    );
    let mut disagree = Vec::new();
    for (name, theirs_name, ours) in upright_figures() {
        let theirs = figure(&mujoco, theirs_name);
        let err = (ours - theirs).abs() / theirs.abs();
        println!(
            "{name:<26} upright {ours:9.4}  MuJoCo {theirs:9.4}  ({:+.2} %)",
            100.0 * (ours - theirs) / theirs
        );
        if err >= TOLERANCE {
            disagree.push(name);
        }
    }
    // Reported, not compared: the body angle's fall ends against the knee's joint stop, whose
    // impact the URDF leaves to each engine (rapier's stop is rigid and inelastic; MuJoCo's
    // default is a soft 20 ms spring the knee overshoots by 0.4 rad).
    let body = doggo_fall_time(DoggoAngle::Body);
    let theirs = figure(&mujoco, "doggo.body_fall_time");
    println!(
        "{:<26} upright {body:9.4}  MuJoCo {theirs:9.4}  (not compared: joint stops)",
        "doggo.body_fall_time"
    );
    assert!(
        disagree.is_empty(),
        "beyond {} % of MuJoCo: {disagree:?}",
        100.0 * TOLERANCE
    );
}
