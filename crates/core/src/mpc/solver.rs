//! [`Mpc`]: the problem, its cached factorizations, the caller's stage buffer, and `solve`.

use super::adapt;
use super::admm::{self, Problem, Residuals, Scratch};
use super::bounds::{bounded, MpcBounds};
use super::error::MpcError;
use super::factor::{factor as factor_stages, Recursion};
use super::problem::MpcProblem;
use super::settings::MpcSettings;
use super::stage::Stage;
use crate::dims::{expect_shape, Alloc, NonFiniteError, SquareDim};
use nalgebra::{DefaultAllocator, Dim, OMatrix, OVector, U1};

/// A solve's outcome, for the log.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MpcReport {
    /// ADMM iterations run (0: the unconstrained optimum was feasible and is exact).
    pub iterations: u32,
    /// Whether the residuals met the tolerances within the budget.
    pub converged: bool,
    /// Whether the unconstrained optimum satisfied every bound (no iteration needed).
    pub unconstrained: bool,
    /// Final primal residual `max |(x, u) − z|` (distance of the plan from the box).
    pub primal_residual: f64,
    /// Final dual residual `max ρ |z − z_prev|`.
    pub dual_residual: f64,
    /// Times the penalty was rescaled (and the stages refactorized) during the solve.
    pub rho_updates: u32,
}

/// The first input of the plan, inside the input box, and how it was found.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcSolution<NU: Dim>
where
    DefaultAllocator: nalgebra::allocator::Allocator<NU>,
{
    /// `u_0` clipped to `[u_min, u_max]`: never outside the actuator limits.
    pub command: OVector<f64, NU>,
    /// Iterations, convergence, residuals.
    pub report: MpcReport,
}

/// A constrained linear MPC (see [`super`]) over the stage buffer `S` (`[Stage; N]` in the loop,
/// `Vec<Stage>` with `alloc`): `horizon` stages of it are used.
#[derive(Clone, Debug, PartialEq)]
pub struct Mpc<NX: SquareDim, NU: Dim, S>
where
    DefaultAllocator: Alloc<NX, NU>,
{
    /// Model, weights and bounds (checked).
    problem: MpcProblem<NX, NU>,
    rho_x: OVector<f64, NX>,
    rho_u: OVector<f64, NU>,
    settings: MpcSettings,
    horizon: usize,
    stages: S,
    scratch: Scratch<NX, NU>,
    /// The stages hold a previous solution to warm-start from.
    warm: bool,
    /// Product of the penalty rescales so far (1: the penalties the problem was built with).
    drift: f64,
}

/// The problem data [`Mpc::new`] takes: `x+ = A x + B u`, stage cost `xᵀQx + uᵀRu`, terminal
/// cost `xᵀPx` (the DARE solution makes the unconstrained MPC the LQR).
pub struct MpcModel<'a, NX: SquareDim, NU: Dim>
where
    DefaultAllocator: Alloc<NX, NU>,
{
    /// State transition.
    pub a: &'a OMatrix<f64, NX, NX>,
    /// Input matrix.
    pub b: &'a OMatrix<f64, NX, NU>,
    /// State weight (symmetric, ⪰ 0).
    pub q: &'a OMatrix<f64, NX, NX>,
    /// Input weight (symmetric, ≻ 0).
    pub r: &'a OMatrix<f64, NU, NU>,
    /// Terminal weight (symmetric, ⪰ 0).
    pub p: &'a OMatrix<f64, NX, NX>,
}

