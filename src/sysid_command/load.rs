//! The data files `upright sysid` reads: CSV (through the sysid crate's reader) or an upright
//! MCAP log, told apart by extension or magic bytes. From a log, each `channel.field` column
//! comes with the `t` of its channel; columns of different channels are interpolated onto the
//! input channel's instants where the channels overlap.

use crate::log::reader::{read_log, ChannelData, LogContents, LogReadError};
use std::io::Read;
use std::path::{Path, PathBuf};
use upright_sysid::data::{check_time_axis, interpolate};
use upright_sysid::{Dataset, SysidError};

/// The first bytes of every MCAP file.
const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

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

/// Whether `path` is an MCAP log: by its `.mcap` extension, else by its magic bytes.
pub fn is_mcap(path: &Path) -> Result<bool, LoadError> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
    {
        return Ok(true);
    }
    let read_err = |source| LoadError::Read {
        path: path.to_path_buf(),
        source,
    };
    let mut head = Vec::with_capacity(MCAP_MAGIC.len());
    std::fs::File::open(path)
        .map_err(read_err)?
        .take(MCAP_MAGIC.len() as u64)
        .read_to_end(&mut head)
        .map_err(read_err)?;
    Ok(head == MCAP_MAGIC)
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

fn channel_list(log: &LogContents) -> String {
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

fn log_column(path: &Path, log: &LogContents, name: &str) -> Result<TimedColumn, LoadError> {
    let fail = |reason: String| LoadError::Column {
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

/// The requested columns on the first column's time axis, over the span every channel covers.
fn log_dataset(
    path: &Path,
    log: &LogContents,
    columns: &[&str],
    dt: Option<f64>,
) -> Result<Dataset, LoadError> {
    let timed = columns
        .iter()
        .map(|c| log_column(path, log, c))
        .collect::<Result<Vec<_>, _>>()?;
    let Some(reference) = timed.first() else {
        return Err(LoadError::LogNeedsColumns {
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
    Dataset::from_timed_columns(names, &time, values, dt).map_err(|source| LoadError::Data {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::{json, Map, Value};

    fn channel(fields: &[&str], rows: &[Vec<f64>]) -> ChannelData {
        ChannelData {
            fields: fields.iter().map(|f| f.to_string()).collect(),
            messages: rows
                .iter()
                .map(|r| {
                    fields
                        .iter()
                        .zip(r)
                        .map(|(f, v)| (f.to_string(), json!(v)))
                        .collect::<Map<String, Value>>()
                })
                .collect(),
        }
    }

    fn log() -> LogContents {
        let mut log = LogContents::default();
        // Commands at 0, 0.1, ..., 0.9; sensors at 0.05, 0.15, ... (offset by half a step).
        let command: Vec<Vec<f64>> = (0..10).map(|k| vec![0.1 * k as f64, k as f64]).collect();
        let sensors: Vec<Vec<f64>> = (0..10)
            .map(|k| vec![0.1 * k as f64 + 0.05, 2.0 * (0.1 * k as f64 + 0.05)])
            .collect();
        log.channels
            .insert("/command".into(), channel(&["t", "applied_left"], &command));
        log.channels
            .insert("/sensors".into(), channel(&["t", "pitch"], &sensors));
        log
    }

    #[test]
    fn channels_are_aligned_on_the_input_time() {
        let path = Path::new("run.mcap");
        let ds = log_dataset(
            path,
            &log(),
            &["command.applied_left", "sensors.pitch"],
            None,
        )
        .unwrap();
        // The overlap [0.05, 0.95] keeps commands 0.1 ..= 0.9; pitch = 2 t interpolates exactly.
        assert_eq!(ds.len(), 9);
        let u = ds.column("command.applied_left").unwrap();
        let y = ds.column("sensors.pitch").unwrap();
        assert_eq!(u[0], 1.0);
        for (k, v) in y.iter().enumerate() {
            assert!((v - 0.2 * (k + 1) as f64).abs() < 1e-12, "{k}: {v}");
        }
    }

    #[test]
    fn bad_columns_say_what_the_log_has() {
        let path = Path::new("run.mcap");
        let err = |c: &str| {
            log_dataset(path, &log(), &[c], None)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default()
        };
        let e = err("sensors.roll");
        assert!(
            e.contains("run.mcap") && e.contains("no field `roll`") && e.contains("pitch"),
            "{e}"
        );
        let e = err("imu.gyro");
        assert!(
            e.contains("no channel `imu`") && e.contains("command (t, applied_left)"),
            "{e}"
        );
        assert!(err("pitch").contains("not channel.field"));
        let mut broken = log();
        if let Some(ch) = broken.channels.get_mut("/sensors") {
            ch.messages[3].insert("pitch".into(), Value::Null);
        }
        let e = log_dataset(path, &broken, &["sensors.pitch"], None)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("message 4 of 10"), "{e}");
    }
}
