//! The motor behind each actuator of a robot file: what joint effort a command gives at a joint
//! rate, through the motor's model, its direction and (for a prismatic joint) a pulley.

use upright_robot::{ActuatorConfig, MotorModel};

use crate::motor_odrive::AMPS_PER_NM;
use crate::motor_xm430::{Xm430, Xm430Params};
use crate::Result;

/// How the command becomes shaft torque.
#[derive(Clone, Copy, Debug)]
enum Drive {
    /// The command is the torque (N·m) or force (N).
    Ideal,
    /// Current control with an ideal current loop, clipped at the drive's limit.
    Odrive { torque_per_amp: f64, limit: f64 },
    /// XM430 current mode: k_t · I, but never beyond what the supply voltage gives at the
    /// shaft's speed (τ between (k_t/R)(±V_bus − k_e ω)).
    Xm430Current {
        params: Xm430Params,
        torque_per_amp: f64,
        limit: f64,
    },
    /// XM430 PWM mode: the voltage through its lag, then τ = (k_t/R)(V − k_e ω).
    Xm430Pwm(Xm430),
}

/// A DC motor as a joint drive: torque = damping · (free_speed − joint rate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct DcDrive {
    /// Joint rate at which the motor gives no torque (rad/s or m/s).
    pub free_speed: f64,
    /// Torque per unit of rate below the free speed (N·m·s/rad or N·s/m).
    pub damping: f64,
}

/// One actuator's motor and transmission.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Motor {
    drive: Drive,
    direction: f64,
    /// Pulley radius (m) for a prismatic joint; 1 for a direct drive.
    radius: f64,
    effort: f64,
}

impl Motor {
    /// The motor an actuator of a robot file declares (checked by upright-robot: a motor is
    /// named, a prismatic joint has a pulley unless the command is the force itself).
    pub fn new(config: &ActuatorConfig, prismatic: bool) -> Result<Self> {
        let params = Xm430Params::default();
        let drive = match config.motor.unwrap_or(MotorModel::IdealTorque) {
            MotorModel::IdealTorque => Drive::Ideal,
            MotorModel::OdriveCurrent => Drive::Odrive {
                torque_per_amp: config.torque_constant.unwrap_or(1.0 / AMPS_PER_NM),
                limit: config.limit,
            },
            MotorModel::Xm430Current => Drive::Xm430Current {
                params,
                // For the motor whose model is τ = (k_t/R)(V − k_e ω), k_t equals k_e in SI.
                torque_per_amp: config.torque_constant.unwrap_or(params.back_emf()),
                limit: config.limit,
            },
            MotorModel::Xm430Pwm => Drive::Xm430Pwm(Xm430::new(params)?),
        };
        let radius = match (prismatic, config.pulley_radius) {
            (true, Some(r)) => r,
            _ => 1.0,
        };
        Ok(Self {
            drive,
            direction: f64::from(*config.direction.get_ref()),
            radius,
            effort: 0.0,
        })
    }

    /// The joint effort (N·m, or N on a prismatic joint) over the next `dt` for `command` (in
    /// the actuator's units; `None`: torque off, the joint free) at joint rate `rate`.
    pub fn effort(&mut self, command: Option<f64>, rate: f64, dt: f64) -> f64 {
        let omega = self.direction * rate / self.radius;
        let torque = match (command, &mut self.drive) {
            (None, Drive::Xm430Pwm(servo)) => {
                servo.set_voltage(0.0);
                0.0
            }
            (None, _) => 0.0,
            (Some(u), Drive::Ideal) => u,
            (
                Some(u),
                Drive::Odrive {
                    torque_per_amp,
                    limit,
                },
            ) => u.clamp(-*limit, *limit) * *torque_per_amp,
            (
                Some(u),
                Drive::Xm430Current {
                    params,
                    torque_per_amp,
                    limit,
                },
            ) => {
                let wanted = u.clamp(-*limit, *limit) * *torque_per_amp;
                let k = params.torque_per_volt();
                let back = params.back_emf() * omega;
                wanted.clamp(
                    k * (-params.bus_voltage - back),
                    k * (params.bus_voltage - back),
                )
            }
            (Some(u), Drive::Xm430Pwm(servo)) => {
                let v = servo.advance(u, dt);
                servo.params().torque(v, omega)
            }
        };
        self.effort = self.direction * torque / self.radius;
        self.effort
    }

    /// For an XM430 in PWM mode on a joint that can carry rapier's implicit motor: advances the
    /// voltage over `dt` and returns the joint's drive, `Some(None)` with the torque off (the
    /// H-bridge floats: no drive, no back-EMF braking). `None` for every other motor, whose
    /// [`Self::effort`] is applied as an explicit torque.
    pub fn implicit(
        &mut self,
        command: Option<f64>,
        rate: f64,
        dt: f64,
    ) -> Option<Option<DcDrive>> {
        let Drive::Xm430Pwm(servo) = &mut self.drive else {
            return None;
        };
        let Some(pwm) = command else {
            servo.set_voltage(0.0);
            self.effort = 0.0;
            return Some(None);
        };
        let v = servo.advance(pwm, dt);
        let p = *servo.params();
        let omega = self.direction * rate / self.radius;
        self.effort = self.direction * p.torque(v, omega) / self.radius;
        Some(Some(DcDrive {
            free_speed: self.direction * p.free_speed(v) * self.radius,
            damping: p.electrical_damping() / (self.radius * self.radius),
        }))
    }

    /// The last effort applied (N·m or N).
    pub fn last_effort(&self) -> f64 {
        self.effort
    }

    /// The internal voltage state (V) of an XM430 in PWM mode; 0 for other motors.
    pub fn voltage(&self) -> f64 {
        match &self.drive {
            Drive::Xm430Pwm(servo) => servo.voltage(),
            _ => 0.0,
        }
    }

    /// Sets the internal voltage state (V); no effect on motors without one.
    pub fn set_voltage(&mut self, v: f64) {
        if let Drive::Xm430Pwm(servo) = &mut self.drive {
            servo.set_voltage(v);
        }
    }
}
