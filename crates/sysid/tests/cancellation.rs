//! `identify_cancellable` stops when its hook says so, whichever stage it is in.

use std::cell::Cell;
use upright_sysid::{identify, identify_cancellable, Dataset, IdentifyOptions, SysidError};

/// A first-order plant behind a deadband, long enough for every candidate to be searched.
fn plant() -> Dataset {
    let u: Vec<f64> = (0..1500)
        .map(|k| ((k / 7 * 7919) % 200) as f64 / 100.0 - 1.0)
        .collect();
    let mut y = vec![0.0; u.len()];
    for k in 1..u.len() {
        let drive = if u[k - 1].abs() <= 0.2 {
            0.0
        } else {
            u[k - 1] - 0.2 * u[k - 1].signum()
        };
        y[k] = 0.8 * y[k - 1] + drive + 0.01 * ((k * 37 % 11) as f64 - 5.0) / 5.0;
    }
    Dataset::from_columns(vec!["u".into(), "y".into()], vec![u, y], 0.01).unwrap()
}

#[test]
fn a_raised_flag_stops_identification_before_it_starts() {
    let err = identify_cancellable(
        &plant(),
        &IdentifyOptions::default(),
        &mut |_, _| {},
        &|| true,
    )
    .unwrap_err();
    assert!(matches!(err, SysidError::Cancelled), "{err}");
}

#[test]
fn a_flag_raised_during_the_candidate_search_stops_it() {
    // The hook says "go on" for its first 30 questions, then "stop": the search must be asking
    // it between fits (the full run asks it hundreds of times) and stop with Cancelled, asking
    // only a bounded number of times more (the cut-short searches see every cost as infinite).
    let data = plant();
    let asked = Cell::new(0usize);
    let full = || {
        asked.set(asked.get() + 1);
        false
    };
    identify_cancellable(&data, &IdentifyOptions::default(), &mut |_, _| {}, &full).unwrap();
    let questions = asked.get();
    assert!(questions > 100, "{questions}");
    asked.set(0);
    let stages = Cell::new(0usize);
    let late = || {
        asked.set(asked.get() + 1);
        asked.get() > 30
    };
    let err = identify_cancellable(
        &data,
        &IdentifyOptions::default(),
        &mut |_, _| stages.set(stages.get() + 1),
        &late,
    )
    .unwrap_err();
    assert!(matches!(err, SysidError::Cancelled), "{err}");
    assert!(asked.get() < 30 + 100, "{}", asked.get());
    assert!(stages.get() >= 1);
}

#[test]
fn a_hook_that_never_fires_changes_nothing() {
    let data = plant();
    let plain = identify(&data, &IdentifyOptions::default()).unwrap();
    let hooked = identify_cancellable(&data, &IdentifyOptions::default(), &mut |_, _| {}, &|| {
        false
    })
    .unwrap();
    assert_eq!(plain.to_json(), hooked.to_json());
}
