//! Measured data: a CSV reader into named columns, with the sample-time checks identification
//! needs (strictly increasing time, uniform grid or an explicit resampling onto one).

use crate::error::SysidError;
use std::path::Path;

/// Relative deviation of a time step from the median beyond which sampling counts as irregular.
/// Logged timestamps carry float rounding (EMPS: ±2e-5 relative), never this much.
const IRREGULAR_TOLERANCE: f64 = 0.05;

/// Most samples a data set may hold, read or resampled: about 17 minutes at 1 kHz. Checked before
/// anything of that size is allocated, so that a jump in `t` or a tiny `dt` is an error rather
/// than a resampling grid of billions of points; identification at the limit takes about a
/// minute and a half on one core.
pub const MAX_SAMPLES: usize = 1_000_000;

/// The byte-order mark some editors put at the start of a UTF-8 file.
const BOM: char = '\u{feff}';

/// How the time axis of a data set was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// Sample time of the (possibly resampled) uniform grid, seconds.
    pub dt: f64,
    /// Whether the original timestamps were irregular and the data were resampled.
    pub resampled: bool,
    /// Smallest original time step, seconds (equal to `dt` when no `t` column was given).
    pub min_dt: f64,
    /// Largest original time step, seconds.
    pub max_dt: f64,
    /// Number of original samples before resampling.
    pub original_samples: usize,
}

/// A table of equally long numeric columns on a uniform time grid.
#[derive(Debug, Clone)]
pub struct Dataset {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    /// 1-based file line of each sample, for error messages.
    lines: Vec<usize>,
    timing: Timing,
    warnings: Vec<String>,
}

