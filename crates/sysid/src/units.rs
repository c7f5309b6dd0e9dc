//! Units of the report's plot axes: the signals' units come from the caller (a `unit` argument)
//! or from their column names (`"velocity (rad/s)"`, `"current [A]"`); a signal of unknown unit
//! says so ("units of `y`") rather than leaving the axis bare.

/// One signal of the data set as a plot axis names it: its column and its unit, if known.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Signal {
    /// The column name, without a unit suffix.
    pub name: String,
    /// The unit (`"rad/s"`), when the caller or the column name gives it.
    pub unit: Option<String>,
}

impl Signal {
    /// A signal from its column name, reading a trailing `(unit)` or `[unit]` as its unit.
    pub fn from_column(column: &str) -> Self {
        match split_unit(column) {
            Some((name, unit)) => Self {
                name: name.to_string(),
                unit: Some(unit.to_string()),
            },
            None => Self {
                name: column.to_string(),
                unit: None,
            },
        }
    }

    /// The unit as an axis prints it: the known one, or "units of `name`".
    pub fn unit_text(&self) -> String {
        match &self.unit {
            Some(u) => u.clone(),
            None => format!("units of {}", self.name),
        }
    }

    /// The unit of the signal's time derivative (`rad/s` from `rad`).
    pub fn rate_unit_text(&self) -> String {
        match &self.unit {
            Some(u) if u.contains(['/', ' ', '·', '*']) => format!("({u})/s"),
            Some(u) => format!("{u}/s"),
            None => format!("units of {}/s", self.name),
        }
    }
}

/// Splits `"name (unit)"` or `"name [unit]"` into its name and a non-empty unit.
fn split_unit(column: &str) -> Option<(&str, &str)> {
    let trimmed = column.trim_end();
    let open = match trimmed.chars().last()? {
        ')' => '(',
        ']' => '[',
        _ => return None,
    };
    let start = trimmed.rfind(open)?;
    let name = trimmed[..start].trim_end();
    let unit = trimmed[start + 1..trimmed.len() - 1].trim();
    (!name.is_empty() && !unit.is_empty()).then_some((name, unit))
}

/// An axis label: what is plotted and its unit in parentheses.
pub(crate) fn label(quantity: &str, unit: &str) -> String {
    format!("{quantity} ({unit})")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_come_from_parentheses_or_brackets() {
        let v = Signal::from_column("wheel velocity (rad/s)");
        assert_eq!(
            (v.name.as_str(), v.unit.as_deref()),
            ("wheel velocity", Some("rad/s"))
        );
        let i = Signal::from_column("current [A]");
        assert_eq!((i.name.as_str(), i.unit.as_deref()), ("current", Some("A")));
        assert_eq!(i.rate_unit_text(), "A/s");
        assert_eq!(v.rate_unit_text(), "(rad/s)/s");
    }

    #[test]
    fn a_column_without_a_unit_says_so() {
        for column in ["sensors.wheel", "u", "()", "x ()", "(rad)"] {
            let s = Signal::from_column(column);
            assert_eq!(s.unit, None, "{column}");
            assert_eq!(s.unit_text(), format!("units of {column}"));
        }
    }
}
