//! Input-rate limits `|u_k − u_{k−1}| ≤ Δu_max` (with `u_{−1}` the input applied last cycle).
//!
//! A rate limit couples consecutive inputs, which the ADMM splitting of [`super::Mpc`] (every
//! constraint a box on one stage's input or state) cannot express directly. Written with the
//! previous input as part of the state and the input's change as the decision variable,
//!
//! ```text
//! x̃_k = [x_k; u_{k−1}],   Δu_k = u_k − u_{k−1},
//! x̃_{k+1} = [A B; 0 I] x̃_k + [B; I] Δu_k,
//! ```
//!
//! every constraint is a box again: the rate limit is the box on `Δu_k`, the actuator limit on
//! `u_k` the box on the second block of `x̃_{k+1}`, a state bound the box on its first block.
//! The stage cost `x_kᵀQx_k + u_kᵀRu_k` is `x̃_kᵀ diag(Q, R) x̃_k` shifted by one stage (its
//! `u_{−1}` term is a constant), the terminal cost `x̃_Nᵀ diag(P, R) x̃_N` carries the last
//! input's, and the change itself is free (weight 0). So with no bound active the augmented
//! problem is exactly the original one and its first input is still the LQR's, `−K x_0`; the
//! subproblem stays convex because `[B; I]ᵀ diag(P, R) [B; I] = BᵀPB + R ≻ 0`.
//!
//! The cost is `n_u` more states per stage; the iteration budget still bounds the work.

use super::bounds::MpcBounds;
use super::error::MpcError;
use super::problem::MpcProblem;
use super::settings::MpcSettings;
use super::solver::{Mpc, MpcModel, MpcSolution};
use super::stage::Stage;
use crate::dims::{expect_shape, Alloc, NonFiniteError, SquareDim};
use nalgebra::{DefaultAllocator, Dim, DimAdd, DimSum, OMatrix, OVector, U1};

/// The augmented state dimension `n_x + n_u`.
pub type RateDim<NX, NU> = DimSum<NX, NU>;

/// A constrained MPC with input-rate limits (see the module docs): [`Mpc`] on the augmented
/// problem over the stage buffer `S` (stages of `n_x + n_u` states).
#[derive(Clone, Debug, PartialEq)]
pub struct RateMpc<NX, NU, S>
where
    NX: SquareDim + DimAdd<NU>,
    NU: Dim,
    RateDim<NX, NU>: SquareDim,
    DefaultAllocator: Alloc<NX, NU> + Alloc<RateDim<NX, NU>, NU>,
{
    mpc: Mpc<RateDim<NX, NU>, NU, S>,
    nx: usize,
    /// The augmented start `[x_0; u_{−1}]`, built in place each solve.
    start: OVector<f64, RateDim<NX, NU>>,
    u_min: OVector<f64, NU>,
    u_max: OVector<f64, NU>,
    du_max: OVector<f64, NU>,
}