impl Dataset {
    /// Builds a data set from columns sampled every `dt` seconds.
    pub fn from_columns(
        names: Vec<String>,
        columns: Vec<Vec<f64>>,
        dt: f64,
    ) -> Result<Self, SysidError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SysidError::InvalidSampleTime(dt));
        }
        let len = columns.first().map_or(0, Vec::len);
        check_sample_count(len, "data set")?;
        if let Some((i, c)) = columns.iter().enumerate().find(|(_, c)| c.len() != len) {
            return Err(SysidError::RaggedRow {
                row: i,
                expected: len,
                found: c.len(),
            });
        }
        if names.len() != columns.len() {
            return Err(SysidError::InvalidOption {
                name: "columns".into(),
                reason: format!("{} names for {} columns", names.len(), columns.len()),
            });
        }
        Ok(Self {
            names,
            columns,
            lines: (1..=len).collect(),
            timing: Timing {
                dt,
                resampled: false,
                min_dt: dt,
                max_dt: dt,
                original_samples: len,
            },
            warnings: Vec::new(),
        })
    }

    /// Reads a CSV file (see [`Dataset::from_csv_str`]).
    pub fn from_csv_path(path: &Path, dt: Option<f64>) -> Result<Self, SysidError> {
        let text = std::fs::read_to_string(path).map_err(|source| SysidError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_csv_str(&text, dt)
    }

    /// Parses CSV text with a header row (a UTF-8 byte-order mark before it is skipped). A
    /// column named `t` is taken as time in seconds; without one, `dt` must be given and the
    /// samples are taken as evenly spaced. Empty fields are kept as NaN and reported when the
    /// column is used. At most [`MAX_SAMPLES`] data rows.
    pub fn from_csv_str(text: &str, dt: Option<f64>) -> Result<Self, SysidError> {
        let table = parse_table(text)?;
        let time_index = table.names.iter().position(|n| n == "t");
        let Some(ti) = time_index else {
            let dt = dt.ok_or_else(|| SysidError::MissingTime {
                columns: table.names.clone(),
            })?;
            let mut ds = Self::from_columns(table.names, table.columns, dt)?;
            ds.lines = table.lines;
            return Ok(ds);
        };
        let mut names = table.names;
        let mut columns = table.columns;
        let time = columns.remove(ti);
        names.remove(ti);
        Self::with_time(names, &time, columns, table.lines, dt)
    }

    /// Builds a data set from columns sampled at the instants `time` (seconds, strictly
    /// increasing). Irregular instants are resampled onto a uniform grid at `dt` (default: the
    /// median step) and reported, as for a CSV `t` column; rows in errors count from 1.
    pub fn from_timed_columns(
        names: Vec<String>,
        time: &[f64],
        columns: Vec<Vec<f64>>,
        dt: Option<f64>,
    ) -> Result<Self, SysidError> {
        if let Some((i, c)) = columns
            .iter()
            .enumerate()
            .find(|(_, c)| c.len() != time.len())
        {
            return Err(SysidError::RaggedRow {
                row: i,
                expected: time.len(),
                found: c.len(),
            });
        }
        if names.len() != columns.len() {
            return Err(SysidError::InvalidOption {
                name: "columns".into(),
                reason: format!("{} names for {} columns", names.len(), columns.len()),
            });
        }
        check_sample_count(time.len(), "data set")?;
        Self::with_time(names, time, columns, (1..=time.len()).collect(), dt)
    }

    /// The shared tail of the timed constructors: checks the time axis, resamples if irregular.
    fn with_time(
        names: Vec<String>,
        time: &[f64],
        columns: Vec<Vec<f64>>,
        lines: Vec<usize>,
        dt: Option<f64>,
    ) -> Result<Self, SysidError> {
        if let Some(dt) = dt.filter(|d| !(d.is_finite() && *d > 0.0)) {
            return Err(SysidError::InvalidSampleTime(dt));
        }
        check_time(time, &lines)?;
        let steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
        let median_dt = median(&steps).ok_or_else(|| too_few(time.len(), 2, "a time axis"))?;
        let min_dt = steps.iter().copied().fold(f64::INFINITY, f64::min);
        let max_dt = steps.iter().copied().fold(0.0, f64::max);
        let irregular = steps
            .iter()
            .any(|s| (s - median_dt).abs() > IRREGULAR_TOLERANCE * median_dt);
        let uniform_dt = dt.unwrap_or(median_dt);
        // A dt other than the data's own step asks for a grid too (the data were labelled with
        // it and left as they were before).
        let regrid = (uniform_dt - median_dt).abs() > IRREGULAR_TOLERANCE * median_dt;
        let mut warnings = Vec::new();
        let (columns, lines) = if irregular || regrid {
            check_grid(time, uniform_dt, max_dt)?;
            warnings.push(if irregular {
                format!(
                    "irregular timestamps (dt from {min_dt:.6} to {max_dt:.6} s): resampled by \
                     linear interpolation onto a uniform grid at {uniform_dt:.6} s"
                )
            } else {
                format!(
                    "timestamps every {median_dt:.6} s: resampled by linear interpolation onto \
                     the grid at dt = {uniform_dt:.6} s that was asked for"
                )
            });
            resample(time, &columns, &lines, uniform_dt)
        } else {
            (columns, lines)
        };
        Ok(Self {
            names,
            columns,
            lines,
            timing: Timing {
                dt: uniform_dt,
                resampled: irregular || regrid,
                min_dt,
                max_dt,
                original_samples: time.len(),
            },
            warnings,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.lines.len()
    }

    /// Whether the data set has no samples.
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// Sample time, seconds.
    pub fn dt(&self) -> f64 {
        self.timing.dt
    }

    /// How the time axis was obtained.
    pub fn timing(&self) -> &Timing {
        &self.timing
    }

    /// Data-quality warnings raised while reading (e.g. resampling).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Column names (without the time column).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The named column, checked to be finite everywhere.
    pub fn column(&self, name: &str) -> Result<&[f64], SysidError> {
        let index =
            self.names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| SysidError::MissingColumn {
                    name: name.to_string(),
                    available: self.names.clone(),
                })?;
        let column = self.columns.get(index).map_or(&[][..], Vec::as_slice);
        if let Some(i) = column.iter().position(|v| !v.is_finite()) {
            return Err(SysidError::NonFinite {
                row: self.lines.get(i).copied().unwrap_or(i + 1),
                column: name.to_string(),
            });
        }
        Ok(column)
    }
}

/// Header names, columns and the file line of each row.
struct Table {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    lines: Vec<usize>,
}

fn parse_table(text: &str) -> Result<Table, SysidError> {
    let text = text.strip_prefix(BOM).unwrap_or(text);
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty());
    let (_, header) = rows.next().ok_or(SysidError::MissingHeader)?;
    let mut names: Vec<String> = header.split(',').map(unquote).collect();
    // A trailing comma leaves an unnamed last field; it carries no column.
    let trailing = names.last().is_some_and(String::is_empty);
    if trailing {
        names.pop();
    }
    if names.is_empty() || names.iter().any(String::is_empty) {
        return Err(SysidError::MissingHeader);
    }
    let mut columns = vec![Vec::new(); names.len()];
    let mut lines = Vec::new();
    for (line, row) in rows {
        let mut fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if trailing && fields.len() == names.len() + 1 {
            fields.pop();
        }
        if lines.len() == MAX_SAMPLES {
            return Err(SysidError::TooManySamples {
                found: MAX_SAMPLES + 1,
                limit: MAX_SAMPLES,
                what: format!("CSV rows (line {line} is one too many)"),
            });
        }
        if fields.len() != names.len() {
            return Err(SysidError::RaggedRow {
                row: line,
                expected: names.len(),
                found: fields.len(),
            });
        }
        for ((field, column), name) in fields.iter().zip(columns.iter_mut()).zip(&names) {
            column.push(parse_field(field, line, name)?);
        }
        lines.push(line);
    }
    if lines.is_empty() {
        return Err(SysidError::NoDataRows {
            columns: names.clone(),
        });
    }
    Ok(Table {
        names,
        columns,
        lines,
    })
}

