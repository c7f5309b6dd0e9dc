//! The key expressions of a session and of a robot's telemetry.
//!
//! The loop's keys have three chunks or more (`upright/<session>/loop/...`) and telemetry keys
//! exactly three (`upright/<robot>/<channel>`), so a session named like a robot never mixes
//! the two: `upright/bbot/command` is Bbot's command telemetry, `upright/bbot/loop/command`
//! the commands of session `bbot`.

/// The session's sensor states (hardware → controller).
pub fn state(session: &str) -> String {
    format!("upright/{session}/loop/state")
}

/// The session's commands (controller → hardware).
pub fn command(session: &str) -> String {
    format!("upright/{session}/loop/command")
}

/// The session's safety events (hardware → anyone).
pub fn events(session: &str) -> String {
    format!("upright/{session}/loop/events")
}

/// The hardware node's liveliness token.
pub fn hardware_token(session: &str) -> String {
    format!("upright/{session}/loop/hardware")
}

/// A controller's liveliness token.
pub fn controller_token(session: &str, id: u64) -> String {
    format!("upright/{session}/loop/controller/{id}")
}

/// Every controller token of the session.
pub fn controller_tokens(session: &str) -> String {
    format!("upright/{session}/loop/controller/*")
}

/// A telemetry channel: `topic` is the log's (`/sensors`), the key's last chunk drops the slash.
pub fn telemetry(robot: &str, topic: &str) -> String {
    format!("upright/{robot}/{}", topic.trim_start_matches('/'))
}
