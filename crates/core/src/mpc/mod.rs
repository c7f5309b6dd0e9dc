//! Constrained linear MPC for the loop: `#![no_std]`, no allocation, fixed iteration budget.
//!
//! The problem, over a horizon of `N` stages from the measured state `x_0`:
//!
//! ```text
//! minimize   Σ_{k<N} (x_kᵀ Q x_k + u_kᵀ R u_k) + x_Nᵀ P x_N
//! subject to x_{k+1} = A x_k + B u_k,
//!            u_min ≤ u_k ≤ u_max        (actuator limits),
//!            x_min ≤ x_{k+1} ≤ x_max    (optional state bounds, e.g. leg angle limits)
//!            |u_k − u_{k−1}| ≤ Δu_max   (optional rate limits, [`RateMpc`]; u_{−1} applied)
//! ```
//!
//! With `P` the DARE solution the unconstrained optimum is exactly the LQR, `u_0 = −K x_0`.
//!
//! **Why ADMM on the sparse form, with Riccati-cached factorizations** (the TinyMPC approach):
//! the `(x, u)` step of ADMM is an LQR problem with fixed quadratic weights, so its stage
//! gains are factorized once when the problem is built and an iteration costs two
//! sweeps of small matrix-vector products, `O(N (n_x² + n_x n_u))`, with no factorization, no
//! branch on data except the clip, and a memory footprint linear in `N`. A condensed QP would
//! need an `(N n_u)²` dense Hessian (80 KB at Doggo's size and `N = 50`) and an active-set
//! method has a data-dependent, combinatorial worst case; ADMM's work per solve is bounded by
//! the iteration budget ([`Mpc::work_bound`]), which is what a hard 1 kHz deadline needs.
//! ADMM converges to moderate accuracy fast and then linearly; warm starting from the previous
//! plan shifted by one stage keeps the iteration count low in the loop, and when the
//! unconstrained optimum (the LQR rollout) already satisfies every bound the solve returns it,
//! exact, without iterating.
//!
//! Unlike TinyMPC, the gains vary along the horizon: the subproblem's terminal weight is
//! `P + ρ` (the true terminal cost plus the penalty), so the cached recursion solves exactly
//! the stated problem rather than one with an approximate terminal cost.
//!
//! A fixed penalty suits one problem and not another (a bound on a lightly weighted state wants
//! a far softer one than the inputs); with [`MpcSettings::rho_updates`] > 0 the penalty adapts
//! to the balance of the residuals, as in OSQP, at the cost of one refactorization of the
//! horizon per rescale, at most that many times per solve.
//!
//! The returned command is always clipped to the input box, converged or not, and the
//! [`MpcReport`] says how many iterations ran, whether the tolerances were met and the final
//! residuals. [`MpcController`] runs it in the loop and falls back to the saturated LQR when a
//! solve does not converge.

mod adapt;
mod admm;
mod bounds;
mod controller;
mod error;
mod factor;
mod planner;
mod problem;
mod rate;
mod settings;
mod solver;
mod stage;

pub use bounds::MpcBounds;
pub use controller::MpcController;
pub use error::MpcError;
pub use planner::Planner;
pub use rate::{RateDim, RateMpc};
pub use settings::MpcSettings;
pub use solver::{Mpc, MpcModel, MpcReport, MpcSolution};
pub use stage::{Stage, StageAlloc};
