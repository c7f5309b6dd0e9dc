//! The motor behind each actuator of a robot file: what joint effort a command gives at a joint
//! rate, through the motor's model, its direction and (for a prismatic joint) a pulley.

use upright_robot::{ActuatorConfig, MotorModel};

use crate::motor_odrive::AMPS_PER_NM;
use crate::motor_xm430::{Xm430, Xm430Params, PWM_FULL_SCALE};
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

/// A motor about rest, linearized in joint units: effort = `per_internal`·s + `per_rate`·(joint
/// rate) + `per_command`·command, with its internal state (an XM430's lagged voltage)
/// ṡ = `pole`·s + `lag_gain`·command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LinearDrive {
    /// Effort per unit of the internal state (N·m/V).
    pub per_internal: f64,
    /// Effort per unit of joint rate: minus the back-EMF damping (N·m·s/rad or N·s/m).
    pub per_rate: f64,
    /// Effort per unit of command, directly (N·m per command unit).
    pub per_command: f64,
    /// The internal state's pole (1/s); `None`: the motor has none.
    pub pole: Option<f64>,
    /// The internal state's rate per unit of command.
    pub lag_gain: f64,
}

/// One actuator's motor and transmission.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Motor {
    drive: Drive,
    direction: f64,
    /// Pulley radius (m) for a prismatic joint; 1 for a direct drive.
    radius: f64,
    effort: f64,
    /// Added to every enabled command after its limit (actuator units): the file's
    /// `hold_current`, unless the commands arrive with it already (behind an emulated drive,
    /// from a backend that adds it).
    hold: f64,
    /// Where an ODrive's current window is centred: 0, or the hold once the commands carry it
    /// ([`Self::clear_hold`]), so the whole current is bounded to hold ± limit either way.
    center: f64,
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
            hold: config.hold_current,
            center: 0.0,
        })
    }

    /// Stops adding the hold current: the commands are the drive's whole current.
    pub fn clear_hold(&mut self) {
        self.center += self.hold;
        self.hold = 0.0;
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
            (Some(u), Drive::Ideal) => u + self.hold,
            (
                Some(u),
                Drive::Odrive {
                    torque_per_amp,
                    limit,
                },
            ) => {
                let about_hold = (u - self.center).clamp(-*limit, *limit);
                (about_hold + self.center + self.hold) * *torque_per_amp
            }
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

    /// The joint effort (N·m, or N) a zero command gives through the hold current the motor
    /// adds (the file's `hold_current` on a current or torque drive), at any joint rate.
    pub fn hold_effort(&self) -> f64 {
        let torque = match self.drive {
            Drive::Ideal => self.hold,
            Drive::Odrive { torque_per_amp, .. } => self.hold * torque_per_amp,
            Drive::Xm430Current { .. } | Drive::Xm430Pwm(_) => 0.0,
        };
        self.direction * torque / self.radius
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

    /// The motor about rest (zero command, zero rate, inside every limit) as a linear map from
    /// command, joint rate and internal state to joint effort.
    pub fn linear(&self) -> LinearDrive {
        let joint = self.direction / self.radius;
        let direct = |per_command: f64| LinearDrive {
            per_internal: 0.0,
            per_rate: 0.0,
            per_command: joint * per_command,
            pole: None,
            lag_gain: 0.0,
        };
        match &self.drive {
            Drive::Ideal => direct(1.0),
            Drive::Odrive { torque_per_amp, .. } => direct(*torque_per_amp),
            // Inside its voltage bounds the current loop hides the back-EMF.
            Drive::Xm430Current { torque_per_amp, .. } => direct(*torque_per_amp),
            Drive::Xm430Pwm(servo) => {
                let p = servo.params();
                LinearDrive {
                    per_internal: joint * p.torque_per_volt(),
                    // τ = k(V − k_e·ω) with ω = direction·rate/radius, effort = direction·τ/radius.
                    per_rate: -p.electrical_damping() / (self.radius * self.radius),
                    per_command: 0.0,
                    pole: Some(-1.0 / p.time_constant),
                    lag_gain: p.bus_voltage / (PWM_FULL_SCALE * p.time_constant),
                }
            }
        }
    }

    /// Whether this motor has an implicit form ([`Self::implicit`]), which the plant runs on a
    /// floating base's wheels.
    pub fn has_implicit_form(&self) -> bool {
        matches!(self.drive, Drive::Xm430Pwm(_))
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
