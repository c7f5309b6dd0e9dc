//! The report as a plain-text before/after table, for terminals and logs.

use crate::report::Report;
use std::fmt::Write;

/// A number in at most a dozen characters: four decimals in the usual range, else scientific.
pub(crate) fn fmt_number(v: f64) -> String {
    if !v.is_finite() {
        "–".into()
    } else if v == 0.0 || (1e-3..1e5).contains(&v.abs()) {
        format!("{}", (v * 1e4).round() / 1e4)
    } else {
        format!("{v:.3e}")
    }
}

/// A time in seconds to the microsecond, without trailing zeros.
fn seconds(v: f64) -> String {
    let text = format!("{v:.6}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Width of the row labels.
const LABEL: usize = 40;
/// Width of each value column.
const VALUE: usize = 12;

fn row(out: &mut String, label: &str, before: f64, after: f64) {
    let _ = writeln!(
        out,
        "{label:<LABEL$}{:>VALUE$}{:>VALUE$}",
        fmt_number(before),
        fmt_number(after)
    );
}

impl Report {
    /// The before/after table: free-run fit and RMSE on validation data (and, for inverse
    /// models, the relative error on both data sets), then the effects found, in order.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let spec = self
            .model
            .get("spec")
            .and_then(|v| v.as_str())
            .unwrap_or("?");
        let validation = self
            .model
            .get("validation")
            .and_then(|v| v.as_str())
            .unwrap_or("?");
        let _ = writeln!(
            out,
            "{} samples, dt = {} s, model {spec}, validated on the {validation}\n",
            self.samples,
            seconds(self.dt)
        );
        let _ = writeln!(
            out,
            "{:<LABEL$}{:>VALUE$}{:>VALUE$}",
            "", "declared", "identified"
        );
        row(
            &mut out,
            "fit % (free run, validation)",
            self.before.fit_percent,
            self.after.fit_percent,
        );
        row(
            &mut out,
            "RMSE (validation)",
            self.before.rmse,
            self.after.rmse,
        );
        if let Some(relerr) = self.model.get("relative_error_percent") {
            for (set, label) in [
                ("estimation", "relative error % (estimation data)"),
                ("validation", "relative error % (validation data)"),
            ] {
                let at = |when: &str| relerr[set][when].as_f64().unwrap_or(f64::NAN);
                row(&mut out, label, at("before"), at("after"));
            }
        }
        row(
            &mut out,
            "Ljung-Box p (residual whiteness)",
            self.residual.before.ljung_box_p,
            self.residual.after.ljung_box_p,
        );
        out.push('\n');
        if self.effects.is_empty() && self.unexplained.is_some() {
            out.push_str("No catalogue effect found, and the declared model does not explain the data (below).\n");
        } else if self.effects.is_empty() {
            out.push_str("No effect found: the declared model explains the data.\n");
        } else {
            out.push_str("Effects found, most important first:\n");
        }
        for (i, e) in self.effects.iter().enumerate() {
            let parameters: Vec<String> = e
                .parameters
                .iter()
                .map(|(k, v)| format!("{k} = {}", fmt_number(*v)))
                .collect();
            let bic = e
                .evidence
                .get("delta_bic")
                .and_then(|v| v.as_f64())
                .map(|b| format!("  (ΔBIC {b:.1})"))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "  {}. {:<18}{}{bic}",
                i + 1,
                e.kind.name(),
                parameters.join(", ")
            );
        }
        for note in self.notes() {
            let _ = writeln!(out, "{note}");
        }
        if let Some(warnings) = self.data.get("warnings").and_then(|w| w.as_array()) {
            for w in warnings.iter().filter_map(|w| w.as_str()) {
                let _ = writeln!(out, "warning: {w}");
            }
        }
        out
    }
}

impl Report {
    /// What the findings leave open, one sentence each: the unexplained part of the final
    /// model's error, heavy-tailed noise, friction switching. The text and the HTML show them.
    pub fn notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        if let Some(u) = &self.unexplained {
            let mut what = Vec::new();
            if !u.white {
                what.push(format!(
                    "not white (Ljung-Box Q = {:.1}, p = {:.1e})",
                    u.ljung_box_q, u.ljung_box_p
                ));
            }
            if !u.independent {
                what.push(format!(
                    "correlated with the input (portmanteau p = {:.1e}; CCF peak {:.3} at lag {})",
                    u.independence_p, u.ccf_peak, u.ccf_peak_lag
                ));
            }
            let with: Vec<String> = u
                .correlates_with
                .iter()
                .filter(|c| c.significant)
                .map(|c| format!("{} (r = {:.3})", c.signal, c.correlation))
                .collect();
            if !with.is_empty() {
                what.push(format!("following {}", with.join(", ")));
            }
            notes.push(format!(
                "Unexplained: the final model's error is still {}; no catalogue effect \
                 explains it.",
                what.join(" and ")
            ));
        }
        let noise = &self.noise;
        if noise.distribution == "heavy_tailed" {
            notes.push(format!(
                "noise: heavy-tailed (kurtosis {:.1}; {} samples between 3.5 and 5 σ where a \
                 Gaussian puts {:.1}), so samples beyond 5 σ are not reported as outliers",
                noise.kurtosis, noise.shoulder, noise.shoulder_expected
            ));
        }
        if noise.friction_switching {
            notes.push(format!(
                "noise: {} of the {} residuals beyond 5 σ sit at near-zero velocity (friction \
                 switching on a noisy velocity sign), not reported as outliers",
                noise.at_low_velocity.unwrap_or(0),
                noise.beyond
            ));
        }
        notes
    }
}

#[cfg(test)]
mod tests {
    use super::fmt_number;

    #[test]
    fn numbers_are_short() {
        assert_eq!(fmt_number(20.39351), "20.3935");
        assert_eq!(fmt_number(5e-8), "5.000e-8");
        assert_eq!(fmt_number(f64::NAN), "–");
        assert_eq!(fmt_number(0.0), "0");
        assert_eq!(super::seconds(0.001_000_024), "0.001");
        assert_eq!(super::seconds(4.0), "4");
    }
}
