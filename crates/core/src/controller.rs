//! The loop's controller: estimate, regulate, map to actuator units, screen by safety. One
//! [`Controller::step`] per cycle, on fixed-size matrices, with zero heap allocation.

use crate::actuator::ActuatorMap;
use crate::dims::SquareDim;
use crate::estimator::Estimator;
use crate::hardware::{CommandFrame, SensorFrame};
use crate::kalman::{Kalman, KalmanAlloc, UpdateReport};
use crate::safety::{Safety, SafetyStatus};
use nalgebra::{Const, DefaultAllocator, OMatrix, OVector, U1};

/// Everything one step produced, for the actuators and for the log.
#[derive(Clone, Debug, PartialEq)]
pub struct StepOutput<NX: SquareDim, const NU: usize>
where
    DefaultAllocator: nalgebra::allocator::Allocator<NX>,
{
    /// What goes to the hardware (after safety).
    pub command: CommandFrame<NU>,
    /// The regulator's command in actuator units, before safety.
    pub requested: [f64; NU],
    /// The state estimate used.
    pub estimate: OVector<f64, NX>,
    /// What the safety layer did.
    pub safety: SafetyStatus<NU>,
    /// What the estimator's update did.
    pub update: UpdateReport,
}

/// Estimator + LQR regulator `u = u_ref − K (x̂ − x_ref)` + actuator maps + safety.
///
/// `NX` is a nalgebra dimension (`U6` for Doggo's six states); inputs and outputs are const
/// generics because they size the hardware frames. The estimator is the plain [`Kalman`]
/// filter unless another [`Estimator`] is given (the delayed-measurement filter,
/// [`crate::delayed::DelayedKalman`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Controller<
    NX: SquareDim,
    const NU: usize,
    const NY: usize,
    E = Kalman<NX, Const<NU>, Const<NY>>,
> where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    estimator: E,
    gain: OMatrix<f64, Const<NU>, NX>,
    x_ref: OVector<f64, NX>,
    u_ref: OVector<f64, Const<NU>>,
    maps: [ActuatorMap; NU],
    safety: Safety<NY, NU>,
    /// The input, in model units, that the hardware actually received last cycle.
    applied: OVector<f64, Const<NU>>,
}

impl<NX: SquareDim, const NU: usize, const NY: usize, E> Controller<NX, NU, NY, E>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
    E: Estimator<NX, NU, NY>,
{
    /// Assembles a controller regulating to `x_ref = 0`, `u_ref = 0`.
    pub fn new(
        estimator: E,
        gain: OMatrix<f64, Const<NU>, NX>,
        maps: [ActuatorMap; NU],
        safety: Safety<NY, NU>,
    ) -> Self {
        let x_ref = estimator.state() * 0.0;
        Self {
            estimator,
            gain,
            x_ref,
            u_ref: OVector::zeros_generic(Const::<NU>, U1),
            maps,
            safety,
            applied: OVector::zeros_generic(Const::<NU>, U1),
        }
    }

    /// Sets the operating point the regulator holds.
    pub fn set_reference(&mut self, x_ref: OVector<f64, NX>, u_ref: OVector<f64, Const<NU>>) {
        self.x_ref = x_ref;
        self.u_ref = u_ref;
    }

    /// The regulator's gain, per actuator.
    pub fn gain(&self) -> &OMatrix<f64, Const<NU>, NX> {
        &self.gain
    }

    /// Replaces the regulator's gain (a re-design with other weights); call it between steps.
    pub fn set_gain(&mut self, gain: OMatrix<f64, Const<NU>, NX>) {
        self.gain = gain;
    }

    /// The safety layer (to re-arm or e-stop).
    pub fn safety_mut(&mut self) -> &mut Safety<NY, NU> {
        &mut self.safety
    }

    /// The estimator.
    pub fn estimator(&self) -> &E {
        &self.estimator
    }

    /// The same controller (gain, maps, references, safety layer, last applied input) on the
    /// estimator `wrap` makes of this one's, e.g. its Kalman filter inside a
    /// [`crate::DelayedKalman`] for sensors that arrive late; `wrap`'s error is returned as is.
    pub fn map_estimator<E2, X>(
        self,
        wrap: impl FnOnce(E) -> Result<E2, X>,
    ) -> Result<Controller<NX, NU, NY, E2>, X>
    where
        E2: Estimator<NX, NU, NY>,
    {
        Ok(Controller {
            estimator: wrap(self.estimator)?,
            gain: self.gain,
            x_ref: self.x_ref,
            u_ref: self.u_ref,
            maps: self.maps,
            safety: self.safety,
            applied: self.applied,
        })
    }

    /// One cycle: predict with last cycle's applied input, update with `sensors`, regulate, map,
    /// screen. A failed estimator update (covariance gone bad) is returned as an error after the
    /// safety layer has been tripped, so the caller can log it while the actuators are safe.
    pub fn step(&mut self, sensors: &SensorFrame<NY>) -> Result<StepOutput<NX, NU>, E::Error> {
        let update = estimate_or_trip(
            &mut self.estimator,
            &mut self.safety,
            &mut self.applied,
            sensors,
        )?;
        let x = self.estimator.state();
        let u = &self.u_ref - &self.gain * (x - &self.x_ref);
        let (requested, command, safety) =
            actuate(&self.maps, &mut self.safety, &mut self.applied, sensors, &u);
        Ok(StepOutput {
            command,
            requested,
            estimate: x.clone(),
            safety,
            update,
        })
    }
}

/// The estimator's cycle on last cycle's applied input. On failure (covariance gone bad) the
/// safety layer is tripped and the applied input zeroed before the error is returned, so the
/// actuators are safe while the caller logs it and the next prediction assumes no push. Shared
/// by every controller of the loop ([`Controller`], [`crate::mpc::MpcController`]).
pub(crate) fn estimate_or_trip<NX: SquareDim, const NU: usize, const NY: usize, E>(
    estimator: &mut E,
    safety: &mut Safety<NY, NU>,
    applied: &mut OVector<f64, Const<NU>>,
    sensors: &SensorFrame<NY>,
) -> Result<UpdateReport, E::Error>
where
    DefaultAllocator: nalgebra::allocator::Allocator<NX>,
    E: Estimator<NX, NU, NY>,
{
    estimator.estimate(applied, sensors).inspect_err(|_| {
        safety.estop();
        applied.fill(0.0);
    })
}

/// The regulator's command `u` (model units) mapped to actuator units and screened by safety;
/// `applied` becomes what the hardware receives, back in model units (zero while disabled),
/// since that, not `u`, is what the estimator must predict with next cycle. Returns the
/// requested actuator values, the screened command and what safety did.
pub(crate) fn actuate<const NU: usize, const NY: usize>(
    maps: &[ActuatorMap; NU],
    safety: &mut Safety<NY, NU>,
    applied: &mut OVector<f64, Const<NU>>,
    sensors: &SensorFrame<NY>,
    u: &OVector<f64, Const<NU>>,
) -> ([f64; NU], CommandFrame<NU>, SafetyStatus<NU>) {
    let requested: [f64; NU] = core::array::from_fn(|i| maps[i].to_actuator(u[i]));
    let (command, status) = safety.check(sensors, &requested);
    for i in 0..NU {
        applied[i] = if command.enable {
            maps[i].to_model(command.values[i])
        } else {
            0.0
        };
    }
    (requested, command, status)
}
