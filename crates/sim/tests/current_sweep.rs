//! The current sweep recovers the ODrive conversion and deadband, and shows the direction
//! convention: a positive current turns the motor positive. The robot is Doggo's files
//! (robots/doggo.toml), the knee swept on its side.

mod support;

use upright_sim::effects::{Deadband, Effect};
use upright_sim::motor_odrive::{AMPS_PER_NM, ODRIVE_DEADBAND_A};
use upright_sim::{current_sweep, SweepConfig};

/// Least squares torque = g·i + c over the samples with command above `min` A.
fn fit_positive_side(command: &[f64], torque: &[f64], min: f64) -> (f64, f64) {
    let pts: Vec<(f64, f64)> = command
        .iter()
        .zip(torque)
        .filter(|(i, _)| **i > min)
        .map(|(i, t)| (*i, *t))
        .collect();
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let sxy: f64 = pts.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = pts.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
    let g = sxy / sxx;
    (g, my - g * mx)
}

#[test]
fn sweep_recovers_conversion_deadband_and_direction() {
    let mut config = SweepConfig::default();
    config.inputs.deadband = Some(Effect::undeclared(Deadband {
        width: ODRIVE_DEADBAND_A,
    }));
    let rec = current_sweep(&support::robot("doggo.toml"), &config).expect("sweep runs");
    // No torque at all inside the deadband.
    let inside = rec
        .command
        .iter()
        .zip(&rec.torque)
        .filter(|(i, _)| i.abs() <= ODRIVE_DEADBAND_A);
    assert!(inside.clone().count() > 10);
    assert!(inside.map(|(_, t)| t.abs()).fold(0.0, f64::max) == 0.0);
    let (g, c) = fit_positive_side(&rec.command, &rec.torque, 2.0 * ODRIVE_DEADBAND_A);
    let amps_per_nm = 1.0 / g;
    let deadband = -c / g;
    println!("sweep: {amps_per_nm:.4} A/N·m, deadband {deadband:.5} A");
    assert!((amps_per_nm - AMPS_PER_NM).abs() / AMPS_PER_NM < 0.01);
    assert!((deadband - ODRIVE_DEADBAND_A).abs() / ODRIVE_DEADBAND_A < 0.01);
    // During the positive half the knee turns positive.
    let quarter = rec.rate.len() / 4;
    assert!(rec.rate[quarter] > 0.0, "rate {}", rec.rate[quarter]);
    assert!(rec.angle[rec.angle.len() / 2] > 0.0);
}