fn unquote(s: &str) -> String {
    s.trim().trim_matches('"').trim().to_string()
}

/// Empty fields and NaN become NaN (reported when the column is used); text is an error now.
fn parse_field(field: &str, line: usize, name: &str) -> Result<f64, SysidError> {
    let field = field.trim_matches('"');
    if field.is_empty() {
        return Ok(f64::NAN);
    }
    field.parse::<f64>().map_err(|_| SysidError::NotANumber {
        row: line,
        column: name.to_string(),
        text: field.to_string(),
    })
}

/// Checks that `time` is finite and strictly increasing; rows in errors count from 1.
pub fn check_time_axis(time: &[f64]) -> Result<(), SysidError> {
    let lines: Vec<usize> = (1..=time.len()).collect();
    check_time(time, &lines)
}

fn check_time(time: &[f64], lines: &[usize]) -> Result<(), SysidError> {
    if time.len() < 2 {
        return Err(too_few(time.len(), 2, "a time axis"));
    }
    let line = |i: usize| lines.get(i).copied().unwrap_or(i + 1);
    if let Some(i) = time.iter().position(|v| !v.is_finite()) {
        return Err(SysidError::NonFinite {
            row: line(i),
            column: "t".into(),
        });
    }
    for (i, w) in time.windows(2).enumerate() {
        if w[1] <= w[0] {
            return Err(SysidError::NonMonotonicTime {
                row: line(i + 1),
                value: w[1],
                previous: w[0],
            });
        }
    }
    Ok(())
}

/// [`SysidError::TooManySamples`] when `count` is over [`MAX_SAMPLES`].
fn check_sample_count(count: usize, what: &str) -> Result<(), SysidError> {
    if count > MAX_SAMPLES {
        return Err(SysidError::TooManySamples {
            found: count,
            limit: MAX_SAMPLES,
            what: what.to_string(),
        });
    }
    Ok(())
}

/// Number of points of the uniform grid at `dt` over the span of `time` (see [`resample`]), as a
/// float so that a grid of 10¹⁸ points is counted, not allocated.
fn grid_points(time: &[f64], dt: f64) -> f64 {
    // A span that is a whole number of steps in decimal (0.3 / 0.1) is not quite one in binary:
    // round within a part per million of a step so that the last sample is not lost.
    match (time.first(), time.last()) {
        (Some(t0), Some(t_end)) => ((t_end - t0) / dt + 1e-6).floor() + 1.0,
        _ => 0.0,
    }
}

