//! Effects injected into a first-order plant without telling the declared ARX(1,1,1) model:
//! the tracer must name the right one first, with its parameter within 15 %.

mod common;

use common::*;
use upright_sysid::{identify, EffectKind, IdentifyOptions};

const N: usize = 3000;
const A: f64 = 0.8;
const B: f64 = 1.0;
const NOISE: f64 = 0.02;

fn run(inj: Injected, seed: u64) -> upright_sysid::Report {
    let mut rng = Rng::new(seed);
    let u = random_steps(&mut rng, N, 1.0, 30);
    let y = first_order_plant(&u, A, B, NOISE, inj, &mut rng);
    let report = identify(&dataset(u, y, 0.01), &IdentifyOptions::default()).expect("identify");
    eprintln!(
        "{inj:?}: {:?} params {:?}, fit {:.2} -> {:.2}",
        kinds(&report),
        report
            .effects
            .iter()
            .map(|e| e.parameters.clone())
            .collect::<Vec<_>>(),
        report.before.fit_percent,
        report.after.fit_percent
    );
    report
}

fn assert_first(report: &upright_sysid::Report, kind: EffectKind, expected: f64) {
    assert_eq!(
        report.effects.first().map(|e| e.kind),
        Some(kind),
        "{:?}",
        kinds(report)
    );
    let got = parameter(report, kind).expect("parameter");
    assert!(within(got, expected, 0.15), "{kind:?}: {got} vs {expected}");
    assert!(report.after.fit_percent > report.before.fit_percent);
}

#[test]
fn clean_data_yields_no_effect() {
    for seed in [1, 2, 3] {
        let r = run(Injected::default(), seed);
        assert!(r.effects.is_empty(), "seed {seed}: {:?}", kinds(&r));
        assert!(r.before.fit_percent > 90.0);
    }
}

/// Noise-free data of exactly the declared model (the Python stub's example): the innovation
/// is rounding (1e-19), and neither a term that makes it an exact 0 (an output offset of 0.0,
/// ΔBIC -91,865 before the BIC had a rounding floor) nor the whiteness of the arithmetic is a
/// finding.
#[test]
fn noise_free_data_of_the_declared_model_names_nothing() {
    let u: Vec<f64> = (0..500).map(|k| (k as f64 * 0.37).sin()).collect();
    let y: Vec<f64> = (0..500)
        .map(|k| if k == 0 { 0.0 } else { 0.5 * u[k - 1] })
        .collect();
    let r = identify(&dataset(u, y, 0.01), &IdentifyOptions::default()).expect("identify");
    assert!(r.effects.is_empty(), "{:?}", kinds(&r));
    assert!(r.unexplained.is_none(), "{:?}", r.unexplained);
    assert!(r.before.fit_percent > 99.999_999);
}

#[test]
fn deadband_is_found() {
    let r = run(
        Injected {
            deadband: Some(0.3),
            ..Default::default()
        },
        11,
    );
    assert_first(&r, EffectKind::Deadband, 0.3);
}

#[test]
fn saturation_is_found() {
    let r = run(
        Injected {
            saturation: Some(0.6),
            ..Default::default()
        },
        12,
    );
    assert_first(&r, EffectKind::Saturation, 0.6);
}

#[test]
fn input_delay_is_found() {
    let r = run(
        Injected {
            extra_delay: 3,
            ..Default::default()
        },
        13,
    );
    assert_first(&r, EffectKind::InputDelay, 3.0);
}

#[test]
fn coulomb_friction_is_found() {
    let r = run(
        Injected {
            coulomb: Some(0.1),
            ..Default::default()
        },
        14,
    );
    assert_first(&r, EffectKind::CoulombFriction, 0.1);
}

#[test]
fn backlash_is_found() {
    let r = run(
        Injected {
            backlash: Some(0.4),
            ..Default::default()
        },
        15,
    );
    assert_first(&r, EffectKind::Backlash, 0.4);
}

