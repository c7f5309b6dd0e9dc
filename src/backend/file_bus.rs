//! A robot file's Dynamixel bus as plain data: which servo drives which actuator (in which
//! operating mode), which servos with their torque off are encoders, and which servo and
//! register each sensor reads. Built once from the file; the backend and the emulator both use
//! it, so they agree on IDs, directions and units.

use crate::config::{MotorModel, Quantity, RobotConfig};

/// Operating Mode value of current control (Goal Current).
pub const CURRENT_MODE: u8 = 0;
/// Operating Mode value of PWM control (Goal PWM).
pub const PWM_MODE: u8 = 16;

/// How the loop commands the bus's driving servos (one mode for all: one Sync Write a cycle).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Goal {
    /// Goal PWM (±885).
    Pwm,
    /// Goal Current (A on the loop's side, 2.69 mA units on the wire).
    Current,
}

impl Goal {
    /// The Operating Mode it needs.
    pub fn mode(self) -> u8 {
        match self {
            Self::Pwm => PWM_MODE,
            Self::Current => CURRENT_MODE,
        }
    }
}

/// One servo of the bus.
#[derive(Clone, Debug, PartialEq)]
pub struct BusServo {
    /// Its ID.
    pub id: u8,
    /// The URDF joint its shaft turns with.
    pub joint: String,
    /// `1` or `-1`: the servo's positive count against the joint's positive motion.
    pub direction: f64,
    /// Metres of joint travel per radian of shaft (a pulley on a prismatic joint), else 1.
    pub travel_per_rad: f64,
    /// The actuator it realizes; `None`: an encoder, torque off.
    pub actuator: Option<usize>,
}

/// What a sensor reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Register {
    /// Present Position, as the joint's position.
    Position,
    /// Present Velocity, as the joint's rate.
    Velocity,
}

/// A robot file's Dynamixel bus.
#[derive(Clone, Debug, PartialEq)]
pub struct FileBus {
    /// Driving servos in actuator order, then encoders.
    pub servos: Vec<BusServo>,
    /// The drivers' mode.
    pub goal: Goal,
    /// Per sensor: the servo (index into `servos`) and the register it reads.
    pub sensors: Vec<(usize, Register)>,
    /// Per actuator: its limit (actuator units).
    pub limits: Vec<f64>,
}

impl FileBus {
    /// The bus `config` declares, or what is missing (a `key: why` text).
    pub fn from_robot(config: &RobotConfig) -> Result<Self, String> {
        let goal = goal_of(config)?;
        let mut servos = Vec::new();
        for (i, a) in config.actuators.iter().enumerate() {
            let key = format!("actuators.{}", a.name);
            let id = a.dynamixel_id.ok_or(format!("{key}.dynamixel_id: the Dynamixel backend drives each actuator through its servo's ID"))?;
            let joint = a
                .joint
                .clone()
                .ok_or(format!("{key}.joint: names no joint"))?;
            servos.push(BusServo {
                id,
                joint,
                direction: f64::from(*a.direction.get_ref()),
                travel_per_rad: a.pulley_radius.unwrap_or(1.0),
                actuator: Some(i),
            });
        }
        for e in &config.backend.encoders {
            let Some(id) = e.dynamixel_id else { continue };
            // An encoder on a prismatic joint turns with the same pulley as its motor.
            let travel = servos
                .iter()
                .find(|s| s.joint == e.joint)
                .map_or(1.0, |s| s.travel_per_rad);
            servos.push(BusServo {
                id,
                joint: e.joint.clone(),
                direction: f64::from(e.direction),
                travel_per_rad: travel,
                actuator: None,
            });
        }
        let sensors = config
            .sensors
            .iter()
            .map(|s| sensor_source(config, &servos, s))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            servos,
            goal,
            sensors,
            limits: config.actuators.iter().map(|a| a.limit).collect(),
        })
    }

    /// Every servo's ID, in bus order.
    pub fn ids(&self) -> Vec<u8> {
        self.servos.iter().map(|s| s.id).collect()
    }

    /// The driving servos' IDs, in actuator order.
    pub fn drive_ids(&self) -> Vec<u8> {
        self.servos
            .iter()
            .filter(|s| s.actuator.is_some())
            .map(|s| s.id)
            .collect()
    }

    /// The encoders' IDs.
    pub fn encoder_ids(&self) -> Vec<u8> {
        self.servos
            .iter()
            .filter(|s| s.actuator.is_none())
            .map(|s| s.id)
            .collect()
    }
}

/// One mode for every driving servo: PWM for `xm430_pwm`, current for `xm430_current`.
fn goal_of(config: &RobotConfig) -> Result<Goal, String> {
    let mut goal = None;
    for a in &config.actuators {
        let this = match a.motor {
            Some(MotorModel::Xm430Pwm) => Goal::Pwm,
            Some(MotorModel::Xm430Current) => Goal::Current,
            other => {
                let motor = other.map_or("none", MotorModel::as_str);
                return Err(format!("actuators.{}.motor: `{motor}` is not a Dynamixel servo (xm430_pwm or xm430_current)", a.name));
            }
        };
        if goal.is_some_and(|g| g != this) {
            return Err(format!(
                "actuators.{}.motor: every servo of the bus runs in one mode",
                a.name
            ));
        }
        goal = Some(this);
    }
    goal.ok_or_else(|| "actuators: none".to_string())
}

/// The servo and register behind sensor `s`: the servo on the joint of the state it measures.
fn sensor_source(
    config: &RobotConfig,
    servos: &[BusServo],
    s: &crate::config::SensorConfig,
) -> Result<(usize, Register), String> {
    let key = format!("sensors.{}.state", s.name);
    let state = s.state.and_then(|i| config.states.get(i)).ok_or(format!(
        "{key}: the Dynamixel backend reads each sensor from the joint of a named state"
    ))?;
    let register = match state.quantity {
        Quantity::Position => Register::Position,
        Quantity::Velocity => Register::Velocity,
        Quantity::Voltage => return Err(format!("{key}: no servo register holds a voltage state")),
    };
    let joint = state.joint.as_deref().unwrap_or_default();
    let servo = servos.iter().position(|v| v.joint == joint).ok_or(format!(
        "{key}: no servo on joint `{joint}` (an actuator's dynamixel_id or a [[backend.encoders]] entry)"
    ))?;
    Ok((servo, register))
}

/// The indices of joint `joint`'s position and velocity states in `config`'s `[[states]]` (what
/// an emulator writes back to the device on that joint).
pub(crate) fn joint_states(config: &RobotConfig, joint: &str) -> Result<(usize, usize), String> {
    let state = |q: Quantity| {
        config
            .states
            .iter()
            .position(|s| s.quantity == q && s.joint.as_deref() == Some(joint))
            .ok_or(format!("states: joint `{joint}` has no {q:?} state"))
    };
    Ok((state(Quantity::Position)?, state(Quantity::Velocity)?))
}
