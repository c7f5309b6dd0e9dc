//! Integral action on one regulated state, with anti-windup.
//!
//! A constant disturbance the model does not know (a centre of mass off the axle, a slope, a
//! payload, a motor bias) moves the closed loop's equilibrium: under `u = −K x̂` the robot settles
//! where `K x̂ = 0` with the disturbance balanced by some state, for Bbot a wheel angle far from
//! its start. An integrator `z ← z + Δt·(x̂_i − r_i)` on that state, fed back as `u = −K x̂ − k_z z`
//! with `[K, k_z]` from the LQR on the model augmented by `z`, can only be at rest where
//! `x̂_i = r_i`: the disturbance is rejected whatever it is, without a model of it.
//!
//! Anti-windup by conditional integration: while the safety layer clamps or rate-limits any
//! actuator (or has tripped), the loop is open at the actuator, so `z` is frozen instead of
//! integrating an error the command cannot act on; `|z|` is also bounded by a limit, so a long
//! stall cannot leave a kick stored in the integrator.

/// Why an integrator could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegralError {
    /// The step `dt` is not a finite number > 0.
    BadStep,
    /// The bound on `|z|` is not a number > 0 (infinity is allowed: no bound).
    BadLimit,
    /// A gain is NaN or infinite.
    BadGain {
        /// The actuator whose gain is bad.
        actuator: usize,
    },
    /// The regulated state is not a state of the estimate.
    BadState {
        /// The state index asked for.
        state: usize,
        /// The estimate's number of states.
        states: usize,
    },
}

impl core::fmt::Display for IntegralError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::BadStep => write!(f, "integration step must be a finite number > 0"),
            Self::BadLimit => write!(f, "integrator bound must be a number > 0"),
            Self::BadGain { actuator } => {
                write!(f, "integral gain of actuator {actuator} is not finite")
            }
            Self::BadState { state, states } => write!(
                f,
                "integrated state {state} does not exist: the estimate has {states} states"
            ),
        }
    }
}

/// The integrator `z` on state `state` of the estimate and its feedback `−k_z z` per actuator,
/// in model units (what the controller's `u_ref` is in).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegralAction<const NU: usize> {
    state: usize,
    dt: f64,
    gain: [f64; NU],
    limit: f64,
    z: f64,
    frozen: u64,
}

impl<const NU: usize> IntegralAction<NU> {
    /// An integrator of state `state` at step `dt` (s), fed back with `gain` (one per actuator:
    /// the augmented LQR's column for `z`), `|z|` bounded by `limit`. Starts at `z = 0`.
    pub fn new(state: usize, dt: f64, gain: [f64; NU], limit: f64) -> Result<Self, IntegralError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(IntegralError::BadStep);
        }
        if limit.is_nan() || limit <= 0.0 {
            return Err(IntegralError::BadLimit);
        }
        if let Some(actuator) = gain.iter().position(|g| !g.is_finite()) {
            return Err(IntegralError::BadGain { actuator });
        }
        Ok(Self {
            state,
            dt,
            gain,
            limit,
            z: 0.0,
            frozen: 0,
        })
    }

    /// The index of the integrated state.
    pub fn state(&self) -> usize {
        self.state
    }

    /// The integrator's value `z` (state units · s).
    pub fn value(&self) -> f64 {
        self.z
    }

    /// The feedback gains `k_z`, one per actuator.
    pub fn gain(&self) -> &[f64; NU] {
        &self.gain
    }

    /// Steps on which anti-windup froze the integrator so far.
    pub fn frozen_steps(&self) -> u64 {
        self.frozen
    }

    /// Empties the integrator (after a re-arm, say).
    pub fn reset(&mut self) {
        self.z = 0.0;
    }

    /// The integrator's share of the input, `−k_z z`, per actuator in model units.
    pub fn feedback(&self) -> [f64; NU] {
        core::array::from_fn(|i| -self.gain[i] * self.z)
    }

    /// Integrates `error` (the regulated state minus its reference) over one step, unless the
    /// actuators were `saturated` this step or `error` is not finite; clamps `|z|` to the limit.
    /// Returns whether it integrated.
    pub fn advance(&mut self, error: f64, saturated: bool) -> bool {
        if saturated || !error.is_finite() {
            self.frozen += 1;
            return false;
        }
        self.z = (self.z + self.dt * error).clamp(-self.limit, self.limit);
        true
    }
}
