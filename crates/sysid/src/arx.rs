//! ARX(na, nb, nk) models: least-squares fit, one-step prediction and free-run simulation.
//!
//! Convention: `y[k] = Σᵢ aᵢ y[k-i] + Σⱼ bⱼ u[k-nk-j+1] (+ c) (- level·sign(y[k-1]))`, i.e. the
//! coefficients of the difference equation, so a first-order model reads b/(z - a) as in the
//! Bbot motor model (MATLAB's A(q) polynomial has the opposite sign on aᵢ).

use crate::error::SysidError;
use crate::linalg::least_squares;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The orders of an ARX model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ArxOrders {
    /// Number of past outputs.
    pub na: usize,
    /// Number of past inputs.
    pub nb: usize,
    /// Input delay in samples (1 for a strictly proper model).
    pub nk: usize,
}

/// Optional terms added to the ARX regression by identified effects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct ArxTerms {
    /// A constant term c (an output offset of c / (1 - Σa)).
    pub intercept: bool,
    /// A Coulomb friction term -level·sign(y[k-1]), the output being a velocity.
    pub coulomb: bool,
    /// A static input curve (Hammerstein): u² and u³ at each input lag besides u.
    pub curve: bool,
}

/// A fitted ARX model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArxModel {
    /// Orders (nk includes any identified extra delay).
    pub orders: ArxOrders,
    /// Output coefficients a₁..a_na.
    pub a: Vec<f64>,
    /// Input coefficients b₁..b_nb.
    pub b: Vec<f64>,
    /// Constant term, when fitted.
    pub intercept: Option<f64>,
    /// Coulomb level, when fitted.
    pub coulomb: Option<f64>,
    /// Coefficients of u² at each input lag, then of u³, when an input curve is fitted.
    pub curve: Option<Vec<f64>>,
}

/// The transfer-function view of a first-order model b/(z - a).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FirstOrderView {
    /// Pole a.
    pub a: f64,
    /// Numerator b.
    pub b: f64,
    /// Static gain b / (1 - a).
    pub dc_gain: f64,
    /// Time constant -dt / ln(a), seconds (NaN when the pole is not in (0, 1)).
    pub time_constant: f64,
}

impl ArxOrders {
    /// First sample index at which every regressor exists.
    pub fn first_index(&self, terms: ArxTerms) -> usize {
        let input = (self.nk + self.nb).saturating_sub(1);
        self.na.max(input).max(usize::from(terms.coulomb))
    }

    /// Number of parameters of the regression.
    pub fn parameter_count(&self, terms: ArxTerms) -> usize {
        self.na
            + self.nb
            + usize::from(terms.intercept)
            + usize::from(terms.coulomb)
            + if terms.curve { 2 * self.nb } else { 0 }
    }

    fn regressor_names(&self, terms: ArxTerms) -> Vec<String> {
        let mut names: Vec<String> = (1..=self.na).map(|i| format!("y[k-{i}]")).collect();
        names.extend((0..self.nb).map(|j| format!("u[k-{}]", self.nk + j)));
        if terms.intercept {
            names.push("1".into());
        }
        if terms.coulomb {
            names.push("-sign(y[k-1])".into());
        }
        if terms.curve {
            for power in [2, 3] {
                names.extend((0..self.nb).map(|j| format!("u[k-{}]^{power}", self.nk + j)));
            }
        }
        names
    }
}

/// One regression row at time k, from the output history `y` (measured or simulated), written
/// into `row` (of length `parameter_count`): no allocation, as it runs once per sample per fit.
pub(crate) fn fill_row(
    orders: ArxOrders,
    terms: ArxTerms,
    u: &[f64],
    y: &[f64],
    k: usize,
    row: &mut [f64],
) {
    let at = |s: &[f64], lag: usize| {
        k.checked_sub(lag)
            .and_then(|i| s.get(i))
            .copied()
            .unwrap_or(0.0)
    };
    let mut c = 0;
    for i in 1..=orders.na {
        row[c] = at(y, i);
        c += 1;
    }
    for j in 0..orders.nb {
        row[c] = at(u, orders.nk + j);
        c += 1;
    }
    if terms.intercept {
        row[c] = 1.0;
        c += 1;
    }
    if terms.coulomb {
        row[c] = -signum0(at(y, 1));
        c += 1;
    }
    if terms.curve {
        for power in [2, 3] {
            for j in 0..orders.nb {
                row[c] = at(u, orders.nk + j).powi(power);
                c += 1;
            }
        }
    }
}

