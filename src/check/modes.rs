//! The model's modes: which are unstable, whether each can be reached by the actuators and seen
//! by the declared sensors (PBH tests), and the LQR's closed loop on it.

use super::finding::{Finding, Severity};
use super::CheckInput;
use nalgebra::{Complex, DMatrix, Dyn};
use upright_core::eig::{self, Domain};
use upright_core::{check_gain, dlqr};

/// Moduli within this of 1 are on the stability boundary (integrators such as a wheel angle).
const BOUNDARY: f64 = 1e-6;

/// The model and its closed loop, in figures.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSummary {
    /// Unstable open-loop modes as continuous-time rates (1/s), fastest first.
    pub unstable_rates: Vec<f64>,
    /// The LQR gain on the model inputs, when the design succeeded.
    pub gain: Option<DMatrix<f64>>,
    /// Closed-loop spectral radius (discrete), when designed.
    pub spectral_radius: Option<f64>,
    /// Slowest closed-loop time constant (s), when designed.
    pub slowest_time_constant: Option<f64>,
}

/// The unstable open-loop modes, the PBH tests and the LQR design of `input`.
pub fn model_findings(input: &CheckInput) -> (ModelSummary, Vec<Finding>) {
    let mut findings = Vec::new();
    let eigs = eig::eigenvalues::<Dyn>(&input.ad);
    let mut unstable_rates: Vec<f64> = eigs
        .iter()
        .flat_map(|e| e.iter())
        .filter(|z| z.norm() > 1.0 + BOUNDARY)
        .map(|z| z.norm().ln() * input.rate_hz)
        .collect();
    unstable_rates.sort_by(|a, b| b.total_cmp(a));
    findings.push(open_loop_finding(&unstable_rates));
    findings.extend(controllability(input));
    findings.extend(observability(input));
    let (gain, spectral_radius, slowest_time_constant, lqr) = design(input);
    findings.extend(lqr);
    let summary = ModelSummary {
        unstable_rates,
        gain,
        spectral_radius,
        slowest_time_constant,
    };
    (summary, findings)
}

fn open_loop_finding(rates: &[f64]) -> Finding {
    let text = if rates.is_empty() {
        "no unstable open-loop mode".to_string()
    } else {
        let list: Vec<String> = rates.iter().map(|r| format!("{r:.2}")).collect();
        format!(
            "{} unstable open-loop mode(s): {} rad/s (time to double {:.0} ms for the fastest)",
            rates.len(),
            list.join(", "),
            std::f64::consts::LN_2 / rates[0] * 1e3
        )
    };
    Finding::new(Severity::Ok, "open loop", text)
}

/// `A/(1+ε)`: its strictly unstable eigenvalues are `A`'s beyond the boundary, so a PBH test on
/// it ignores the boundary modes, which are judged separately.
fn beyond_boundary(ad: &DMatrix<f64>) -> DMatrix<f64> {
    ad / (1.0 + 10.0 * BOUNDARY)
}

fn controllability(input: &CheckInput) -> Vec<Finding> {
    let strict = eig::uncontrollable_mode::<Dyn, Dyn>(
        &beyond_boundary(&input.ad),
        &input.bd,
        Domain::Discrete,
    )
    .map(|z| z * (1.0 + 10.0 * BOUNDARY));
    // The dual test on (Aᵀ, BBᵀ) is the controllability test on (A, B).
    let bbt = &input.bd * input.bd.transpose();
    let boundary =
        eig::unobservable_mode::<Dyn>(&input.ad.transpose(), &bbt, Domain::Discrete, true);
    let mut out = Vec::new();
    if let Some(z) = strict {
        let state = dominant_state(&input.ad, &input.bd, z, true, &input.states);
        out.push(
            Finding::new(
                Severity::Fail,
                "controllability",
                format!(
                    "an unstable mode ({:.2} rad/s, mostly `{state}`) cannot be moved by any actuator",
                    z.norm().ln() * input.rate_hz
                ),
            )
            .with_fix("add an actuator that acts on it, or check each actuator's model_input and the model's B matrix"),
        );
    }
    if let Some(z) = boundary {
        let state = dominant_state(&input.ad, &input.bd, z, true, &input.states);
        out.push(
            Finding::new(
                Severity::Fail,
                "controllability",
                format!("a marginal mode (|z| = 1, mostly `{state}`) cannot be moved by any actuator: the LQR has no stabilizing solution"),
            )
            .with_fix(format!("give `{state}` no weight in lqr.q_diag, or drop it from the model")),
        );
    }
    if out.is_empty() {
        out.push(Finding::new(
            Severity::Ok,
            "controllability",
            "every unstable and marginal mode is reachable by the actuators (PBH test)",
        ));
    }
    out
}

