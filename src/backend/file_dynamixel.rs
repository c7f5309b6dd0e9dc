//! Any robot file's Dynamixel bus as the loop's [`Hardware`], over any [`Transport`] (a U2D2's
//! serial port, or the pseudo-terminal of `upright emulate --robot FILE`).
//!
//! Setup ([`FileDynamixel::connect`]): the IMU first (Ping, model number, Return Delay 0: its
//! replies still come after the power-up Return Delay the master's deadlines assume until the
//! servos' setup lowers it), then every servo pinged and its model number checked; the driving
//! servos get Return Delay 0, the file's operating mode (PWM for `xm430_pwm`, current for
//! `xm430_current`), the bus watchdog and torque on; the encoders the same with torque off; the
//! held servos (`backend.leg_ids`) position mode, Goal Position where they are, torque on.
//!
//! Each cycle `read` sends one Fast Sync Read of every servo's present state and one Bulk Read
//! of the IMU's state block, and `write` one Sync Write of the goals. Nothing is retried: a lost
//! reply (timeout, CRC, truncation) makes the channels it would have filled stale for that
//! cycle, the estimator predicting through the gap and the safety layer's stale-sensor watchdog
//! deciding; only [`FileBus::lost_reply_limit`] consecutive cycles with a loss end the run. IMU
//! channels are fresh when its Sample Count moved. `write` with `enable == false` turns the
//! drivers' torque off; [`FileDynamixel::shutdown`] (or drop) turns torque off on every servo.
//!
//! Units: the loop's commands are in actuator units (PWM counts, or amperes), the controller's
//! maps having applied scale and direction; sensors are joint positions (rad, or m through the
//! pulley) and rates, signed by each servo's direction, and the IMU's pitch (rad) and rates
//! (rad/s) in the frame of the link it is fixed to.

use super::file_bus::{BusServo, FileBus, Goal, ImuReading, Register, Source, POSITION_MODE};
use super::lost_replies::LostReplies;
use std::time::Instant;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::dynamixel::control_table::address;
use upright_drivers::dynamixel::imu_registers::{self, ImuState, RATE_SCALE};
use upright_drivers::dynamixel::units::{amps_to_current, position_to_rad, velocity_to_rad_per_s};
use upright_drivers::dynamixel::xm430_setup::shutdown;
use upright_drivers::dynamixel::{
    BulkReadRecord, Error as BusError, Master, PresentState, StateRead, SyncWriteRecord, Transport,
    Xm430Setup,
};

/// What went wrong on a robot file's Dynamixel bus.
#[derive(Debug, thiserror::Error)]
pub enum FileBusError {
    /// A transfer failed (with the driver's actual-versus-expected detail).
    #[error("{during} (IDs {ids:?}): {source}")]
    Bus {
        /// What was being done.
        during: &'static str,
        /// The devices involved.
        ids: Vec<u8>,
        /// The driver's error.
        source: BusError,
    },
    /// The loop's frames do not match the bus (a sensor or actuator count).
    #[error("the loop has {frame} {what}, the bus file {bus}")]
    Size {
        /// Sensors or actuators.
        what: &'static str,
        /// The loop's count.
        frame: usize,
        /// The file's.
        bus: usize,
    },
    /// Replies were lost on too many consecutive cycles: the bus or a device is gone.
    #[error(
        "{cycles} consecutive cycles lost a reply (limit {limit}); last: {}",
        last.as_ref().map_or_else(|| "none recorded".to_string(), ToString::to_string)
    )]
    BusSilent {
        /// Consecutive cycles with a loss.
        cycles: u32,
        /// The limit.
        limit: u32,
        /// The last loss.
        last: Option<Box<FileBusError>>,
    },
}

impl FileBusError {
    /// Whether a reply did not come in time (a lost status packet, a silent device).
    pub fn is_timeout(&self) -> bool {
        matches!(
            self,
            Self::Bus {
                source: BusError::Timeout { .. },
                ..
            }
        )
    }

