//! Doggo's LQR from the matrices printed in its report (`robots/doggo_report.toml`, 200 Hz exact
//! ZOH): the gain and the closed-loop poles; the report's own gain
//! (`robots/doggo_report_gain.toml`) checked against the same model; then the designed gain on
//! the simulation of Doggo's files (`robots/doggo.toml` and its URDF: pinned foot, no effects,
//! the drives at 40 A) with full state feedback from the sim's true state, started 0.005 rad off
//! upright, beside the gain designed the same way (same Q, R, rate) on the sim's own sampled
//! linearization: what a model that matches the plant gives.
//!
//! Run: `cargo run --release --example doggo_lqr` (from the repository root).

use nalgebra::{DMatrix, DVector};
use std::path::Path;
use std::process::ExitCode;
use upright::config::RobotConfig;
use upright::lqr_file::{read_gain, read_problem, LqrProblem};
use upright::lqr_report::{check, design, to_text};
use upright_sim::motor_odrive::AMPS_PER_NM;
use upright_sim::RobotSim;

/// Simulated time of the response (s).
const SECONDS: f64 = 3.0;
/// Initial body tilt (rad).
const PHI0: f64 = 0.005;
/// Each drive's current limit about the knee's hold (A): the ODrive's 40 A, not the file's
/// 20 A, at which 0.005 rad already saturates both motors (robots/doggo.toml's `[sim]`).
const DRIVE_LIMIT_A: f64 = 40.0;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("doggo_lqr: {e}");
            ExitCode::from(1)
        }
    }
}

fn run() -> Result<(), String> {
    let problem = read_problem(Path::new("robots/doggo_report.toml")).map_err(|e| e.to_string())?;
    let designed = design(&problem)?;
    println!(
        "Designed on the report's model (robots/doggo_report.toml):\n{}",
        to_text(&designed)
    );
    let gain = read_gain(Path::new("robots/doggo_report_gain.toml"), &problem)
        .map_err(|e| e.to_string())?;
    let checked = check(&problem, &gain)?;
    println!(
        "The report's own gain (robots/doggo_report_gain.toml):\n{}",
        to_text(&checked)
    );
    let rate = problem.rate_hz.unwrap_or(200.0);
    let k_amps = &designed.k * AMPS_PER_NM;
    simulate("the gain designed on the report's model", &k_amps, rate)?;
    let own = sim_model_gain(&problem, rate)?;
    simulate(
        "the gain designed on the sim's own linearization",
        &own,
        rate,
    )
}

/// Doggo's files at `rate_hz`, started `phi` off upright, no push, the drives at
/// [`DRIVE_LIMIT_A`].
fn doggo(rate_hz: f64, phi: f64) -> Result<RobotSim, String> {
    let path = Path::new("robots/doggo.toml");
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let text = text.replacen("rate_hz = 200.0", &format!("rate_hz = {rate_hz:?}"), 1);
    let mut config = RobotConfig::from_str_at(&text, path).map_err(|e| e.to_string())?;
    config.sim.initial_pitch = phi;
    config.sim.push_impulse = None;
    for a in &mut config.actuators {
        a.limit = DRIVE_LIMIT_A;
    }
    RobotSim::new(&config).map_err(|e| format!("Doggo sim: {e}"))
}

/// The LQR with the problem's Q and R on the sim's sampled model at `rate_hz`, inputs in amps.
fn sim_model_gain(problem: &LqrProblem, rate_hz: f64) -> Result<DMatrix<f64>, String> {
    // The model's inputs are the joints' torques; the problem's R weighs amps.
    let model = doggo(rate_hz, 0.0)?.linearize();
    let bd_amps = &model.bd / AMPS_PER_NM;
    let sol = upright_core::dlqr(&model.ad, &bd_amps, &problem.q, &problem.r)
        .map_err(|e| format!("LQR on the sim's model: {e}"))?;
    println!(
        "Gain designed on the sim's own model (same Q, R), A (current u = -K x):\n{:.3}closed-loop spectral radius {:.6}\n",
        sol.k, sol.stability
    );
    Ok(sol.k)
}

/// `k_amps` (u = -K x, amps about the holding current) on the simulation of Doggo's files:
/// prints the body angle's response.
fn simulate(what: &str, k_amps: &DMatrix<f64>, rate_hz: f64) -> Result<(), String> {
    let mut doggo = doggo(rate_hz, PHI0)?;
    let cycles = (SECONDS * rate_hz).round() as usize;
    let mut peak = [0.0f64; 3];
    let mut peak_current = 0.0f64;
    let mut phi = Vec::with_capacity(cycles);
    for _ in 0..cycles {
        // The file's states: [θ1, θ2, φ, θ̇1, θ̇2, φ̇], the report's order.
        let x = DVector::from_vec(doggo.plant().state());
        let current = -(k_amps * &x);
        let command = [current[0], current[1]];
        for (p, v) in peak.iter_mut().zip(x.iter()) {
            *p = p.max(v.abs());
        }
        peak_current = peak_current.max(command[0].abs().max(command[1].abs()));
        phi.push(x[2]);
        if let Err(e) = doggo.advance(&command, true) {
            println!("Doggo sim: the run ended at {:.3} s: {e}", doggo.time());
            break;
        }
    }
    println!("{what} on the Doggo simulation (pinned foot, no effects, full state feedback):");
    print_response(&phi, rate_hz, peak, peak_current);
    Ok(())
}

fn print_response(phi: &[f64], rate_hz: f64, peak: [f64; 3], peak_current: f64) {
    let last = phi.last().copied().unwrap_or(f64::NAN);
    let settle = phi
        .iter()
        .rposition(|p| p.abs() > 0.02 * PHI0)
        .map_or(0.0, |i| (i + 1) as f64 / rate_hz);
    println!("  φ0 = {PHI0} rad, {SECONDS} s at {rate_hz} Hz");
    println!(
        "  |θ1| max {:.4} rad, |θ2| max {:.4} rad, |φ| max {:.4} rad",
        peak[0], peak[1], peak[2]
    );
    println!("  largest commanded current {peak_current:.2} A");
    println!("  φ at the end      {last:.2e} rad");
    if last.abs() < 0.02 * PHI0 {
        println!("  settled within 2 % of φ0 after {settle:.3} s: balanced");
    } else {
        println!(
            "  not settled within 2 % of φ0 (|φ| = {:.3e} rad at the end)",
            last.abs()
        );
    }
    println!();
}