impl<NX, NU, S> RateMpc<NX, NU, S>
where
    NX: SquareDim + DimAdd<NU>,
    NU: Dim,
    RateDim<NX, NU>: SquareDim,
    DefaultAllocator: Alloc<NX, NU> + Alloc<RateDim<NX, NU>, NU>,
    S: AsRef<[Stage<RateDim<NX, NU>, NU>]> + AsMut<[Stage<RateDim<NX, NU>, NU>]>,
{
    /// The MPC of `model` within `bounds` whose inputs change by at most `du_max` (per input,
    /// model units per step, > 0; `+∞` for none) from one step to the next. `stages` holds
    /// stages of `n_x + n_u` states ([`Stage::zeros`] with that dimension).
    pub fn new(
        model: &MpcModel<'_, NX, NU>,
        bounds: MpcBounds<NX, NU>,
        du_max: OVector<f64, NU>,
        settings: MpcSettings,
        horizon: usize,
        stages: S,
    ) -> Result<Self, MpcError> {
        let (nx, nu) = model.b.shape_generic();
        let problem = MpcProblem::new(model, bounds)?;
        expect_shape("du_max", &du_max, nu.value(), 1)?;
        if let Some(index) = du_max.iter().position(|d| d.is_nan() || *d <= 0.0) {
            return Err(MpcError::BadBound {
                kind: "rate",
                index,
            });
        }
        let mpc = Mpc::with_problem(augment(&problem, &du_max), settings, horizon, stages)?;
        let MpcBounds { u_min, u_max, .. } = problem.bounds;
        Ok(Self {
            mpc,
            nx: nx.value(),
            start: OVector::zeros_generic(nx.add(nu), U1),
            u_min,
            u_max,
            du_max,
        })
    }

    /// Plans from the state `x0` with `u_prev` the input applied last step, and returns the
    /// first input: within `u_prev ± du_max` and within `[u_min, u_max]` (the box wins where
    /// the two do not meet, a `u_prev` outside the box).
    pub fn solve(
        &mut self,
        x0: &OVector<f64, NX>,
        u_prev: &OVector<f64, NU>,
    ) -> Result<MpcSolution<NU>, MpcError> {
        expect_shape("x0", x0, self.nx, 1)?;
        expect_shape("u_prev", u_prev, self.u_min.len(), 1)?;
        if let Some(row) = u_prev.iter().position(|v| !v.is_finite()) {
            return Err(MpcError::NonFinite(NonFiniteError {
                name: "u_prev",
                row,
                col: 0,
            }));
        }
        let nx = self.nx;
        for (j, v) in x0.iter().enumerate() {
            self.start[j] = *v;
        }
        for (i, v) in u_prev.iter().enumerate() {
            self.start[nx + i] = *v;
        }
        let solution = self.mpc.solve(&self.start)?;
        // The solver returns Δu_0 inside ±du_max; the input is u_prev + Δu_0, in the box.
        let mut command = solution.command;
        for i in 0..command.len() {
            command[i] = (u_prev[i] + command[i]).clamp(self.u_min[i], self.u_max[i]);
        }
        Ok(MpcSolution {
            command,
            report: solution.report,
        })
    }

    /// Clips `u` to the rate window around `u_prev`, then to the input box.
    pub fn saturate(&self, u: &mut OVector<f64, NU>, u_prev: &OVector<f64, NU>) {
        for i in 0..u.len() {
            let (lo, hi) = (u_prev[i] - self.du_max[i], u_prev[i] + self.du_max[i]);
            u[i] = u[i].clamp(lo, hi).clamp(self.u_min[i], self.u_max[i]);
        }
    }

    /// The planned input `u_k` of the last plan (`k < horizon`), written into `out`.
    pub fn planned_input(&self, k: usize, out: &mut OVector<f64, NU>) {
        let x = self.mpc.plan()[k].state();
        for i in 0..out.len() {
            out[i] = x[self.nx + i];
        }
    }

    /// The planned state `x_{k+1}` of the last plan (`k < horizon`), written into `out`.
    pub fn planned_state(&self, k: usize, out: &mut OVector<f64, NX>) {
        let x = self.mpc.plan()[k].state();
        for j in 0..out.len() {
            out[j] = x[j];
        }
    }

    /// The input box.
    pub fn input_limits(&self) -> (&OVector<f64, NU>, &OVector<f64, NU>) {
        (&self.u_min, &self.u_max)
    }

    /// The rate limits `du_max`.
    pub fn rate_limits(&self) -> &OVector<f64, NU> {
        &self.du_max
    }

    /// The augmented problem's solver (horizon, settings, work bound, raw plan).
    pub fn inner(&self) -> &Mpc<RateDim<NX, NU>, NU, S> {
        &self.mpc
    }

    /// Forgets the previous solution: the next solve starts cold.
    pub fn reset(&mut self) {
        self.mpc.reset();
    }
}

/// The augmented problem of `m`: `[A B; 0 I]`, `[B; I]`, `diag(Q, R)`, weight 0 on the change, `diag(P, R)`; the change
/// within `±du_max`, the state within `[x_min; u_min] .. [x_max; u_max]`; valid by construction
/// when `m` is and `du_max` is positive.
fn augment<NX, NU>(
    m: &MpcProblem<NX, NU>,
    du_max: &OVector<f64, NU>,
) -> MpcProblem<RateDim<NX, NU>, NU>
where
    NX: SquareDim + DimAdd<NU>,
    NU: Dim,
    RateDim<NX, NU>: SquareDim,
    DefaultAllocator: Alloc<NX, NU> + Alloc<RateDim<NX, NU>, NU>,
{
    let (nxd, nud) = m.b.shape_generic();
    let (nx, nu) = (nxd.value(), nud.value());
    let mx = nxd.add(nud);
    let mut a = OMatrix::zeros_generic(mx, mx);
    let mut b = OMatrix::zeros_generic(mx, nud);
    let mut q = OMatrix::zeros_generic(mx, mx);
    let mut p = OMatrix::zeros_generic(mx, mx);
    for i in 0..nx {
        for j in 0..nx {
            a[(i, j)] = m.a[(i, j)];
            q[(i, j)] = m.q[(i, j)];
            p[(i, j)] = m.p[(i, j)];
        }
        for j in 0..nu {
            a[(i, nx + j)] = m.b[(i, j)];
            b[(i, j)] = m.b[(i, j)];
        }
    }
    for i in 0..nu {
        a[(nx + i, nx + i)] = 1.0;
        b[(nx + i, i)] = 1.0;
        for j in 0..nu {
            q[(nx + i, nx + j)] = m.r[(i, j)];
            p[(nx + i, nx + j)] = m.r[(i, j)];
        }
    }
    let stack = |top: &OVector<f64, NX>, bottom: &OVector<f64, NU>| {
        OVector::from_fn_generic(mx, U1, |j, _| if j < nx { top[j] } else { bottom[j - nx] })
    };
    let bounds = &m.bounds;
    MpcProblem {
        a,
        b,
        q,
        r: OMatrix::zeros_generic(nud, nud),
        p,
        bounds: MpcBounds {
            u_min: -du_max,
            u_max: du_max.clone(),
            x_min: stack(&bounds.x_min, &bounds.u_min),
            x_max: stack(&bounds.x_max, &bounds.u_max),
        },
    }
}
