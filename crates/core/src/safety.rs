//! The safety layer: the last thing between any controller and the actuators.
//!
//! Whatever it is given (NaN, infinities, huge values, stale sensors), its output is within the
//! configured limits. Trips latch: once tripped, the output stays the safe command until
//! [`Safety::rearm`] is called, and a re-armed layer trips again at once if the cause persists.

use crate::hardware::{CommandFrame, SensorFrame};

/// An allowed interval `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
}

impl Window {
    /// No limit.
    pub const UNBOUNDED: Self = Self {
        min: f64::NEG_INFINITY,
        max: f64::INFINITY,
    };

    /// Whether `v` lies inside (NaN never does).
    pub fn contains(&self, v: f64) -> bool {
        v >= self.min && v <= self.max
    }
}

/// The limits, per actuator and per sensor channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyLimits<const NY: usize, const NU: usize> {
    /// Allowed command per actuator (e.g. current limit, PWM limit 885).
    pub command: [Window; NU],
    /// Largest change of each command per cycle (`f64::INFINITY`: no rate limit).
    pub rate: [f64; NU],
    /// Allowed value per sensor channel (leg angle windows; `Window::UNBOUNDED` for none).
    pub sensor: [Window; NY],
    /// Tilt cutoff: the channel holding the body angle and the largest allowed `|angle|`.
    pub tilt: Option<(usize, f64)>,
    /// Most consecutive cycles each channel may go without a fresh sample (`u32::MAX`: no watchdog).
    pub max_stale_cycles: [u32; NY],
}

/// Why the layer tripped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TripReason {
    /// [`Safety::estop`] was called.
    EStop,
    /// A fresh sensor value was NaN or infinite.
    NonFiniteSensor {
        /// Channel index.
        channel: usize,
    },
    /// A command was NaN or infinite.
    NonFiniteCommand {
        /// Actuator index.
        actuator: usize,
    },
    /// A sensor left its window (e.g. a leg angle limit).
    SensorOutOfWindow {
        /// Channel index.
        channel: usize,
        /// The value seen.
        value: f64,
    },
    /// The body tilted past the cutoff.
    Tilt {
        /// The angle seen.
        angle: f64,
    },
    /// The controller's commands stopped arriving (a controller in another process died or hung).
    CommandTimeout {
        /// Consecutive cycles without a command.
        missed_cycles: u32,
    },
    /// A channel went stale for too long.
    Watchdog {
        /// Channel index.
        channel: usize,
        /// Cycles without a fresh sample.
        stale_cycles: u32,
    },
}

/// A limits table that cannot be enforced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LimitsError {
    /// An actuator window is empty or NaN.
    EmptyCommandWindow {
        /// Actuator index.
        actuator: usize,
    },
    /// A rate limit is negative or NaN.
    BadRate {
        /// Actuator index.
        actuator: usize,
    },
    /// The tilt channel does not exist or the cutoff is not positive.
    BadTilt,
}

/// What the layer did this cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyStatus<const NU: usize> {
    /// The latched trip, if any.
    pub tripped: Option<TripReason>,
    /// Per actuator: the command was clamped or rate-limited.
    pub limited: [bool; NU],
}

/// The stateful layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Safety<const NY: usize, const NU: usize> {
    limits: SafetyLimits<NY, NU>,
    tripped: Option<TripReason>,
    stale: [u32; NY],
    last: [f64; NU],
}

impl<const NY: usize, const NU: usize> Safety<NY, NU> {
    /// A layer enforcing `limits`, armed.
    pub fn new(limits: SafetyLimits<NY, NU>) -> Result<Self, LimitsError> {
        Self::validate(&limits)?;
        let last = core::array::from_fn(|i| safe_value(&limits.command[i]));
        Ok(Self {
            limits,
            tripped: None,
            stale: [0; NY],
            last,
        })
    }

    /// Enforces `limits` from the next check on, keeping the latched trip and the watchdog's
    /// counts; unusable limits are refused and the current ones kept.
    pub fn set_limits(&mut self, limits: SafetyLimits<NY, NU>) -> Result<(), LimitsError> {
        Self::validate(&limits)?;
        self.limits = limits;
        Ok(())
    }

