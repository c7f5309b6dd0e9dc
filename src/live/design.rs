//! Re-designing the LQR gain for new weights, as the run designed it: the discrete LQR on the
//! model sampled at the loop rate, its rows copied to the actuators that realize each input.

use super::tuning::{Designer, Tunables};
use crate::config::RobotConfig;
use nalgebra::{DMatrix, DVector};

/// The designer of a plain LQR controller (no integrator, no reading offset) on `(ad, bd)` for
/// `config`'s actuators.
pub fn lqr_designer(config: &RobotConfig, ad: DMatrix<f64>, bd: DMatrix<f64>) -> Designer {
    let inputs: Vec<usize> = config.actuators.iter().map(|a| a.model_input).collect();
    Box::new(move |q: &[f64], r: &[f64]| {
        if q.len() != ad.nrows() || r.len() != bd.ncols() {
            return Err(format!(
                "{} state and {} input weights for a model of {} states and {} inputs",
                q.len(),
                r.len(),
                ad.nrows(),
                bd.ncols()
            ));
        }
        let q = DMatrix::from_diagonal(&DVector::from_column_slice(q));
        let r = DMatrix::from_diagonal(&DVector::from_column_slice(r));
        let lqr = upright_core::dlqr::<nalgebra::Dyn, nalgebra::Dyn>(&ad, &bd, &q, &r)
            .map_err(|e| e.to_string())?;
        let mut gain = Vec::with_capacity(inputs.len() * ad.nrows());
        for &input in &inputs {
            gain.extend((0..ad.nrows()).map(|j| lqr.k[(input, j)]));
        }
        Ok(gain)
    })
}

/// `designer` if, on the config's own weights, it gives the gain the controller runs with
/// (`running`, row-major) to 1e-9 relative: the re-design is then the run's own design. A run
/// whose gain it does not reproduce (another state layout, an integrator) gets no weights.
fn reproducing(
    config: &RobotConfig,
    mut designer: Designer,
    running: Option<&[f64]>,
) -> Option<Designer> {
    let running = running?;
    let ours = designer(config.lqr.q_diag.get_ref(), config.lqr.r_diag.get_ref()).ok()?;
    let scale = running.iter().fold(1.0_f64, |m, k| m.max(k.abs()));
    let same = ours.len() == running.len()
        && ours
            .iter()
            .zip(running)
            .all(|(a, b)| (a - b).abs() <= 1e-9 * scale);
    same.then_some(designer)
}

impl Tunables {
    /// What `config` offers: its weights with `designer` if that reproduces the controller's
    /// `running` gain (see above), its tilt cutoff and its actuators' bounds.
    pub fn of(config: &RobotConfig, designer: Option<Designer>, running: Option<&[f64]>) -> Self {
        let designer = designer.and_then(|d| reproducing(config, d, running));
        let lqr = designer.map(|d| {
            let q = config.lqr.q_diag.get_ref().clone();
            let r = config.lqr.r_diag.get_ref().clone();
            (q, r, d)
        });
        let tilt_limit = config
            .safety
            .tilt_limit
            .filter(|_| config.safety.tilt_channel.is_some());
        let actuator_limits = config
            .actuators
            .iter()
            .map(|a| (a.name.clone(), a.limit.abs()))
            .collect();
        Self {
            lqr,
            tilt_limit,
            actuator_limits,
        }
    }
}