/// Refuses a resampling grid of more than [`MAX_SAMPLES`] points before it is allocated.
fn check_grid(time: &[f64], dt: f64, max_step: f64) -> Result<(), SysidError> {
    let points = grid_points(time, dt);
    if points <= MAX_SAMPLES as f64 {
        return Ok(());
    }
    Err(SysidError::GridTooLarge {
        span: time.last().copied().unwrap_or(0.0) - time.first().copied().unwrap_or(0.0),
        dt,
        max_step,
        points,
        limit: MAX_SAMPLES,
    })
}

/// For each instant of `at`, the index j of the sample at or before it in `time` (strictly
/// increasing) and the weight of sample j + 1; instants outside the span take the end value.
fn brackets(time: &[f64], at: &[f64]) -> Vec<(usize, f64)> {
    let mut j = 0;
    at.iter()
        .map(|&t| {
            while j + 2 < time.len() && time[j + 1] <= t {
                j += 1;
            }
            let (ta, tb) = (time[j], time[(j + 1).min(time.len() - 1)]);
            let w = if tb > ta {
                ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (j, w)
        })
        .collect()
}

fn apply_brackets(values: &[f64], brackets: &[(usize, f64)]) -> Vec<f64> {
    brackets
        .iter()
        .map(|&(j, w)| {
            let (a, b) = (values[j], values[(j + 1).min(values.len() - 1)]);
            a + w * (b - a)
        })
        .collect()
}

/// Linear interpolation of `values`, sampled at the strictly increasing instants `time`, at the
/// ascending instants `at` (held at the end values outside the span). Empty when `time` is
/// empty or the lengths differ.
pub fn interpolate(time: &[f64], values: &[f64], at: &[f64]) -> Vec<f64> {
    if time.is_empty() || time.len() != values.len() {
        return Vec::new();
    }
    apply_brackets(values, &brackets(time, at))
}

/// Linear interpolation of every column onto `t0 + k dt`, within the original time span.
fn resample(
    time: &[f64],
    columns: &[Vec<f64>],
    lines: &[usize],
    dt: f64,
) -> (Vec<Vec<f64>>, Vec<usize>) {
    let (Some(&t0), Some(&t_end)) = (time.first(), time.last()) else {
        return (columns.to_vec(), lines.to_vec());
    };
    // Inside the span: the grid stops at its last point, at most t_end.
    let count = grid_points(time, dt) as usize;
    let grid: Vec<f64> = (0..count)
        .map(|k| (t0 + k as f64 * dt).min(t_end))
        .collect();
    let at = brackets(time, &grid);
    let out = columns.iter().map(|c| apply_brackets(c, &at)).collect();
    let out_lines = at
        .iter()
        .map(|&(j, _)| lines.get(j).copied().unwrap_or(j + 1))
        .collect();
    (out, out_lines)
}

/// Median of a slice (NaN-free input assumed), `None` when empty.
pub(crate) fn median(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    // Selection, not a sort: linear time, as the residual tests take medians of a million
    // samples several times per candidate.
    let mut v = values.to_vec();
    let mid = v.len() / 2;
    let (below, upper, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    let upper = *upper;
    Some(if values.len() % 2 == 0 {
        let lower = below.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    } else {
        upper
    })
}

pub(crate) fn too_few(found: usize, needed: usize, what: &str) -> SysidError {
    SysidError::TooFewSamples {
        found,
        needed,
        what: what.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_columns_and_time() {
        let ds = Dataset::from_csv_str("t,u,y\n0,1,2\n0.5,3,4\n1.0,5,6\n", None).unwrap();
        assert_eq!(ds.len(), 3);
        assert!((ds.dt() - 0.5).abs() < 1e-12);
        assert_eq!(ds.column("y").unwrap(), &[2.0, 4.0, 6.0]);
        assert!(!ds.timing().resampled);
    }

    #[test]
    fn missing_column_lists_available() {
        let ds = Dataset::from_csv_str("u,y\n1,2\n3,4\n", Some(0.1)).unwrap();
        let err = ds.column("x").unwrap_err().to_string();
        assert!(err.contains("`x`") && err.contains("u, y"), "{err}");
    }

    #[test]
    fn nan_reports_its_line() {
        let ds = Dataset::from_csv_str("u,y\n1,2\n3,nan\n4,5\n", Some(0.1)).unwrap();
        match ds.column("y") {
            Err(SysidError::NonFinite { row, column }) => {
                assert_eq!((row, column.as_str()), (3, "y"))
            }
            other => panic!("expected NonFinite, got {other:?}"),
        }
    }

    #[test]
    fn non_monotonic_time_reports_its_line() {
        let err = Dataset::from_csv_str("t,u\n0,1\n1,2\n0.5,3\n", None).unwrap_err();
        assert!(
            matches!(err, SysidError::NonMonotonicTime { row: 4, .. }),
            "{err:?}"
        );
    }

    #[test]
    fn text_and_ragged_rows_are_errors() {
        assert!(matches!(
            Dataset::from_csv_str("u,y\n1,abc\n", Some(1.0)),
            Err(SysidError::NotANumber { row: 2, .. })
        ));
        assert!(matches!(
            Dataset::from_csv_str("u,y\n1,2,3\n", Some(1.0)),
            Err(SysidError::RaggedRow { row: 2, .. })
        ));
        assert!(matches!(
            Dataset::from_csv_str("", Some(1.0)),
            Err(SysidError::MissingHeader)
        ));
        assert!(matches!(
            Dataset::from_csv_str("u,y\n1,2\n", None),
            Err(SysidError::MissingTime { .. })
        ));
    }

    #[test]
    fn irregular_time_is_resampled_and_reported() {
        // y = 2 t sampled at uneven instants: interpolation onto the median step is exact.
        let csv = "t,y\n0,0\n0.1,0.2\n0.25,0.5\n0.3,0.6\n0.4,0.8\n0.5,1.0\n";
        let ds = Dataset::from_csv_str(csv, None).unwrap();
        assert!(ds.timing().resampled);
        assert!((ds.dt() - 0.1).abs() < 1e-12);
        assert_eq!(ds.len(), 6);
        let y = ds.column("y").unwrap();
        for (k, v) in y.iter().enumerate() {
            assert!((v - 0.2 * k as f64).abs() < 1e-12, "{k}: {v}");
        }
        assert!(ds.warnings()[0].contains("resampled"));
    }

    #[test]
    fn timed_columns_are_checked_and_interpolated() {
        let ds = Dataset::from_timed_columns(
            vec!["y".into()],
            &[0.0, 0.1, 0.25, 0.3],
            vec![vec![0.0, 1.0, 2.5, 3.0]],
            None,
        )
        .unwrap();
        assert!(ds.timing().resampled);
        assert_eq!(ds.len(), 4);
        assert!((ds.column("y").unwrap()[2] - 2.0).abs() < 1e-12);
        assert!(matches!(
            Dataset::from_timed_columns(
                vec!["y".into()],
                &[0.0, 1.0, 1.0],
                vec![vec![1.0; 3]],
                None
            ),
            Err(SysidError::NonMonotonicTime { row: 3, .. })
        ));
        assert!(matches!(
            Dataset::from_timed_columns(vec!["y".into()], &[0.0, 1.0], vec![vec![1.0; 3]], None),
            Err(SysidError::RaggedRow { .. })
        ));
        let v = interpolate(&[0.0, 1.0, 2.0], &[0.0, 10.0, 30.0], &[-1.0, 0.5, 1.5, 3.0]);
        assert_eq!(v, vec![0.0, 5.0, 20.0, 30.0]);
    }

    #[test]
    fn quoted_header_and_trailing_comma() {
        let ds = Dataset::from_csv_str("\"a\",\"b\",\n1,2,\n3,,\n", Some(4.0)).unwrap();
        assert_eq!(ds.column("a").unwrap(), &[1.0, 3.0]);
        assert!(ds.column("b").is_err());
    }
}
