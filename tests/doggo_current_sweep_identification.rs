//! Doggo's torque/current characterization, closed with identification: the simulated current
//! sweep (knee on the stand, triangle to ±peak, the ODrive's deadband on) is fitted with
//! `upright-sysid`'s static curve, which must recover the report's 39.5388 A/N·m and 0.0241 A
//! within 2 %, and say the deadband term is needed (the fit without it is clearly worse). The
//! robot is its files, robots/doggo.toml.

use std::path::Path;

use upright_robot::RobotConfig;
use upright_sim::effects::{Deadband, Effect};
use upright_sim::motor_odrive::{AMPS_PER_NM, ODRIVE_DEADBAND_A};
use upright_sim::{current_sweep, SweepConfig};
use upright_sysid::static_curve::fit_static_curve;

#[test]
fn the_sweep_identifies_the_conversion_and_the_deadband() {
    let mut config = SweepConfig::default();
    config.inputs.deadband = Some(Effect::undeclared(Deadband {
        width: ODRIVE_DEADBAND_A,
    }));
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/doggo.toml");
    let robot = RobotConfig::from_path(&robot).unwrap_or_else(|e| panic!("{e}"));
    let sweep = current_sweep(&robot, &config).expect("the sweep runs");
    let fit = fit_static_curve(&sweep.command, &sweep.torque).expect("the curve fits");
    let amps_per_nm = 1.0 / fit.gain;
    println!(
        "{amps_per_nm:.4} A/N·m (report {AMPS_PER_NM}), deadband {:.5} A (report {ODRIVE_DEADBAND_A}), \
         rmse {:.2e} N·m, without the deadband {:.2e} N·m",
        fit.width, fit.rmse, fit.rmse_without_deadband
    );
    assert!((amps_per_nm / AMPS_PER_NM - 1.0).abs() < 0.02, "{fit:?}");
    assert!(
        (fit.width / ODRIVE_DEADBAND_A - 1.0).abs() < 0.02,
        "{fit:?}"
    );
    assert!(fit.rmse < 0.5 * fit.rmse_without_deadband, "{fit:?}");
}
