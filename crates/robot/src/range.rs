//! The allowed interval of a numeric config value, and how an error states it.

/// An interval of finite numbers; NaN and infinities are never inside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Interval {
    /// Lower bound (`None`: none beyond finiteness).
    pub lo: Option<f64>,
    /// Whether the lower bound itself is allowed.
    pub lo_closed: bool,
    /// Upper bound (`None`: none beyond finiteness).
    pub hi: Option<f64>,
    /// Unit shown after the interval (`""`: none).
    pub unit: &'static str,
}

impl Interval {
    /// Any finite number.
    pub const FINITE: Self = Self {
        lo: None,
        lo_closed: true,
        hi: None,
        unit: "",
    };
    /// A finite number > 0.
    pub const POSITIVE: Self = Self {
        lo: Some(0.0),
        lo_closed: false,
        ..Self::FINITE
    };
    /// A finite number >= 0.
    pub const NON_NEGATIVE: Self = Self {
        lo: Some(0.0),
        lo_closed: true,
        ..Self::FINITE
    };

    /// `(0, hi]` in `unit`.
    pub const fn positive_up_to(hi: f64, unit: &'static str) -> Self {
        Self {
            hi: Some(hi),
            unit,
            ..Self::POSITIVE
        }
    }

    /// `[-bound, bound]` in `unit`.
    pub const fn symmetric(bound: f64, unit: &'static str) -> Self {
        Self {
            lo: Some(-bound),
            lo_closed: true,
            hi: Some(bound),
            unit,
        }
    }

    /// Whether `v` is finite and inside.
    pub fn contains(&self, v: f64) -> bool {
        let above = match self.lo {
            Some(lo) if self.lo_closed => v >= lo,
            Some(lo) => v > lo,
            None => true,
        };
        v.is_finite() && above && self.hi.is_none_or(|hi| v <= hi)
    }
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.lo, self.hi) {
            (None, None) => write!(f, "a finite number")?,
            (Some(lo), None) => {
                let op = if self.lo_closed { ">=" } else { ">" };
                write!(f, "a finite number {op} {lo}")?;
            }
            (lo, Some(hi)) => {
                let open = if self.lo_closed { '[' } else { '(' };
                let lo = lo.map_or("-inf".to_string(), |l| l.to_string());
                write!(f, "a finite number in {open}{lo}, {hi}]")?;
            }
        }
        if self.unit.is_empty() {
            Ok(())
        } else {
            write!(f, " ({})", self.unit)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Interval;

    #[test]
    fn nan_and_infinities_are_never_inside() {
        for range in [
            Interval::FINITE,
            Interval::POSITIVE,
            Interval::symmetric(1.0, ""),
        ] {
            assert!(!range.contains(f64::NAN));
            assert!(!range.contains(f64::INFINITY));
            assert!(!range.contains(f64::NEG_INFINITY));
        }
    }

    #[test]
    fn bounds_are_open_or_closed_as_stated() {
        assert!(!Interval::POSITIVE.contains(0.0));
        assert!(Interval::NON_NEGATIVE.contains(0.0));
        let rate = Interval::positive_up_to(100_000.0, "Hz");
        assert!(rate.contains(100_000.0) && !rate.contains(100_000.1));
        assert_eq!(rate.to_string(), "a finite number in (0, 100000] (Hz)");
        assert_eq!(Interval::POSITIVE.to_string(), "a finite number > 0");
        assert_eq!(
            Interval::symmetric(1.5, "rad").to_string(),
            "a finite number in [-1.5, 1.5] (rad)"
        );
    }
}
