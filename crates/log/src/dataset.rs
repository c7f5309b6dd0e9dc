//! Logs as identification data: each `channel.field` column comes with the `t` of its channel,
//! and columns of different channels are interpolated onto the first column's instants where
//! the channels overlap. `upright sysid` and the Python wheel both read logs through this.

use crate::file_end::MAGIC;
use crate::reader::{ChannelData, LogContents};
use std::io::Read;
use std::path::{Path, PathBuf};
use upright_sysid::data::{check_time_axis, interpolate};
use upright_sysid::{Dataset, SysidError};

/// Why a log's columns could not be turned into a data set.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The data checks refused the columns (the message names row and column).
    #[error("{path}: {source}")]
    Data {
        /// The log file.
        path: PathBuf,
        /// What is wrong, and where.
        source: SysidError,
    },
    /// No column was asked for.
    #[error("{path}: no columns asked of the log; it has {channels}")]
    NoColumns {
        /// The log file.
        path: PathBuf,
        /// Its channels and their fields ([`channel_list`]).
        channels: String,
    },
    /// A `channel.field` column of the log is missing or unusable.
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

/// Whether `path` is an MCAP file: by its `.mcap` extension, else by its magic bytes.
pub fn is_mcap(path: &Path) -> std::io::Result<bool> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
    {
        return Ok(true);
    }
    let mut head = Vec::with_capacity(MAGIC.len());
    std::fs::File::open(path)?
        .take(MAGIC.len() as u64)
        .read_to_end(&mut head)?;
    Ok(head == MAGIC)
}

/// The channels of a log and their fields, e.g. `channels command (t, applied_left); sensors
/// (t, pitch)`, for messages that say what there is.
pub fn channel_list(log: &LogContents) -> String {
    let list: Vec<String> = log
        .channels
        .iter()
        .map(|(topic, ch)| {
            format!(
                "{} ({})",
                topic.trim_start_matches('/'),
                ch.fields.join(", ")
            )
        })
        .collect();
    if list.is_empty() {
        "no channels".into()
    } else {
        format!("channels {}", list.join("; "))
    }
}

/// One requested log column with its channel's time axis.
struct TimedColumn {
    name: String,
    time: Vec<f64>,
    values: Vec<f64>,
}

fn log_column(path: &Path, log: &LogContents, name: &str) -> Result<TimedColumn, DatasetError> {
    let fail = |reason: String| DatasetError::Column {
        path: path.to_path_buf(),
        column: name.to_string(),
        reason,
    };
    let (channel, field) = name.split_once('.').ok_or_else(|| {
        fail(format!(
            "not channel.field; the log has {}",
            channel_list(log)
        ))
    })?;
    let topic = format!("/{}", channel.trim_start_matches('/'));
    let data: &ChannelData = log.channels.get(&topic).ok_or_else(|| {
        fail(format!(
            "no channel `{channel}`; the log has {}",
            channel_list(log)
        ))
    })?;
    let values = data.column(field).ok_or_else(|| {
        fail(format!(
            "channel `{channel}` has no field `{field}`; its fields: {}",
            data.fields.join(", ")
        ))
    })?;
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(fail(format!(
            "message {} of {} messages: value is NaN, infinite or not a number",
            k + 1,
            values.len()
        )));
    }
    let time = data
        .column("t")
        .ok_or_else(|| fail(format!("channel `{channel}` has no time field `t`")))?;
    check_time_axis(&time)
        .map_err(|e| fail(format!("in channel `{channel}` (rows are messages): {e}")))?;
    Ok(TimedColumn {
        name: name.to_string(),
        time,
        values,
    })
}

/// The `channel.field` `columns` of `log` (read from `path`, which errors name) as a data set on
/// the first column's time axis, over the span every channel covers. `dt` is the resampling
/// grid when that axis is irregular.
pub fn log_dataset(
    path: &Path,
    log: &LogContents,
    columns: &[&str],
    dt: Option<f64>,
) -> Result<Dataset, DatasetError> {
    let timed = columns
        .iter()
        .map(|c| log_column(path, log, c))
        .collect::<Result<Vec<_>, _>>()?;
    let Some(reference) = timed.first() else {
        return Err(DatasetError::NoColumns {
            path: path.to_path_buf(),
            channels: channel_list(log),
        });
    };
    let span = |c: &TimedColumn| (c.time.first().copied(), c.time.last().copied());
    let lo = timed
        .iter()
        .filter_map(|c| span(c).0)
        .fold(f64::NEG_INFINITY, f64::max);
    let hi = timed
        .iter()
        .filter_map(|c| span(c).1)
        .fold(f64::INFINITY, f64::min);
    let kept: Vec<usize> = (0..reference.time.len())
        .filter(|&k| (lo..=hi).contains(&reference.time[k]))
        .collect();
    let time: Vec<f64> = kept.iter().map(|&k| reference.time[k]).collect();
    let values = timed
        .iter()
        .map(|c| {
            if c.time == reference.time {
                kept.iter().map(|&k| c.values[k]).collect()
            } else {
                interpolate(&c.time, &c.values, &time)
            }
        })
        .collect();
    let names = timed.iter().map(|c| c.name.clone()).collect();
    Dataset::from_timed_columns(names, &time, values, dt).map_err(|source| DatasetError::Data {
        path: path.to_path_buf(),
        source,
    })
}
