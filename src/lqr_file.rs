//! The TOML form of an LQR problem: keys `A`, `B`, `Q`, `R` (arrays of rows) and optional
//! `rate_hz` (present: discretize by exact ZOH at that rate and solve the DARE; absent: CARE).
//! A robot config may carry the same keys in an `[lqr]` table of its own.
//!
//! Every error names the file, the key and, where the parser knows it, the line.

use crate::toml_span::line_of;
use nalgebra::DMatrix;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;
use upright_core::{MAX_INPUTS, MAX_STATES};

/// An LQR problem read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct LqrProblem {
    /// State matrix (continuous).
    pub a: DMatrix<f64>,
    /// Input matrix (continuous).
    pub b: DMatrix<f64>,
    /// State weight.
    pub q: DMatrix<f64>,
    /// Input weight.
    pub r: DMatrix<f64>,
    /// Sample rate for a discrete design, if given.
    pub rate_hz: Option<f64>,
}

/// What is wrong with an LQR file.
#[derive(Debug, thiserror::Error)]
pub enum LqrFileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Not valid TOML, a missing key, an unknown key, or a value of the wrong type.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A matrix has an impossible shape.
    #[error("{path}:{line}: key `{key}`: {message}")]
    Shape {
        /// The file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// Line where the value starts.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// `rate_hz` is not a positive finite number.
    #[error("{path}:{line}: key `rate_hz`: {value} is not a positive sample rate")]
    BadRate {
        /// The file.
        path: PathBuf,
        /// Line of the value.
        line: usize,
        /// The value.
        value: f64,
    },
}

type Rows = Spanned<Vec<Vec<f64>>>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProblem {
    #[serde(rename = "A")]
    a: Rows,
    #[serde(rename = "B")]
    b: Rows,
    #[serde(rename = "Q")]
    q: Rows,
    #[serde(rename = "R")]
    r: Rows,
    rate_hz: Option<Spanned<f64>>,
}