/// sign with sign(0) = 0, so a resting output carries no friction.
pub(crate) fn signum0(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl ArxModel {
    /// Least-squares fit on input `u` and output `y`. Rows whose output or past outputs are
    /// flagged in `excluded` (e.g. outliers) are left out.
    pub fn fit(
        orders: ArxOrders,
        terms: ArxTerms,
        u: &[f64],
        y: &[f64],
        excluded: &[bool],
    ) -> Result<Self, SysidError> {
        if orders.nb == 0 {
            return Err(SysidError::InvalidModelSpec {
                spec: format!("{orders:?}"),
                reason: "nb must be at least 1".into(),
            });
        }
        let n = u.len().min(y.len());
        let start = orders.first_index(terms);
        let is_excluded = |k: usize| {
            (0..=orders.na).any(|i| {
                k.checked_sub(i)
                    .and_then(|j| excluded.get(j))
                    .copied()
                    .unwrap_or(false)
            })
        };
        let rows: Vec<usize> = (start..n).filter(|&k| !is_excluded(k)).collect();
        let p = orders.parameter_count(terms);
        let mut phi = DMatrix::zeros(rows.len(), p);
        let mut target = DVector::zeros(rows.len());
        let mut row = vec![0.0; p];
        for (r, &k) in rows.iter().enumerate() {
            fill_row(orders, terms, u, y, k, &mut row);
            for (c, v) in row.iter().enumerate() {
                phi[(r, c)] = *v;
            }
            target[r] = y[k];
        }
        let theta = least_squares(&phi, &target, &orders.regressor_names(terms))?;
        Ok(Self::from_parameters(orders, terms, theta.as_slice()))
    }

    /// The model with layout (orders, terms) and parameter vector θ in the regressor's column
    /// order: a, b, intercept, level, curve.
    pub(crate) fn from_parameters(orders: ArxOrders, terms: ArxTerms, theta: &[f64]) -> Self {
        let (na, nb) = (orders.na, orders.nb);
        let mut next = na + nb;
        let mut take = |on: bool, count: usize| {
            on.then(|| {
                next += count;
                theta[next - count..next].to_vec()
            })
        };
        let intercept = take(terms.intercept, 1).map(|v| v[0]);
        let coulomb = take(terms.coulomb, 1).map(|v| v[0]);
        let curve = take(terms.curve, 2 * nb);
        Self {
            orders,
            a: theta[..na].to_vec(),
            b: theta[na..na + nb].to_vec(),
            intercept,
            coulomb,
            curve,
        }
    }

    /// θ in the order of [`ArxModel::from_parameters`].
    pub(crate) fn parameters(&self) -> Vec<f64> {
        let mut t = self.a.clone();
        t.extend(&self.b);
        t.extend(self.intercept);
        t.extend(self.coulomb);
        t.extend(self.curve.iter().flatten());
        t
    }

    /// The optional terms this model carries.
    pub fn terms(&self) -> ArxTerms {
        ArxTerms {
            intercept: self.intercept.is_some(),
            coulomb: self.coulomb.is_some(),
            curve: self.curve.is_some(),
        }
    }

    /// The static input curve f(u) = u + quadratic·u² + cubic·u³ the curve terms amount to at
    /// steady state, normalised by the linear gain Σb: (quadratic, cubic).
    pub fn input_curve(&self) -> Option<(f64, f64)> {
        let c = self.curve.as_ref()?;
        let nb = self.b.len();
        let gain: f64 = self.b.iter().sum();
        let sum = |part: &[f64]| part.iter().sum::<f64>() / gain;
        Some((sum(&c[..nb]), sum(&c[nb..])))
    }

    /// The model's output at k from the history `y`, without allocating.
    fn step(&self, u: &[f64], y: &[f64], k: usize) -> f64 {
        let at = |s: &[f64], lag: usize| {
            k.checked_sub(lag)
                .and_then(|i| s.get(i))
                .copied()
                .unwrap_or(0.0)
        };
        let mut out = self.intercept.unwrap_or(0.0);
        for (i, a) in self.a.iter().enumerate() {
            out += a * at(y, i + 1);
        }
        for (j, b) in self.b.iter().enumerate() {
            out += b * at(u, self.orders.nk + j);
        }
        if let Some(c) = self.coulomb {
            out -= c * signum0(at(y, 1));
        }
        if let Some(curve) = &self.curve {
            let nb = self.b.len();
            for (j, (c2, c3)) in curve[..nb].iter().zip(&curve[nb..]).enumerate() {
                let v = at(u, self.orders.nk + j);
                out += v * v * (c2 + c3 * v);
            }
        }
        out
    }

    /// One-step-ahead prediction from measured outputs; the first samples (no full history)
    /// are copied from `y`.
    pub fn predict(&self, u: &[f64], y: &[f64]) -> Vec<f64> {
        let n = u.len().min(y.len());
        let start = self.orders.first_index(self.terms()).min(n);
        let mut out: Vec<f64> = y[..start].to_vec();
        out.extend((start..n).map(|k| self.step(u, y, k)));
        out
    }

    /// Free-run simulation: the model's own past outputs feed back, starting from the first
    /// measured samples as initial conditions. This is the error that matters for control.
    pub fn simulate(&self, u: &[f64], y_initial: &[f64]) -> Vec<f64> {
        let n = u.len();
        let start = self
            .orders
            .first_index(self.terms())
            .min(y_initial.len())
            .min(n);
        let mut out: Vec<f64> = y_initial[..start].to_vec();
        for k in start..n {
            let next = self.step(u, &out, k);
            out.push(next);
        }
        out
    }

    /// The first-order view b/(z - a) (only for na = nb = 1).
    pub fn first_order(&self, dt: f64) -> Option<FirstOrderView> {
        match (self.a.as_slice(), self.b.as_slice()) {
            ([a], [b]) => Some(FirstOrderView {
                a: *a,
                b: *b,
                dc_gain: b / (1.0 - a),
                time_constant: if *a > 0.0 && *a < 1.0 {
                    -dt / a.ln()
                } else {
                    f64::NAN
                },
            }),
            _ => None,
        }
    }

    /// Static gain Σb / (1 - Σa).
    pub fn dc_gain(&self) -> f64 {
        self.b.iter().sum::<f64>() / (1.0 - self.a.iter().sum::<f64>())
    }

    /// The output offset implied by the intercept, c / (1 - Σa).
    pub fn output_offset(&self) -> Option<f64> {
        self.intercept
            .map(|c| c / (1.0 - self.a.iter().sum::<f64>()))
    }
}

/// A record of the second-order plant `x[k] = 1.8 x[k-1] - 0.82 x[k-2] + 0.01 (u[k-1] + u[k-2])`
/// (unit DC gain) under a held random input, its output `y = x + noise·uniform`, and the
/// least-squares ARX(2, 2, 1) fit that output noise biases: the instrumental-variable and
/// output-error refinements are each tested on removing that bias, from the same record.
#[cfg(test)]
pub(crate) fn noisy_second_order(
    seed: u64,
    n: usize,
    noise: f64,
) -> (Vec<f64>, Vec<f64>, ArxModel) {
    // Xorshift64: a fixed seed gives the same record on every machine.
    let mut s = seed;
    let mut uniform = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let u: Vec<f64> = (0..n / 10)
        .flat_map(|_| vec![2.0 * uniform(); 10])
        .collect();
    let mut x = vec![0.0; n];
    for k in 2..n {
        x[k] = 1.8 * x[k - 1] - 0.82 * x[k - 2] + 0.01 * u[k - 1] + 0.01 * u[k - 2];
    }
    let y: Vec<f64> = x.iter().map(|v| v + noise * uniform()).collect();
    let orders = ArxOrders {
        na: 2,
        nb: 2,
        nk: 1,
    };
    let ls = ArxModel::fit(orders, ArxTerms::default(), &u, &y, &[]).unwrap();
    (u, y, ls)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_order_noise_free_is_exact() {
        let u: Vec<f64> = (0..200)
            .map(|k| ((k * 37 % 17) as f64 - 8.0) / 8.0)
            .collect();
        let mut y = vec![0.0; u.len()];
        for k in 3..u.len() {
            y[k] = 1.2 * y[k - 1] - 0.5 * y[k - 2] + 0.3 * u[k - 2] + 0.1 * u[k - 3];
        }
        let orders = ArxOrders {
            na: 2,
            nb: 2,
            nk: 2,
        };
        let m = ArxModel::fit(orders, ArxTerms::default(), &u, &y, &[]).unwrap();
        for (got, want) in m.a.iter().chain(&m.b).zip([1.2, -0.5, 0.3, 0.1]) {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
        let sim = m.simulate(&u, &y);
        assert!(crate::metrics::fit_percent(&y[3..], &sim[3..]) > 99.999);
    }

    #[test]
    fn first_order_view_matches_bbot() {
        let m = ArxModel {
            orders: ArxOrders {
                na: 1,
                nb: 1,
                nk: 1,
            },
            a: vec![0.8444],
            b: vec![0.00002648],
            intercept: None,
            coulomb: None,
            curve: None,
        };
        let v = m.first_order(1.0 / 80.0).unwrap();
        assert!((v.dc_gain - 1.7018e-4).abs() < 1e-8);
        assert!((v.time_constant - 0.0739).abs() < 5e-5);
    }
}
