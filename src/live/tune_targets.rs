//! What each controller of the runtime lets the live view change: the plain LQR controller its
//! gain and safety limits; those with an integrator or an MPC their safety limits only (their
//! gain is not a plain LQR re-design).

use super::tuning::TuneTarget;
use crate::app::file_controller::FileController;
use nalgebra::{Const, DefaultAllocator, OMatrix};
use upright_core::dims::SquareDim;
use upright_core::kalman::KalmanAlloc;
use upright_core::{Controller, Estimator, OffsetFreeController, Safety, Window};

/// A new tilt cutoff (`None`) or command bound of actuator `Some(i)` for `safety`.
fn set_limit<const NY: usize, const NU: usize>(
    safety: &mut Safety<NY, NU>,
    actuator: Option<usize>,
    limit: f64,
) -> bool {
    let mut limits = *safety.limits();
    match actuator {
        None => match limits.tilt.as_mut() {
            Some((_, cutoff)) => *cutoff = limit,
            None => return false,
        },
        Some(i) if i < NU => {
            limits.command[i] = Window {
                min: -limit,
                max: limit,
            }
        }
        Some(_) => return false,
    }
    safety.set_limits(limits).is_ok()
}

impl<NX: SquareDim, const NU: usize, const NY: usize, E> TuneTarget for Controller<NX, NU, NY, E>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
    E: Estimator<NX, NU, NY>,
{
    fn gain(&self) -> Option<Vec<f64>> {
        let k = Controller::gain(self);
        Some(k.transpose().iter().copied().collect())
    }

    fn set_gain(&mut self, gain: &[f64]) -> bool {
        let current = Controller::gain(self);
        if gain.len() != current.len() {
            return false;
        }
        let (rows, cols) = current.shape_generic();
        let k = OMatrix::<f64, Const<NU>, NX>::from_row_iterator_generic(
            rows,
            cols,
            gain.iter().copied(),
        );
        Controller::set_gain(self, k);
        true
    }

    fn set_limit(&mut self, actuator: Option<usize>, limit: f64) -> bool {
        set_limit(self.safety_mut(), actuator, limit)
    }

    fn estop(&mut self) {
        self.safety_mut().estop();
    }
}

impl<NX: SquareDim, const NU: usize, const NY: usize> TuneTarget
    for OffsetFreeController<NX, NU, NY>
where
    DefaultAllocator: KalmanAlloc<NX, Const<NU>, Const<NY>>,
{
    fn set_limit(&mut self, actuator: Option<usize>, limit: f64) -> bool {
        set_limit(self.safety_mut(), actuator, limit)
    }

    fn estop(&mut self) {
        self.safety_mut().estop();
    }
}

/// The plain LQR variants take everything; the MPC its limits and the stop; any other
/// variant the stop only (the run then ends with the hardware in its safe state).
impl<const NY: usize, const NU: usize> TuneTarget for FileController<NY, NU> {
    fn gain(&self) -> Option<Vec<f64>> {
        if let Self::OnTime(c) = self {
            TuneTarget::gain(c)
        } else if let Self::Delayed(c) = self {
            TuneTarget::gain(c)
        } else {
            None
        }
    }

    fn set_gain(&mut self, gain: &[f64]) -> bool {
        if let Self::OnTime(c) = self {
            TuneTarget::set_gain(c, gain)
        } else if let Self::Delayed(c) = self {
            TuneTarget::set_gain(c, gain)
        } else {
            false
        }
    }

    fn set_limit(&mut self, actuator: Option<usize>, limit: f64) -> bool {
        if let Self::OnTime(c) = self {
            TuneTarget::set_limit(c, actuator, limit)
        } else if let Self::Delayed(c) = self {
            TuneTarget::set_limit(c, actuator, limit)
        } else if let Self::Mpc(c) = self {
            set_limit(c.safety_mut(), actuator, limit)
        } else {
            false
        }
    }

    fn estop(&mut self) {
        if let Self::OnTime(c) = self {
            c.safety_mut().estop();
        } else if let Self::Delayed(c) = self {
            c.safety_mut().estop();
        } else if let Self::Mpc(c) = self {
            c.safety_mut().estop();
        }
    }
}

/// The hardware node's own safety layer: its limits and the stop latch (the gain is the
/// controller node's, in another process).
impl<const NY: usize, const NU: usize> TuneTarget for Safety<NY, NU> {
    fn set_limit(&mut self, actuator: Option<usize>, limit: f64) -> bool {
        set_limit(self, actuator, limit)
    }

    fn estop(&mut self) {
        Safety::estop(self);
    }
}
