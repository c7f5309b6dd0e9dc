//! One line of the check's verdict.

/// How much a finding matters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// Checked and fine.
    Ok,
    /// The robot can run, but the team should know.
    Warning,
    /// The robot cannot run as configured.
    Fail,
}

impl Severity {
    /// `ok`, `warning`, `FAIL`.
    pub fn label(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Warning => "warning",
            Self::Fail => "FAIL",
        }
    }
}

/// What one check found, and what to change when it is not fine.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// How much it matters.
    pub severity: Severity,
    /// What was checked (`controllability`, `bus`, `actuator pwm_left`).
    pub topic: String,
    /// What was found, with figures.
    pub text: String,
    /// What to change (empty when nothing needs to).
    pub fix: String,
}

impl Finding {
    /// A finding without a fix.
    pub fn new(severity: Severity, topic: impl Into<String>, text: impl Into<String>) -> Self {
        Self {
            severity,
            topic: topic.into(),
            text: text.into(),
            fix: String::new(),
        }
    }

    /// The same finding with what to change.
    pub fn with_fix(mut self, fix: impl Into<String>) -> Self {
        self.fix = fix.into();
        self
    }
}
