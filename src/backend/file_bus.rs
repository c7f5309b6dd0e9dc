//! A robot file's Dynamixel bus as plain data: which servo drives which actuator (in which
//! operating mode), which servos with their torque off are encoders, which are held in place
//! (`backend.leg_ids`), the IMU (`backend.imu_id`), and which servo register or IMU reading
//! each sensor reads. Built once from the file; the backend and the emulator both use
//! it, so they agree on IDs, directions and units.

use crate::config::{MotorModel, Quantity, RobotConfig};
use std::time::Duration;
use upright_drivers::dynamixel::xm430_setup::WATCHDOG_UNIT;

/// Bus Watchdog written to the servos by default: 5 × 20 ms (a servo stops when the host has
/// been silent for that long).
pub const DEFAULT_WATCHDOG: Duration = Duration::from_millis(100);
/// Largest Bus Watchdog setting (127 × 20 ms).
pub const MAX_WATCHDOG: Duration = Duration::from_millis(2540);

/// Operating Mode value of current control (Goal Current).
pub const CURRENT_MODE: u8 = 0;
/// Operating Mode value of PWM control (Goal PWM).
pub const PWM_MODE: u8 = 16;
/// Operating Mode value of position control (Goal Position): the held servos.
pub const POSITION_MODE: u8 = 3;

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

/// What a servo sensor reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Register {
    /// Present Position, as the joint's position.
    Position,
    /// Present Velocity, as the joint's rate.
    Velocity,
}

/// What an IMU sensor reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImuReading {
    /// The pitch of the link it is fixed to (rad).
    Pitch,
    /// The gyro about axis `0` (x, roll), `1` (y, pitch) or `2` (z, yaw) of the link's frame
    /// (rad/s).
    Gyro(usize),
}

/// Where one sensor channel comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// A register of a servo (index into [`FileBus::servos`]).
    Servo {
        /// The servo.
        servo: usize,
        /// The register.
        register: Register,
    },
    /// The IMU's state block.
    Imu(ImuReading),
}

/// The IMU on the bus.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BusImu {
    /// Its ID.
    pub id: u8,
    /// The URDF link it is fixed to (the link every IMU sensor names); `None`: no sensor reads
    /// it (it is still set up and read every cycle, as the bus's budget counts it).
    pub link: Option<String>,
}

/// A robot file's Dynamixel bus.
#[derive(Clone, Debug, PartialEq)]
pub struct FileBus {
    /// Driving servos in actuator order, then encoders.
    pub servos: Vec<BusServo>,
    /// Servos no actuator drives and no sensor reads, held in position mode where they are at
    /// start and read every cycle (`backend.leg_ids`).
    pub held: Vec<u8>,
    /// The IMU (`backend.imu_id`).
    pub imu: Option<BusImu>,
    /// The drivers' mode.
    pub goal: Goal,
    /// Per sensor: where its reading comes from.
    pub sensors: Vec<Source>,
    /// Per actuator: its limit (actuator units).
    pub limits: Vec<f64>,
    /// Consecutive cycles with a lost reply after which the backend takes the bus for gone
    /// ([`super::lost_reply_limit`]).
    pub lost_reply_limit: u32,
    /// Bus Watchdog of every servo (a multiple of 20 ms, at most [`MAX_WATCHDOG`]; zero: off).
    pub watchdog: Duration,
}

