//! A body IMU beside a robot file's ODrive boards: the Dynamixel-bus IMU (`backend.imu_id`,
//! upright-drivers `dynamixel::imu_registers`) on its own serial port, read with one Bulk Read
//! of its state block per cycle. The ODrive backend reads a link's pitch and its gyro from it
//! instead of the MoCap radio when the file gives the IMU's ID ([`super::file_odrive`]).
//!
//! The same device and protocol as on a Dynamixel robot, so one emulation serves both; a
//! reading is fresh when the IMU's Sample Count moved since the last read.

use upright_drivers::dynamixel::imu_registers::{self, ImuState};
use upright_drivers::dynamixel::{BulkReadRecord, Error as BusError, Master, Transport};

/// A body IMU the ODrive backend polls once per cycle.
pub trait BodyImu: Send {
    /// The IMU's state block if it holds a new sample since the last poll; `Ok(None)` when it
    /// does not, or when its reply was lost to the wire (the channels stay stale, the safety
    /// layer's watchdog decides). Any other failure is an error text.
    fn poll(&mut self) -> Result<Option<ImuState>, String>;
}

/// The Dynamixel-bus IMU of `backend.imu_id` on its own bus.
pub struct DynamixelBodyImu<T: Transport> {
    master: Master<T>,
    id: u8,
    last_sample: Option<u16>,
}

impl<T: Transport> DynamixelBodyImu<T> {
    /// Pings the IMU `id` on `master`, checks its model number and sets its Return Delay to 0.
    pub fn connect(mut master: Master<T>, id: u8) -> Result<Self, String> {
        let ping = master
            .ping(id)
            .map_err(|e| format!("the body IMU (backend.imu_id {id}): ping: {e}"))?;
        if ping.model_number != imu_registers::MODEL_NUMBER {
            return Err(format!(
                "the body IMU (backend.imu_id {id}): model {}, an IMU is {}",
                ping.model_number,
                imu_registers::MODEL_NUMBER
            ));
        }
        master
            .write(id, imu_registers::address::RETURN_DELAY_TIME, &[0])
            .map_err(|e| format!("the body IMU (backend.imu_id {id}): return delay: {e}"))?;
        Ok(Self {
            master,
            id,
            last_sample: None,
        })
    }
}

/// Whether a Dynamixel read failed on the wire only (tolerated as a stale cycle).
fn lost_on_the_wire(e: &BusError) -> bool {
    matches!(
        e,
        BusError::Timeout { .. } | BusError::CrcMismatch { .. } | BusError::Truncated { .. }
    )
}

impl<T: Transport + Send> BodyImu for DynamixelBodyImu<T> {
    fn poll(&mut self) -> Result<Option<ImuState>, String> {
        let record = BulkReadRecord {
            id: self.id,
            address: ImuState::ADDRESS,
            length: ImuState::LEN as u16,
        };
        let mut state = None;
        let read = self.master.bulk_read(&[record], |_, _, data| {
            state = Some(ImuState::from_le_bytes(data)?);
            Ok(())
        });
        match read {
            Ok(()) => {}
            Err(e) if lost_on_the_wire(&e) => return Ok(None),
            Err(e) => return Err(format!("the body IMU (backend.imu_id {}): {e}", self.id)),
        }
        let Some(state) = state else { return Ok(None) };
        let fresh = self.last_sample != Some(state.sample_count);
        self.last_sample = Some(state.sample_count);
        Ok(fresh.then_some(state))
    }
}
