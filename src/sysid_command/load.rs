//! The data files `upright sysid` reads: CSV (through the sysid crate's reader) or an upright
//! MCAP log (through `upright-log`, which aligns the `channel.field` columns), told apart by
//! extension or magic bytes. What a log lacks is printed as warnings before it is used.

use crate::log::reader::{read_log, LogReadError};
use crate::log::{channel_list, log_dataset, DatasetError};
use std::path::{Path, PathBuf};
use upright_sysid::{Dataset, SysidError};

/// Why a data file could not be turned into a data set.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be opened or read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The CSV reader or the data checks refused the data (the message names row and column).
    #[error("{path}: {source}")]
    Data {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        source: SysidError,
    },
    /// The log could not be read at all.
    #[error(transparent)]
    Log(#[from] LogReadError),
    /// A log has no default columns.
    #[error(
        "{path}: an MCAP log needs --input and --output naming fields as channel.field; \
         it has {channels}"
    )]
    LogNeedsColumns {
        /// The log file.
        path: PathBuf,
        /// Its channels and their fields.
        channels: String,
    },
    /// A `channel.field` column of a log is missing or unusable.
    #[error("{path}: column `{column}`: {reason}")]
    Column {
        /// The log file.
        path: PathBuf,
        /// The column as given.
        column: String,
        /// What is wrong with it.
        reason: String,
    },
}

impl From<DatasetError> for LoadError {
    fn from(e: DatasetError) -> Self {
        match e {
            DatasetError::Data { path, source } => Self::Data { path, source },
            DatasetError::NoColumns { path, channels } => Self::LogNeedsColumns { path, channels },
            DatasetError::Column {
                path,
                column,
                reason,
            } => Self::Column {
                path,
                column,
                reason,
            },
        }
    }
}

/// Whether `path` is an MCAP log: by its `.mcap` extension, else by its magic bytes.
pub fn is_mcap(path: &Path) -> Result<bool, LoadError> {
    crate::log::is_mcap(path).map_err(|source| LoadError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads `path` (CSV or MCAP log) and checks that each of `columns` exists and is finite.
/// `dt` is the sample time for a CSV without `t`, else the resampling grid of irregular time.
pub fn load_dataset(path: &Path, columns: &[&str], dt: Option<f64>) -> Result<Dataset, LoadError> {
    let data_err = |source| LoadError::Data {
        path: path.to_path_buf(),
        source,
    };
    let data = if is_mcap(path)? {
        let log = read_log(path)?;
        if let Some(t) = &log.truncated {
            eprintln!(
                "upright sysid: warning: {}: log cut short {t}; using the messages before it",
                path.display()
            );
        }
        for warning in crate::log::warnings(&log) {
            eprintln!("upright sysid: warning: {}: {warning}", path.display());
        }
        log_dataset(path, &log, columns, dt)?
    } else {
        let text = std::fs::read_to_string(path).map_err(|source| LoadError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Dataset::from_csv_str(&text, dt).map_err(data_err)?
    };
    for column in columns {
        data.column(column).map_err(data_err)?;
    }
    Ok(data)
}

/// The channels of a log and their fields, for messages that list what there is.
pub fn describe_channels(path: &Path) -> Result<String, LoadError> {
    Ok(channel_list(&read_log(path)?))
}
