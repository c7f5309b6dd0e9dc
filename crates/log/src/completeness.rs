//! Whether a log holds every cycle: the writer's counts (the `upright.summary` metadata, or the
//! `/log_stats` message) against the messages of each per-cycle channel, and, in a file the
//! writer did not finish (no counts), the gaps in the `/timing` cycle numbers.

use super::reader::LogContents;

/// The channels that get one message per logged cycle.
const PER_CYCLE: [&str; 4] = ["/sensors", "/estimate", "/command", "/timing"];

/// Something missing from a log.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LogWarning {
    /// Cycles the loop ran but the writer never got: its queue was full.
    #[error("{dropped} of {cycles} cycles were not logged: the log queue was full (the writer fell behind)")]
    QueueDrops {
        /// Records dropped.
        dropped: u64,
        /// Cycles the loop handed to the log (logged + dropped).
        cycles: u64,
    },
    /// A per-cycle channel with more or fewer messages than the cycles the writer logged.
    #[error("{topic} holds {found} messages but the writer logged {expected} cycles: {} {}", found.abs_diff(*expected), if found < expected { "missing" } else { "extra" })]
    Count {
        /// The channel.
        topic: String,
        /// Its messages.
        found: u64,
        /// The cycles the writer logged.
        expected: u64,
    },
    /// A log without the writer's counts whose `/timing` skips cycle numbers.
    #[error(
        "/timing skips {missing} of the cycles {first}..={last} (dropped by a full queue or lost)"
    )]
    CycleGaps {
        /// Cycle numbers absent.
        missing: u64,
        /// First cycle logged.
        first: u64,
        /// Last cycle logged.
        last: u64,
    },
}

/// What is missing from `log`, by the counts it carries; empty when it holds every cycle.
pub fn warnings(log: &LogContents) -> Vec<LogWarning> {
    let mut out = Vec::new();
    let Some((records, dropped)) = writer_counts(log) else {
        out.extend(cycle_gaps(log));
        return out;
    };
    if dropped > 0 {
        out.push(LogWarning::QueueDrops {
            dropped,
            cycles: records.saturating_add(dropped),
        });
    }
    for topic in PER_CYCLE {
        if let Some(ch) = log.channels.get(topic) {
            let found = ch.messages.len() as u64;
            if found != records {
                out.push(LogWarning::Count {
                    topic: topic.to_string(),
                    found,
                    expected: records,
                });
            }
        }
    }
    out
}

/// The writer's (records, dropped), from the summary metadata or else the `/log_stats` message.
fn writer_counts(log: &LogContents) -> Option<(u64, u64)> {
    if let Some(s) = log.metadata.get("upright.summary") {
        let count = |k: &str| s.get(k).and_then(|v| v.parse::<u64>().ok());
        if let (Some(records), Some(dropped)) = (count("records"), count("dropped")) {
            return Some((records, dropped));
        }
    }
    let stats = log.channels.get("/log_stats")?.messages.last()?;
    let count = |k: &str| stats.get(k).and_then(serde_json::Value::as_u64);
    Some((count("records")?, count("dropped")?))
}

/// Cycle numbers missing between the first and last `/timing` message.
fn cycle_gaps(log: &LogContents) -> Option<LogWarning> {
    let cycles = log.channels.get("/timing")?.column("cycle")?;
    let mut seen: Vec<u64> = cycles
        .iter()
        .filter(|c| c.is_finite() && **c >= 0.0)
        .map(|&c| c as u64)
        .collect();
    seen.sort_unstable();
    seen.dedup();
    let (&first, &last) = (seen.first()?, seen.last()?);
    let missing = (last - first + 1).saturating_sub(seen.len() as u64);
    (missing > 0).then_some(LogWarning::CycleGaps {
        missing,
        first,
        last,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reader::ChannelData;
    use serde_json::json;

    fn channel(n: u64, skip: u64) -> ChannelData {
        let messages = (0..n)
            .filter(|k| *k != skip)
            .map(|k| {
                json!({"t": k as f64, "cycle": k})
                    .as_object()
                    .cloned()
                    .unwrap()
            })
            .collect();
        ChannelData {
            fields: vec!["t".into(), "cycle".into()],
            messages,
        }
    }

    #[test]
    fn a_complete_log_has_no_warning_and_a_short_channel_one() {
        let mut log = LogContents::default();
        log.channels.insert("/timing".into(), channel(10, 99));
        log.metadata.insert(
            "upright.summary".into(),
            [("records", "10"), ("dropped", "0")]
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .into(),
        );
        assert!(warnings(&log).is_empty());
        log.channels.insert("/sensors".into(), channel(10, 3));
        let w = warnings(&log);
        assert_eq!(w.len(), 1);
        assert_eq!(
            w[0].to_string(),
            "/sensors holds 9 messages but the writer logged 10 cycles: 1 missing"
        );
    }

    #[test]
    fn without_counts_the_cycle_numbers_tell() {
        let mut log = LogContents::default();
        log.channels.insert("/timing".into(), channel(10, 4));
        assert_eq!(
            warnings(&log),
            vec![LogWarning::CycleGaps {
                missing: 1,
                first: 0,
                last: 9
            }]
        );
    }
}
