//! A discrete Kalman filter for the loop: full covariance (Joseph form) or a fixed steady-state
//! gain, missing measurements, and innovation gating.
//!
//! A measurement that did not arrive (a dropped MoCap packet, a stale encoder) is *masked*, never
//! read as zero: its row is taken out of `C` and its innovation out of the update, exactly, in a
//! fixed-size computation (the masked block of `S` is replaced by the identity, so the gain's
//! column for that channel is zero). Gating compares each channel's normalized innovation
//! `ν_i² / S_ii` (its Mahalanobis distance, chi-square with 1 degree of freedom) or the whole
//! vector's `νᵀ S⁻¹ ν` (chi-square with `m` degrees) with a threshold, so a spike like Doggo's
//! encoder velocities is rejected and counted instead of kicking the estimate; an outlier that
//! persists, or that several channels see at once, is the truth and is re-admitted with the
//! covariance inflated ([`crate::gate`]).

pub use crate::gate::{
    Gate, CHI2_1DOF_999, CHI2_999, DEFAULT_JUMP_CHANNELS, DEFAULT_RESYNC_AFTER, MAX_INFLATION,
};

use crate::dims::{expect_finite, expect_shape, Alloc, NonFiniteError, ShapeError, SquareDim};
use crate::gate::{GateState, Innovation, Verdict};
use crate::kalman_gain::kalman_gain;
use crate::riccati::LqrError;
use crate::stein::symmetric_part;
use nalgebra::allocator::Allocator;
use nalgebra::{Cholesky, DefaultAllocator, Dim, OMatrix, OVector};

mod snapshot;
pub(crate) use snapshot::Snapshot;

/// Most output channels a filter can have (the mask is a fixed-size array).
pub const MAX_OUTPUTS: usize = 64;

/// Why the filter could not be built or updated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KalmanError {
    /// A matrix or vector has the wrong shape.
    Shape(ShapeError),
    /// A matrix holds NaN or an infinity.
    NonFinite(NonFiniteError),
    /// The innovation covariance lost positive definiteness (a covariance went bad).
    InnovationNotPositiveDefinite,
    /// The steady-state gain could not be designed.
    Design(LqrError),
}

impl From<ShapeError> for KalmanError {
    fn from(e: ShapeError) -> Self {
        Self::Shape(e)
    }
}
impl From<NonFiniteError> for KalmanError {
    fn from(e: NonFiniteError) -> Self {
        Self::NonFinite(e)
    }
}
impl From<LqrError> for KalmanError {
    fn from(e: LqrError) -> Self {
        Self::Design(e)
    }
}

impl core::fmt::Display for KalmanError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Shape(e) => e.fmt(f),
            Self::NonFinite(e) => e.fmt(f),
            Self::InnovationNotPositiveDefinite => {
                write!(
                    f,
                    "innovation covariance C P Cᵀ + R is not positive definite"
                )
            }
            Self::Design(e) => write!(f, "steady-state gain: {e}"),
        }
    }
}

/// What one update did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct UpdateReport {
    /// Channels that updated the estimate.
    pub used: u32,
    /// Fresh channels rejected by the gate.
    pub rejected: u32,
    /// Channels missing (not fresh, or not finite).
    pub missing: u32,
    /// Fresh channels outside the gate that were used anyway, with the covariance inflated:
    /// rejected `resync_after` times in a row, part of a jump several channels saw at once,
    /// or not yet back within the gate since (counted among `used`).
    pub readmitted: u32,
}

/// Allocations of an `NX`-state, `NU`-input, `NY`-output filter.
pub trait KalmanAlloc<NX: SquareDim, NU: Dim, NY: Dim>:
    Alloc<NX, NY> + Allocator<NX, NU> + Allocator<NU, NX> + Allocator<NU> + Allocator<NY, NX>
{
}
impl<NX: SquareDim, NU: Dim, NY: Dim> KalmanAlloc<NX, NU, NY> for DefaultAllocator where
    DefaultAllocator:
        Alloc<NX, NY> + Allocator<NX, NU> + Allocator<NU, NX> + Allocator<NU> + Allocator<NY, NX>
{
}

