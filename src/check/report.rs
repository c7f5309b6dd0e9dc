//! The check's report: every finding, then the verdict.

use super::finding::{Finding, Severity};
use super::modes::ModelSummary;

/// What `upright check` found about one robot.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckReport {
    /// The robot's name.
    pub name: String,
    /// The loop rate checked (Hz).
    pub rate_hz: f64,
    /// The model's figures.
    pub summary: ModelSummary,
    /// Every finding, in the order checked.
    pub findings: Vec<Finding>,
}

impl CheckReport {
    /// Whether the robot can run as configured (no finding is a failure).
    pub fn can_run(&self) -> bool {
        self.findings.iter().all(|f| f.severity != Severity::Fail)
    }

    /// The findings that fail the robot.
    pub fn failures(&self) -> impl Iterator<Item = &Finding> {
        self.findings
            .iter()
            .filter(|f| f.severity == Severity::Fail)
    }
}

impl std::fmt::Display for CheckReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "upright check: {} at {} Hz", self.name, self.rate_hz)?;
        for finding in &self.findings {
            writeln!(
                f,
                "  {:<8} {:<18} {}",
                finding.severity.label(),
                finding.topic,
                finding.text
            )?;
            if !finding.fix.is_empty() {
                writeln!(f, "  {:<8} {:<18} fix: {}", "", "", finding.fix)?;
            }
        }
        let warnings = self
            .findings
            .iter()
            .filter(|x| x.severity == Severity::Warning)
            .count();
        let failures = self.failures().count();
        if failures == 0 {
            write!(f, "verdict: can run ({warnings} warning(s))")
        } else {
            write!(
                f,
                "verdict: cannot run as configured ({failures} failure(s), {warnings} warning(s))"
            )
        }
    }
}
