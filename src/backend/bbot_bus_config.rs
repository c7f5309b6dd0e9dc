//! What Bbot's Dynamixel bus is, read from a robot config: the wheel servos (one per actuator,
//! `backend.ids` in actuator order), the leg servos (`backend.leg_ids`), the IMU
//! (`backend.imu_id`), each wheel's motor direction and PWM limit, and the bus watchdog.

use super::error::BbotBusError;
use crate::config::{ActuatorKind, RobotConfig};
use std::time::Duration;
use upright_drivers::dynamixel::xm430_setup::WATCHDOG_UNIT;

/// Largest unicast Dynamixel ID.
pub const MAX_UNICAST_ID: u8 = 252;
/// Full-scale Goal PWM of the XM430 (100 % duty).
pub const PWM_FULL_SCALE: f64 = 885.0;
/// Bus watchdog written to the servos by default: 5 × 20 ms (the servos stop when the host
/// goes silent for that long).
pub const DEFAULT_WATCHDOG: Duration = Duration::from_millis(100);
/// Largest Bus Watchdog setting (127 × 20 ms).
pub const MAX_WATCHDOG: Duration = Duration::from_millis(2540);

/// Bbot's bus.
#[derive(Clone, Debug, PartialEq)]
pub struct BbotBusConfig {
    /// Wheel servo IDs, in actuator order (left, right).
    pub wheel_ids: [u8; 2],
    /// Leg servo IDs (read every cycle, never driven by the loop).
    pub leg_ids: Vec<u8>,
    /// The IMU's ID.
    pub imu_id: u8,
    /// Motor direction of each wheel (±1): a servo's readings times it are model units.
    pub directions: [f64; 2],
    /// Largest |Goal PWM| of each wheel (the config's limit, at most 885).
    pub pwm_limits: [f64; 2],
    /// Bus Watchdog of every servo (multiple of 20 ms, at most 2.54 s; zero: off).
    pub watchdog: Duration,
    /// Consecutive cycles with a lost reply after which the backend gives up with an error.
    /// Below it a lost reply only makes its channels stale, so that the estimator predicts
    /// through it and the safety layer's stale-sensor watchdog decides; by default twice the
    /// largest `max_stale_cycles` of the sensors (that watchdog has tripped by then).
    pub lost_reply_limit: u32,
}

impl BbotBusConfig {
    /// The bus a config describes: two PWM actuators on `backend.ids`, the legs and the IMU.
    pub fn from_robot(config: &RobotConfig) -> Result<Self, BbotBusError> {
        let wheel_ids = wheel_ids(config)?;
        let [left, right] = [0, 1].map(|i| config.actuators.get(i));
        let (Some(left), Some(right), 2) = (left, right, config.actuators.len()) else {
            return Err(config_error(
                "actuators",
                format!(
                    "Bbot has 2 wheels, the config has {} actuators",
                    config.actuators.len()
                ),
            ));
        };
        for actuator in [left, right] {
            if actuator.kind != ActuatorKind::Pwm {
                return Err(config_error(
                    "actuators.kind",
                    format!(
                        "{}: kind = \"{}\", the wheels are driven by PWM",
                        actuator.name, actuator.kind
                    ),
                ));
            }
        }
        let imu_id = config
            .backend
            .imu_id
            .ok_or_else(|| config_error("backend.imu_id", "missing".into()))?;
        let bus = Self {
            wheel_ids,
            leg_ids: config.backend.leg_ids.clone(),
            imu_id,
            directions: [left, right].map(|a| f64::from(a.direction.get_ref().signum())),
            pwm_limits: [left, right].map(|a| a.limit.abs().min(PWM_FULL_SCALE)),
            watchdog: DEFAULT_WATCHDOG,
            lost_reply_limit: super::lost_reply_limit(config),
        };
        bus.check_ids()?;
        Ok(bus)
    }

    /// Sets the bus watchdog (rounded down to 20 ms; above 2.54 s is an error).
    pub fn with_watchdog(mut self, watchdog: Duration) -> Result<Self, BbotBusError> {
        if watchdog > MAX_WATCHDOG {
            return Err(config_error(
                "watchdog",
                format!(
                    "{} ms, at most {} ms",
                    watchdog.as_millis(),
                    MAX_WATCHDOG.as_millis()
                ),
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

    /// Every servo, wheels first: the IDs of the cycle's state read.
    pub fn servo_ids(&self) -> Vec<u8> {
        self.wheel_ids
            .iter()
            .chain(&self.leg_ids)
            .copied()
            .collect()
    }

    /// Every ID is unicast and appears once.
    fn check_ids(&self) -> Result<(), BbotBusError> {
        let mut all = self.servo_ids();
        all.push(self.imu_id);
        if let Some(&bad) = all.iter().find(|&&id| id > MAX_UNICAST_ID) {
            return Err(config_error(
                "backend",
                format!("ID {bad} is not a unicast ID (0..=252)"),
            ));
        }
        let mut sorted = all.clone();
        sorted.sort_unstable();
        match sorted.windows(2).find(|pair| pair[0] == pair[1]) {
            Some(pair) => Err(config_error(
                "backend",
                format!(
                    "ID {} is used twice in {all:?} (wheels, legs, IMU)",
                    pair[0]
                ),
            )),
            None => Ok(()),
        }
    }
}

fn wheel_ids(config: &RobotConfig) -> Result<[u8; 2], BbotBusError> {
    let ids = config.backend.ids.as_deref().unwrap_or_default();
    <[u8; 2]>::try_from(ids).map_err(|_| {
        config_error(
            "backend.ids",
            format!("{ids:?}: exactly 2 wheel servo IDs, in actuator order"),
        )
    })
}

fn config_error(field: &'static str, reason: String) -> BbotBusError {
    BbotBusError::Config { field, reason }
}