/// Covariance propagation, or a fixed gain.
#[derive(Clone, Debug, PartialEq)]
enum Mode<NX: Dim, NY: Dim>
where
    DefaultAllocator: Allocator<NX, NY> + Allocator<NY, NY>,
{
    Full,
    Steady {
        gain: OMatrix<f64, NX, NY>,
        innovation_cov: OMatrix<f64, NY, NY>,
    },
}

/// The filter. `x[k+1] = A x + B u + w`, `y = C x + v`.
#[derive(Clone, Debug, PartialEq)]
pub struct Kalman<NX: SquareDim, NU: Dim, NY: Dim>
where
    DefaultAllocator: KalmanAlloc<NX, NU, NY>,
{
    a: OMatrix<f64, NX, NX>,
    b: OMatrix<f64, NX, NU>,
    c: OMatrix<f64, NY, NX>,
    q: OMatrix<f64, NX, NX>,
    r: OMatrix<f64, NY, NY>,
    x: OVector<f64, NX>,
    p: OMatrix<f64, NX, NX>,
    mode: Mode<NX, NY>,
    gate: Gate,
    screen: GateState,
    /// Per channel, the first channel with a parallel row of `C` (see [`Innovation`]).
    directions: [usize; MAX_OUTPUTS],
    rejections: OVector<u32, NY>,
    readmissions: OVector<u32, NY>,
}

