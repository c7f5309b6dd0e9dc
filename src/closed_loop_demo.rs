//! `upright demo`, what `cargo run --release` runs: the loop closed with identification.
//!
//! 1. The simulated Bbot balances (1 kHz, push at 3 s) with a PWM deadband on both wheel motors
//!    that its model does not declare; every cycle is logged.
//! 2. The wheel actuator, applied PWM → wheel velocity, is identified from that log with the
//!    declared model ARX(2, 2, 1), and the tracer looks for what the residual says it lacks.
//! 3. The deadband it finds goes into the actuator map as deadband compensation, at the
//!    command's resolution (a whole Goal PWM count, [`compensated_width`]), and the robot runs
//!    again under the same push.
//! 4. One table: the model error before and after, and the closed loop before and after (pitch
//!    RMS, the residual oscillation in the last second, and the wheel position the robot is
//!    left standing at: inside the deadband the controller cannot move the wheels, so the
//!    regulated wheel angle stays off target), beside a run without the deadband for
//!    reference; and the HTML report.
//!
//! The LQR itself is kept: the sim's linearization that it is designed on lacks nothing else,
//! so the redesign is the actuator map (the model plus the identified effect).

use crate::app::{run_inproc, AppError, InprocSummary, LoadedRobot, RunSettings};
use crate::sysid_command::{load_dataset, LoadError};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use upright_sysid::arx::ArxOrders;
use upright_sysid::{identify, EffectKind, IdentifyOptions, ModelSpec, Report, SysidError};

/// The deadband hidden in the wheel motors, in PWM units of ±885 (6.8 % of full scale).
pub const HIDDEN_DEADBAND: f64 = 60.0;
/// The wheel sensor that identification reads, beside the first actuator's applied command.
pub const WHEEL_SENSOR: &str = "wheel_velocity_left";
/// The estimated state the deadband leaves off target.
pub const WHEEL_ANGLE: &str = "estimate.wheel_angle";
/// The wheel command's resolution (PWM units): Goal PWM is a whole number of counts, and the
/// Dynamixel backend rounds every command to one.
pub const COMMAND_RESOLUTION: f64 = 1.0;
/// The declared actuator model: two poles (motor lag and the wheel-body coupling), two zeros.
pub const DECLARED: ArxOrders = ArxOrders {
    na: 2,
    nb: 2,
    nk: 1,
};

/// What the demo did and found.
#[derive(Debug)]
pub struct ClosedLoopDemo {
    /// The run without the deadband, for reference.
    pub reference: InprocSummary,
    /// The run with the hidden deadband, uncompensated.
    pub before: InprocSummary,
    /// The run with the identified deadband compensated.
    pub after: InprocSummary,
    /// Identification of the wheel actuator from the `before` log.
    pub report: Report,
    /// The deadband width identification found (PWM units), if it found one.
    pub found_deadband: Option<f64>,
    /// The width the `after` run compensates (PWM units; 0 when none was found).
    pub compensated_deadband: f64,
    /// The HTML report.
    pub html: PathBuf,
    /// |Estimated wheel angle| at the end of each run (rad; the target is 0): reference,
    /// before, after.
    pub final_wheel_angle: [f64; 3],
}

