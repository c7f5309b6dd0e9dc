//! `upright monitor`'s flags.

use super::live_source::LiveSource;
use super::source::{SourceError, TelemetrySource};
use super::zenoh_source::ZenohSource;
use crate::transport::zenoh_link::{ZenohEndpoints, DEFAULT_CONNECT};
use std::path::PathBuf;

/// Where the monitor reads the robot from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum MonitorTransport {
    /// The run's live view (`upright run --live`), over the Foxglove WebSocket protocol.
    #[default]
    Live,
    /// The telemetry a `--transport zenoh` hardware node publishes under
    /// `upright/<robot>/<channel>` (`--zenoh-connect`).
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
    /// `--transport zenoh`: the hardware node to connect to, once per endpoint (default
    /// tcp/127.0.0.1:7447, the hardware node's default on this machine).
    #[arg(long, value_name = "tcp/HOST:PORT")]
    pub zenoh_connect: Vec<String>,
    /// `--transport zenoh`: a Zenoh configuration file (JSON5) to start from, e.g. with
    /// authentication; mode, endpoints and scouting are always set by upright.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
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
            MonitorTransport::Zenoh => {
                let source = ZenohSource::connect(&self.zenoh_endpoints(), self.robot.as_deref())?;
                Ok(Box::new(source))
            }
        }
    }

    /// The Zenoh endpoints to watch from: connect only, listen nowhere.
    fn zenoh_endpoints(&self) -> ZenohEndpoints {
        ZenohEndpoints {
            listen: Vec::new(),
            connect: if self.zenoh_connect.is_empty() {
                vec![DEFAULT_CONNECT.into()]
            } else {
                self.zenoh_connect.clone()
            },
            open_network: false,
            config_file: self.zenoh_config.clone(),
        }
    }
}