impl FileBus {
    /// The bus `config` declares, or what is missing (a `key: why` text).
    pub fn from_robot(config: &RobotConfig) -> Result<Self, String> {
        let goal = goal_of(config)?;
        let mut servos = Vec::new();
        for (i, a) in config.actuators.iter().enumerate() {
            let key = format!("actuators.{}", a.name);
            let id = config.actuator_servo_id(i).ok_or(format!("{key}.dynamixel_id: the Dynamixel backend drives each actuator through its servo's ID (or backend.ids, in actuator order)"))?;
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
            .collect::<Result<Vec<_>, _>>()?;
        let imu = imu_of(config, &sensors)?;
        Ok(Self {
            servos,
            held: config.backend.leg_ids.clone(),
            imu,
            goal,
            sensors,
            limits: config.actuators.iter().map(|a| a.limit).collect(),
            lost_reply_limit: super::lost_reply_limit(config),
            watchdog: DEFAULT_WATCHDOG,
        })
    }

    /// Sets the bus watchdog (rounded down to 20 ms), or says why it cannot be.
    pub fn with_watchdog(mut self, watchdog: Duration) -> Result<Self, String> {
        if watchdog > MAX_WATCHDOG {
            return Err(format!(
                "bus watchdog: {} ms, at most {} ms",
                watchdog.as_millis(),
                MAX_WATCHDOG.as_millis()
            ));
        }
        self.watchdog = watchdog;
        Ok(self)
    }

    /// The Bus Watchdog register value (20 ms units).
    pub fn watchdog_units(&self) -> u8 {
        let units = self.watchdog.as_millis() / WATCHDOG_UNIT.as_millis();
        u8::try_from(units).unwrap_or(u8::MAX).min(127)
    }

    /// Every servo's ID, in the order of the cycle's state read: [`Self::servos`], then the
    /// held ones.
    pub fn ids(&self) -> Vec<u8> {
        self.servos
            .iter()
            .map(|s| s.id)
            .chain(self.held.iter().copied())
            .collect()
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

/// The IMU of `backend.imu_id`, fixed to the one link its sensors name.
fn imu_of(config: &RobotConfig, sensors: &[Source]) -> Result<Option<BusImu>, String> {
    let mut link: Option<&str> = None;
    for (s, source) in config.sensors.iter().zip(sensors) {
        if !matches!(source, Source::Imu(_)) {
            continue;
        }
        let this = imu_link(config, s).unwrap_or_default();
        match link {
            Some(first) if first != this => {
                return Err(format!(
                    "sensors.{}: reads link `{this}`, another sensor link `{first}`: the bus has one IMU (backend.imu_id), fixed to one link",
                    s.name
                ))
            }
            _ => link = Some(this),
        }
        if config.backend.imu_id.is_none() {
            return Err(format!(
                "backend.imu_id: sensor `{}` reads link `{this}`, which only the IMU on the bus measures; give its ID",
                s.name
            ));
        }
    }
    Ok(config.backend.imu_id.map(|id| BusImu {
        id,
        link: link.map(str::to_string),
    }))
}

/// The link an IMU sensor reads: its own `link` (a gyro), else its state's.
fn imu_link<'c>(config: &'c RobotConfig, s: &'c crate::config::SensorConfig) -> Option<&'c str> {
    s.link.as_deref().or_else(|| {
        let state = config.states.get(s.state?)?;
        state.link.as_deref()
    })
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

/// Where sensor `s` reads: the IMU for a gyro or a link's pitch state, else the servo on the
/// joint of the state it measures (the sensor's own `joint` among a mean state's `joints`).
fn sensor_source(
    config: &RobotConfig,
    servos: &[BusServo],
    s: &crate::config::SensorConfig,
) -> Result<Source, String> {
    if let (Some(_), Some(axis)) = (&s.link, s.gyro_axis) {
        return Ok(Source::Imu(ImuReading::Gyro(axis.index())));
    }
    let key = format!("sensors.{}.state", s.name);
    let state = s.state.and_then(|i| config.states.get(i)).ok_or(format!(
        "{key}: the Dynamixel backend reads each sensor from the joint or link of a named state, or is a gyro (`link`, `gyro_axis`)"
    ))?;
    if state.link.is_some() {
        return match state.quantity {
            Quantity::Position => Ok(Source::Imu(ImuReading::Pitch)),
            Quantity::Velocity => Ok(Source::Imu(ImuReading::Gyro(1))),
            Quantity::Voltage => Err(format!("{key}: no IMU register holds a voltage")),
        };
    }
    let register = match state.quantity {
        Quantity::Position => Register::Position,
        Quantity::Velocity => Register::Velocity,
        Quantity::Voltage => return Err(format!("{key}: no servo register holds a voltage state")),
    };
    let joints = state.joint_names();
    let joint = match (&s.joint, joints.as_slice()) {
        (Some(own), _) => own.as_str(),
        (None, [only]) => only,
        (None, _) => {
            return Err(format!(
                "sensors.{}.joint: state `{}` is the mean of joints {}; name the one whose servo gives this reading",
                s.name,
                state.name,
                joints.join(", ")
            ))
        }
    };
    let servo = servos.iter().position(|v| v.joint == joint).ok_or(format!(
        "{key}: no servo on joint `{joint}` (an actuator's dynamixel_id or a [[backend.encoders]] entry)"
    ))?;
    Ok(Source::Servo { servo, register })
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
