//! Building a Bbot settles it onto its wheels for 0.5 s of physics: the work is bounded before
//! it starts (a control rate of 1e9 Hz used to take 5e8 steps, hours, deaf to SIGTERM), and the
//! caller's stop flag is asked at every step.

use std::cell::Cell;
use upright_sim::bbot::MAX_SETTLE_STEPS;
use upright_sim::{Bbot, BbotConfig, SimError};

#[test]
fn a_physics_step_too_fine_to_settle_is_refused_before_any_step() {
    for control_hz in [1e9, 1e300, 250_000.0] {
        let config = BbotConfig {
            control_hz,
            ..BbotConfig::default()
        };
        let asked = Cell::new(0u32);
        let stop = || {
            asked.set(asked.get() + 1);
            false
        };
        let err = Bbot::bbot_until(&config, &stop).err();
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
    let config = BbotConfig {
        control_hz: 200_000.0,
        ..BbotConfig::default()
    };
    let steps = Cell::new(0usize);
    let count = || {
        steps.set(steps.get() + 1);
        false
    };
    assert!(Bbot::bbot_until(&config, &count).is_ok());
    // 0.5 s / 5 µs, less one for rounding (0.5 / dt is 99999.99…).
    assert!(
        (MAX_SETTLE_STEPS - 1..=MAX_SETTLE_STEPS).contains(&steps.get()),
        "{} steps",
        steps.get()
    );
}

#[test]
fn settling_stops_at_the_step_the_stop_flag_is_raised() {
    let config = BbotConfig {
        control_hz: 1000.0,
        ..BbotConfig::default()
    };
    let asked = Cell::new(0u32);
    let stop_on_tenth = || {
        asked.set(asked.get() + 1);
        asked.get() >= 10
    };
    let err = Bbot::bbot_until(&config, &stop_on_tenth).err();
    assert!(
        matches!(err, Some(SimError::Stopped { .. })),
        "{:?}",
        err.map(|e| e.to_string())
    );
    assert_eq!(asked.get(), 10, "went on after the flag was raised");
}
