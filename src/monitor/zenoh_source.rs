//! Zenoh telemetry as the monitor's source: the `upright/<robot>/<channel>` messages a
//! `--transport zenoh` hardware node publishes, through [`TelemetryWatcher`].

use super::source::{Sample, SourceError, TelemetrySource};
use crate::transport::zenoh_link::{TelemetryWatcher, WatchError, Watched, ZenohEndpoints};
use std::time::Duration;

/// How long the monitor waits for a robot's telemetry token before it says none is there.
const PATIENCE: Duration = Duration::from_secs(5);

/// A robot's telemetry, subscribed.
pub(crate) struct ZenohSource {
    watcher: TelemetryWatcher,
}

impl ZenohSource {
    /// Connects where `endpoints` say and subscribes to `wanted`'s telemetry (any robot's
    /// without: the first found by name).
    pub(crate) fn connect(
        endpoints: &ZenohEndpoints,
        wanted: Option<&str>,
    ) -> Result<Self, SourceError> {
        let addr = endpoints.connect.join(", ");
        let watcher =
            TelemetryWatcher::connect(endpoints, wanted, PATIENCE).map_err(|e| match e {
                WatchError::OtherRobot { found, wanted, .. } => SourceError::OtherRobot {
                    addr,
                    found: found.join(", "),
                    wanted,
                },
                e => SourceError::Connect {
                    addr,
                    message: e.to_string(),
                },
            })?;
        Ok(Self { watcher })
    }
}

impl TelemetrySource for ZenohSource {
    fn robot(&self) -> String {
        self.watcher.robot().to_string()
    }

    fn stride(&self) -> u64 {
        self.watcher.every()
    }

    fn next_sample(&mut self, wait: Duration) -> Result<Option<Sample>, SourceError> {
        match self.watcher.next(wait) {
            Ok(Watched::Message { topic, payload }) => {
                // A message that is not JSON is skipped, as the live source skips bad frames.
                Ok(serde_json::from_slice(&payload)
                    .ok()
                    .map(|message| Sample { topic, message }))
            }
            Ok(Watched::Nothing) => Ok(None),
            Ok(Watched::Ended) => Err(SourceError::Ended),
            Err(e) => Err(SourceError::Protocol(e.to_string())),
        }
    }
}
