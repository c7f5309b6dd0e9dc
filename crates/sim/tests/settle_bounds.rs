//! Building a floating base (Bbot, robots/bbot.toml) settles it onto its wheels for 0.5 s of
//! physics: the work is bounded before it starts (a control rate of 1e9 Hz used to take 5e8
//! steps, hours, deaf to SIGTERM), and the caller's stop flag is asked at every step.

mod support;

use std::cell::Cell;
use upright_robot::RobotConfig;
use upright_sim::generic::MAX_SETTLE_STEPS;
use upright_sim::{RobotSim, SimError};

/// robots/bbot.toml at `control_hz`.
fn bbot_at(control_hz: f64) -> RobotConfig {
    let mut config = support::robot("bbot.toml");
    config.set_rate_hz(control_hz);
    config
}

#[test]
fn a_physics_step_too_fine_to_settle_is_refused_before_any_step() {
    for control_hz in [1e9, 1e300, 250_000.0] {
        let config = bbot_at(control_hz);
        let asked = Cell::new(0u32);
        let stop = || {
            asked.set(asked.get() + 1);
            false
        };
        let err = RobotSim::new_until(&config, &stop).err();
        assert!(
            matches!(
                err,
                Some(SimError::InvalidConfig {
                    field: "physics_dt",
                    ..
                })
            ),
            "{control_hz} Hz: {err:?}"
        );
        assert_eq!(asked.get(), 0, "{control_hz} Hz: stepped before refusing");
    }
}

#[test]
fn the_highest_rate_that_settles_takes_at_most_the_bound() {
    let config = bbot_at(200_000.0);
    let steps = Cell::new(0usize);
    let count = || {
        steps.set(steps.get() + 1);
        false
    };
    let built = RobotSim::new_until(&config, &count);
    assert!(built.is_ok(), "{:?}", built.err());
    // 0.5 s / 5 µs, less one for rounding (0.5 / dt is 99999.99…).
    assert!(
        (MAX_SETTLE_STEPS - 1..=MAX_SETTLE_STEPS).contains(&steps.get()),
        "{} steps",
        steps.get()
    );
}

#[test]
fn settling_stops_at_the_step_the_stop_flag_is_raised() {
    let config = bbot_at(1000.0);
    let asked = Cell::new(0u32);
    let stop_on_tenth = || {
        asked.set(asked.get() + 1);
        asked.get() >= 10
    };
    let err = RobotSim::new_until(&config, &stop_on_tenth).err();
    assert!(
        matches!(err, Some(SimError::Stopped { .. })),
        "{:?}",
        err.map(|e| e.to_string())
    );
    assert_eq!(asked.get(), 10, "went on after the flag was raised");
}