/// A robot config that embeds the problem in an `[lqr]` table (its other keys are not ours).
#[derive(Deserialize)]
struct Embedded {
    lqr: RawProblem,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGain {
    #[serde(rename = "K")]
    k: Rows,
}

/// Reads an LQR problem from `path`.
pub fn read_problem(path: &Path) -> Result<LqrProblem, LqrFileError> {
    let text = read(path)?;
    let raw: RawProblem = match toml::from_str(&text) {
        Ok(raw) => raw,
        Err(direct) => match toml::from_str::<toml::Table>(&text) {
            Ok(table) if table.contains_key("lqr") && !table.contains_key("A") => {
                toml::from_str::<Embedded>(&text)
                    .map(|e| e.lqr)
                    .map_err(|e| parse_error(path, &e))?
            }
            _ => return Err(parse_error(path, &direct)),
        },
    };
    let a = matrix(path, &text, "A", &raw.a)?;
    let n = a.nrows();
    expect_dims(path, &text, "A", &raw.a, &a, Some(n), Some(n))?;
    expect_at_most(path, &text, "A", &raw.a, n, MAX_STATES, "states")?;
    let b = matrix(path, &text, "B", &raw.b)?;
    expect_dims(path, &text, "B", &raw.b, &b, Some(n), None)?;
    let m = b.ncols();
    expect_at_most(path, &text, "B", &raw.b, m, MAX_INPUTS, "inputs (columns)")?;
    let q = matrix(path, &text, "Q", &raw.q)?;
    expect_dims(path, &text, "Q", &raw.q, &q, Some(n), Some(n))?;
    let r = matrix(path, &text, "R", &raw.r)?;
    expect_dims(path, &text, "R", &raw.r, &r, Some(m), Some(m))?;
    let rate_hz = match raw.rate_hz {
        Some(rate) if !(*rate.get_ref() > 0.0 && rate.get_ref().is_finite()) => {
            return Err(LqrFileError::BadRate {
                path: path.to_path_buf(),
                line: line_of(&text, rate.span().start),
                value: *rate.get_ref(),
            })
        }
        Some(rate) => Some(*rate.get_ref()),
        None => None,
    };
    Ok(LqrProblem {
        a,
        b,
        q,
        r,
        rate_hz,
    })
}

/// Reads a gain `K` (key `K`, `m × n`) from `path` and checks it fits the problem.
pub fn read_gain(path: &Path, problem: &LqrProblem) -> Result<DMatrix<f64>, LqrFileError> {
    let text = read(path)?;
    let raw: RawGain = toml::from_str(&text).map_err(|e| parse_error(path, &e))?;
    let k = matrix(path, &text, "K", &raw.k)?;
    expect_dims(
        path,
        &text,
        "K",
        &raw.k,
        &k,
        Some(problem.b.ncols()),
        Some(problem.a.nrows()),
    )?;
    Ok(k)
}

fn read(path: &Path) -> Result<String, LqrFileError> {
    std::fs::read_to_string(path).map_err(|source| LqrFileError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn parse_error(path: &Path, e: &toml::de::Error) -> LqrFileError {
    LqrFileError::Parse {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().to_string(),
    }
}

fn shape_error(
    path: &Path,
    text: &str,
    key: &'static str,
    rows: &Rows,
    message: String,
) -> LqrFileError {
    LqrFileError::Shape {
        path: path.to_path_buf(),
        key,
        line: line_of(text, rows.span().start),
        message,
    }
}

/// Rows to a matrix; every row must have the same length and hold finite numbers.
fn matrix(
    path: &Path,
    text: &str,
    key: &'static str,
    rows: &Rows,
) -> Result<DMatrix<f64>, LqrFileError> {
    let data = rows.get_ref();
    let cols = data.first().map_or(0, Vec::len);
    if data.is_empty() || cols == 0 {
        return Err(shape_error(path, text, key, rows, "is empty".into()));
    }
    for (i, row) in data.iter().enumerate() {
        if row.len() != cols {
            return Err(shape_error(
                path,
                text,
                key,
                rows,
                format!("row {} has {} entries, row 1 has {cols}", i + 1, row.len()),
            ));
        }
        if let Some(j) = row.iter().position(|v| !v.is_finite()) {
            return Err(shape_error(
                path,
                text,
                key,
                rows,
                format!("entry ({}, {}) is not a finite number", i + 1, j + 1),
            ));
        }
    }
    Ok(DMatrix::from_fn(data.len(), cols, |r, c| data[r][c]))
}

/// The Riccati solvers' size limit, checked with the key's line before any work.
fn expect_at_most(
    path: &Path,
    text: &str,
    key: &'static str,
    rows: &Rows,
    size: usize,
    limit: usize,
    what: &str,
) -> Result<(), LqrFileError> {
    if size <= limit {
        return Ok(());
    }
    Err(shape_error(
        path,
        text,
        key,
        rows,
        format!("{size} {what}: the Riccati solvers take at most {limit}"),
    ))
}

fn expect_dims(
    path: &Path,
    text: &str,
    key: &'static str,
    rows: &Rows,
    m: &DMatrix<f64>,
    want_rows: Option<usize>,
    want_cols: Option<usize>,
) -> Result<(), LqrFileError> {
    let rows_ok = want_rows.is_none_or(|r| r == m.nrows());
    let cols_ok = want_cols.is_none_or(|c| c == m.ncols());
    if rows_ok && cols_ok {
        return Ok(());
    }
    let show = |d: Option<usize>| d.map_or("any".to_string(), |v| v.to_string());
    Err(shape_error(
        path,
        text,
        key,
        rows,
        format!(
            "is {}x{}, expected {}x{}",
            m.nrows(),
            m.ncols(),
            show(want_rows),
            show(want_cols)
        ),
    ))
}
