//! Actuator maps: from the model's input (torque, or PWM for Bbot's augmented model) to what the
//! motor controller takes (current, PWM), with optional deadband compensation, and back.
//!
//! The same deadband and saturation functions describe the plant effect (in the simulation and
//! in identification) and its compensation here, so the two cannot drift apart.

/// Deadband: zero for `|u| ≤ width`, `u − sign(u)·width` beyond (DESIGN.md's definition).
pub fn deadband(u: f64, width: f64) -> f64 {
    if u > width {
        u - width
    } else if u < -width {
        u + width
    } else {
        0.0
    }
}

/// Symmetric saturation to `±|limit|` (a NaN limit leaves `u` unchanged rather than panicking).
pub fn saturate(u: f64, limit: f64) -> f64 {
    let l = limit.abs();
    u.max(-l).min(l)
}

/// Half-width of the compensation's blend zone, as a fraction of the deadband's width.
///
/// Inside the blend a command `c` is scaled by `(blend + width) / blend`, so the plant's
/// deadband still swallows every `|c| < blend · width / (blend + width)`: a blend of `w/2` left
/// a dead zone of `w/3` (20 PWM of Bbot's 60, which parked the wheel 0.14 rad from home where
/// the reference run ends 0.007 rad away). At `w/50` the dead zone left is `w/51`; the blend
/// still keeps the command continuous through zero, and an identified width within 2 % of the
/// true one (59.9 or 60.1 for 60) jumps by no more than the deadband already absorbs.
pub const BLEND_FRACTION: f64 = 0.02;

/// A linear map `command = direction · scale · u`, with optional deadband compensation.
///
/// Compensation adds `sign(c)·width` to a command `c`, so a plant with that deadband produces
/// the intended `c`. Near zero it blends linearly over `±blend` instead of jumping by `2·width`,
/// which would chatter around zero (Doggo's limit cycle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatorMap {
    /// Actuator units per model unit (e.g. 39.5388 A/N·m).
    pub scale: f64,
    /// `+1` or `−1`: the motor's direction relative to the model's positive input. Doggo lost a
    /// week to inconsistent conventions: every motor states its own.
    pub direction: f64,
    /// Deadband width to compensate, in actuator units (0: none).
    pub deadband: f64,
    /// Half-width of the blend zone around zero, in actuator units.
    pub blend: f64,
}

impl ActuatorMap {
    /// The identity (model input already in actuator units).
    pub const IDENTITY: Self = Self {
        scale: 1.0,
        direction: 1.0,
        deadband: 0.0,
        blend: 0.0,
    };

    /// Torque (N·m) to current (A) at `amps_per_nm` (Doggo's ODrives: 39.5388 A/N·m).
    pub fn torque_to_current(amps_per_nm: f64) -> Self {
        Self {
            scale: amps_per_nm,
            ..Self::IDENTITY
        }
    }

    /// Torque to PWM through the DC gain of a first-order motor model (Bbot: 1.7018e-4 torque
    /// units per PWM unit), i.e. `pwm = τ / gain`.
    pub fn torque_to_pwm(torque_per_pwm: f64) -> Self {
        Self {
            scale: 1.0 / torque_per_pwm,
            ..Self::IDENTITY
        }
    }

    /// Adds compensation of a deadband of `width` actuator units (Doggo: 0.0241 A), blended over
    /// `±width·`[`BLEND_FRACTION`] around zero.
    pub fn with_deadband_compensation(self, width: f64) -> Self {
        Self {
            deadband: width.abs(),
            blend: width.abs() * BLEND_FRACTION,
            ..self
        }
    }

    /// Reverses the motor direction.
    pub fn reversed(self) -> Self {
        Self {
            direction: -self.direction,
            ..self
        }
    }

    /// Model input to actuator command.
    pub fn to_actuator(&self, u: f64) -> f64 {
        let c = self.direction * self.scale * u;
        if self.deadband <= 0.0 {
            return c;
        }
        if c.abs() >= self.blend {
            c + c.signum() * self.deadband
        } else {
            c * (self.blend + self.deadband) / self.blend.max(f64::MIN_POSITIVE)
        }
    }

    /// Actuator command back to the model input it produces (the compensation undone), for the
    /// estimator to predict with what was actually applied after the safety layer.
    pub fn to_model(&self, command: f64) -> f64 {
        let c = if self.deadband <= 0.0 {
            command
        } else {
            let edge = self.blend + self.deadband;
            if command.abs() >= edge {
                command - command.signum() * self.deadband
            } else {
                command * self.blend / edge
            }
        };
        let gain = self.direction * self.scale;
        if gain == 0.0 || !gain.is_finite() {
            0.0
        } else {
            c / gain
        }
    }
}
