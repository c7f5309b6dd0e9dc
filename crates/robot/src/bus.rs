//! Where a robot file's joints meet a bus: the Dynamixel ID of each actuator's servo, servos
//! held in place and an IMU on the same bus, and encoders that drive nothing (a Dynamixel servo
//! with its torque off read as an encoder), each ID used once on the bus.

use super::checker::Checker;
use super::spans::Step::{Item, Key};
use super::{ConfigError, RobotConfig};
use serde::Deserialize;

/// An encoder on a joint that nothing drives (`[[backend.encoders]]`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EncoderConfig {
    /// Name, for errors and logs (`pole_servo`).
    pub name: String,
    /// The URDF joint it reads.
    pub joint: String,
    /// A Dynamixel servo with its torque off, read as an encoder: its ID.
    pub dynamixel_id: Option<u8>,
    /// An ODrive's encoder input: the board (index in `backend.odrive.ports`).
    pub board: Option<usize>,
    /// An ODrive's encoder input: the axis (0 or 1) whose encoder it is; the axis drives
    /// nothing.
    pub axis: Option<usize>,
    /// `1` or `-1`: the encoder's positive count against the joint's positive angle.
    #[serde(default = "plus_one")]
    pub direction: i8,
}

fn plus_one() -> i8 {
    1
}

/// Largest unicast Dynamixel ID (253 to 255 are reserved and broadcast).
pub const MAX_DYNAMIXEL_ID: u8 = 252;

impl RobotConfig {
    /// The Dynamixel ID of actuator `i`'s servo: its own `dynamixel_id`, else entry `i` of
    /// `backend.ids` on a bus without ODrive boards (Bbot's files list the wheels there).
    pub fn actuator_servo_id(&self, i: usize) -> Option<u8> {
        let own = self.actuators.get(i)?.dynamixel_id;
        let listed = || {
            (self.backend.odrive.is_none())
                .then(|| self.backend.ids.as_ref()?.get(i).copied())
                .flatten()
        };
        own.or_else(listed)
    }
}

/// Every Dynamixel ID a robot file binds is unicast and appears once (actuators' `dynamixel_id`
/// or `backend.ids`, `backend.leg_ids`, `backend.imu_id`, encoders'); encoder directions are
/// ±1; an encoder names a joint the states know; a sensor's `joint` is one of its state's.
pub(crate) fn check_bus(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    let mut seen: Vec<(u8, String)> = Vec::new();
    let mut claim = |id: u8, owner: String, at: &[super::spans::Step<'_>], key: &str| {
        if id > MAX_DYNAMIXEL_ID {
            let allowed = format!("a unicast Dynamixel ID, 0 to {MAX_DYNAMIXEL_ID}");
            return Err(c.out_of_range(at, key, id.to_string(), allowed));
        }
        if let Some((_, first)) = seen.iter().find(|(i, _)| *i == id) {
            let message = format!("Dynamixel ID {id} is also {first}: one device per ID on a bus");
            return Err(c.invalid(at, key, message));
        }
        seen.push((id, owner));
        Ok(())
    };
    let b = &config.backend;
    check_listed_ids(c, config)?;
    for (i, a) in config.actuators.iter().enumerate() {
        let Some(id) = config.actuator_servo_id(i) else {
            continue;
        };
        let (at, key) = match a.dynamixel_id {
            Some(_) => (
                vec![Key("actuators"), Item(i), Key("dynamixel_id")],
                format!("actuators.{}.dynamixel_id", a.name),
            ),
            None => (
                vec![Key("backend"), Key("ids"), Item(i)],
                format!("backend.ids[{i}]"),
            ),
        };
        claim(id, format!("the servo of actuator `{}`", a.name), &at, &key)?;
    }
    for (i, &id) in b.leg_ids.iter().enumerate() {
        let at = [Key("backend"), Key("leg_ids"), Item(i)];
        let owner = format!("leg servo {i} (backend.leg_ids)");
        claim(id, owner, &at, &format!("backend.leg_ids[{i}]"))?;
    }
    if let Some(id) = b.imu_id {
        let at = [Key("backend"), Key("imu_id")];
        claim(id, "the IMU (backend.imu_id)".into(), &at, "backend.imu_id")?;
    }
    for (i, e) in b.encoders.iter().enumerate() {
        let at = |f| [Key("backend"), Key("encoders"), Item(i), Key(f)];
        let key = |f: &str| format!("backend.encoders.{}.{f}", e.name);
        if e.direction != 1 && e.direction != -1 {
            let allowed = "1 or -1".to_string();
            return Err(c.out_of_range(
                &at("direction"),
                &key("direction"),
                e.direction.to_string(),
                allowed,
            ));
        }
        if !config
            .states
            .iter()
            .any(|s| s.joint_names().contains(&e.joint.as_str()))
        {
            let message = format!("`{}` is not the joint of any state", e.joint);
            return Err(c.invalid(&at("joint"), &key("joint"), message));
        }
        if let Some(id) = e.dynamixel_id {
            claim(
                id,
                format!("encoder `{}`", e.name),
                &at("dynamixel_id"),
                &key("dynamixel_id"),
            )?;
        }
        check_encoder_axis(c, config, i)?;
    }
    check_sensor_joints(c, config)
}

