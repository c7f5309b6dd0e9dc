//! Starting a run's MCAP log, for every robot: a new file per run under the log directory,
//! channels named after the config's sensors and actuators and the robot's model states.

use super::error::AppError;
use super::settings::LoadedRobot;
use crate::log::{LogHandle, LogLayout};
use std::path::{Path, PathBuf};

/// The log's channel names for `robot`, its model states named `states` (estimate order).
pub fn run_layout(robot: &LoadedRobot, states: &[&str]) -> LogLayout {
    let config = &robot.config;
    LogLayout {
        robot: config.name.clone(),
        sensors: config.sensors.iter().map(|s| s.name.clone()).collect(),
        states: states.iter().map(|s| (*s).to_string()).collect(),
        actuators: config.actuators.iter().map(|a| a.name.clone()).collect(),
    }
}

/// Starts a new MCAP log under `dir` for a run of `robot` with model states `states`,
/// recording `effects` (JSON; `[]` on hardware: nothing was injected).
pub fn start_run_log(
    robot: &LoadedRobot,
    states: &[&str],
    effects: &str,
    dir: &Path,
) -> Result<(LogHandle, PathBuf), AppError> {
    check_log_dir(dir)?;
    let path = new_log_path(dir, &robot.config.name);
    let log = LogHandle::start(&path, run_layout(robot, states), &robot.text, effects)?;
    Ok((log, path))
}

/// Fails when `dir`, or the nearest of its parents that exists, is not a directory (creating
/// the log there would fail with a bare "File exists" or "Not a directory").
pub fn check_log_dir(dir: &Path) -> Result<(), AppError> {
    let existing = dir.ancestors().find(|p| p.exists());
    match existing {
        Some(file) if !file.as_os_str().is_empty() && !file.is_dir() => {
            Err(AppError::LogDirIsFile {
                dir: dir.to_path_buf(),
                file: file.to_path_buf(),
            })
        }
        _ => Ok(()),
    }
}

/// `DIR/<robot>-<unix ms>-<pid>.mcap`: unique per run, even for two nodes started together.
pub fn new_log_path(dir: &Path, robot: &str) -> PathBuf {
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis());
    dir.join(format!("{robot}-{stamp}-{}.mcap", std::process::id()))
}

#[cfg(test)]
mod tests {
    use super::check_log_dir;

    #[test]
    fn a_file_where_the_log_directory_should_be_is_named() {
        let dir = std::env::temp_dir().join(format!("upright-run-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch dir");
        let file = dir.join("a-file");
        std::fs::write(&file, b"x").expect("write file");
        let message = |p: &std::path::Path| check_log_dir(p).err().map(|e| e.to_string());
        let expected = format!("{} is a file, expected a directory", file.display());
        for under in [file.clone(), file.join("sub"), file.join("sub/deeper")] {
            let got = message(&under).unwrap_or_default();
            assert!(
                got.starts_with(&format!("--log {}: ", under.display())),
                "{got}"
            );
            assert!(got.ends_with(&expected), "{got}");
        }
        assert_eq!(message(&dir), None);
        assert_eq!(message(&dir.join("new/dirs")), None);
        assert_eq!(message(std::path::Path::new("relative-runs")), None);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
