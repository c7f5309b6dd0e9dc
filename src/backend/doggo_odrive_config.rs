//! What Doggo's ODrive boards are, read from a robot config (`[backend.odrive]`): the firmware
//! family, one serial port per board, the motor on each axis (which actuator drives it, and
//! its motor and encoder directions, explicit per motor), the MoCap stream, and each
//! actuator's current scale and limit.

use super::doggo_odrive_error::DoggoOdriveError;
use crate::config::{ActuatorKind, OdriveBackendConfig, OdriveMotorConfig, RobotConfig};
use upright_drivers::odrive::FirmwareVersion;

/// Actuators (model inputs) of Doggo: knee and hip.
pub const JOINTS: usize = 2;

/// One motor on an ODrive axis.
#[derive(Clone, Debug, PartialEq)]
pub struct DoggoMotor {
    /// Its name in the config.
    pub name: String,
    /// Board index.
    pub board: usize,
    /// Axis on the board.
    pub axis: usize,
    /// The actuator (and joint) it belongs to: 0 knee, 1 hip.
    pub joint: usize,
    /// ±1: motor current per model-frame current.
    pub direction: f64,
    /// ±1: model-frame angle per encoder angle.
    pub encoder_direction: f64,
}

/// Doggo's boards.
#[derive(Clone, Debug, PartialEq)]
pub struct DoggoOdriveConfig {
    /// Firmware family of every board.
    pub firmware: FirmwareVersion,
    /// Serial port of each board.
    pub ports: Vec<String>,
    /// Serial port of the MoCap radio.
    pub mocap_port: Option<String>,
    /// Rigid-body id of the body in the MoCap stream.
    pub mocap_body_id: u8,
    /// Every driven motor.
    pub motors: Vec<DoggoMotor>,
    /// Each actuator's direction (±1), as its actuator map applied it.
    pub actuator_directions: [f64; JOINTS],
    /// Each actuator's current per N·m of joint torque (A/N·m).
    pub amps_per_nm: [f64; JOINTS],
    /// Each actuator's largest |current| (A).
    pub current_limits: [f64; JOINTS],
    /// Each actuator's `hold_current` (A, its own frame), added to every enabled command.
    pub hold_currents: [f64; JOINTS],
    /// Consecutive cycles with a lost reply after which the backend gives up with an error;
    /// below it a lost reply only makes its channels stale. By default twice the largest
    /// `max_stale_cycles` of the sensors (the safety layer's watchdog has tripped by then).
    pub lost_reply_limit: u32,
}

impl DoggoOdriveConfig {
    /// The boards a config describes: two current actuators and `[backend.odrive]`.
    pub fn from_robot(config: &RobotConfig) -> Result<Self, DoggoOdriveError> {
        let odrive = config
            .backend
            .odrive
            .as_ref()
            .ok_or_else(|| config_error("backend.odrive", "missing".into()))?;
        let actuators = actuators(config)?;
        let firmware = odrive.firmware.parse().map_err(|e| {
            config_error(
                "backend.odrive.firmware",
                format!("{:?}: {e}", odrive.firmware),
            )
        })?;
        let motors = odrive
            .motors
            .iter()
            .map(|m| motor(m, config, odrive))
            .collect::<Result<Vec<_>, _>>()?;
        let boards = Self {
            firmware,
            ports: odrive.ports.clone(),
            mocap_port: odrive.mocap_port.clone(),
            mocap_body_id: odrive.mocap_body_id,
            motors,
            actuator_directions: actuators.map(|a| f64::from(a.direction.get_ref().signum())),
            amps_per_nm: actuators.map(|a| a.scale),
            current_limits: actuators.map(|a| a.limit.abs()),
            hold_currents: actuators.map(|a| a.hold_current),
            lost_reply_limit: super::lost_reply_limit(config),
        };
        boards.check_layout()?;
        Ok(boards)
    }

    /// Number of boards.
    pub fn boards(&self) -> usize {
        self.ports.len()
    }