#[test]
fn two_effects_are_both_found_in_order() {
    let r = run(
        Injected {
            deadband: Some(0.3),
            extra_delay: 2,
            ..Default::default()
        },
        16,
    );
    // The 2-sample delay ruins the fit more than the deadband dents it: it comes first.
    assert_eq!(
        kinds(&r),
        vec![EffectKind::InputDelay, EffectKind::Deadband],
        "{:?}",
        kinds(&r)
    );
    assert!(within(
        parameter(&r, EffectKind::Deadband).unwrap_or(0.0),
        0.3,
        0.15
    ));
    assert_eq!(parameter(&r, EffectKind::InputDelay), Some(2.0));
}

#[test]
fn two_effects_come_out_in_order_of_importance() {
    // A 2-sample delay ruins the fit; a small Coulomb level only dents it.
    let r = run(
        Injected {
            extra_delay: 2,
            coulomb: Some(0.05),
            ..Default::default()
        },
        17,
    );
    assert_eq!(
        kinds(&r),
        vec![EffectKind::InputDelay, EffectKind::CoulombFriction]
    );
    assert_eq!(parameter(&r, EffectKind::InputDelay), Some(2.0));
    assert!(within(
        parameter(&r, EffectKind::CoulombFriction).unwrap_or(0.0),
        0.05,
        0.15
    ));
    let bic = |i: usize| r.effects[i].evidence["delta_bic"].as_f64().unwrap_or(0.0);
    assert!(bic(0) < bic(1), "{} vs {}", bic(0), bic(1));
}

#[test]
fn output_offset_is_found() {
    let r = run(
        Injected {
            offset: Some(0.5),
            ..Default::default()
        },
        18,
    );
    assert_first(&r, EffectKind::OutputOffset, 0.5);
}

#[test]
fn isolated_spikes_are_counted_as_outliers() {
    let mut rng = Rng::new(19);
    let u = random_steps(&mut rng, N, 1.0, 30);
    let mut y = first_order_plant(&u, A, B, NOISE, Injected::default(), &mut rng);
    // Twelve glitches of 40 noise standard deviations, spread over both segments.
    for k in (0..12).map(|i| 150 + 240 * i) {
        y[k] += if k % 2 == 0 { 0.8 } else { -0.8 };
    }
    let r = identify(&dataset(u, y, 0.01), &IdentifyOptions::default()).expect("identify");
    assert_eq!(kinds(&r), vec![EffectKind::Outliers]);
    assert_eq!(parameter(&r, EffectKind::Outliers), Some(12.0));
}

#[test]
fn coarse_output_quantization_is_reported_with_its_step() {
    let mut rng = Rng::new(20);
    let u = random_steps(&mut rng, N, 1.0, 30);
    let step = 0.1;
    let y: Vec<f64> = first_order_plant(&u, A, B, NOISE, Injected::default(), &mut rng)
        .iter()
        .map(|v| step * (v / step).round())
        .collect();
    let r = identify(&dataset(u, y, 0.01), &IdentifyOptions::default()).expect("identify");
    let q = parameter(&r, EffectKind::Quantization).expect("quantization reported");
    assert!(within(q, step, 0.01), "step {q}");
    // Quantization adds no model term: it is the only finding, and the fit is unchanged.
    assert_eq!(kinds(&r), vec![EffectKind::Quantization]);
    assert_eq!(r.before.fit_percent, r.after.fit_percent);
}

#[test]
fn one_signed_velocity_gives_an_offset_not_friction() {
    // The output never reverses, so sign(y) is constant: an offset, never Coulomb friction.
    let mut rng = Rng::new(21);
    let u: Vec<f64> = random_steps(&mut rng, N, 0.5, 30)
        .iter()
        .map(|v| v + 1.0)
        .collect();
    let inj = Injected {
        offset: Some(0.5),
        ..Default::default()
    };
    let y = first_order_plant(&u, A, B, NOISE, inj, &mut rng);
    assert!(y.iter().skip(20).all(|v| *v > 0.0));
    let r = identify(&dataset(u, y, 0.01), &IdentifyOptions::default()).expect("identify");
    assert_eq!(kinds(&r), vec![EffectKind::OutputOffset]);
    assert!(within(
        parameter(&r, EffectKind::OutputOffset).unwrap_or(0.0),
        0.5,
        0.15
    ));
}
