//! The constrained MPC a robot file asks for (`[controller] kind = "mpc"`): upright-core's
//! ADMM MPC on the same sampled model and weights as the LQR, in actuator space (each actuator
//! one input, as the loop commands them), its terminal cost the DARE solution (so with no bound
//! active it is the LQR), its input bounds the actuators' limits, its rate bounds the
//! actuators' per-cycle `rate_limit` and `[controller] rate_limit` (per second), its state
//! bounds `[[controller.state_bounds]]`, and the LQR gain as its fallback on a cycle whose
//! solve does not converge.

use super::controller_builder::{design_parts, BuildError, Design, Parts};
use crate::config::RobotConfig;
use nalgebra::{Const, DMatrix, DVector, Dyn, OMatrix, OVector};
use upright_core::mpc::{
    Mpc, MpcBounds, MpcController, MpcError, MpcModel, MpcSettings, MpcSolution, Planner, RateMpc,
    Stage,
};
use upright_core::{dlqr, Kalman};

/// The stages of a robot file's MPC, on the heap (allocated once, at build).
type Stages<const NU: usize> = Vec<Stage<Dyn, Const<NU>>>;

/// A robot file's planner: the plain MPC, or the rate-limited one when a rate limit is set.
// Built once per run and kept by value: boxing the larger variant would only add an
// indirection to every cycle.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum FilePlanner<const NU: usize> {
    /// Input box and state bounds.
    Plain(Mpc<Dyn, Const<NU>, Stages<NU>>),
    /// Input box, state bounds and input-rate limits.
    Rate(RateMpc<Dyn, Const<NU>, Stages<NU>>),
}

impl<const NU: usize> FilePlanner<NU> {
    /// The solver's horizon, iteration budget and worst-case work (multiply-adds per step).
    pub fn budget(&self) -> (usize, u32, usize) {
        let mpc = match self {
            Self::Plain(m) => m,
            Self::Rate(r) => r.inner(),
        };
        (
            mpc.horizon(),
            mpc.settings().max_iterations,
            mpc.work_bound(),
        )
    }
}

impl<const NU: usize> Planner<Dyn, Const<NU>> for FilePlanner<NU> {
    fn plan(
        &mut self,
        x0: &DVector<f64>,
        u_prev: &OVector<f64, Const<NU>>,
    ) -> Result<MpcSolution<Const<NU>>, MpcError> {
        match self {
            Self::Plain(m) => m.plan(x0, u_prev),
            Self::Rate(r) => r.plan(x0, u_prev),
        }
    }

    fn saturate(&self, u: &mut OVector<f64, Const<NU>>, u_prev: &OVector<f64, Const<NU>>) {
        match self {
            Self::Plain(m) => m.saturate(u, u_prev),
            Self::Rate(r) => Planner::saturate(r, u, u_prev),
        }
    }
}

/// The MPC controller of a robot file: states sized at run time, on the plain Kalman filter
/// unless another estimator is given (the delayed-measurement filter).
pub type FileMpc<const NU: usize, const NY: usize, E = Kalman<Dyn, Const<NU>, Const<NY>>> =
    MpcController<Dyn, NU, NY, FilePlanner<NU>, E>;

/// Builds the MPC controller for `config` on the sampled model `(ad, bd)`.
pub fn build_mpc<const NU: usize, const NY: usize>(
    config: &RobotConfig,
    ad: DMatrix<f64>,
    bd: DMatrix<f64>,
) -> Result<(FileMpc<NU, NY>, Design), BuildError> {
    let parts = design_parts::<Dyn, NU, NY>(config, ad.clone(), bd)?;
    let b = parts.b_act.clone();
    let q = DMatrix::from_diagonal(&DVector::from_vec(config.lqr.q_diag.get_ref().clone()));
    let r = actuator_weights::<NU>(config);
    // The terminal cost is the cost-to-go of the LQR on the same actuator-space problem.
    let p = dlqr::<Dyn, Const<NU>>(&ad, &b, &q, &r)
        .map_err(BuildError::Lqr)?
        .p;
    let model = MpcModel {
        a: &ad,
        b: &b,
        q: &q,
        r: &r,
        p: &p,
    };
    let planner = planner::<NU>(config, &model).map_err(|e| BuildError::Mpc(e.to_string()))?;
    let Parts {
        kalman,
        gain,
        maps,
        safety,
        design,
        ..
    } = parts;
    let controller = MpcController::new(kalman, planner, gain, maps, safety);
    Ok((controller, design))
}

/// The plain or rate-limited MPC of `model` with the file's bounds and budget.
fn planner<const NU: usize>(
    config: &RobotConfig,
    model: &MpcModel<'_, Dyn, Const<NU>>,
) -> Result<FilePlanner<NU>, MpcError> {
    let n = model.a.nrows();
    let limit = OVector::<f64, Const<NU>>::from_fn(|i, _| {
        let act = &config.actuators[i];
        act.limit / act.scale.abs()
    });
    let mut bounds = MpcBounds::symmetric_inputs(Dyn(n), limit);
    for bound in &config.controller.state_bounds {
        // Checked at load: a known state within the LQR's.
        let Some(j) = bound.index(config).filter(|j| *j < n) else {
            continue;
        };
        bounds.x_min[j] = bound.min.unwrap_or(f64::NEG_INFINITY);
        bounds.x_max[j] = bound.max.unwrap_or(f64::INFINITY);
    }
    let settings = MpcSettings {
        max_iterations: config.controller.max_iterations,
        ..MpcSettings::default()
    };
    let horizon = config.controller.horizon;
    let du = rate_limits::<NU>(config);
    if du.iter().all(|d| *d == f64::INFINITY) {
        let stages = vec![Stage::zeros(Dyn(n), Const::<NU>); horizon];
        return Mpc::new(model, bounds, settings, horizon, stages).map(FilePlanner::Plain);
    }
    let stages = vec![Stage::zeros(Dyn(n + NU), Const::<NU>); horizon];
    RateMpc::new(model, bounds, du, settings, horizon, stages).map(FilePlanner::Rate)
}

/// Each actuator's largest change per cycle in model units: its own `rate_limit` (per cycle,
/// what the safety layer enforces) and `[controller] rate_limit` (per second), the tighter;
/// `+∞` where neither is set.
fn rate_limits<const NU: usize>(config: &RobotConfig) -> OVector<f64, Const<NU>> {
    let hz = *config.loop_.rate_hz.get_ref();
    OVector::<f64, Const<NU>>::from_fn(|i, _| {
        let act = &config.actuators[i];
        let own = act.rate_limit.unwrap_or(f64::INFINITY);
        let chosen = config
            .controller
            .rate_limit
            .as_ref()
            .and_then(|r| r.get(i))
            .map_or(f64::INFINITY, |per_s| per_s / hz);
        own.min(chosen) / act.scale.abs()
    })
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
