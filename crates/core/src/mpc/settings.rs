//! The solver's knobs: iteration budget, tolerances, penalty, relaxation, warm start.

use super::error::MpcError;

/// How the ADMM iteration runs. The defaults suit a 1 kHz loop: at most 50 iterations, 1e-4
/// tolerances, warm-started, at most 10 penalty rescales.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MpcSettings {
    /// Iteration budget per solve (≥ 1). With it the work per step is bounded: see
    /// [`super::Mpc::work_bound`].
    pub max_iterations: u32,
    /// Absolute tolerance on the primal and dual residuals (> 0).
    pub eps_abs: f64,
    /// Relative tolerance on the residuals (≥ 0), scaled by the size of the iterates.
    pub eps_rel: f64,
    /// Dimensionless ADMM penalty scale σ (> 0) of the inputs: the penalty on a bounded input
    /// is `σ (R + BᵀPB)_ii`, the curvature of the cost-to-go in that input, so one σ fits
    /// problems of any units. 1 is within a factor 3 of the fastest on Doggo and Bbot.
    pub rho: f64,
    /// Dimensionless ADMM penalty scale σ_x (> 0) of the states: the penalty on a bounded state
    /// starts at `σ_x P_jj`. `P` overstates the curvature along the horizon on stiff problems
    /// (Doggo: 1e-3 is fastest with a fixed penalty, 1 needs 100× the iterations) and not on
    /// others (random plants: 1 is fastest); with adaptation (`rho_updates`) 1 suits both.
    pub rho_state: f64,
    /// Over-relaxation α in (0, 2); 1 is plain ADMM, 1.6 usually converges faster.
    pub relaxation: f64,
    /// Most penalty rescales per solve (adaptive ρ, see [`super`]); each costs one
    /// refactorization of the horizon and is counted in [`super::Mpc::work_bound`]. 0 keeps
    /// the penalty fixed. Rescales persist: a warm-started loop adapts once and then keeps it.
    pub rho_updates: u32,
    /// Start each solve from the previous solution shifted by one stage (else from the
    /// unconstrained solution clipped to the bounds, with zero multipliers).
    pub warm_start: bool,
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            eps_abs: 1e-4,
            eps_rel: 1e-4,
            rho: 1.0,
            rho_state: 1.0,
            relaxation: 1.6,
            rho_updates: 10,
            warm_start: true,
        }
    }
}

impl MpcSettings {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), MpcError> {
        let bad = |name| Err(MpcError::BadSetting { name });
        if self.max_iterations == 0 {
            return bad("max_iterations");
        }
        if !(self.eps_abs.is_finite() && self.eps_abs > 0.0) {
            return bad("eps_abs");
        }
        if !(self.eps_rel.is_finite() && self.eps_rel >= 0.0) {
            return bad("eps_rel");
        }
        if !(self.rho.is_finite() && self.rho > 0.0) {
            return bad("rho");
        }
        if !(self.rho_state.is_finite() && self.rho_state > 0.0) {
            return bad("rho_state");
        }
        if !(self.relaxation.is_finite() && self.relaxation > 0.0 && self.relaxation < 2.0) {
            return bad("relaxation");
        }
        Ok(())
    }
}
