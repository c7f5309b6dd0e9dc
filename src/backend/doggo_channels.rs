//! Which reading fills each sensor channel of a Doggo config, in the config's order, and in
//! which units: the body angle φ from the MoCap stream (rad), and each joint's angle (rad) and
//! rate (rad/s) from its motors' encoders, signed by each encoder's direction and averaged
//! over the motors of the joint (the left and right hind leg).

use super::doggo_odrive_error::DoggoOdriveError;
use crate::config::SensorConfig;

/// The channel names the boards and the MoCap stream can fill.
pub const CHANNEL_NAMES: [&str; 5] = ["phi", "theta1", "theta2", "theta1_rate", "theta2_rate"];

/// Where one sensor channel comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// The body angle from the MoCap quaternion.
    BodyAngle,
    /// Joint 0 (knee) or 1 (hip) angle from the encoders' `pos_estimate`.
    JointAngle(usize),
    /// Joint 0 or 1 rate from the encoders' `vel_estimate`.
    JointRate(usize),
}

impl Channel {
    /// The channel a config name stands for.
    pub fn named(name: &str) -> Option<Self> {
        Some(match name {
            "phi" => Self::BodyAngle,
            "theta1" => Self::JointAngle(0),
            "theta2" => Self::JointAngle(1),
            "theta1_rate" => Self::JointRate(0),
            "theta2_rate" => Self::JointRate(1),
            _ => return None,
        })
    }
}

/// The channel of every configured sensor, in order.
pub fn channels_of<const NY: usize>(
    sensors: &[SensorConfig],
) -> Result<[Channel; NY], DoggoOdriveError> {
    if sensors.len() != NY {
        return Err(DoggoOdriveError::Config {
            field: "sensors",
            reason: format!("{} channels configured, the loop has {NY}", sensors.len()),
        });
    }
    let mut channels = [Channel::BodyAngle; NY];
    for (index, (slot, sensor)) in channels.iter_mut().zip(sensors).enumerate() {
        *slot = Channel::named(&sensor.name).ok_or_else(|| DoggoOdriveError::UnknownSensor {
            index,
            name: sensor.name.clone(),
        })?;
    }
    Ok(channels)
}
