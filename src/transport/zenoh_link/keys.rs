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

/// The liveliness token of a robot's telemetry while it is published, naming its decimation
/// (`upright/<robot>/telemetry/<every>`): a watcher learns that the robot is up, how many cycles
/// lie between two published records, and (when the token goes) that the run ended.
pub fn telemetry_token(robot: &str, every: u64) -> String {
    format!("upright/{robot}/telemetry/{every}")
}

/// Every telemetry token of `robot` (`*`: of every robot).
pub fn telemetry_tokens(robot: &str) -> String {
    format!("upright/{robot}/telemetry/*")
}

/// The robot and the decimation a telemetry token names, if `key` is one.
pub fn parse_telemetry_token(key: &str) -> Option<(&str, u64)> {
    let mut chunks = key.split('/');
    match (
        chunks.next(),
        chunks.next(),
        chunks.next(),
        chunks.next(),
        chunks.next(),
    ) {
        (Some("upright"), Some(robot), Some("telemetry"), Some(every), None) => {
            Some((robot, every.parse().ok()?))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_telemetry_token_names_its_robot_and_decimation() {
        let key = telemetry_token("bbot", 10);
        assert_eq!(key, "upright/bbot/telemetry/10");
        assert_eq!(parse_telemetry_token(&key), Some(("bbot", 10)));
        assert_eq!(parse_telemetry_token("upright/bbot/telemetry/x"), None);
        assert_eq!(parse_telemetry_token("upright/bbot/loop/hardware"), None);
        assert_eq!(
            parse_telemetry_token("upright/bbot/telemetry/10/more"),
            None
        );
    }
}
