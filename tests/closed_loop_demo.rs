//! `upright demo` end to end (the library call `cargo run --release` makes): the hidden wheel
//! deadband is found from the balancing log within 10 % of its width, the identified model fits
//! better than the declared one, and compensating the deadband brings every closed-loop figure
//! within 25 % of the run without it. Three 10 s runs at 1 kHz of sim time.

mod common_cli;

use common_cli::Scratch;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use upright::closed_loop_demo::{run_closed_loop_demo, HIDDEN_DEADBAND};

#[test]
fn the_demo_finds_the_hidden_deadband_and_compensating_it_helps() {
    let runs = Scratch::new("demo", "runs");
    let demo = run_closed_loop_demo(
        upright::demo::DEMO_TOML,
        Path::new("robots/bbot.toml"),
        &runs,
        &AtomicBool::new(false),
    )
    .expect("the demo runs");
    println!("{demo}");
    let width = demo.found_deadband.expect("a deadband is found");
    assert!(
        (width / HIDDEN_DEADBAND - 1.0).abs() < 0.10,
        "found {width}, hidden {HIDDEN_DEADBAND}"
    );
    assert!(demo.report.after.fit_percent > demo.report.before.fit_percent);
    let [reference, before, after] = demo.final_wheel_angle;
    assert!(
        before > 10.0 * reference,
        "the deadband leaves the wheel off target: {before} vs {reference}"
    );
    assert!(
        after < 0.5 * before,
        "compensation brings it back: {after} vs {before}"
    );
    // Issue #13: after compensation every closed-loop figure is within 25 % of the reference
    // (the last second's pitch, 1e-4 rad in both, within 25 % or 1e-4 rad).
    let near = |after: f64, reference: f64, what: &str| {
        let tolerance = (0.25 * reference).max(1e-4);
        assert!(
            (after - reference).abs() <= tolerance,
            "{what}: {after} after compensation, {reference} without the deadband"
        );
    };
    near(after, reference, "wheel angle at the end");
    let (r, a) = (&demo.reference.balance, &demo.after.balance);
    near(a.pitch_rms(), r.pitch_rms(), "pitch RMS");
    near(a.peak_after_push, r.peak_after_push, "peak after the push");
    near(a.tail_peak, r.tail_peak, "largest pitch in the last second");
    for run in [&demo.reference, &demo.before, &demo.after] {
        assert_eq!(run.tripped_cycles, 0);
        assert_eq!(run.log.dropped, 0);
        assert!(run.balance.settled(), "{}", run.balance);
    }
    assert!(std::fs::read_to_string(&demo.html)
        .unwrap_or_default()
        .contains("<svg"));
}
