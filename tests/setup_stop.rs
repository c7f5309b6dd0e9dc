//! The process's stop flag (registered by `main` for SIGINT/SIGTERM) interrupts building the
//! simulation of Bbot's files, whose floating base settles onto its wheels before any loop
//! starts. Its own test binary: the flag is process-wide.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use upright::config::RobotConfig;
use upright::robot::setup_stop::robot_sim;
use upright_sim::SimError;

#[test]
fn a_raised_stop_flag_stops_building_the_simulation() {
    let text = include_str!("../robots/bbot.toml");
    let config = RobotConfig::from_str_at(text, Path::new("robots/bbot.toml")).expect("bbot");
    let flag = Arc::new(AtomicBool::new(false));
    upright::robot::stop_setup_on(flag.clone());
    assert!(robot_sim(&config).is_ok(), "builds while the flag is down");
    flag.store(true, Ordering::Relaxed);
    let err = robot_sim(&config).err();
    assert!(
        matches!(err, Some(SimError::Stopped { .. })),
        "{:?}",
        err.map(|e| e.to_string())
    );
}