    /// Whether a cycle's reply was lost to the wire: it did not come in time, came corrupted
    /// or came short. These are tolerated for a while; anything else is not.
    pub fn is_lost_reply(&self) -> bool {
        matches!(
            self,
            Self::Bus {
                source: BusError::Timeout { .. }
                    | BusError::CrcMismatch { .. }
                    | BusError::Truncated { .. },
                ..
            }
        )
    }
}

/// A robot file's servos and IMU on one Dynamixel bus.
pub struct FileDynamixel<T: Transport> {
    master: Master<T>,
    bus: FileBus,
    ids: Vec<u8>,
    drives: Vec<u8>,
    present: Vec<PresentState>,
    imu: ImuState,
    /// Sample Count of the last IMU read (`None` before the first).
    last_sample: Option<u16>,
    torque_on: bool,
    shut_down: bool,
    epoch: Instant,
    lost: LostReplies<FileBusError>,
}

/// A closure turning a driver error of `during` on `ids` into a [`FileBusError`].
fn bus_error(during: &'static str, ids: &[u8]) -> impl FnOnce(BusError) -> FileBusError {
    let ids = ids.to_vec();
    move |source| FileBusError::Bus {
        during,
        ids,
        source,
    }
}

impl<T: Transport> FileDynamixel<T> {
    /// Sets up every device of `bus` on `master`: drivers' torque on at goal 0, held servos
    /// holding where they are.
    pub fn connect(mut master: Master<T>, bus: FileBus) -> Result<Self, FileBusError> {
        if let Some(imu) = &bus.imu {
            setup_imu(&mut master, imu.id)?;
        }
        let drives = bus.drive_ids();
        let encoders = bus.encoder_ids();
        let driving = Xm430Setup {
            operating_mode: bus.goal.mode(),
            bus_watchdog: bus.watchdog_units(),
            ..Xm430Setup::default()
        };
        driving
            .apply(&mut master, &drives)
            .map_err(bus_error("setting up the driving servos", &drives))?;
        let reading = Xm430Setup {
            torque: false,
            ..driving
        };
        reading
            .apply(&mut master, &encoders)
            .map_err(bus_error("setting up the encoder servos", &encoders))?;
        setup_held(&mut master, &bus.held, bus.watchdog_units())?;
        let ids = bus.ids();
        Ok(Self {
            master,
            present: vec![PresentState::default(); ids.len()],
            ids,
            drives,
            imu: ImuState::default(),
            last_sample: None,
            lost: LostReplies::new(bus.lost_reply_limit),
            bus,
            torque_on: true,
            shut_down: false,
            epoch: Instant::now(),
        })
    }

    /// The bus master (its transport, link timing).
    pub fn master(&self) -> &Master<T> {
        &self.master
    }

    /// The bus master, mutably (a test's reply margin, diagnostics between runs).
    pub fn master_mut(&mut self) -> &mut Master<T> {
        &mut self.master
    }

    /// The present state of every servo from the last read, in [`FileBus::ids`] order.
    pub fn present(&self) -> &[PresentState] {
        &self.present
    }

    /// The IMU's state block from the last read.
    pub fn imu(&self) -> &ImuState {
        &self.imu
    }

    /// Replies lost since connect.
    pub fn lost_replies(&self) -> u64 {
        self.lost.total()
    }

    /// Turns torque off on every servo (one broadcast, then each servo checked).
    pub fn shutdown(&mut self) -> Result<(), FileBusError> {
        self.shut_down = true;
        self.torque_on = false;
        shutdown(&mut self.master, &self.ids).map_err(bus_error("turning torque off", &self.ids))
    }

    fn set_torque(&mut self, on: bool) -> Result<(), FileBusError> {
        let value = [u8::from(on)];
        let records: Vec<_> = self
            .drives
            .iter()
            .map(|&id| SyncWriteRecord { id, data: &value })
            .collect();
        self.master
            .sync_write(address::TORQUE_ENABLE, 1, &records)
            .map_err(bus_error("Sync Write of Torque Enable", &self.drives))?;
        self.torque_on = on;
        Ok(())
    }

