//! What a probe's answer means for a robot config's `[[backend.odrive.motors]]`.
//!
//! The backend sends each motor `direction` times the model-frame current and reads its
//! encoder as `encoder_direction` times the model-frame angle, so a positive model current
//! moves the model angle by `direction · s · encoder_direction`, where `s` is what the probe
//! measured (+1: a positive command turned the encoder positive). The loop feeds back with the
//! right sign only when that product is +1, that is `encoder_direction = s · direction`. Which
//! of the two keys is wrong when it is not, the probe cannot see (it needs the joint watched:
//! did it move the model's positive way?), so both fixes are given, the encoder's first.

use super::odrive_probe::ProbeOutcome;
use super::odrive_tool_error::OdriveToolError;
use crate::backend::FileOdriveBus;
use crate::config::{OdriveBackendConfig, RobotConfig};
use std::path::Path;

/// Which board of the config a probed port is.
pub enum BoardChoice<'a> {
    /// `--board N`.
    Index(usize),
    /// The port, found in `backend.odrive.ports`.
    Port(&'a Path),
}

/// The measurement in one sentence.
pub fn describe(outcome: &ProbeOutcome) -> String {
    let unit = match outcome.firmware.command_unit() {
        upright_drivers::odrive::firmware::CommandUnit::NewtonMetres => {
            format!(" ({:.4} N·m)", outcome.command)
        }
        upright_drivers::odrive::firmware::CommandUnit::Amperes => String::new(),
    };
    let cut = outcome
        .cut_short
        .as_ref()
        .map_or_else(String::new, |why| format!("; {why}"));
    let verdict = if outcome.agrees() {
        "positive command, positive encoder: command and encoder agree"
    } else {
        "positive command, negative encoder: command and encoder DISAGREE"
    };
    format!(
        "axis {}: +{} A{unit} for {:.2} s turned the encoder {:+.4} turn{cut}; {verdict}\n",
        outcome.axis,
        outcome.current_a,
        outcome.elapsed.as_secs_f64(),
        outcome.travel_turns
    )
}

/// The rule for the axis's entry when no config is given.
pub fn generic_advice(outcome: &ProbeOutcome) -> String {
    if outcome.agrees() {
        "in this axis's [[backend.odrive.motors]] entry, encoder_direction must equal direction \
         (both 1 or both -1)\n"
            .to_owned()
    } else {
        "in this axis's [[backend.odrive.motors]] entry, encoder_direction must be the opposite \
         of direction (direction = 1 with encoder_direction = -1, or direction = -1 with \
         encoder_direction = 1)\n"
            .to_owned()
    }
}

/// One motor of the config on the probed axis.
struct ConfiguredMotor {
    name: String,
    direction: f64,
    encoder_direction: f64,
}

/// The motors of a robot config on the axis about to be probed (found before the motor
/// moves, so that a config that cannot be judged costs no pulse).
pub struct ConfigTarget {
    file: String,
    board: usize,
    axis: usize,
    motors: Vec<ConfiguredMotor>,
}

impl ConfigTarget {
    /// The `[[backend.odrive.motors]]` entries of `config` (read from `file`) on `axis` of the
    /// board `board` names.
    pub fn resolve(
        file: &Path,
        config: &RobotConfig,
        board: BoardChoice<'_>,
        axis: usize,
    ) -> Result<Self, OdriveToolError> {
        let config_error = |message: String| OdriveToolError::Config {
            file: file.display().to_string(),
            message,
        };
        // The file must be one the ODrive backend runs; its motors are read as written.
        FileOdriveBus::from_robot(config).map_err(config_error)?;
        let boards = config
            .backend
            .odrive
            .as_ref()
            .ok_or_else(|| config_error("backend.odrive: missing".into()))?;
        let board = match board {
            BoardChoice::Index(index) if index < boards.ports.len() => index,
            BoardChoice::Index(index) => {
                return Err(config_error(format!(
                    "--board {index}: backend.odrive.ports has {} board(s)",
                    boards.ports.len()
                )))
            }
            BoardChoice::Port(port) => board_of_port(boards, port).ok_or_else(|| {
                config_error(format!(
                    "{} is not one of backend.odrive.ports ({}); say which board it is with \
                     --board N",
                    port.display(),
                    boards.ports.join(", ")
                ))
            })?,
        };
        let motors: Vec<ConfiguredMotor> = boards
            .motors
            .iter()
            .filter(|m| m.board == board && m.axis == axis)
            .map(|m| ConfiguredMotor {
                name: m.name.clone(),
                direction: f64::from(m.direction),
                encoder_direction: f64::from(m.encoder_direction),
            })
            .collect();
        if motors.is_empty() {
            return Err(config_error(format!(
                "no [[backend.odrive.motors]] entry drives board {board} axis {axis}"
            )));
        }
        Ok(Self {
            file: file.display().to_string(),
            board,
            axis,
            motors,
        })
    }

    /// The verdict on each motor, with the fix where it is wrong.
    pub fn advice(&self, outcome: &ProbeOutcome) -> String {
        let measured = f64::from(outcome.encoder_sign());
        let mut out = String::new();
        for motor in &self.motors {
            let (d, e) = (motor.direction, motor.encoder_direction);
            out.push_str(&format!(
                "{} (board {}, axis {}) in {}: direction = {d}, encoder_direction = {e}: ",
                motor.name, self.board, self.axis, self.file
            ));
            if e == measured * d {
                out.push_str(
                    "consistent, the loop feeds back with the right sign (that positive is the \
                     model's positive way is for you to see: the joint should have moved that \
                     way)\n",
                );
            } else {
                out.push_str(&format!(
                    "MISMATCH, the loop would feed back with the wrong sign\n  fix, in the \
                     [[backend.odrive.motors]] entry with name = \"{}\": encoder_direction = \
                     {}\n  (or, if the joint moved against the model's positive way: direction \
                     = {}, encoder_direction = {})\n",
                    motor.name,
                    measured * d,
                    -d,
                    -measured * d
                ));
            }
        }
        out
    }
}

/// The board whose configured port is `port` (the same path, or the same file behind links).
fn board_of_port(boards: &OdriveBackendConfig, port: &Path) -> Option<usize> {
    let canonical = |p: &Path| std::fs::canonicalize(p).ok();
    boards.ports.iter().position(|configured| {
        let configured = Path::new(configured);
        configured == port
            || (canonical(configured).is_some() && canonical(configured) == canonical(port))
    })
}
