//! What the LQR asks of each actuator: the linear closed loop's largest command after each
//! configured disturbance, against the actuator's limit. Beyond the limit the actuator clips
//! and the linear design no longer describes the loop.

use super::finding::{Finding, Severity};
use super::CheckInput;
use nalgebra::{DMatrix, DVector};

/// Most closed-loop steps simulated per disturbance (the response has long decayed by then).
const MAX_STEPS: usize = 200_000;

/// Beyond this multiple of its limit the robot cannot run as configured: the linear design
/// then holds for under a tenth of the configured disturbance, and clipping does not rescue it
/// (Doggo's shipped tilt asks 1.3×, Bbot's push 1.7×, and both recover).
const FAIL_FACTOR: f64 = 10.0;

/// One actuator as the check sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorLimit {
    /// Its name.
    pub name: String,
    /// The model input it realizes.
    pub model_input: usize,
    /// Actuator units per model unit.
    pub scale: f64,
    /// Largest |command| (actuator units).
    pub limit: f64,
    /// The unit of its command, for the report (`PWM`, `A`).
    pub unit: String,
}

/// A disturbance the robot must recover from, as the state just after it.
#[derive(Clone, Debug, PartialEq)]
pub struct Disturbance {
    /// What it is (`an initial tilt of 0.05 rad`).
    pub label: String,
    /// The model state just after it.
    pub x0: Vec<f64>,
}

/// For each disturbance and actuator: the peak command of the linear closed loop under `k`.
pub fn effort_findings(input: &CheckInput, k: &DMatrix<f64>) -> Vec<Finding> {
    let closed = &input.ad - &input.bd * k;
    let mut out = Vec::new();
    for d in &input.disturbances {
        if d.x0.len() != input.ad.nrows() {
            continue;
        }
        let peaks = peak_inputs(&closed, k, &DVector::from_vec(d.x0.clone()), input.rate_hz);
        for a in &input.actuators {
            let Some(peak) = peaks.get(a.model_input).map(|p| p * a.scale.abs()) else {
                continue;
            };
            out.push(effort_finding(a, d, peak));
        }
    }
    out
}

fn effort_finding(a: &ActuatorLimit, d: &Disturbance, peak: f64) -> Finding {
    let topic = format!("actuator {}", a.name);
    if peak <= a.limit {
        return Finding::new(
            Severity::Ok,
            topic,
            format!(
                "after {}: the LQR asks at most {:.3} {} ({:.0} % of its {} {} limit)",
                d.label,
                peak,
                a.unit,
                100.0 * peak / a.limit,
                a.limit,
                a.unit
            ),
        );
    }
    let severity = if peak > FAIL_FACTOR * a.limit {
        Severity::Fail
    } else {
        Severity::Warning
    };
    Finding::new(
        severity,
        topic,
        format!(
            "after {}: the LQR asks {:.3} {}, {:.1}× its {} {} limit: the command clips and the linear design no longer holds; it holds for {:.0} % of this disturbance",
            d.label,
            peak,
            a.unit,
            peak / a.limit,
            a.limit,
            a.unit,
            100.0 * a.limit / peak
        ),
    )
    .with_fix("raise the limit (a stronger motor or drive), weight this input more in lqr.r_diag, or use a constrained controller")
}

/// Largest |u_j| of `x_{k+1} = (A − BK) x_k`, `u = −K x`, from `x0`, per model input.
fn peak_inputs(
    closed: &DMatrix<f64>,
    k: &DMatrix<f64>,
    x0: &DVector<f64>,
    rate_hz: f64,
) -> Vec<f64> {
    let steps = ((20.0 * rate_hz) as usize).clamp(1, MAX_STEPS);
    let start = x0.norm().max(f64::MIN_POSITIVE);
    let mut x = x0.clone();
    let mut peaks = vec![0.0f64; k.nrows()];
    for _ in 0..steps {
        let u = k * &x;
        for (p, v) in peaks.iter_mut().zip(u.iter()) {
            *p = p.max(v.abs());
        }
        x = closed * x;
        if !x.iter().all(|v| v.is_finite()) || x.norm() < 1e-9 * start {
            break;
        }
    }
    peaks
}