    /// The raw goal of each driver for `values` (actuator units), clamped to each limit.
    fn goals(&self, values: &[f64], enable: bool) -> Vec<i16> {
        values
            .iter()
            .zip(&self.bus.limits)
            .map(|(&v, &limit)| {
                let v = if enable { v.clamp(-limit, limit) } else { 0.0 };
                match self.bus.goal {
                    // A float-to-int cast saturates and maps NaN to 0.
                    Goal::Pwm => v.round() as i16,
                    Goal::Current => amps_to_current(v),
                }
            })
            .collect()
    }

    fn write_goals(&mut self, goals: &[i16]) -> Result<(), FileBusError> {
        let bytes: Vec<[u8; 2]> = goals.iter().map(|g| g.to_le_bytes()).collect();
        let records: Vec<_> = self
            .drives
            .iter()
            .zip(&bytes)
            .map(|(&id, data)| SyncWriteRecord { id, data })
            .collect();
        let (at, during) = match self.bus.goal {
            Goal::Pwm => (address::GOAL_PWM, "Sync Write of Goal PWM"),
            Goal::Current => (address::GOAL_CURRENT, "Sync Write of Goal Current"),
        };
        self.master
            .sync_write(at, 2, &records)
            .map_err(bus_error(during, &self.drives))
    }

    /// Fast Sync Read of every servo's present state.
    fn read_servos(&mut self) -> Result<(), FileBusError> {
        self.master
            .read_present(&self.ids, &mut self.present, StateRead::Fast)
            .map_err(bus_error(
                "Fast Sync Read of the servos' present state",
                &self.ids,
            ))
    }

    /// Bulk Read of the IMU's state block; whether it holds a new sample (no IMU: `false`).
    fn read_imu(&mut self) -> Result<bool, FileBusError> {
        let Some(id) = self.bus.imu.as_ref().map(|imu| imu.id) else {
            return Ok(false);
        };
        let record = BulkReadRecord {
            id,
            address: ImuState::ADDRESS,
            length: ImuState::LEN as u16,
        };
        let imu = &mut self.imu;
        self.master
            .bulk_read(&[record], |_, _, data| {
                *imu = ImuState::from_le_bytes(data)?;
                Ok(())
            })
            .map_err(bus_error("Bulk Read of the IMU state", &[id]))?;
        let fresh = self.last_sample != Some(self.imu.sample_count);
        self.last_sample = Some(self.imu.sample_count);
        Ok(fresh)
    }

    /// A lost reply becomes `None` (and is counted); any other error stays an error.
    fn tolerate<V>(&mut self, result: Result<V, FileBusError>) -> Result<Option<V>, FileBusError> {
        self.lost.tolerate(result, FileBusError::is_lost_reply)
    }

    /// The value of `source` from this cycle's readings.
    fn value(&self, source: Source) -> f64 {
        match source {
            Source::Servo { servo, register } => {
                joint_value(&self.bus.servos[servo], &self.present[servo], register)
            }
            Source::Imu(reading) => imu_value(&self.imu, reading),
        }
    }
}

/// A joint's position or rate from its servo's present state.
pub(crate) fn joint_value(servo: &BusServo, present: &PresentState, register: Register) -> f64 {
    let shaft = match register {
        Register::Position => position_to_rad(present.position),
        Register::Velocity => velocity_to_rad_per_s(present.velocity),
    };
    servo.direction * shaft * servo.travel_per_rad
}

/// An IMU reading in SI units. The block holds the gyro as Z, Y, X.
pub(crate) fn imu_value(imu: &ImuState, reading: ImuReading) -> f64 {
    match reading {
        ImuReading::Pitch => imu.pitch_rad(),
        ImuReading::Gyro(axis) => {
            let raw = imu.gyro_zyx.get(2usize.wrapping_sub(axis)).copied();
            raw.map_or(f64::NAN, |r| f64::from(r) * RATE_SCALE)
        }
    }
}

impl<T: Transport, const NY: usize, const NU: usize> Hardware<NY, NU> for FileDynamixel<T> {
    type Error = FileBusError;