/// Why the demo failed.
#[derive(Debug, thiserror::Error)]
pub enum ClosedLoopDemoError {
    /// A run failed.
    #[error(transparent)]
    Run(#[from] AppError),
    /// The log could not be read back.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// Identification failed.
    #[error("identification of the wheel actuator: {0}")]
    Identify(#[from] SysidError),
    /// The config has no actuator to identify.
    #[error("{path}: the config has no actuator")]
    NoActuator {
        /// The config.
        path: PathBuf,
    },
    /// The report could not be written.
    #[error("{path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// Runs the demo on `config_text` (named `config_name` in errors), logging under `runs`.
pub fn run_closed_loop_demo(
    config_text: &str,
    config_name: &Path,
    runs: &Path,
    stop: &AtomicBool,
) -> Result<ClosedLoopDemo, ClosedLoopDemoError> {
    let settings = RunSettings {
        log_dir: runs.to_path_buf(),
        ..RunSettings::default()
    };
    let mut robot = LoadedRobot::from_text(config_text, config_name, &settings)?;
    robot.config.sim.undeclared_deadband = None;
    let reference = run_inproc(&robot, &settings, stop)?;
    robot.config.sim.undeclared_deadband = Some(HIDDEN_DEADBAND);
    let before = run_inproc(&robot, &settings, stop)?;

    let report = identify_wheel(&robot, &before.log.path)?;
    let found_deadband = report
        .effects
        .iter()
        .find(|e| e.kind == EffectKind::Deadband)
        .and_then(|e| e.parameters.get("width").copied());
    let html = before.log.path.with_extension("sysid.html");
    std::fs::write(&html, report.to_html()).map_err(|source| ClosedLoopDemoError::Write {
        path: html.clone(),
        source,
    })?;

    let compensated_deadband = found_deadband.map_or(0.0, compensated_width);
    for actuator in &mut robot.config.actuators {
        actuator.deadband_compensation = compensated_deadband;
    }
    let after = run_inproc(&robot, &settings, stop)?;
    let mut final_wheel_angle = [0.0; 3];
    for (angle, run) in final_wheel_angle
        .iter_mut()
        .zip([&reference, &before, &after])
    {
        *angle = last_abs(&run.log.path, WHEEL_ANGLE)?;
    }
    Ok(ClosedLoopDemo {
        reference,
        before,
        after,
        report,
        found_deadband,
        compensated_deadband,
        html,
        final_wheel_angle,
    })
}

/// The width to compensate for an identified deadband `width`: the nearest whole command count.
///
/// Why not the identified width itself: an error `e` in the compensated width acts on the
/// regulated wheel as a constant input bias of `e` PWM while the controller pushes it home, and
/// the LQR's wheel-angle gain (about 100 PWM/rad) turns that into a wheel left `e / 100` rad off
/// target (measured 0.0095 rad per PWM, on Bbot's dedicated simulation and on its files'). Finer
/// than a count, the identified width is below what the servo can realize (it rounds each
/// command) and its fraction is the identification's error (60.11 and 60.23 for the hidden 60
/// on the two simulations' logs), which the closed loop amplifies: compensated at 60.23 the
/// wheel ends 0.0094 rad off against 0.0071 without the deadband, at 60 it ends 0.0075.
/// Compensating a fixed fraction short of the width does not help: each PWM under leaves
/// 0.0095 rad the other way (98 % of it, 58.9: 0.0031 rad; 95 %: 0.021).
pub(crate) fn compensated_width(width: f64) -> f64 {
    (width / COMMAND_RESOLUTION).round() * COMMAND_RESOLUTION
}

/// The `(input, output)` columns of the wheel actuator in an upright log.
fn wheel_columns(robot: &LoadedRobot) -> Result<(String, String), ClosedLoopDemoError> {
    let actuator =
        robot
            .config
            .actuators
            .first()
            .ok_or_else(|| ClosedLoopDemoError::NoActuator {
                path: robot.path.clone(),
            })?;
    Ok((
        format!("command.applied_{}", actuator.name),
        format!("sensors.{WHEEL_SENSOR}"),
    ))
}

/// Identifies applied PWM → wheel velocity from the log at `path`.
fn identify_wheel(robot: &LoadedRobot, path: &Path) -> Result<Report, ClosedLoopDemoError> {
    let (input, output) = wheel_columns(robot)?;
    let data = load_dataset(path, &[&input, &output], None)?;
    let options = IdentifyOptions {
        input,
        output,
        model: ModelSpec::Arx(DECLARED),
        ..IdentifyOptions::default()
    };
    Ok(identify(&data, &options)?)
}

/// |last value| of `column` in the log at `path`.
fn last_abs(path: &Path, column: &str) -> Result<f64, ClosedLoopDemoError> {
    let data = load_dataset(path, &[column], None)?;
    Ok(data.column(column)?.last().map_or(f64::NAN, |v| v.abs()))
}

impl std::fmt::Display for ClosedLoopDemo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = &self.report;
        writeln!(
            f,
            "Hidden: a {HIDDEN_DEADBAND} PWM deadband on both wheel motors (not in the model)."
        )?;
        writeln!(
            f,
            "Identified from the log: applied PWM -> {WHEEL_SENSOR}, declared ARX({}, {}, {}).",
            DECLARED.na, DECLARED.nb, DECLARED.nk
        )?;
        match self.found_deadband {
            Some(w) => writeln!(
                f,
                "  effect found: deadband, width {w:.1} PWM ({:+.1} % of the hidden {HIDDEN_DEADBAND})",
                100.0 * (w / HIDDEN_DEADBAND - 1.0)
            )?,
            None => writeln!(f, "  no deadband found; the second run is not compensated")?,
        }
        if self.found_deadband.is_some() {
            writeln!(
                f,
                "  compensated at {:.0} PWM (the width to the command's resolution, {COMMAND_RESOLUTION} PWM)",
                self.compensated_deadband
            )?;
        }
        let names: Vec<&str> = r.effects.iter().map(|e| e.kind.name()).collect();
        writeln!(
            f,
            "  all effects, most important first: {}",
            names.join(", ")
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "{:<44}{:>12}{:>12}{:>12}",
            "", "no deadband", "before", "after"
        )?;
        writeln!(
            f,
            "{:<44}{:>12}{:>12.2}{:>12.2}",
            "model fit, free run on held-out data (%)",
            "",
            r.before.fit_percent,
            r.after.fit_percent
        )?;
        writeln!(
            f,
            "{:<44}{:>12}{:>12.3e}{:>12.3e}",
            "model RMSE (rad/s)", "", r.before.rmse, r.after.rmse
        )?;
        let runs = [&self.reference, &self.before, &self.after];
        let row = |f: &mut std::fmt::Formatter<'_>, label: &str, v: [f64; 3]| {
            writeln!(f, "{label:<44}{:>12.4}{:>12.4}{:>12.4}", v[0], v[1], v[2])
        };
        row(f, "pitch RMS (rad)", runs.map(|s| s.balance.pitch_rms()))?;
        row(
            f,
            "peak pitch after the push (rad)",
            runs.map(|s| s.balance.peak_after_push),
        )?;
        row(
            f,
            "largest |pitch| in the last second (rad)",
            runs.map(|s| s.balance.tail_peak),
        )?;
        row(
            f,
            "|wheel angle| at the end, target 0 (rad)",
            self.final_wheel_angle,
        )?;
        writeln!(
            f,
            "{:<44}{:>12}{:>12}{:>12}",
            "safety trips (cycles)",
            runs[0].tripped_cycles,
            runs[1].tripped_cycles,
            runs[2].tripped_cycles
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "logs: {}",
            runs.map(|s| s.log.path.display().to_string()).join(", ")
        )?;
        write!(f, "report: {}", self.html.display())
    }
}

#[cfg(test)]
mod tests {
    use super::compensated_width;

    #[test]
    fn the_compensated_width_is_the_identified_one_to_a_whole_count() {
        assert_eq!(compensated_width(60.112), 60.0);
        assert_eq!(compensated_width(60.232), 60.0);
        assert_eq!(compensated_width(59.6), 60.0);
        assert_eq!(compensated_width(24.4), 24.0);
        assert_eq!(compensated_width(0.0), 0.0);
    }
}