impl<NX: SquareDim, NU: Dim, NY: Dim> Kalman<NX, NU, NY>
where
    DefaultAllocator: KalmanAlloc<NX, NU, NY>,
{
    /// A full-covariance filter starting at `x0` with covariance `p0`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        a: OMatrix<f64, NX, NX>,
        b: OMatrix<f64, NX, NU>,
        c: OMatrix<f64, NY, NX>,
        q: OMatrix<f64, NX, NX>,
        r: OMatrix<f64, NY, NY>,
        x0: OVector<f64, NX>,
        p0: OMatrix<f64, NX, NX>,
    ) -> Result<Self, KalmanError> {
        let (n, m, ny) = (a.nrows(), b.ncols(), c.nrows());
        expect_shape("A", &a, n, n)?;
        expect_shape("B", &b, n, m)?;
        expect_shape("C", &c, ny, n)?;
        expect_shape("Q", &q, n, n)?;
        expect_shape("R", &r, ny, ny)?;
        expect_shape("x0", &x0, n, 1)?;
        expect_shape("P0", &p0, n, n)?;
        if ny > MAX_OUTPUTS {
            return Err(ShapeError {
                name: "C",
                expected: (MAX_OUTPUTS, n),
                actual: (ny, n),
            }
            .into());
        }
        for (name, m) in [("A", &a), ("Q", &q), ("P0", &p0)] {
            expect_finite(name, m)?;
        }
        expect_finite("B", &b)?;
        expect_finite("C", &c)?;
        expect_finite("R", &r)?;
        expect_finite("x0", &x0)?;
        if Cholesky::new(r.clone()).is_none() {
            return Err(KalmanError::InnovationNotPositiveDefinite);
        }
        let rejections = OVector::<u32, NY>::zeros_generic(c.shape_generic().0, nalgebra::U1);
        let directions = directions(&c);
        Ok(Self {
            a,
            b,
            c,
            q,
            r,
            x: x0,
            p: p0,
            mode: Mode::Full,
            gate: Gate::Off,
            screen: GateState::default(),
            directions,
            readmissions: rejections.clone(),
            rejections,
        })
    }

    /// A filter with the fixed steady-state gain (no covariance propagation: a few
    /// multiply-adds per step), starting at `x0`.
    pub fn steady_state(
        a: OMatrix<f64, NX, NX>,
        b: OMatrix<f64, NX, NU>,
        c: OMatrix<f64, NY, NX>,
        q: OMatrix<f64, NX, NX>,
        r: OMatrix<f64, NY, NY>,
        x0: OVector<f64, NX>,
    ) -> Result<Self, KalmanError> {
        let gains = kalman_gain(&a, &c, &q, &r)?;
        let innovation_cov = symmetric_part(&(&c * &gains.p_prior * c.transpose() + &r));
        let p0 = gains.p_prior.clone();
        let mut filter = Self::new(a, b, c, q, r, x0, p0)?;
        filter.mode = Mode::Steady {
            gain: gains.filter_gain,
            innovation_cov,
        };
        Ok(filter)
    }

    /// Sets the gate.
    pub fn with_gate(mut self, gate: Gate) -> Self {
        self.gate = gate;
        self
    }

    /// Re-admit a channel's outlier after `n` consecutive rejections of that channel (the whole
    /// update's, under [`Gate::Joint`]); default [`DEFAULT_RESYNC_AFTER`], `u32::MAX` never.
    pub fn with_resync_after(mut self, n: u32) -> Self {
        self.screen.resync_after = n;
        self
    }

    /// Under [`Gate::PerChannel`], take an update with outliers on channels measuring at least
    /// `n` different directions of the state (channels with parallel rows of `C` count once)
    /// for a jump in the truth, and re-admit them all at once; default
    /// [`DEFAULT_JUMP_CHANNELS`], values below 2 mean 2 (one channel alone is a spike),
    /// `u32::MAX` never.
    pub fn with_jump_channels(mut self, n: u32) -> Self {
        self.screen.jump_channels = n;
        self
    }

    /// The current estimate.
    pub fn state(&self) -> &OVector<f64, NX> {
        &self.x
    }

    /// Overwrites the estimate (e.g. after a reset).
    pub fn set_state(&mut self, x: OVector<f64, NX>) {
        self.x = x;
    }

    /// The current covariance (the steady-state prior in steady-state mode).
    pub fn covariance(&self) -> &OMatrix<f64, NX, NX> {
        &self.p
    }

    /// Per-channel count of measurements rejected by the gate since start.
    pub fn rejections(&self) -> &OVector<u32, NY> {
        &self.rejections
    }

    /// Per-channel count of outliers the gate re-admitted since start.
    pub fn readmissions(&self) -> &OVector<u32, NY> {
        &self.readmissions
    }

    /// Time update with the input that was actually applied over the last period.
    pub fn predict(&mut self, u: &OVector<f64, NU>) {
        self.x = &self.a * &self.x + &self.b * u;
        if matches!(self.mode, Mode::Full) {
            self.p = symmetric_part(&(&self.a * &self.p * self.a.transpose() + &self.q));
        }
    }

    /// Measurement update. `fresh[i] == false` marks channel `i` missing; `fresh` must have one
    /// entry per output.
    pub fn update(
        &mut self,
        y: &OVector<f64, NY>,
        fresh: &[bool],
    ) -> Result<UpdateReport, KalmanError> {
        let ny = self.c.nrows();
        expect_shape("y", y, ny, 1)?;
        if fresh.len() != ny {
            return Err(ShapeError {
                name: "fresh",
                expected: (ny, 1),
                actual: (fresh.len(), 1),
            }
            .into());
        }
        let mut innovation = y - &self.c * &self.x;
        // C P is shared by S = C P Cᵀ + R and the gain K = (C P)ᵀ S⁻¹.
        let (mut cp, mut s) = match &self.mode {
            Mode::Full => {
                let cp = &self.c * &self.p;
                let s = symmetric_part(&(&cp * self.c.transpose() + &self.r));
                (Some(cp), s)
            }
            Mode::Steady { innovation_cov, .. } => (None, innovation_cov.clone()),
        };
        let mut channels = [Innovation::default(); MAX_OUTPUTS];
        for (i, c) in channels.iter_mut().enumerate().take(ny) {
            *c = Innovation {
                present: fresh[i] && innovation[i].is_finite(),
                value: innovation[i],
                variance: s[(i, i)],
                noise: self.r[(i, i)],
                direction: self.directions[i],
            };
        }
        let channels = &channels[..ny.min(MAX_OUTPUTS)];
        let verdicts = self.screen(channels, &innovation, &s)?;
        let report = self.count(&verdicts, ny);
        if report.used == 0 {
            return Ok(report);
        }
        if report.readmitted > 0 {
            if let Some(p) = self.inflated(channels, &verdicts) {
                // The re-admitted update runs on the inflated P: kept by a full filter, used
                // for this one update by a steady-state one (whose P stays the steady prior).
                let cp_inflated = &self.c * &p;
                s = symmetric_part(&(&cp_inflated * self.c.transpose() + &self.r));
                if matches!(self.mode, Mode::Full) {
                    self.p = p;
                }
                cp = Some(cp_inflated);
            }
        }
        mask(&mut innovation, &mut s, &verdicts);
        match (&self.mode, cp.as_mut()) {
            // Masked innovations are zero, so M ν ignores the masked columns by itself; the
            // steady-state path stays a handful of multiply-adds.
            (Mode::Steady { gain, .. }, None) => self.x += gain * &innovation,
            (mode, Some(cp)) => {
                let chol = Cholesky::new(s).ok_or(KalmanError::InnovationNotPositiveDefinite)?;
                let update_p = matches!(mode, Mode::Full);
                self.apply_gain(&innovation, &chol, &verdicts, cp, update_p);
            }
            (Mode::Full, None) => {}
        }
        Ok(report)
    }

    /// The gate's verdict on every channel of one update (`s` is the innovation covariance).
    fn screen(
        &mut self,
        channels: &[Innovation],
        innovation: &OVector<f64, NY>,
        s: &OMatrix<f64, NY, NY>,
    ) -> Result<[Verdict; MAX_OUTPUTS], KalmanError> {
        let mut verdicts = [Verdict::Missing; MAX_OUTPUTS];
        for (v, c) in verdicts.iter_mut().zip(channels) {
            *v = if c.present {
                Verdict::Used
            } else {
                Verdict::Missing
            };
        }
        match self.gate {
            Gate::Off => {}
            Gate::PerChannel(threshold) => {
                self.screen
                    .screen_channels(threshold, channels, &mut verdicts)
            }
            Gate::Joint(threshold) => {
                // νᵀ S⁻¹ ν over the present channels (a factor of its own: the update's S may
                // yet be inflated).
                let (mut nu, mut s) = (innovation.clone(), s.clone());
                mask(&mut nu, &mut s, &verdicts);
                let chol = Cholesky::new(s).ok_or(KalmanError::InnovationNotPositiveDefinite)?;
                let verdict = self
                    .screen
                    .screen_joint(nu.dot(&chol.solve(&nu)) > threshold);
                for v in verdicts.iter_mut().filter(|v| v.kept()) {
                    *v = verdict;
                }
            }
        }
        Ok(verdicts)
    }

    /// P with each re-admitted channel's missing variance added along its row `c_i` of `C`
    /// (`P += δ_i c_iᵀ c_i / |c_i|⁴`, so `c_i P c_iᵀ` grows by `δ_i`), one channel after the
    /// other so that two channels seeing one state share the increase; `None` when nothing
    /// needed adding.
    fn inflated(
        &self,
        channels: &[Innovation],
        verdicts: &[Verdict; MAX_OUTPUTS],
    ) -> Option<OMatrix<f64, NX, NX>> {
        let threshold = match self.gate {
            Gate::PerChannel(t) | Gate::Joint(t) => t,
            Gate::Off => return None,
        };
        let mut p = self.p.clone();
        let mut changed = false;
        for (i, c) in channels.iter().enumerate() {
            let norm2 = self.c.row(i).norm_squared();
            if verdicts[i] != Verdict::Readmitted || norm2 <= 0.0 {
                continue;
            }
            let variance = quadratic_form(&p, &self.c, i) + self.r[(i, i)];
            let delta = Innovation { variance, ..*c }.missing_variance(threshold);
            if delta > 0.0 {
                add_outer(&mut p, &self.c, i, delta / (norm2 * norm2));
                changed = true;
            }
        }
        changed.then_some(p)
    }

    /// Tallies the verdicts into the report and the per-channel counters.
    fn count(&mut self, verdicts: &[Verdict; MAX_OUTPUTS], ny: usize) -> UpdateReport {
        let mut report = UpdateReport::default();
        for (i, v) in verdicts.iter().enumerate().take(ny) {
            match v {
                Verdict::Missing => report.missing += 1,
                Verdict::Used => report.used += 1,
                Verdict::Readmitted => {
                    report.used += 1;
                    report.readmitted += 1;
                    self.readmissions[i] = self.readmissions[i].saturating_add(1);
                }
                Verdict::Rejected => {
                    report.rejected += 1;
                    self.rejections[i] = self.rejections[i].saturating_add(1);
                }
            }
        }
        report
    }

    /// `x += K ν` with masked channels' gain columns zero, and (`update_p`) the Joseph-form
    /// covariance update; without it (a steady-state filter's inflated update) P stays the
    /// steady prior.
    fn apply_gain(
        &mut self,
        innovation: &OVector<f64, NY>,
        chol: &Cholesky<f64, NY>,
        verdicts: &[Verdict; MAX_OUTPUTS],
        cp: &mut OMatrix<f64, NY, NX>,
        update_p: bool,
    ) {
        for (i, mut row) in cp.row_iter_mut().enumerate() {
            if !verdicts.get(i).is_some_and(|v| v.kept()) {
                row.fill(0.0);
            }
        }
        let gain = chol.solve(cp).transpose();
        self.x += &gain * innovation;
        if !update_p {
            return;
        }
        let (n, _) = self.a.shape_generic();
        let i_kc = OMatrix::<f64, NX, NX>::identity_generic(n, n) - &gain * &self.c;
        let joseph = &i_kc * &self.p * i_kc.transpose() + &gain * &self.r * gain.transpose();
        self.p = symmetric_part(&joseph);
    }
}

