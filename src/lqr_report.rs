//! Designing the gain of an [`LqrProblem`] or checking a given one, and printing the result as
//! text or as the JSON other tools read (`{"K", "P", "poles", "stable"}`); [`run`] is the
//! `upright lqr` command.

use crate::lqr_file::{read_gain, read_problem, LqrFileError, LqrProblem};
use nalgebra::{Complex, DMatrix, DVector};
use serde_json::{json, Value};
use std::path::Path;
use std::process::ExitCode;
use upright_core::eig::symmetric_eigen_range;
use upright_core::{check_gain_with, dlqr_with, lqr_with, zoh, Cancel, Domain, LqrError, Never};

/// Exit status of `upright lqr` stopped by SIGINT or SIGTERM (128 + SIGINT, as a shell reports).
pub const EXIT_INTERRUPTED: u8 = 130;

/// Why a design or a check failed.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// The model could not be discretized at `rate_hz`.
    #[error("{0}")]
    Discretize(String),
    /// The Riccati solver found no answer (or was cancelled).
    #[error("{0}")]
    Solve(LqrError),
}

impl From<LqrError> for DesignError {
    fn from(e: LqrError) -> Self {
        Self::Solve(e)
    }
}

/// A design or a check, ready to print.
#[derive(Clone, Debug, PartialEq)]
pub struct LqrReport {
    /// The gain (designed, or the one checked).
    pub k: DMatrix<f64>,
    /// Riccati solution (design) or cost matrix of the checked gain (when it stabilizes).
    pub p: Option<DMatrix<f64>>,
    /// Closed-loop poles.
    pub poles: DVector<Complex<f64>>,
    /// Whether `A − BK` is stable.
    pub stable: bool,
    /// Discrete or continuous.
    pub domain: Domain,
    /// For a check: the verdict's extra figures.
    pub check: Option<CheckFigures>,
}

/// What a gain check adds to a report.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckFigures {
    /// `A + BK` is stable (the gain was printed for `u = +Kx`).
    pub stable_with_opposite_sign: bool,
    /// `trace(P_K) / trace(P*)`.
    pub cost_ratio: Option<f64>,
    /// `‖K − K*‖_F / ‖K*‖_F`.
    pub distance_to_optimal: Option<f64>,
    /// The optimal gain, or why there is none.
    pub optimal: Result<DMatrix<f64>, String>,
}

/// The problem's matrices in the domain it is designed in (ZOH at `rate_hz` if given).
fn plant(problem: &LqrProblem) -> Result<(DMatrix<f64>, DMatrix<f64>, Domain), String> {
    match problem.rate_hz {
        Some(rate) => {
            let (ad, bd) = zoh(&problem.a, &problem.b, 1.0 / rate).map_err(|e| e.to_string())?;
            Ok((ad, bd, Domain::Discrete))
        }
        None => Ok((problem.a.clone(), problem.b.clone(), Domain::Continuous)),
    }
}

/// Solves the problem (DARE at `rate_hz`, else CARE).
pub fn design(problem: &LqrProblem) -> Result<LqrReport, String> {
    design_with(problem, &Never).map_err(|e| e.to_string())
}

/// [`design`] whose solver asks `cancel` once per iteration.
pub fn design_with(problem: &LqrProblem, cancel: &dyn Cancel) -> Result<LqrReport, DesignError> {
    let (a, b, domain) = plant(problem).map_err(DesignError::Discretize)?;
    let s = match domain {
        Domain::Discrete => dlqr_with(&a, &b, &problem.q, &problem.r, cancel),
        Domain::Continuous => lqr_with(&a, &b, &problem.q, &problem.r, cancel),
    }?;
    Ok(LqrReport {
        k: s.k,
        p: Some(s.p),
        poles: s.poles,
        stable: true,
        domain,
        check: None,
    })
}

/// Evaluates a given gain on the problem.
pub fn check(problem: &LqrProblem, k: &DMatrix<f64>) -> Result<LqrReport, String> {
    check_with(problem, k, &Never).map_err(|e| e.to_string())
}

/// [`check`] whose solvers ask `cancel` once per iteration.
pub fn check_with(
    problem: &LqrProblem,
    k: &DMatrix<f64>,
    cancel: &dyn Cancel,
) -> Result<LqrReport, DesignError> {
    let (a, b, domain) = plant(problem).map_err(DesignError::Discretize)?;
    let c = check_gain_with(&a, &b, &problem.q, &problem.r, k, domain, cancel)?;
    Ok(LqrReport {
        k: k.clone(),
        p: c.cost.clone(),
        poles: c.poles.clone(),
        stable: c.stable,
        domain,
        check: Some(CheckFigures {
            stable_with_opposite_sign: c.stable_with_opposite_sign,
            cost_ratio: c.cost_ratio,
            distance_to_optimal: c.distance_to_optimal,
            optimal: c.optimal.map(|s| s.k).map_err(|e| e.to_string()),
        }),
    })
}

fn rows(m: &DMatrix<f64>) -> Value {
    Value::Array(
        m.row_iter()
            .map(|r| Value::Array(r.iter().map(|v| json!(v)).collect()))
            .collect(),
    )
}

