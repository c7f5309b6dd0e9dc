//! A current sweep: a slow triangle of command on one actuator of a robot file, the robot lying
//! on its side (no gravity in the leg's plane, so the command moves the joints against inertia
//! alone).
//!
//! A team should characterize every part before controlling anything: which way each motor
//! turns for a positive command, where the drive's deadband is, what torque a current gives.
//! The sweep records exactly that: the command, the effort the drive delivered, and what the
//! joint's encoder saw.

use upright_robot::RobotConfig;

use crate::error::require_positive;
use crate::generic::RobotSim;
use crate::input_chain::InputEffects;
use crate::rapier3d::math::Vector;
use crate::{Result, SimError};

/// A sweep's configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepConfig {
    /// Which actuator, by index in the robot file's `[[actuators]]`.
    pub actuator: usize,
    /// Peak command of the triangle (the actuator's units: A for a current drive).
    pub peak: f64,
    /// Duration of the whole triangle 0 → +peak → −peak → 0 (s).
    pub duration: f64,
    /// Effects between the command and the motor (the drive's deadband, say), on every actuator.
    pub inputs: InputEffects,
}

impl Default for SweepConfig {
    fn default() -> Self {
        Self {
            actuator: 0,
            peak: 0.1,
            duration: 2.0,
            inputs: InputEffects::default(),
        }
    }
}

/// What a sweep recorded, one entry per control period.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepRecord {
    /// Time of each command (s).
    pub t: Vec<f64>,
    /// Command sent (actuator units).
    pub command: Vec<f64>,
    /// Effort the drive delivered over the period that followed (N·m, or N), ground truth.
    pub torque: Vec<f64>,
    /// Position of the swept actuator's joint at the end of the period (rad, or m).
    pub angle: Vec<f64>,
    /// Rate of the swept actuator's joint at the end of the period (rad/s, or m/s).
    pub rate: Vec<f64>,
}

/// The triangle wave at phase `s` in [0, 1): 0 → +1 → −1 → 0.
fn triangle(s: f64) -> f64 {
    if s < 0.25 {
        4.0 * s
    } else if s < 0.75 {
        2.0 - 4.0 * s
    } else {
        4.0 * s - 4.0
    }
}

/// Runs the sweep on the robot `robot` describes, at its loop rate, from its zero state, without
/// gravity and without the actuators' `hold_current` (on its side the robot needs no holding).
pub fn current_sweep(robot: &RobotConfig, config: &SweepConfig) -> Result<SweepRecord> {
    require_positive("sweep.peak", config.peak)?;
    require_positive("sweep.duration", config.duration)?;
    let Some(joint) = robot
        .actuators
        .get(config.actuator)
        .and_then(|a| a.joint.clone())
    else {
        return Err(SimError::InvalidConfig {
            field: "sweep.actuator",
            value: config.actuator as f64,
            reason: "the index of an actuator of the robot file that drives a joint",
        });
    };
    let mut robot = robot.clone();
    robot.sim.initial_pitch = 0.0;
    robot.sim.push_at_s = None;
    let mut sim = RobotSim::with_input_effects(&robot, &config.inputs)?;
    sim.clear_hold_currents();
    sim.plant_mut().world_mut().physics.gravity = Vector::ZERO;
    let zero = vec![0.0; sim.plant().state().len()];
    sim.plant_mut().set_state(&zero);
    let steps = (config.duration / sim.timing().control_period).round() as usize;
    let mut command = vec![0.0; sim.actuators()];
    let mut record = SweepRecord::default();
    for k in 0..steps {
        let value = config.peak * triangle(k as f64 / steps as f64);
        command[config.actuator] = value;
        record.t.push(sim.time());
        sim.advance(&command, true)?;
        record.command.push(value);
        record
            .torque
            .push(sim.plant().applied_effort()[config.actuator]);
        let (angle, rate) = sim.plant().joint_motion(&joint).unwrap_or_default();
        record.angle.push(angle);
        record.rate.push(rate);
    }
    Ok(record)
}

#[cfg(test)]
mod tests {
    use super::triangle;

    #[test]
    fn triangle_visits_both_peaks() {
        assert_eq!(triangle(0.0), 0.0);
        assert_eq!(triangle(0.25), 1.0);
        assert_eq!(triangle(0.75), -1.0);
        assert!(triangle(0.999).abs() < 0.01);
    }
}
