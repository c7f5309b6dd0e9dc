//! `upright monitor`: a terminal view of a running robot for when there is a shell but no
//! screen: its rate, period error, pitch, commands, safety state and the messages this view
//! lost, refreshed in place (plain ANSI), or as plain lines for scripts (`--plain`, `--once`).
//!
//! It reads the run's live view (`upright run --live`) as any Foxglove client does, or
//! (`--transport zenoh`) the `upright/<robot>/<channel>` telemetry a Zenoh hardware node
//! publishes; both are a [`source::TelemetrySource`] feeding the same view.

mod args;
mod live_source;
mod render;
mod source;
mod view;
mod zenoh_source;

pub use args::{MonitorArgs, MonitorTransport};
pub use source::{Sample, SourceError, TelemetrySource};
pub use view::{MonitorView, Snapshot, SolverView};

use std::io::Write as _;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// `--once` prints when this many `/timing` messages arrived (enough for a rate).
const ONCE_AFTER: u64 = 10;
/// How often the view is redrawn.
const REFRESH: Duration = Duration::from_millis(250);
/// How often `--plain` prints a line.
const PLAIN_EVERY: Duration = Duration::from_secs(1);

/// How the view is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// One line once enough arrived, then exit.
    Once,
    /// A line a second until the run ends.
    Plain,
    /// Redrawn in place with ANSI escapes.
    Screen,
}

/// `upright monitor`: exit 0 when the run ended or Ctrl-C; 1 when it cannot connect or the
/// stream is not the robot asked for; 2 on a bad flag.
pub fn monitor_command(args: &MonitorArgs, stop: &AtomicBool) -> ExitCode {
    let mut source = match args.connect() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("upright monitor: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    // Escapes only for a terminal: piped into a file or a script, it prints plain lines.
    let mode = if args.once {
        Mode::Once
    } else if args.plain || !std::io::IsTerminal::is_terminal(&std::io::stdout()) {
        Mode::Plain
    } else {
        Mode::Screen
    };
    let mut view =
        MonitorView::new(source.robot(), args.pitch.clone()).with_stride(source.stride());
    match watch(source.as_mut(), &mut view, mode, stop) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("upright monitor: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Feeds `view` from `source` and shows it in `mode` until the stream ends, `stop` is raised,
/// or (`--once`) one line was printed.
fn watch(
    source: &mut dyn TelemetrySource,
    view: &mut MonitorView,
    mode: Mode,
    stop: &AtomicBool,
) -> Result<(), SourceError> {
    let mut out = std::io::stdout();
    let mut last_draw = Instant::now();
    if mode == Mode::Screen {
        let _ = write!(out, "{}", render::HIDE_CURSOR);
    }
    let result = loop {
        if stop.load(Ordering::Relaxed) {
            break Ok(());
        }
        match source.next_sample(REFRESH) {
            Ok(Some(sample)) => view.add(&sample),
            Ok(None) => {}
            Err(SourceError::Ended) => break Ok(()),
            Err(e) => break Err(e),
        }
        let snapshot = view.snapshot();
        match mode {
            Mode::Once if snapshot.timing_messages >= ONCE_AFTER => {
                let _ = writeln!(out, "{}", render::line(&snapshot));
                return Ok(());
            }
            Mode::Plain if last_draw.elapsed() >= PLAIN_EVERY => {
                let _ = writeln!(out, "{}", render::line(&snapshot));
                last_draw = Instant::now();
            }
            Mode::Screen if last_draw.elapsed() >= REFRESH => {
                let _ = write!(out, "{}", render::screen(&snapshot));
                let _ = out.flush();
                last_draw = Instant::now();
            }
            _ => {}
        }
    };
    // The last state, as a line, whatever the mode (a --once that did not get enough says so).
    let snapshot = view.snapshot();
    if mode == Mode::Screen {
        let _ = write!(out, "{}", render::SHOW_CURSOR);
    }
    if mode == Mode::Once && snapshot.timing_messages < ONCE_AFTER {
        return Err(SourceError::TooShort {
            got: snapshot.timing_messages,
            wanted: ONCE_AFTER,
        });
    }
    let _ = writeln!(out, "{}", render::line(&snapshot));
    result
}
