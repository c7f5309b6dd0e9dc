//! Where a robot file's joints meet a bus: the Dynamixel ID of each actuator's servo, and
//! encoders that drive nothing (a Dynamixel servo with its torque off read as an encoder), each
//! ID used once on the bus.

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

/// Every Dynamixel ID a robot file binds appears once (actuators' `dynamixel_id`, encoders');
/// encoder directions are ±1; an encoder names a joint the states know. (Bbot's `backend.ids`,
/// `leg_ids` and `imu_id` are checked by its backend when it connects.)
pub(crate) fn check_bus(c: &Checker<'_>, config: &RobotConfig) -> Result<(), ConfigError> {
    let mut seen: Vec<(u8, String)> = Vec::new();
    let mut claim = |id: u8, owner: String, at: &[super::spans::Step<'_>], key: &str| {
        if let Some((_, first)) = seen.iter().find(|(i, _)| *i == id) {
            let message = format!("Dynamixel ID {id} is also {first}: one device per ID on a bus");
            return Err(c.invalid(at, key, message));
        }
        seen.push((id, owner));
        Ok(())
    };
    let b = &config.backend;
    for (i, a) in config.actuators.iter().enumerate() {
        if let Some(id) = a.dynamixel_id {
            let at = [Key("actuators"), Item(i), Key("dynamixel_id")];
            let key = format!("actuators.{}.dynamixel_id", a.name);
            claim(id, format!("the servo of actuator `{}`", a.name), &at, &key)?;
        }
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