    /// One Fast Sync Read of every servo and one Bulk Read of the IMU. Servo channels are fresh
    /// when the servos' read came back, IMU channels when it holds a new sample; a lost reply
    /// leaves its channels stale with their last value.
    fn read(&mut self, sensors: &mut SensorFrame<NY>) -> Result<(), FileBusError> {
        if self.bus.sensors.len() != NY {
            return Err(FileBusError::Size {
                what: "sensors",
                frame: NY,
                bus: self.bus.sensors.len(),
            });
        }
        let servos = self.read_servos();
        let imu = self.read_imu();
        let servos_fresh = self.tolerate(servos)?.is_some();
        let imu = self.tolerate(imu)?;
        // An IMU read that brought no new sample is not a loss.
        let complete = servos_fresh && imu.is_some();
        self.lost
            .end_cycle(complete)
            .map_err(|gone| FileBusError::BusSilent {
                cycles: gone.cycles,
                limit: gone.limit,
                last: gone.last.map(Box::new),
            })?;
        let imu_fresh = imu.unwrap_or(false);
        for (i, &source) in self.bus.sensors.iter().enumerate() {
            let fresh = match source {
                Source::Servo { .. } => servos_fresh,
                Source::Imu(_) => imu_fresh,
            };
            sensors.fresh[i] = fresh;
            if fresh {
                sensors.values[i] = self.value(source);
            }
        }
        sensors.stamp_ns = u64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(u64::MAX);
        Ok(())
    }

    /// One Sync Write of the goals (preceded by one of Torque Enable when `enable` changes it).
    fn write(&mut self, command: &CommandFrame<NU>) -> Result<(), FileBusError> {
        if self.drives.len() != NU {
            return Err(FileBusError::Size {
                what: "actuators",
                frame: NU,
                bus: self.drives.len(),
            });
        }
        if !command.enable && self.torque_on {
            self.set_torque(false)?;
        }
        if command.enable && !self.torque_on && !self.shut_down {
            self.set_torque(true)?;
        }
        let goals = self.goals(&command.values, command.enable);
        self.write_goals(&goals)
    }
}

impl<T: Transport> Drop for FileDynamixel<T> {
    /// Turns torque off if [`FileDynamixel::shutdown`] was not called.
    fn drop(&mut self) {
        if !self.shut_down {
            let _ = self.shutdown();
        }
    }
}

/// The IMU: Ping, model number, Return Delay 0.
fn setup_imu<T: Transport>(master: &mut Master<T>, id: u8) -> Result<(), FileBusError> {
    let error = bus_error("setting up the IMU", &[id]);
    let check = |master: &mut Master<T>| {
        let ping = master.ping(id)?;
        if ping.model_number != imu_registers::MODEL_NUMBER {
            return Err(BusError::ModelMismatch {
                id,
                expected: imu_registers::MODEL_NUMBER,
                actual: ping.model_number,
            });
        }
        master.write(id, imu_registers::address::RETURN_DELAY_TIME, &[0])
    };
    check(master).map_err(error)
}

/// The held servos: position mode, Goal PWM back to the PWM Limit (in position mode it bounds
/// the drive), Goal Position at Present Position, the watchdog, torque on.
fn setup_held<T: Transport>(
    master: &mut Master<T>,
    ids: &[u8],
    bus_watchdog: u8,
) -> Result<(), FileBusError> {
    let setup = Xm430Setup {
        operating_mode: POSITION_MODE,
        bus_watchdog,
        torque: false,
        ..Xm430Setup::default()
    };
    let during = "setting up the held servos (backend.leg_ids)";
    setup.apply(master, ids).map_err(bus_error(during, ids))?;
    for &id in ids {
        hold_position(master, id).map_err(bus_error(during, &[id]))?;
    }
    Ok(())
}

fn hold_position<T: Transport>(master: &mut Master<T>, id: u8) -> Result<(), BusError> {
    let mut limit = [0u8; 2];
    master.read(id, address::PWM_LIMIT, &mut limit)?;
    master.write(id, address::GOAL_PWM, &limit)?;
    let mut position = [0u8; 4];
    master.read(id, address::PRESENT_POSITION, &mut position)?;
    master.write(id, address::GOAL_POSITION, &position)?;
    master.write(id, address::TORQUE_ENABLE, &[1])
}
