//! `upright log info` and `upright log export`: a summary of a log, and one CSV per channel.

use super::completeness::warnings;
use super::reader::{ChannelData, LogContents};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A human-readable summary: channels with message counts and time span, metadata, drops, and
/// a warning for every cycle the log is missing.
pub fn info(path: &Path, log: &LogContents) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{}", path.display());
    if let Some(t) = &log.truncated {
        let _ = writeln!(
            out,
            "  truncated (the writer did not finish) {t}; what comes before it is read"
        );
    }
    for (topic, ch) in &log.channels {
        let span = time_span(ch).map_or(String::new(), |(a, b)| format!(", t {a:.3} .. {b:.3} s"));
        let _ = writeln!(
            out,
            "  {topic:<12} {:>8} messages, {} fields{span}",
            ch.messages.len(),
            ch.fields.len()
        );
    }
    if let Some(s) = log.metadata.get("upright.summary") {
        let get = |k: &str| s.get(k).map_or("?", String::as_str);
        let _ = writeln!(
            out,
            "  cycles logged {}, dropped {}",
            get("records"),
            get("dropped")
        );
    } else if let Some(stats) = log
        .channels
        .get("/log_stats")
        .and_then(|c| c.messages.last())
    {
        let get = |k: &str| stats.get(k).map_or("?".to_string(), Value::to_string);
        let _ = writeln!(
            out,
            "  cycles logged {}, dropped {} (from /log_stats)",
            get("records"),
            get("dropped")
        );
    } else {
        let _ = writeln!(
            out,
            "  cycles logged: not recorded (the writer stores its counts when it finishes)"
        );
    }
    if let Some(timing) = log.channels.get("/timing") {
        let overruns = timing
            .column("overrun")
            .map_or(0, |c| c.iter().filter(|&&o| o != 0.0).count());
        let _ = writeln!(out, "  overruns {overruns}");
    }
    if let Some(safety) = log.channels.get("/safety") {
        for m in &safety.messages {
            if m.get("tripped") == Some(&Value::Bool(true)) {
                let _ = writeln!(
                    out,
                    "  safety trip at cycle {}: {}",
                    m.get("cycle").unwrap_or(&Value::Null),
                    m.get("reason").unwrap_or(&Value::Null)
                );
            }
        }
    }
    for name in log.metadata.keys() {
        let _ = writeln!(out, "  metadata: {name}");
    }
    for warning in warnings(log) {
        let _ = writeln!(out, "  warning: {warning}");
    }
    out
}

fn time_span(ch: &ChannelData) -> Option<(f64, f64)> {
    let t = ch.column("t")?;
    Some((*t.first()?, *t.last()?))
}

/// Writes `DIR/<topic>.csv` for every channel; returns the files written.
pub fn export_csv(log: &LogContents, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    for (topic, ch) in &log.channels {
        let name = topic.trim_start_matches('/').replace('/', "_");
        let path = dir.join(format!("{name}.csv"));
        let mut text = ch.fields.join(",");
        text.push('\n');
        for m in &ch.messages {
            let row: Vec<String> = ch.fields.iter().map(|f| cell(m.get(f))).collect();
            text.push_str(&row.join(","));
            text.push('\n');
        }
        std::fs::write(&path, text)?;
        written.push(path);
    }
    Ok(written)
}

fn cell(v: Option<&Value>) -> String {
    match v {
        Some(Value::Number(n)) => n.to_string(),
        Some(Value::Bool(b)) => u8::from(*b).to_string(),
        Some(Value::String(s)) => format!("\"{}\"", s.replace('"', "\"\"")),
        Some(other) => other.to_string(),
        None => String::new(),
    }
}
