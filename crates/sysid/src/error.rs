//! Typed errors of the identification pipeline: each says what went wrong and where.

use thiserror::Error;

/// Everything that can go wrong between reading a data file and writing a report.
#[derive(Debug, Error)]
pub enum SysidError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The path that was being read.
        path: String,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// The file has no header row, or the header is empty.
    #[error("CSV has no header row")]
    MissingHeader,
    /// The file has a header row but no data rows.
    #[error("CSV has a header row ({}) but no data rows: the file holds no samples", columns.join(", "))]
    NoDataRows {
        /// The header's column names.
        columns: Vec<String>,
    },
    /// A CSV without a `t` column, read without a sample time.
    #[error(
        "CSV has no `t` column (time in seconds) among its columns {} and no sample time was \
         given: add a `t` column, or give the sample time of the evenly spaced rows \
         (`upright sysid --dt SECONDS`)",
        columns.join(", ")
    )]
    MissingTime {
        /// The header's column names.
        columns: Vec<String>,
    },
    /// More samples than [`crate::data::MAX_SAMPLES`].
    #[error("{what}: {found} samples, more than the limit of {limit}")]
    TooManySamples {
        /// Samples found (or the first count past the limit).
        found: usize,
        /// The limit.
        limit: usize,
        /// What held them.
        what: String,
    },
    /// Resampling the timestamps would need a grid over [`crate::data::MAX_SAMPLES`] points.
    #[error(
        "resampling the timestamps ({span:.6} s from first to last, steps up to {max_step:.6} \
         s) onto a grid at dt = {dt:.3e} s would take {points:.3e} samples, more than the limit \
         of {limit}: look for a jump in the `t` column, or give a larger dt"
    )]
    GridTooLarge {
        /// Time from the first to the last sample, s.
        span: f64,
        /// The grid's step, s.
        dt: f64,
        /// The largest step between two timestamps, s.
        max_step: f64,
        /// Points the grid would have.
        points: f64,
        /// The limit.
        limit: usize,
    },
    /// The data set holds no samples.
    #[error("the data set is empty: it holds no samples")]
    EmptyData,
    /// The computation was cancelled (Ctrl-C, or the caller's cancel hook) before it finished.
    #[error("cancelled before it finished")]
    Cancelled,
    /// A row has a different number of fields than the header.
    #[error("CSV row {row}: expected {expected} fields, found {found}")]
    RaggedRow {
        /// 1-based line number in the file (the header is line 1).
        row: usize,
        /// Number of header fields.
        expected: usize,
        /// Number of fields on this row.
        found: usize,
    },
    /// A field is not a number.
    #[error("CSV row {row}, column `{column}`: `{text}` is not a number")]
    NotANumber {
        /// 1-based line number in the file.
        row: usize,
        /// Column name.
        column: String,
        /// The offending text.
        text: String,
    },
    /// A field is NaN or infinite.
    #[error("CSV row {row}, column `{column}`: value is NaN or infinite")]
    NonFinite {
        /// 1-based line number in the file.
        row: usize,
        /// Column name.
        column: String,
    },
    /// A requested column does not exist.
    #[error("no column `{name}`; available columns: {}", available.join(", "))]
    MissingColumn {
        /// The requested name.
        name: String,
        /// The columns the data set has.
        available: Vec<String>,
    },
    /// Time does not strictly increase.
    #[error("time is not strictly increasing at row {row} (t = {value}, previous {previous})")]
    NonMonotonicTime {
        /// 1-based line number in the file.
        row: usize,
        /// The time value on that row.
        value: f64,
        /// The time on the previous row.
        previous: f64,
    },
    /// Not enough samples for the requested operation.
    #[error("too few samples: {found}, need at least {needed} ({what})")]
    TooFewSamples {
        /// Samples available.
        found: usize,
        /// Samples needed.
        needed: usize,
        /// What needed them.
        what: String,
    },
    /// The sample time is unknown or not positive.
    #[error("invalid sample time {0} s: give a `t` column or a positive dt")]
    InvalidSampleTime(f64),
    /// The regression is rank deficient: the input does not excite the model.
    #[error("input is not persistently exciting: regressor `{regressor}` is (nearly) collinear with the others")]
    NotPersistentlyExciting {
        /// The name of the regressor that adds no information.
        regressor: String,
    },
    /// The model specification string could not be parsed.
    #[error("invalid model spec `{spec}`: {reason}")]
    InvalidModelSpec {
        /// The text given.
        spec: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An option has a value outside its domain.
    #[error("invalid option {name}: {reason}")]
    InvalidOption {
        /// Option name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
}