impl<NX: SquareDim, NU: Dim, S> Mpc<NX, NU, S>
where
    DefaultAllocator: Alloc<NX, NU>,
    S: AsRef<[Stage<NX, NU>]> + AsMut<[Stage<NX, NU>]>,
{
    /// Checks the data, caches the factorizations for `horizon` stages in `stages`.
    /// `horizon` must be between 1 and `stages.len()`: a buffer too short is an error.
    pub fn new(
        model: &MpcModel<'_, NX, NU>,
        bounds: MpcBounds<NX, NU>,
        settings: MpcSettings,
        horizon: usize,
        stages: S,
    ) -> Result<Self, MpcError> {
        let problem = MpcProblem::new(model, bounds)?;
        Self::with_problem(problem, settings, horizon, stages)
    }

    /// [`Mpc::new`] on a problem already checked ([`MpcProblem::new`] or built valid).
    pub(crate) fn with_problem(
        problem: MpcProblem<NX, NU>,
        settings: MpcSettings,
        horizon: usize,
        mut stages: S,
    ) -> Result<Self, MpcError> {
        let (nx, nu) = problem.b.shape_generic();
        settings.validate()?;
        let capacity = stages.as_ref().len();
        if horizon == 0 || horizon > capacity {
            return Err(MpcError::BadHorizon { horizon, capacity });
        }
        let (rho_x, rho_u) = penalties(&problem, &settings);
        let used = &mut stages.as_mut()[..horizon];
        factor_stages(&problem, &rho_x, &rho_u, used, Recursion::Admm)?;
        let zero_x = OVector::zeros_generic(nx, U1);
        let zero_u = OVector::zeros_generic(nu, U1);
        factor_stages(&problem, &zero_x, &zero_u, used, Recursion::Plain)?;
        Ok(Self {
            problem,
            rho_x,
            rho_u,
            settings,
            horizon,
            stages,
            scratch: Scratch {
                p: zero_x.clone(),
                p_prev: zero_x.clone(),
                x: zero_x,
                g: zero_u.clone(),
                r: zero_u,
            },
            warm: false,
            drift: 1.0,
        })
    }

    /// The horizon `N`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The bounds.
    pub fn bounds(&self) -> &MpcBounds<NX, NU> {
        &self.problem.bounds
    }

    /// The last plan's stages (`u_k` and `x_{k+1}`, k = 0..N−1).
    pub fn plan(&self) -> &[Stage<NX, NU>] {
        &self.stages.as_ref()[..self.horizon]
    }

    /// Forgets the previous solution: the next solve starts cold.
    pub fn reset(&mut self) {
        self.warm = false;
    }

    /// Multiply-adds of one ADMM iteration: with [`MpcSettings::max_iterations`] and the
    /// rollout it bounds the arithmetic of a solve (see [`Mpc::work_bound`]).
    pub fn work_per_iteration(&self) -> usize {
        let (nx, nu) = (self.problem.states(), self.problem.inputs());
        // backward: Bᵀp, S⁻¹g, (A−BK)ᵀp, Kᵀr; forward: Kx, Ax, Bu; projection.
        self.horizon * (2 * nx * nx + 4 * nx * nu + nu * nu + 2 * (nx + nu))
    }

    /// Multiply-adds of a whole solve at most: the unconstrained rollout and the iteration
    /// budget. Every loop in a solve is bounded by the sizes and the budget, so this (times the
    /// target's time per multiply-add) bounds the worst-case time per step.
    pub fn work_bound(&self) -> usize {
        let (nx, nu) = (self.problem.states(), self.problem.inputs());
        let rollout = self.horizon * (nx * nx + 2 * nx * nu);
        // One refactorization: per stage a few n×n and n×m products and an m×m Cholesky.
        let refactor =
            self.horizon * (4 * nx * nx * nx + 4 * nx * nx * nu + 3 * nx * nu * nu + nu * nu * nu);
        rollout
            + self.settings.max_iterations as usize * self.work_per_iteration()
            + self.settings.rho_updates as usize * refactor
    }

    /// Plans from the state `x0` and returns the first input. A non-finite `x0` is an error
    /// and leaves the previous solution in place.
    pub fn solve(&mut self, x0: &OVector<f64, NX>) -> Result<MpcSolution<NU>, MpcError> {
        expect_shape("x0", x0, self.problem.states(), 1)?;
        if let Some(row) = x0.iter().position(|v| !v.is_finite()) {
            return Err(MpcError::NonFinite(NonFiniteError {
                name: "x0",
                row,
                col: 0,
            }));
        }
        let report = if self.plain_rollout(x0) {
            self.accept_plain();
            MpcReport {
                iterations: 0,
                converged: true,
                unconstrained: true,
                ..MpcReport::default()
            }
        } else {
            if !(self.warm && self.settings.warm_start) {
                self.cold_start();
            } else {
                self.shift();
            }
            self.iterate(x0)?
        };
        self.warm = true;
        let first = &self.stages.as_ref()[0];
        let mut command = first.u.clone();
        for i in 0..command.len() {
            let b = &self.problem.bounds;
            command[i] = command[i].clamp(b.u_min[i], b.u_max[i]);
        }
        if !command.iter().all(|v| v.is_finite()) {
            // Only an overflow of a badly scaled problem gets here (finite data, finite x0).
            self.warm = false;
            return Err(MpcError::Diverged {
                iteration: report.iterations,
            });
        }
        Ok(MpcSolution { command, report })
    }

    /// The plain problem's closed-loop rollout `u_k = −K⁰_k x_k` into the stages' `u`, `x`;
    /// whether it satisfies every bound (then it is the constrained optimum too).
    fn plain_rollout(&mut self, x0: &OVector<f64, NX>) -> bool {
        let pb = &self.problem;
        let b = &pb.bounds;
        let x = &mut self.scratch.x;
        x.copy_from(x0);
        let mut feasible = true;
        for st in self.stages.as_mut()[..self.horizon].iter_mut() {
            st.u.gemv(-1.0, &st.plain_gain, x, 0.0);
            st.x.gemv(1.0, &pb.a, x, 0.0);
            st.x.gemv(1.0, &pb.b, &st.u, 1.0);
            x.copy_from(&st.x);
            feasible &= within(&st.u, &b.u_min, &b.u_max) && within(&st.x, &b.x_min, &b.x_max);
        }
        feasible
    }

    /// Takes the feasible plain rollout as the solution: copies equal to it, multipliers zero
    /// (no bound is active).
    fn accept_plain(&mut self) {
        for st in self.stages.as_mut()[..self.horizon].iter_mut() {
            st.z_u.copy_from(&st.u);
            st.z_x.copy_from(&st.x);
            st.y_u.fill(0.0);
            st.y_x.fill(0.0);
        }
    }

    /// A cold start: the plain rollout (in the stages) clipped to the box, zero multipliers.
    fn cold_start(&mut self) {
        let b = &self.problem.bounds;
        for st in self.stages.as_mut()[..self.horizon].iter_mut() {
            clip_into(&mut st.z_u, &st.u, &b.u_min, &b.u_max);
            clip_into(&mut st.z_x, &st.x, &b.x_min, &b.x_max);
            st.y_u.fill(0.0);
            st.y_x.fill(0.0);
        }
    }

    /// A warm start: the previous copies and multipliers moved one stage earlier (the plan
    /// one step on), the last stage's kept.
    fn shift(&mut self) {
        let stages = &mut self.stages.as_mut()[..self.horizon];
        for k in 1..stages.len() {
            let (head, tail) = stages.split_at_mut(k);
            let (to, from) = (&mut head[k - 1], &tail[0]);
            to.z_u.copy_from(&from.z_u);
            to.y_u.copy_from(&from.y_u);
            to.z_x.copy_from(&from.z_x);
            to.y_x.copy_from(&from.y_x);
        }
    }

    /// ADMM until the residuals meet the tolerances or the budget is spent.
    fn iterate(&mut self, x0: &OVector<f64, NX>) -> Result<MpcReport, MpcError> {
        let s = self.settings;
        let mut res = Residuals::default();
        let mut updates = 0;
        for iteration in 1..=s.max_iterations {
            res = self.iteration(x0);
            if !(res.primal.is_finite() && res.dual.is_finite() && res.dual_scale.is_finite()) {
                self.warm = false;
                return Err(MpcError::Diverged { iteration });
            }
            let primal_tol = s.eps_abs + s.eps_rel * res.primal_scale;
            let dual_tol = s.eps_abs + s.eps_rel * res.dual_scale;
            if res.primal <= primal_tol && res.dual <= dual_tol {
                return Ok(report(iteration, true, &res, updates));
            }
            if updates < s.rho_updates && iteration % adapt::INTERVAL == 0 {
                if let Some(factor) = adapt::rescale(&res, self.drift) {
                    if self.rescale_penalty(factor) {
                        updates += 1;
                    } else {
                        updates = s.rho_updates; // the rescaled problem did not factor: stop
                    }
                }
            }
        }
        Ok(report(s.max_iterations, false, &res, updates))
    }

    /// One ADMM iteration over the horizon.
    fn iteration(&mut self, x0: &OVector<f64, NX>) -> Residuals {
        let (data, b) = (&self.problem, &self.problem.bounds);
        let pb = Problem {
            a: &data.a,
            b: &data.b,
            rho_x: &self.rho_x,
            rho_u: &self.rho_u,
            x_min: &b.x_min,
            x_max: &b.x_max,
            u_min: &b.u_min,
            u_max: &b.u_max,
            relaxation: self.settings.relaxation,
        };
        let stages = &mut self.stages.as_mut()[..self.horizon];
        admm::backward(&pb, stages, &mut self.scratch);
        admm::forward(&pb, x0, stages, &mut self.scratch);
        admm::project(&pb, stages)
    }

    /// Multiplies the penalties by `factor`, refactorizes the stages and rescales the scaled
    /// multipliers so the unscaled ones `ρ y` are unchanged. Returns false (with the old
    /// penalties restored) when the rescaled problem does not factor.
    fn rescale_penalty(&mut self, factor: f64) -> bool {
        if self.refactor(factor).is_ok() {
            self.drift *= factor;
            for st in self.stages.as_mut()[..self.horizon].iter_mut() {
                st.y_u /= factor;
                st.y_x /= factor;
            }
            return true;
        }
        // The old penalties factored before, so restoring them succeeds.
        let _ = self.refactor(1.0 / factor);
        false
    }

    /// Scales the penalties by `factor` and reruns the ADMM recursion.
    fn refactor(&mut self, factor: f64) -> Result<(), MpcError> {
        self.rho_x *= factor;
        self.rho_u *= factor;
        let stages = &mut self.stages.as_mut()[..self.horizon];
        factor_stages(
            &self.problem,
            &self.rho_x,
            &self.rho_u,
            stages,
            Recursion::Admm,
        )
    }
}

