//! The two nodes over Zenoh (`--transport zenoh`): opening each node's end of the session and
//! running the same node loops as over shared memory.

use super::error::AppError;
use crate::log::LogHandle;
use crate::transport::zenoh_link::{
    TelemetryOptions, TelemetrySummary, ZenohEndpoints, ZenohHardware, ZenohHardwareOptions,
};
use crate::transport::{
    run_hardware_node_tuned_on, BetweenCycles, HardwareNodeOptions, HardwareNodeOutcome,
};
use std::sync::atomic::AtomicBool;
use upright_core::{Hardware, Safety};

/// The hardware node's Zenoh settings.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ZenohHardwareSettings {
    /// Where it listens and connects.
    pub endpoints: ZenohEndpoints,
    /// Telemetry decimation (every Nth cycle), `None` for none.
    pub telemetry_every: Option<u64>,
    /// Hold the loop until every telemetry channel has a subscriber.
    pub telemetry_wait: bool,
}

/// Runs the hardware node of `session` over Zenoh; the telemetry (if on) names `robot` and
/// `log`'s channels; `between` (the live view's changes) runs before each cycle's screening.
#[allow(clippy::too_many_arguments)] // the node's parts, each once
pub fn run_zenoh_hardware<H, const NY: usize, const NU: usize>(
    bot: &mut H,
    safety: &mut Safety<NY, NU>,
    robot: &str,
    session: &str,
    settings: &ZenohHardwareSettings,
    options: &HardwareNodeOptions,
    stop: &AtomicBool,
    log: &mut LogHandle,
    between: Option<&mut BetweenCycles<'_, NY, NU>>,
) -> Result<(HardwareNodeOutcome, Option<TelemetrySummary>), AppError>
where
    H: Hardware<NY, NU>,
    H::Error: std::fmt::Display,
{
    let zenoh = ZenohHardwareOptions {
        endpoints: settings.endpoints.clone(),
        connect_timeout: options.connect_timeout,
        lockstep: options.pace == crate::runner::Pace::Lockstep,
        telemetry: settings.telemetry_every.map(|every| TelemetryOptions {
            robot: robot.to_string(),
            every,
            wait_for_watchers: settings.telemetry_wait,
        }),
        command_loss: None,
    };
    let mut link = ZenohHardware::open_until(session, &zenoh, log.layout(), stop)
        .map_err(|e| AppError::HardwareNode(e.to_string()))?;
    let outcome =
        run_hardware_node_tuned_on(&mut link, bot, safety, options, stop, Some(log), between)
            .map_err(|e| AppError::HardwareNode(e.to_string()));
    let telemetry = link.finish_telemetry();
    Ok((outcome?, telemetry))
}