/// `c_i P c_iᵀ` for row `i` of `c` (element by element: no temporary matrices).
fn quadratic_form<NX: Dim, NY: Dim>(
    p: &OMatrix<f64, NX, NX>,
    c: &OMatrix<f64, NY, NX>,
    i: usize,
) -> f64
where
    DefaultAllocator: Allocator<NX, NX> + Allocator<NY, NX>,
{
    let n = p.nrows();
    let mut sum = 0.0;
    for j in 0..n {
        for k in 0..n {
            sum += c[(i, j)] * p[(j, k)] * c[(i, k)];
        }
    }
    sum
}

/// `P += scale · c_iᵀ c_i` for row `i` of `c`.
fn add_outer<NX: Dim, NY: Dim>(
    p: &mut OMatrix<f64, NX, NX>,
    c: &OMatrix<f64, NY, NX>,
    i: usize,
    scale: f64,
) where
    DefaultAllocator: Allocator<NX, NX> + Allocator<NY, NX>,
{
    let n = p.nrows();
    for j in 0..n {
        for k in 0..n {
            p[(j, k)] += scale * c[(i, j)] * c[(i, k)];
        }
    }
}

/// For each row of `c`, the first row parallel to it (itself if none; a zero row is its own).
fn directions<NY: Dim, NX: Dim>(c: &OMatrix<f64, NY, NX>) -> [usize; MAX_OUTPUTS]
where
    DefaultAllocator: Allocator<NY, NX>,
{
    let mut out = [0; MAX_OUTPUTS];
    for (i, slot) in out.iter_mut().enumerate().take(c.nrows()) {
        let row = c.row(i);
        *slot = (0..i)
            .find(|&j| {
                let other = c.row(j);
                let dot = row.dot(&other);
                let norms = row.norm_squared() * other.norm_squared();
                norms > 0.0 && dot * dot >= norms * (1.0 - 1e-12)
            })
            .unwrap_or(i);
    }
    out
}

/// Takes masked channels (missing or rejected) out of the update: zero innovation, identity
/// block in `S`.
fn mask<NY: Dim>(
    innovation: &mut OVector<f64, NY>,
    s: &mut OMatrix<f64, NY, NY>,
    verdicts: &[Verdict; MAX_OUTPUTS],
) where
    DefaultAllocator: Allocator<NY, NY> + Allocator<NY>,
{
    for i in 0..innovation.nrows() {
        if verdicts.get(i).is_some_and(|v| v.kept()) {
            continue;
        }
        innovation[i] = 0.0;
        s.row_mut(i).fill(0.0);
        s.column_mut(i).fill(0.0);
        s[(i, i)] = 1.0;
    }
}