    /// Axes the cycle of `board` covers: 0 up to its highest driven axis.
    pub fn board_axes(&self, board: usize) -> usize {
        self.motors
            .iter()
            .filter(|m| m.board == board)
            .map(|m| m.axis + 1)
            .max()
            .unwrap_or(0)
    }

    /// Every board drives a motor, every joint has one, no axis is used twice.
    fn check_layout(&self) -> Result<(), DoggoOdriveError> {
        if let Some(board) = (0..self.boards()).find(|&b| self.board_axes(b) == 0) {
            return Err(config_error(
                "backend.odrive.motors",
                format!(
                    "board {board} ({}) drives no motor",
                    self.ports.get(board).map_or("", String::as_str)
                ),
            ));
        }
        if let Some(joint) = (0..JOINTS).find(|&j| !self.motors.iter().any(|m| m.joint == j)) {
            return Err(config_error(
                "backend.odrive.motors",
                format!("actuator {joint} has no motor"),
            ));
        }
        for (i, a) in self.motors.iter().enumerate() {
            if let Some(b) = self.motors[i + 1..]
                .iter()
                .find(|b| (b.board, b.axis) == (a.board, a.axis))
            {
                return Err(config_error(
                    "backend.odrive.motors",
                    format!(
                        "{} and {} are both on board {} axis {}",
                        a.name, b.name, a.board, a.axis
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The two actuators, which must be currents.
fn actuators(
    config: &RobotConfig,
) -> Result<[&crate::config::ActuatorConfig; 2], DoggoOdriveError> {
    let [knee, hip] = config.actuators.as_slice() else {
        return Err(config_error(
            "actuators",
            format!(
                "Doggo has {JOINTS} actuators (knee, hip), the config has {}",
                config.actuators.len()
            ),
        ));
    };
    for actuator in [knee, hip] {
        if actuator.kind != ActuatorKind::Current {
            return Err(config_error(
                "actuators.kind",
                format!(
                    "{}: kind = \"{}\", the ODrives take currents",
                    actuator.name, actuator.kind
                ),
            ));
        }
        if !(actuator.scale.is_finite() && actuator.scale > 0.0) {
            return Err(config_error(
                "actuators.scale",
                format!(
                    "{}: {}, expected a positive A/N·m",
                    actuator.name, actuator.scale
                ),
            ));
        }
    }
    Ok([knee, hip])
}

/// One motor entry, checked against the ports and the actuators.
fn motor(
    m: &OdriveMotorConfig,
    config: &RobotConfig,
    odrive: &OdriveBackendConfig,
) -> Result<DoggoMotor, DoggoOdriveError> {
    let joint = config
        .actuators
        .iter()
        .position(|a| a.name == m.actuator)
        .ok_or_else(|| {
            let names: Vec<&str> = config.actuators.iter().map(|a| a.name.as_str()).collect();
            config_error(
                "backend.odrive.motors.actuator",
                format!(
                    "{}: {:?} is not an actuator ({})",
                    m.name,
                    m.actuator,
                    names.join(", ")
                ),
            )
        })?;
    if m.board >= odrive.ports.len() {
        return Err(config_error(
            "backend.odrive.motors.board",
            format!(
                "{}: board {}, there are {} ports",
                m.name,
                m.board,
                odrive.ports.len()
            ),
        ));
    }
    Ok(DoggoMotor {
        name: m.name.clone(),
        board: m.board,
        axis: m.axis,
        joint,
        direction: sign(m.direction, &m.name, "backend.odrive.motors.direction")?,
        encoder_direction: sign(
            m.encoder_direction,
            &m.name,
            "backend.odrive.motors.encoder_direction",
        )?,
    })
}

fn sign(value: i8, name: &str, field: &'static str) -> Result<f64, DoggoOdriveError> {
    match value {
        1 | -1 => Ok(f64::from(value)),
        _ => Err(config_error(
            field,
            format!("{name}: {value}, must be 1 or -1"),
        )),
    }
}

fn config_error(field: &'static str, reason: String) -> DoggoOdriveError {
    DoggoOdriveError::Config { field, reason }
}