fn report(iterations: u32, converged: bool, res: &Residuals, rho_updates: u32) -> MpcReport {
    MpcReport {
        iterations,
        converged,
        unconstrained: false,
        primal_residual: res.primal,
        dual_residual: res.dual,
        rho_updates,
    }
}

/// The ADMM penalties: `σ (R + BᵀPB)_ii` on bounded inputs, `σ_x P_jj` on bounded states (the
/// cost's curvature in each coordinate, so that σ and σ_x are dimensionless), zero elsewhere.
fn penalties<NX: SquareDim, NU: Dim>(
    m: &MpcProblem<NX, NU>,
    settings: &MpcSettings,
) -> (OVector<f64, NX>, OVector<f64, NU>)
where
    DefaultAllocator: Alloc<NX, NU>,
{
    let bounds = &m.bounds;
    let s = &m.r + m.b.transpose() * &m.p * &m.b;
    let floor = |v: f64, scale: f64| if v > 1e-12 * scale { v } else { scale.max(1.0) };
    let s_scale = s.amax();
    let p_scale = m.p.amax().max(m.q.amax());
    let rho_u = OVector::from_fn_generic(m.b.shape_generic().1, U1, |i, _| {
        if bounded(bounds.u_min[i], bounds.u_max[i]) {
            settings.rho * floor(s[(i, i)], s_scale)
        } else {
            0.0
        }
    });
    let rho_x = OVector::from_fn_generic(m.a.shape_generic().0, U1, |j, _| {
        if bounded(bounds.x_min[j], bounds.x_max[j]) {
            settings.rho_state * floor(m.p[(j, j)].max(m.q[(j, j)]), p_scale)
        } else {
            0.0
        }
    });
    (rho_x, rho_u)
}

fn within<D: Dim>(v: &OVector<f64, D>, lo: &OVector<f64, D>, hi: &OVector<f64, D>) -> bool
where
    DefaultAllocator: nalgebra::allocator::Allocator<D>,
{
    v.iter()
        .zip(lo.iter().zip(hi.iter()))
        .all(|(x, (l, h))| *l <= *x && *x <= *h)
}

fn clip_into<D: Dim>(
    out: &mut OVector<f64, D>,
    v: &OVector<f64, D>,
    lo: &OVector<f64, D>,
    hi: &OVector<f64, D>,
) where
    DefaultAllocator: nalgebra::allocator::Allocator<D>,
{
    for i in 0..v.len() {
        out[i] = v[i].clamp(lo[i], hi[i]);
    }
}