fn observability(input: &CheckInput) -> Vec<Finding> {
    let n = input.ad.nrows();
    let mut c = DMatrix::<f64>::zeros(input.sensors.len(), n);
    for (row, (_, state)) in input.sensors.iter().enumerate() {
        if let Some(s) = state.filter(|&s| s < n) {
            c[(row, s)] = 1.0;
        }
    }
    let w = c.transpose() * &c;
    let strict =
        eig::unobservable_mode::<Dyn>(&beyond_boundary(&input.ad), &w, Domain::Discrete, false)
            .map(|z| z * (1.0 + 10.0 * BOUNDARY));
    let boundary = eig::unobservable_mode::<Dyn>(&input.ad, &w, Domain::Discrete, true);
    let mut out = Vec::new();
    if let Some(z) = strict {
        let state = dominant_state(&input.ad, &c, z, false, &input.states);
        out.push(
            Finding::new(
                Severity::Fail,
                "observability",
                format!(
                    "an unstable mode ({:.2} rad/s, mostly `{state}`) is seen by no declared sensor: the estimator cannot follow it",
                    z.norm().ln() * input.rate_hz
                ),
            )
            .with_fix(format!("add a sensor that measures `{state}` (or a state it moves), or map an existing sensor to it with `state`")),
        );
    }
    if let Some(z) = boundary {
        let state = dominant_state(&input.ad, &c, z, false, &input.states);
        out.push(Finding::new(
            Severity::Warning,
            "observability",
            format!("a marginal mode (mostly `{state}`) is seen by no sensor: its estimate is dead reckoning and drifts with the sensors' bias"),
        ));
    }
    if strict.is_none() {
        out.push(Finding::new(
            Severity::Ok,
            "observability",
            format!(
                "every unstable mode is seen by the {} declared sensors (PBH test)",
                input.sensors.iter().filter(|(_, s)| s.is_some()).count()
            ),
        ));
    }
    out
}

/// The state with the largest share of the mode at `z` that the actuators (`controls`) cannot
/// move, or that the sensors (`!controls`, `m` = C) cannot see.
fn dominant_state(
    a: &DMatrix<f64>,
    m: &DMatrix<f64>,
    z: Complex<f64>,
    controls: bool,
    names: &[String],
) -> String {
    let n = a.nrows();
    let shifted = a.map(Complex::from) - DMatrix::<Complex<f64>>::identity(n, n) * z;
    let m = m.map(Complex::from);
    // Controllability: a left null vector of [A − zI, B]; observability: a right null vector of
    // [A − zI; C]. Both are the singular vector of the smallest singular value.
    let (stacked, left) = if controls {
        let mut s = DMatrix::<Complex<f64>>::zeros(n, n + m.ncols());
        s.view_mut((0, 0), (n, n)).copy_from(&shifted);
        s.view_mut((0, n), (n, m.ncols())).copy_from(&m);
        (s, true)
    } else {
        let mut s = DMatrix::<Complex<f64>>::zeros(n + m.nrows(), n);
        s.view_mut((0, 0), (n, n)).copy_from(&shifted);
        s.view_mut((n, 0), (m.nrows(), n)).copy_from(&m);
        (s, false)
    };
    let svd = stacked.svd(left, !left);
    let Some(smallest) = (0..svd.singular_values.len())
        .min_by(|&i, &j| svd.singular_values[i].total_cmp(&svd.singular_values[j]))
    else {
        return "?".into();
    };
    let vector: Vec<f64> = match (left, &svd.u, &svd.v_t) {
        (true, Some(u), _) => u.column(smallest).iter().map(|c| c.norm()).collect(),
        (false, _, Some(v_t)) => v_t.row(smallest).iter().map(|c| c.norm()).collect(),
        _ => return "?".into(),
    };
    vector
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .and_then(|(i, _)| names.get(i).cloned())
        .unwrap_or_else(|| "?".into())
}

type Design = (Option<DMatrix<f64>>, Option<f64>, Option<f64>, Vec<Finding>);

fn design(input: &CheckInput) -> Design {
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(input.q_diag.clone()));
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(input.r_diag.clone()));
    let lqr = match dlqr::<Dyn, Dyn>(&input.ad, &input.bd, &q, &r) {
        Ok(lqr) => lqr,
        Err(e) => {
            let f = Finding::new(Severity::Fail, "LQR", format!("no design: {e}"))
                .with_fix("see controllability above; check lqr.q_diag and lqr.r_diag");
            return (None, None, None, vec![f]);
        }
    };
    let closed = &input.ad - &input.bd * &lqr.k;
    let poles = eig::eigenvalues::<Dyn>(&closed);
    let radius = poles.as_ref().map(eig::spectral_radius);
    let slowest = radius.map(|r| -1.0 / (r.max(1e-300).ln() * input.rate_hz));
    let mut out = vec![Finding::new(
        Severity::Ok,
        "LQR",
        format!(
            "closed-loop spectral radius {:.5}, slowest time constant {:.0} ms",
            radius.unwrap_or(f64::NAN),
            slowest.unwrap_or(f64::NAN) * 1e3
        ),
    )];
    match check_gain(&input.ad, &input.bd, &q, &r, &lqr.k, Domain::Discrete) {
        Ok(g) if g.stable => {}
        Ok(g) => out.push(Finding::new(
            Severity::Fail,
            "gain check",
            format!(
                "the designed gain does not stabilize the model (spectral radius {:.4})",
                g.stability
            ),
        )),
        Err(e) => out.push(Finding::new(Severity::Fail, "gain check", e.to_string())),
    }
    (Some(lqr.k), radius, slowest, out)
}