    fn validate(limits: &SafetyLimits<NY, NU>) -> Result<(), LimitsError> {
        for (i, w) in limits.command.iter().enumerate() {
            // NaN bounds fail this test too.
            if w.min.partial_cmp(&w.max).is_none_or(|o| o.is_gt()) {
                return Err(LimitsError::EmptyCommandWindow { actuator: i });
            }
        }
        for (i, r) in limits.rate.iter().enumerate() {
            if r.is_nan() || *r < 0.0 {
                return Err(LimitsError::BadRate { actuator: i });
            }
        }
        if let Some((channel, cutoff)) = limits.tilt {
            if channel >= NY || cutoff.is_nan() || cutoff <= 0.0 {
                return Err(LimitsError::BadTilt);
            }
        }
        Ok(())
    }

    /// The limits being enforced.
    pub fn limits(&self) -> &SafetyLimits<NY, NU> {
        &self.limits
    }

    /// Trips the layer by hand.
    pub fn estop(&mut self) {
        self.tripped.get_or_insert(TripReason::EStop);
    }

    /// Trips the layer for `reason` (kept if a trip is already latched).
    pub fn trip(&mut self, reason: TripReason) {
        self.tripped.get_or_insert(reason);
    }

    /// Clears a latched trip. The next [`Safety::check`] trips again if the cause persists.
    pub fn rearm(&mut self) {
        self.tripped = None;
        self.stale = [0; NY];
    }

    /// The latched trip, if any.
    pub fn tripped(&self) -> Option<TripReason> {
        self.tripped
    }

    /// Screens one command against the latest sensors. The returned command is always within
    /// the command windows; while tripped it is the safe command with `enable == false`.
    pub fn check(
        &mut self,
        sensors: &SensorFrame<NY>,
        command: &[f64; NU],
    ) -> (CommandFrame<NU>, SafetyStatus<NU>) {
        self.update_watchdog(sensors);
        if self.tripped.is_none() {
            self.tripped = self.sensor_trip(sensors).or_else(|| command_trip(command));
        }
        let mut limited = [false; NU];
        let frame = if self.tripped.is_some() {
            self.last = core::array::from_fn(|i| safe_value(&self.limits.command[i]));
            CommandFrame {
                values: self.last,
                enable: false,
            }
        } else {
            let values = core::array::from_fn(|i| {
                let (v, was_limited) = self.limit(i, command[i]);
                limited[i] = was_limited;
                v
            });
            self.last = values;
            CommandFrame {
                values,
                enable: true,
            }
        };
        let status = SafetyStatus {
            tripped: self.tripped,
            limited,
        };
        (frame, status)
    }

    fn update_watchdog(&mut self, sensors: &SensorFrame<NY>) {
        for (count, fresh) in self.stale.iter_mut().zip(sensors.fresh.iter()) {
            *count = if *fresh { 0 } else { count.saturating_add(1) };
        }
    }

    fn sensor_trip(&self, sensors: &SensorFrame<NY>) -> Option<TripReason> {
        for i in 0..NY {
            let value = sensors.values[i];
            if sensors.fresh[i] && !value.is_finite() {
                return Some(TripReason::NonFiniteSensor { channel: i });
            }
            if self.stale[i] > self.limits.max_stale_cycles[i] {
                return Some(TripReason::Watchdog {
                    channel: i,
                    stale_cycles: self.stale[i],
                });
            }
            if !self.limits.sensor[i].contains(value) {
                return Some(TripReason::SensorOutOfWindow { channel: i, value });
            }
        }
        match self.limits.tilt {
            Some((channel, cutoff)) => {
                let angle = sensors.values.get(channel).copied().unwrap_or(f64::NAN);
                // A NaN angle trips too.
                (angle.is_nan() || angle.abs() > cutoff).then_some(TripReason::Tilt { angle })
            }
            None => None,
        }
    }

    /// Rate limit against the last output, then clamp to the window.
    fn limit(&self, i: usize, value: f64) -> (f64, bool) {
        let window = self.limits.command[i];
        let rate = self.limits.rate[i];
        let last = self.last[i];
        let rated = value.clamp(last - rate, last + rate);
        let clamped = rated.clamp(window.min, window.max);
        (clamped, clamped != value)
    }
}

fn command_trip<const NU: usize>(command: &[f64; NU]) -> Option<TripReason> {
    command
        .iter()
        .position(|v| !v.is_finite())
        .map(|actuator| TripReason::NonFiniteCommand { actuator })
}

/// Zero, or the nearest bound when zero is outside the window.
fn safe_value(window: &Window) -> f64 {
    0.0f64.clamp(window.min, window.max)
}