/// `backend.ids` on a Dynamixel bus: one ID per actuator at most, and an actuator that also
/// gives its own `dynamixel_id` gives the same one.
fn check_listed_ids(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    let b = &config.backend;
    let (None, Some(ids)) = (&b.odrive, &b.ids) else {
        return Ok(());
    };
    let n = config.actuators.len();
    if ids.len() > n {
        let message = format!(
            "{} IDs for {n} actuator(s): one servo ID per actuator, in actuator order",
            ids.len()
        );
        return Err(c.invalid(&[Key("backend"), Key("ids")], "backend.ids", message));
    }
    for (i, (&id, a)) in ids.iter().zip(&config.actuators).enumerate() {
        if let Some(own) = a.dynamixel_id.filter(|&own| own != id) {
            let message = format!(
                "is {id}, but actuator `{}` says dynamixel_id = {own}: give one of them",
                a.name
            );
            let at = [Key("backend"), Key("ids"), Item(i)];
            return Err(c.invalid(&at, &format!("backend.ids[{i}]"), message));
        }
    }
    Ok(())
}

/// A sensor's `joint` names one of the joints of the state it measures (a sensor that measures
/// no state, one of the joints the states know).
fn check_sensor_joints(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    for (i, s) in config.sensors.iter().enumerate() {
        let Some(joint) = &s.joint else { continue };
        let at = [Key("sensors"), Item(i), Key("joint")];
        let key = format!("sensors.{}.joint", s.name);
        let message = match s.state.and_then(|j| config.states.get(j)) {
            Some(state) if !state.joint_names().contains(&joint.as_str()) => {
                let joints = state.joint_names();
                if joints.is_empty() {
                    format!("state `{}` is no joint's: remove the key", state.name)
                } else {
                    format!(
                        "`{joint}` is not one of the joints of state `{}` ({})",
                        state.name,
                        joints.join(", ")
                    )
                }
            }
            Some(_) => continue,
            None if config
                .states
                .iter()
                .any(|st| st.joint_names().contains(&joint.as_str())) =>
            {
                continue
            }
            None => format!("`{joint}` is not the joint of any state"),
        };
        return Err(c.invalid(&at, &key, message));
    }
    Ok(())
}

/// An ODrive encoder names a board of `backend.odrive.ports` and an axis (0 or 1) that no motor
/// and no other encoder uses.
fn check_encoder_axis(c: &Checker<'_>, config: &RobotConfig, i: usize) -> Result<(), ConfigError> {
    let e = &config.backend.encoders[i];
    let at = |f| [Key("backend"), Key("encoders"), Item(i), Key(f)];
    let key = |f: &str| format!("backend.encoders.{}.{f}", e.name);
    let (board, axis) = match (e.board, e.axis) {
        (None, None) => return Ok(()),
        (Some(b), Some(a)) => (b, a),
        _ => {
            let message = "an ODrive encoder names both its `board` and its `axis`".into();
            return Err(c.invalid(&at("name"), &key("board"), message));
        }
    };
    let odrive = config.backend.odrive.as_ref();
    let boards = odrive.map_or(0, |o| o.ports.len());
    if board >= boards {
        let allowed = format!("a board index below {boards} (backend.odrive.ports)");
        return Err(c.out_of_range(&at("board"), &key("board"), board.to_string(), allowed));
    }
    if axis > 1 {
        return Err(c.out_of_range(&at("axis"), &key("axis"), axis.to_string(), "0 or 1".into()));
    }
    let motors = odrive.map_or(&[][..], |o| &o.motors[..]);
    if let Some(m) = motors.iter().find(|m| m.board == board && m.axis == axis) {
        let message = format!("board {board} axis {axis} is also motor `{}`", m.name);
        return Err(c.invalid(&at("axis"), &key("axis"), message));
    }
    let others = &config.backend.encoders[..i];
    if let Some(o) = others
        .iter()
        .find(|o| o.board == Some(board) && o.axis == Some(axis))
    {
        let message = format!("board {board} axis {axis} is also encoder `{}`", o.name);
        return Err(c.invalid(&at("axis"), &key("axis"), message));
    }
    Ok(())
}
