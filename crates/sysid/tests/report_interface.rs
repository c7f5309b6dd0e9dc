//! The JSON report keeps the keys DESIGN.md fixes; the HTML page is self-contained.

mod common;

use common::*;
use upright_sysid::{identify, identify_with_progress, IdentifyOptions};

fn deadband_report() -> upright_sysid::Report {
    let mut rng = Rng::new(7);
    let u = random_steps(&mut rng, 2000, 1.0, 30);
    let inj = Injected {
        deadband: Some(0.25),
        ..Default::default()
    };
    let y = first_order_plant(&u, 0.8, 1.0, 0.02, inj, &mut rng);
    identify(&dataset(u, y, 0.01), &IdentifyOptions::default()).expect("identify")
}

#[test]
fn json_has_the_design_keys_and_names() {
    let report = deadband_report();
    let v: serde_json::Value = serde_json::from_str(&report.to_json()).expect("valid JSON");
    assert_eq!(v["samples"], 2000);
    assert!((v["dt"].as_f64().unwrap_or(0.0) - 0.01).abs() < 1e-12);
    assert!(v["model"].is_object());
    for side in ["before", "after"] {
        assert!(
            v[side]["fit_percent"].is_number() && v[side]["rmse"].is_number(),
            "{side}"
        );
        assert!(v["residual"][side].is_object(), "residual.{side}");
    }
    let effect = &v["effects"][0];
    assert_eq!(effect["kind"], "deadband");
    assert!(effect["parameters"]["width"].is_number());
    assert!(effect["evidence"].is_object());
    // The fit percent in the JSON is the free-run fit on validation data, and it improved.
    assert!(v["after"]["fit_percent"].as_f64() > v["before"]["fit_percent"].as_f64());
}

#[test]
fn html_is_self_contained_with_its_plots() {
    let html = deadband_report().to_html();
    assert!(html.starts_with("<!DOCTYPE html>"));
    // Measured vs predicted, ACF, residual vs probe, the identified curve.
    assert_eq!(html.matches("<svg").count(), 4);
    assert!(!html.contains("<script") && !html.contains("src="));
    assert!(!html.contains("NaN"));
    assert!(html.contains("deadband"));
}

#[test]
fn progress_reaches_one() {
    let mut rng = Rng::new(8);
    let u = random_steps(&mut rng, 1000, 1.0, 30);
    let y = first_order_plant(&u, 0.8, 1.0, 0.02, Injected::default(), &mut rng);
    let mut seen = Vec::new();
    identify_with_progress(
        &dataset(u, y, 0.01),
        &IdentifyOptions::default(),
        &mut |f, _| seen.push(f),
    )
    .expect("identify");
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
    assert_eq!(seen.last().copied(), Some(1.0));
}

#[test]
fn the_validation_wording_uses_the_real_fraction() {
    let mut rng = Rng::new(9);
    let u = random_steps(&mut rng, 1000, 1.0, 30);
    let y = first_order_plant(&u, 0.8, 1.0, 0.02, Injected::default(), &mut rng);
    let data = dataset(u, y, 0.01);
    let options = IdentifyOptions {
        estimation_fraction: 0.6,
        ..IdentifyOptions::default()
    };
    let report = identify(&data, &options).expect("identify");
    assert_eq!(report.model["validation"], "last 40 % of the samples");
    assert!(report
        .to_text()
        .contains("validated on the last 40 % of the samples"));
    let report = identify(&data, &IdentifyOptions::default()).expect("identify");
    assert_eq!(report.model["validation"], "last 30 % of the samples");
}