/// The JSON form: `{"K": [[...]], "P": [[...]] | null, "poles": [[re, im], ...], "stable": bool}`
/// plus, for a check, `stable_with_opposite_sign`, `cost_ratio`, `distance_to_optimal`, `K_optimal`.
pub fn to_json(report: &LqrReport) -> Value {
    let mut v = json!({
        "K": rows(&report.k),
        "P": report.p.as_ref().map(rows),
        "poles": report.poles.iter().map(|p| json!([p.re, p.im])).collect::<Vec<_>>(),
        "stable": report.stable,
        "domain": match report.domain { Domain::Discrete => "discrete", Domain::Continuous => "continuous" },
    });
    if let (Some(c), Some(obj)) = (&report.check, v.as_object_mut()) {
        obj.insert(
            "stable_with_opposite_sign".into(),
            json!(c.stable_with_opposite_sign),
        );
        obj.insert("cost_ratio".into(), json!(c.cost_ratio));
        obj.insert("distance_to_optimal".into(), json!(c.distance_to_optimal));
        obj.insert(
            "K_optimal".into(),
            c.optimal.as_ref().map_or(Value::Null, rows),
        );
    }
    v
}

fn fmt_matrix(m: &DMatrix<f64>) -> String {
    m.row_iter()
        .map(|r| {
            let cells: Vec<String> = r.iter().map(|v| format!("{v:>13.6}")).collect();
            format!("  [{}]", cells.join(" "))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The human-readable form.
pub fn to_text(report: &LqrReport) -> String {
    let mut out = String::new();
    let title = if report.check.is_some() {
        "given gain K"
    } else {
        "optimal gain K"
    };
    out.push_str(&format!("{title} (u = -K x):\n{}\n", fmt_matrix(&report.k)));
    if let Some(p) = &report.p {
        let cond =
            symmetric_eigen_range(p).map(|(lo, hi)| if lo > 0.0 { hi / lo } else { f64::INFINITY });
        match cond {
            Some(c) => out.push_str(&format!(
                "P: max |P| = {:.4e}, condition number {c:.3e}\n",
                p.amax()
            )),
            None => out.push_str("P: eigenvalues did not converge\n"),
        }
    }
    let measure = match report.domain {
        Domain::Discrete => "|z|",
        Domain::Continuous => "Re s",
    };
    out.push_str(&format!("closed-loop poles ({measure} shown last):\n"));
    for p in report.poles.iter() {
        let m = match report.domain {
            Domain::Discrete => p.norm(),
            Domain::Continuous => p.re,
        };
        out.push_str(&format!("  {:>12.6} {:+12.6}i   {m:.6}\n", p.re, p.im));
    }
    out.push_str(&format!("stable: {}\n", report.stable));
    if let Some(c) = &report.check {
        out.push_str(&format!(
            "stable with the opposite sign (u = +K x): {}\n",
            c.stable_with_opposite_sign
        ));
        match c.cost_ratio {
            Some(r) => out.push_str(&format!("cost relative to optimal: {r:.6}\n")),
            None => out.push_str("cost relative to optimal: infinite (does not stabilize)\n"),
        }
        if let Some(d) = c.distance_to_optimal {
            out.push_str(&format!(
                "distance to the optimal gain: {:.2} % (Frobenius)\n",
                100.0 * d
            ));
        }
        match &c.optimal {
            Ok(k) => out.push_str(&format!(
                "optimal gain for comparison:\n{}\n",
                fmt_matrix(k)
            )),
            Err(e) => out.push_str(&format!("no optimal gain: {e}\n")),
        }
    }
    out
}

/// Why `upright lqr` stopped.
#[derive(Debug, thiserror::Error)]
enum CommandError {
    #[error(transparent)]
    File(#[from] LqrFileError),
    #[error("{path}: {source}")]
    Design { path: String, source: DesignError },
}

/// `upright lqr FILE [--json] [--check-gain K.toml]`: designs (or checks `gain`), prints the
/// report and returns the exit status: 0 designed / the gain stabilizes, 1 bad input, 3 the gain
/// does not stabilize, [`EXIT_INTERRUPTED`] when `cancel` stopped the solver.
pub fn run(file: &Path, json: bool, gain: Option<&Path>, cancel: &dyn Cancel) -> ExitCode {
    let named = |source| CommandError::Design {
        path: file.display().to_string(),
        source,
    };
    let result = read_problem(file)
        .map_err(CommandError::from)
        .and_then(|problem| match gain {
            Some(path) => {
                let k = read_gain(path, &problem)?;
                check_with(&problem, &k, cancel).map_err(named)
            }
            None => design_with(&problem, cancel).map_err(named),
        });
    match result {
        Ok(report) => {
            if json {
                println!("{}", to_json(&report));
            } else {
                print!("{}", to_text(&report));
            }
            if report.stable {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(3)
            }
        }
        Err(CommandError::Design {
            source: DesignError::Solve(LqrError::Cancelled),
            ..
        }) => {
            eprintln!("upright lqr: interrupted");
            ExitCode::from(EXIT_INTERRUPTED)
        }
        Err(e) => {
            eprintln!("upright lqr: {e}");
            ExitCode::from(1)
        }
    }
}
