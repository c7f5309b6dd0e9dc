//! The parameters a live client may tune: the LQR weights (when the run can re-design its
//! gain), the safety limits and the `stop` latch; each named as its config key and checked
//! against the same range as there. A safety limit can be tightened, never loosened beyond the
//! robot file's value: the file states what the hardware takes.

/// What a parameter sets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Knob {
    /// `lqr.q_diag[i]`: a state's weight, >= 0.
    Q(usize),
    /// `lqr.r_diag[i]`: a model input's weight, > 0.
    R(usize),
    /// `safety.tilt_limit`: the tilt cutoff, in (0, the file's] rad.
    Tilt(f64),
    /// `actuators.NAME.limit`: actuator `i`'s command bound, in (0, the file's].
    Limit(usize, f64),
    /// `stop`: the latch that ends the run (true only; it cannot be cleared).
    Stop,
}

/// One parameter: its name, what it sets and its value now.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Parameter {
    /// The config key it is named after.
    pub(crate) name: String,
    /// What it sets.
    pub(crate) knob: Knob,
    /// The value (`stop`: 0 or 1).
    pub(crate) value: f64,
}

/// A value a client asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Asked {
    /// A number.
    Number(f64),
    /// A boolean.
    Bool(bool),
    /// Anything else (a string, an array, no value).
    Other,
}

impl Knob {
    /// `value` if this knob takes it, else what it takes.
    pub(crate) fn check(self, name: &str, asked: Asked, latched: bool) -> Result<f64, String> {
        let number = |v: Option<f64>, ok: bool, allowed: &str| match v {
            Some(v) if ok => Ok(v),
            Some(v) => Err(format!("{name}: {v}: expected {allowed}")),
            None => Err(format!("{name}: expected {allowed}")),
        };
        let n = match asked {
            Asked::Number(v) => Some(v),
            _ => None,
        };
        let finite = n.is_some_and(f64::is_finite);
        let v = n.unwrap_or(f64::NAN);
        match self {
            Self::Q(_) => number(n, finite && v >= 0.0, "a finite number >= 0"),
            Self::R(_) => number(n, finite && v > 0.0, "a finite number > 0"),
            Self::Tilt(max) | Self::Limit(_, max) => {
                let unit = if matches!(self, Self::Tilt(_)) {
                    " (rad)"
                } else {
                    ""
                };
                let allowed =
                    format!("a finite number in (0, {max}]{unit}, at most the robot file's");
                number(n, finite && v > 0.0 && v <= max, &allowed)
            }
            Self::Stop => match asked {
                Asked::Bool(true) => Ok(1.0),
                Asked::Bool(false) if !latched => Ok(0.0),
                Asked::Bool(false) => Err(format!(
                    "{name}: the stop latch is set and cannot be cleared (start a new run)"
                )),
                _ => Err(format!("{name}: expected true (a boolean)")),
            },
        }
    }
}

/// The parameters a run offers, in a fixed order.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct ParameterTable {
    pub(crate) entries: Vec<Parameter>,
}

impl ParameterTable {
    /// The parameter named `name`.
    pub(crate) fn find(&self, name: &str) -> Option<&Parameter> {
        self.entries.iter().find(|p| p.name == name)
    }

    /// Every name, for an error about an unknown one.
    pub(crate) fn names(&self) -> String {
        let names: Vec<&str> = self.entries.iter().map(|p| p.name.as_str()).collect();
        names.join(", ")
    }

    /// The weights now (`q`, `r`), for a re-design.
    pub(crate) fn weights(&self) -> (Vec<f64>, Vec<f64>) {
        let (mut q, mut r) = (Vec::new(), Vec::new());
        for p in &self.entries {
            match p.knob {
                Knob::Q(_) => q.push(p.value),
                Knob::R(_) => r.push(p.value),
                _ => {}
            }
        }
        (q, r)
    }

    /// Sets `name` to `value` (already checked).
    pub(crate) fn set(&mut self, name: &str, value: f64) {
        if let Some(p) = self.entries.iter_mut().find(|p| p.name == name) {
            p.value = value;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_knob_takes_what_its_config_key_takes() {
        let q = Knob::Q(0).check("lqr.q_diag[0]", Asked::Number(0.0), false);
        assert_eq!(q, Ok(0.0));
        let q = Knob::Q(0).check("lqr.q_diag[0]", Asked::Number(-1.0), false);
        assert_eq!(
            q,
            Err("lqr.q_diag[0]: -1: expected a finite number >= 0".into())
        );
        let r = Knob::R(0).check("lqr.r_diag[0]", Asked::Number(0.0), false);
        assert_eq!(
            r,
            Err("lqr.r_diag[0]: 0: expected a finite number > 0".into())
        );
        let t = Knob::Tilt(0.5).check("safety.tilt_limit", Asked::Number(0.6), false);
        assert_eq!(
            t,
            Err("safety.tilt_limit: 0.6: expected a finite number in (0, 0.5] (rad), at most the robot file's".into())
        );
        let tighter = Knob::Limit(0, 2.3).check("actuators.a.limit", Asked::Number(0.5), false);
        assert_eq!(tighter, Ok(0.5));
        let s = Knob::Stop.check("stop", Asked::Number(1.0), false);
        assert_eq!(s, Err("stop: expected true (a boolean)".into()));
        assert_eq!(Knob::Stop.check("stop", Asked::Bool(true), false), Ok(1.0));
        let cleared = Knob::Stop.check("stop", Asked::Bool(false), true);
        assert!(cleared.is_err_and(|e| e.contains("cannot be cleared")));
        let nan = Knob::Limit(1, 2.0).check("actuators.a.limit", Asked::Number(f64::NAN), false);
        assert!(nan.is_err());
        let text = Knob::Limit(1, 2.0).check("actuators.a.limit", Asked::Other, false);
        assert_eq!(
            text,
            Err(
                "actuators.a.limit: expected a finite number in (0, 2], at most the robot file's"
                    .into()
            )
        );
    }
}
