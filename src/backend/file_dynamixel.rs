//! Any robot file's Dynamixel bus as the loop's [`Hardware`], over any [`Transport`] (a U2D2's
//! serial port, or the pseudo-terminal of `upright emulate --robot FILE`).
//!
//! Setup ([`FileDynamixel::connect`]): every servo is pinged and its model number checked; the
//! driving servos get Return Delay 0, the file's operating mode (PWM for `xm430_pwm`, current for
//! `xm430_current`), the bus watchdog and torque on; the encoders the same with torque off. Each
//! cycle `read` sends one Fast Sync Read of every servo's present state and `write` one Sync
//! Write of the goals. Nothing is retried: a lost reply is an error, which the loop runner turns
//! into the safe command and the end of the run. `write` with `enable == false` turns the
//! drivers' torque off; [`FileDynamixel::shutdown`] (or drop) turns torque off on every servo.
//!
//! Units: the loop's commands are in actuator units (PWM counts, or amperes), the controller's
//! maps having applied scale and direction; sensors are joint positions (rad, or m through the
//! pulley) and rates, signed by each servo's direction.

use super::file_bus::{FileBus, Goal, Register};
use std::time::Instant;
use upright_core::{CommandFrame, Hardware, SensorFrame};
use upright_drivers::dynamixel::control_table::address;
use upright_drivers::dynamixel::units::{amps_to_current, position_to_rad, velocity_to_rad_per_s};
use upright_drivers::dynamixel::xm430_setup::shutdown;
use upright_drivers::dynamixel::{
    Error as BusError, Master, PresentState, StateRead, SyncWriteRecord, Transport, Xm430Setup,
};

/// What went wrong on a robot file's Dynamixel bus.
#[derive(Debug, thiserror::Error)]
pub enum FileBusError {
    /// A transfer failed (with the driver's actual-versus-expected detail).
    #[error("{during} (IDs {ids:?}): {source}")]
    Bus {
        /// What was being done.
        during: &'static str,
        /// The servos involved.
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
}

/// A robot file's servos on one Dynamixel bus.
pub struct FileDynamixel<T: Transport> {
    master: Master<T>,
    bus: FileBus,
    ids: Vec<u8>,
    drives: Vec<u8>,
    present: Vec<PresentState>,
    torque_on: bool,
    shut_down: bool,
    epoch: Instant,
}

impl<T: Transport> FileDynamixel<T> {
    /// Sets up every servo of `bus` on `master`: drivers' torque on at goal 0.
    pub fn connect(mut master: Master<T>, bus: FileBus) -> Result<Self, FileBusError> {
        let drives = bus.drive_ids();
        let encoders = bus.encoder_ids();
        let driving = Xm430Setup {
            operating_mode: bus.goal.mode(),
            ..Xm430Setup::default()
        };
        let error = |during, ids: &[u8]| {
            let ids = ids.to_vec();
            move |source| FileBusError::Bus {
                during,
                ids,
                source,
            }
        };
        driving
            .apply(&mut master, &drives)
            .map_err(error("setting up the driving servos", &drives))?;
        let reading = Xm430Setup {
            torque: false,
            ..driving
        };
        reading
            .apply(&mut master, &encoders)
            .map_err(error("setting up the encoder servos", &encoders))?;
        let ids = bus.ids();
        Ok(Self {
            master,
            present: vec![PresentState::default(); ids.len()],
            ids,
            drives,
            bus,
            torque_on: true,
            shut_down: false,
            epoch: Instant::now(),
        })
    }

    /// The present state of every servo from the last read, in bus order.
    pub fn present(&self) -> &[PresentState] {
        &self.present
    }

    /// Turns torque off on every servo (one broadcast, then each servo checked).
    pub fn shutdown(&mut self) -> Result<(), FileBusError> {
        self.shut_down = true;
        self.torque_on = false;
        shutdown(&mut self.master, &self.ids).map_err(|source| FileBusError::Bus {
            during: "turning torque off",
            ids: self.ids.clone(),
            source,
        })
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
            .map_err(|source| FileBusError::Bus {
                during: "Sync Write of Torque Enable",
                ids: self.drives.clone(),
                source,
            })?;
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
            .map_err(|source| FileBusError::Bus {
                during,
                ids: self.drives.clone(),
                source,
            })
    }
}

/// A joint's position or rate from its servo's present state.
pub(crate) fn joint_value(
    servo: &super::file_bus::BusServo,
    present: &PresentState,
    register: Register,
) -> f64 {
    let shaft = match register {
        Register::Position => position_to_rad(present.position),
        Register::Velocity => velocity_to_rad_per_s(present.velocity),
    };
    servo.direction * shaft * servo.travel_per_rad
}

impl<T: Transport, const NY: usize, const NU: usize> Hardware<NY, NU> for FileDynamixel<T> {
    type Error = FileBusError;

    /// One Fast Sync Read of every servo; every channel is fresh when it succeeds.
    fn read(&mut self, sensors: &mut SensorFrame<NY>) -> Result<(), FileBusError> {
        if self.bus.sensors.len() != NY {
            return Err(FileBusError::Size {
                what: "sensors",
                frame: NY,
                bus: self.bus.sensors.len(),
            });
        }
        self.master
            .read_present(&self.ids, &mut self.present, StateRead::Fast)
            .map_err(|source| FileBusError::Bus {
                during: "Fast Sync Read of the servos' present state",
                ids: self.ids.clone(),
                source,
            })?;
        for (i, &(servo, register)) in self.bus.sensors.iter().enumerate() {
            let value = joint_value(&self.bus.servos[servo], &self.present[servo], register);
            sensors.values[i] = value;
            sensors.fresh[i] = true;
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
