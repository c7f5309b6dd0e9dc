//! `upright monitor`'s flags.

use super::live_source::LiveSource;
use super::source::{SourceError, TelemetrySource};

/// Where the monitor reads the robot from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum MonitorTransport {
    /// The run's live view (`upright run --live`), over the Foxglove WebSocket protocol.
    #[default]
    Live,
    /// The telemetry a `--transport zenoh` hardware node publishes under
    /// `upright/<robot>/<channel>` (not in this build yet).
    Zenoh,
}

/// `upright monitor`.
#[derive(Clone, Debug, PartialEq, Eq, clap::Args)]
pub struct MonitorArgs {
    /// The live view to watch (what `upright run --live` printed).
    #[arg(long, value_name = "ADDR:PORT", default_value = crate::live::DEFAULT_LIVE_ADDR)]
    pub live: String,
    /// Where the robot's telemetry comes from.
    #[arg(long, value_enum, default_value_t = MonitorTransport::Live)]
    pub transport: MonitorTransport,
    /// The robot expected there (its config's `name`); another robot is refused.
    #[arg(long, value_name = "NAME")]
    pub robot: Option<String>,
    /// The `/estimate` field shown as the pitch (default: `pitch`, else the first state whose
    /// name holds `pitch`, else `angle`).
    #[arg(long, value_name = "STATE")]
    pub pitch: Option<String>,
    /// Print one line once 10 cycles arrived, then exit (for scripts).
    #[arg(long)]
    pub once: bool,
    /// Print a plain line a second instead of redrawing the screen (what it does anyway when
    /// its output is not a terminal).
    #[arg(long)]
    pub plain: bool,
}

impl MonitorArgs {
    /// The source these flags name, connected.
    pub(crate) fn connect(&self) -> Result<Box<dyn TelemetrySource>, SourceError> {
        match self.transport {
            MonitorTransport::Live => {
                let source = LiveSource::connect(&self.live, self.robot.as_deref())?;
                Ok(Box::new(source))
            }
            MonitorTransport::Zenoh => Err(SourceError::Unavailable(
                "--transport zenoh: this build reads the live view only (--live ADDR:PORT); \
                 the Zenoh telemetry source comes with the Zenoh transport"
                    .into(),
            )),
        }
    }
}
