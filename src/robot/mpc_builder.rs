//! The constrained MPC a robot file asks for (`[controller] kind = "mpc"`): upright-core's
//! ADMM MPC on the same sampled model and weights as the LQR, in actuator space (each actuator
//! one input, as the loop commands them), its terminal cost the DARE solution (so with no bound
//! active it is the LQR), its input bounds the actuators' limits, and the LQR gain as its
//! fallback on a cycle whose solve does not converge.

use super::controller_builder::{design_parts, BuildError, Design};
use crate::config::RobotConfig;
use nalgebra::{Const, DMatrix, DVector, Dyn, OMatrix, OVector};
use upright_core::dlqr;
use upright_core::mpc::{Mpc, MpcBounds, MpcController, MpcModel, MpcSettings, Stage};

/// The MPC controller of a robot file: states sized at run time, its stages on the heap
/// (allocated once, at build).
pub type FileMpc<const NU: usize, const NY: usize> =
    MpcController<Dyn, NU, NY, Vec<Stage<Dyn, Const<NU>>>>;

/// Builds the MPC controller for `config` on the sampled model `(ad, bd)`.
pub fn build_mpc<const NU: usize, const NY: usize>(
    config: &RobotConfig,
    ad: DMatrix<f64>,
    bd: DMatrix<f64>,
) -> Result<(FileMpc<NU, NY>, Design), BuildError> {
    let parts = design_parts::<Dyn, NU, NY>(config, ad.clone(), bd)?;
    let n = ad.nrows();
    let b = parts.b_act.clone();
    let q = DMatrix::from_diagonal(&DVector::from_vec(config.lqr.q_diag.get_ref().clone()));
    let r = actuator_weights::<NU>(config);
    // The terminal cost is the cost-to-go of the LQR on the same actuator-space problem.
    let p = dlqr::<Dyn, Const<NU>>(&ad, &b, &q, &r)
        .map_err(BuildError::Lqr)?
        .p;
    let limit = OVector::<f64, Const<NU>>::from_fn(|i, _| {
        let act = &config.actuators[i];
        act.limit / act.scale.abs()
    });
    let bounds = MpcBounds::symmetric_inputs(Dyn(n), limit);
    let settings = MpcSettings {
        max_iterations: config.controller.max_iterations,
        ..MpcSettings::default()
    };
    let horizon = config.controller.horizon;
    let stages = vec![Stage::zeros(Dyn(n), Const::<NU>); horizon];
    let model = MpcModel {
        a: &ad,
        b: &b,
        q: &q,
        r: &r,
        p: &p,
    };
    let mpc = Mpc::new(&model, bounds, settings, horizon, stages)
        .map_err(|e| BuildError::Mpc(e.to_string()))?;
    let controller = MpcController::new(parts.kalman, mpc, parts.gain, parts.maps, parts.safety);
    Ok((controller, parts.design))
}

/// The LQR's input weights in actuator space: an actuator sharing its model input with others
/// (Bbot's two wheels) carries its share of that input's weight, so that driving them together
/// costs what the model input does.
fn actuator_weights<const NU: usize>(config: &RobotConfig) -> OMatrix<f64, Const<NU>, Const<NU>> {
    let r = config.lqr.r_diag.get_ref();
    let sharing = |input: usize| {
        config
            .actuators
            .iter()
            .filter(|a| a.model_input == input)
            .count()
            .max(1) as f64
    };
    OMatrix::<f64, Const<NU>, Const<NU>>::from_fn(|i, j| {
        if i == j {
            let input = config.actuators[i].model_input;
            r[input] / sharing(input)
        } else {
            0.0
        }
    })
}
