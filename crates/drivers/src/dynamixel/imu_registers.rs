//! The register map of an IMU that sits on the Dynamixel bus as a device of its own, read with
//! the same Protocol 2.0 instructions as the servos (Ping, Read, Bulk Read, Fast Bulk Read).
//!
//! It mirrors how the ROBOTIS OpenCR board (the ROBOTIS-OP3 sub-controller) exposes its IMU
//! over Protocol 2.0: an EEPROM area with Model Number, Firmware Version, ID and Return Delay
//! Time at the servos' addresses, and a read-only RAM block with the gyroscope (Z, Y, X), the
//! accelerometer (X, Y, Z) and the orientation (roll, pitch, yaw) as little-endian `i16`s at
//! 32..=49. The scales and the Sample Count at 50 are upright's own (the OpenCR documents
//! neither): angles in 0.1 mrad (±3.2767 rad covers ±π), rates in 1 mrad/s (±32.8 rad/s, about
//! a MEMS gyro's ±2000 °/s full scale), accelerations in 1 mg. Axes are the body frame: pitch
//! positive with the top forward, as the simulation and the Bbot model count it.
//!
//! | Address | Size | Item                | Access | Unit        |
//! |--------:|-----:|---------------------|:------:|-------------|
//! | 0       | 2    | Model Number        | R      | [`MODEL_NUMBER`] |
//! | 6       | 1    | Firmware Version    | R      |             |
//! | 7       | 1    | ID                  | R      |             |
//! | 9       | 1    | Return Delay Time   | RW     | 2 µs        |
//! | 32      | 2    | Gyro Z (yaw rate)   | R      | 1 mrad/s    |
//! | 34      | 2    | Gyro Y (pitch rate) | R      | 1 mrad/s    |
//! | 36      | 2    | Gyro X (roll rate)  | R      | 1 mrad/s    |
//! | 38..=42 | 2 ×3 | Acc X, Y, Z         | R      | 1 mg        |
//! | 44      | 2    | Roll                | R      | 0.1 mrad    |
//! | 46      | 2    | Pitch               | R      | 0.1 mrad    |
//! | 48      | 2    | Yaw                 | R      | 0.1 mrad    |
//! | 50      | 2    | Sample Count        | R      | wraps at 2¹⁶ |
//!
//! One read of [`ImuState::LEN`] bytes at [`ImuState::ADDRESS`] gets the whole block; Sample
//! Count tells a new sample from a repeated one.

use super::error::Error;

/// Model number the IMU answers Ping with (upright's own: no ROBOTIS product uses it).
pub const MODEL_NUMBER: u16 = 0x55A1;
/// Bytes of the register file (addresses 0..=51).
pub const TABLE_LEN: usize = 52;

/// Addresses of the items.
pub mod address {
    /// Model Number (2 bytes).
    pub const MODEL_NUMBER: u16 = 0;
    /// Firmware Version (1 byte).
    pub const FIRMWARE_VERSION: u16 = 6;
    /// ID (1 byte).
    pub const ID: u16 = 7;
    /// Return Delay Time, 2 µs units (1 byte, the only writable item).
    pub const RETURN_DELAY_TIME: u16 = 9;
    /// Gyro Z: yaw rate (2 bytes, first of the state block).
    pub const GYRO_Z: u16 = 32;
    /// Gyro Y: pitch rate.
    pub const GYRO_Y: u16 = 34;
    /// Gyro X: roll rate.
    pub const GYRO_X: u16 = 36;
    /// Accelerometer X.
    pub const ACC_X: u16 = 38;
    /// Roll.
    pub const ROLL: u16 = 44;
    /// Pitch.
    pub const PITCH: u16 = 46;
    /// Yaw.
    pub const YAW: u16 = 48;
    /// Sample Count (2 bytes, last of the state block).
    pub const SAMPLE_COUNT: u16 = 50;
}

/// Radians per raw angle unit.
pub const ANGLE_SCALE: f64 = 1e-4;
/// rad/s per raw rate unit.
pub const RATE_SCALE: f64 = 1e-3;
/// g per raw acceleration unit.
pub const ACC_SCALE: f64 = 1e-3;

/// The IMU's state block (addresses 32..=51), as raw register values.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct ImuState {
    /// Gyro Z, Y, X (yaw, pitch, roll rate), 1 mrad/s.
    pub gyro_zyx: [i16; 3],
    /// Accelerometer X, Y, Z, 1 mg.
    pub acc_xyz: [i16; 3],
    /// Roll, pitch, yaw, 0.1 mrad.
    pub roll_pitch_yaw: [i16; 3],
    /// Sample Count: goes up by one with every new sample.
    pub sample_count: u16,
}

impl ImuState {
    /// Start address of the block.
    pub const ADDRESS: u16 = address::GYRO_Z;
    /// Bytes of the block.
    pub const LEN: usize = (address::SAMPLE_COUNT + 2 - address::GYRO_Z) as usize;

    /// The block for a body state: pitch (rad), pitch rate and yaw rate (rad/s), and the
    /// sample count; roll, roll rate and yaw are zero, the accelerometer reads 1 g along z.
    pub fn planar(pitch: f64, pitch_rate: f64, yaw_rate: f64, sample_count: u16) -> Self {
        Self {
            gyro_zyx: [
                to_raw(yaw_rate, RATE_SCALE),
                to_raw(pitch_rate, RATE_SCALE),
                0,
            ],
            acc_xyz: [0, 0, to_raw(1.0, ACC_SCALE)],
            roll_pitch_yaw: [0, to_raw(pitch, ANGLE_SCALE), 0],
            sample_count,
        }
    }

    /// The block for a body in motion: its pitch (rad) and its angular rate about its own x,
    /// y and z axes (rad/s), and the sample count; roll and yaw are zero, the accelerometer
    /// reads 1 g along z.
    pub fn of_body(pitch: f64, rate_xyz: [f64; 3], sample_count: u16) -> Self {
        let [x, y, z] = rate_xyz;
        let mut state = Self::planar(pitch, y, z, sample_count);
        state.gyro_zyx[2] = to_raw(x, RATE_SCALE);
        state
    }

    /// Parses the [`Self::LEN`] bytes read from [`Self::ADDRESS`].
    pub fn from_le_bytes(data: &[u8]) -> Result<Self, Error> {
        let block: &[u8; Self::LEN] = data.try_into().map_err(|_| Error::ParameterLength {
            instruction: "IMU state",
            expected: Self::LEN,
            actual: data.len(),
        })?;
        let word = |i: usize| i16::from_le_bytes([block[2 * i], block[2 * i + 1]]);
        Ok(Self {
            gyro_zyx: [word(0), word(1), word(2)],
            acc_xyz: [word(3), word(4), word(5)],
            roll_pitch_yaw: [word(6), word(7), word(8)],
            sample_count: word(9) as u16,
        })
    }

    /// The bytes as the device stores them.
    pub fn to_le_bytes(&self) -> [u8; Self::LEN] {
        let words = self
            .gyro_zyx
            .iter()
            .chain(&self.acc_xyz)
            .chain(&self.roll_pitch_yaw)
            .copied()
            .chain([self.sample_count as i16]);
        let mut out = [0u8; Self::LEN];
        for (slot, word) in out.chunks_exact_mut(2).zip(words) {
            slot.copy_from_slice(&word.to_le_bytes());
        }
        out
    }

    /// Pitch in radians.
    pub fn pitch_rad(&self) -> f64 {
        f64::from(self.roll_pitch_yaw[1]) * ANGLE_SCALE
    }

    /// Pitch rate (Gyro Y) in rad/s.
    pub fn pitch_rate_rad_per_s(&self) -> f64 {
        f64::from(self.gyro_zyx[1]) * RATE_SCALE
    }

    /// Yaw rate (Gyro Z) in rad/s.
    pub fn yaw_rate_rad_per_s(&self) -> f64 {
        f64::from(self.gyro_zyx[0]) * RATE_SCALE
    }
}

/// Nearest raw value, saturating at the `i16` range (NaN gives 0).
fn to_raw(physical: f64, scale: f64) -> i16 {
    (physical / scale)
        .round()
        .clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_round_trips_at_its_addresses() {
        let state = ImuState::planar(0.0523, -1.25, 0.5, 7);
        let bytes = state.to_le_bytes();
        assert_eq!(bytes.len(), 20);
        let at = |address: u16| {
            let i = usize::from(address - ImuState::ADDRESS);
            i16::from_le_bytes([bytes[i], bytes[i + 1]])
        };
        assert_eq!(at(address::PITCH), 523);
        assert_eq!(at(address::GYRO_Y), -1250);
        assert_eq!(at(address::GYRO_Z), 500);
        assert_eq!(at(address::SAMPLE_COUNT), 7);
        let back = ImuState::from_le_bytes(&bytes).unwrap();
        assert_eq!(back, state);
        assert!((back.pitch_rad() - 0.0523).abs() < 1e-12);
        assert!((back.pitch_rate_rad_per_s() + 1.25).abs() < 1e-12);
        assert!((back.yaw_rate_rad_per_s() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn out_of_range_values_saturate_and_short_blocks_are_refused() {
        let state = ImuState::planar(10.0, f64::NAN, -1e9, 0);
        assert_eq!(state.roll_pitch_yaw[1], i16::MAX);
        assert_eq!(state.gyro_zyx, [i16::MIN, 0, 0]);
        assert_eq!(
            ImuState::from_le_bytes(&[0; 12]),
            Err(Error::ParameterLength {
                instruction: "IMU state",
                expected: 20,
                actual: 12
            })
        );
    }
}
