//! The cases of issue 13's "What was seen", each reproduced: noise that real measurements have
//! must not invent effects, and outliers are counted on the final model.

mod common;

use common::*;
use upright_sysid::{identify, EffectKind, IdentifyOptions, Report};

fn second_order() -> Plant {
    Plant {
        a: vec![1.8, -0.82],
        b: vec![0.01, 0.01],
        nk: 1,
    }
}

fn run(u: Vec<f64>, y: Vec<f64>, plant: &Plant) -> Report {
    let options = IdentifyOptions {
        model: spec_of(plant),
        ..IdentifyOptions::default()
    };
    identify(&dataset(u, y, 0.01), &options).expect("identify")
}

#[test]
fn output_noise_on_a_correctly_declared_second_order_model_invents_nothing() {
    let plant = second_order();
    for seed in 1..=9 {
        let mut rng = Rng::new(100 + seed);
        let u = random_steps(&mut rng, 3000, 1.0, 30);
        let y: Vec<f64> = plant
            .response(&u)
            .iter()
            .map(|v| v + 0.01 * rng.normal())
            .collect();
        let r = run(u, y, &plant);
        assert!(r.effects.is_empty(), "seed {seed}: {:?}", kinds(&r));
    }
}

#[test]
fn equation_error_on_the_same_model_invents_nothing() {
    let plant = second_order();
    for seed in 1..=9 {
        let mut rng = Rng::new(200 + seed);
        let u = random_steps(&mut rng, 3000, 1.0, 30);
        let e: Vec<f64> = (0..u.len()).map(|_| 0.01 * rng.normal()).collect();
        let y = plant.response_equation_error(&u, &e);
        let r = run(u, y, &plant);
        assert!(r.effects.is_empty(), "seed {seed}: {:?}", kinds(&r));
    }
}

#[test]
fn heavy_tailed_noise_is_reported_as_such_not_as_outliers() {
    let plant = Plant {
        a: vec![0.8],
        b: vec![1.0],
        nk: 1,
    };
    for (kind, seeds) in [
        (NoiseKind::Laplace, 300..308),
        (NoiseKind::StudentT3, 400..408),
    ] {
        for seed in seeds {
            let mut rng = Rng::new(seed);
            let u = random_steps(&mut rng, 3000, 1.0, 30);
            let y = add_noise(&plant, &u, kind, 30.0, &mut rng);
            let r = run(u, y, &plant);
            assert!(
                !kinds(&r).contains(&EffectKind::Outliers),
                "{kind:?} seed {seed}: {:?}",
                kinds(&r)
            );
            let noise = &r.noise;
            assert_eq!(
                noise.distribution, "heavy_tailed",
                "{kind:?} seed {seed}: {noise:?}"
            );
            assert!(noise.kurtosis > 4.0, "{kind:?} seed {seed}: {noise:?}");
        }
    }
}

#[test]
fn injected_spikes_are_counted_on_the_final_model() {
    // 90 spikes (1.5 % of 6000 samples) of 3 to 9 (150 to 450 noise standard deviations, on
    // an output of range ±5), at least three samples apart: they pull a first ARX fit far
    // from the plant (a1 0.63 instead of 0.8), whose residual then flags 30 more samples.
    let plant = Plant {
        a: vec![0.8],
        b: vec![1.0],
        nk: 1,
    };
    for seed in [500, 501, 502] {
        let mut rng = Rng::new(seed);
        let n = 6000;
        let u = random_steps(&mut rng, n, 1.0, 30);
        let mut y = add_noise(&plant, &u, NoiseKind::Equation, 34.0, &mut rng);
        let mut at: Vec<usize> = Vec::new();
        while at.len() < 90 {
            let k = 10 + (rng.uniform() * (n - 20) as f64) as usize;
            if at.iter().all(|j| j.abs_diff(k) >= 3) {
                at.push(k);
            }
        }
        for &k in &at {
            let size = 3.0 + 6.0 * rng.uniform();
            y[k] += if rng.uniform() < 0.5 { size } else { -size };
        }
        let r = run(u, y, &plant);
        assert_eq!(kinds(&r), vec![EffectKind::Outliers], "seed {seed}");
        assert_eq!(
            parameter(&r, EffectKind::Outliers),
            Some(90.0),
            "seed {seed}"
        );
        let a1 = r.model["identified"]["a1"].as_f64().unwrap_or(f64::NAN);
        assert!((a1 - 0.8).abs() < 0.02, "seed {seed}: a1 {a1}");
        assert_eq!(
            r.noise.distribution, "gaussian",
            "seed {seed}: {:?}",
            r.noise
        );
    }
}

#[test]
fn friction_switching_near_zero_velocity_is_not_counted_as_outliers() {
    // A velocity plant with asymmetric dry friction, measured with noise: where |v| is within
    // the noise, the sign of the measured velocity is wrong and the friction term jumps.
    for seed in [600, 601, 602] {
        let mut rng = Rng::new(seed);
        let n = 4000;
        let u = random_steps(&mut rng, n, 1.0, 30);
        let mut x = vec![0.0; n];
        for k in 1..n {
            let friction = if x[k - 1] > 0.0 {
                0.15
            } else if x[k - 1] < 0.0 {
                -0.08
            } else {
                0.0
            };
            x[k] = 0.8 * x[k - 1] + u[k - 1] - friction + 0.005 * rng.normal();
        }
        let y: Vec<f64> = x.iter().map(|v| v + 0.02 * rng.normal()).collect();
        let plant = Plant {
            a: vec![0.8],
            b: vec![1.0],
            nk: 1,
        };
        let r = run(u, y, &plant);
        let k = kinds(&r);
        assert!(
            k.contains(&EffectKind::CoulombFriction),
            "seed {seed}: {k:?}"
        );
        assert!(!k.contains(&EffectKind::Outliers), "seed {seed}: {k:?}");
    }
}

#[test]
fn an_offset_larger_than_the_output_range_is_never_a_finding() {
    // The output sits 20 above a response of range about 2: an intercept can fit it, but no
    // physical offset of a sensor is ten times what it measures, so it is not reported.
    let plant = Plant {
        a: vec![0.8],
        b: vec![0.2],
        nk: 1,
    };
    let mut rng = Rng::new(700);
    let u = random_steps(&mut rng, 3000, 1.0, 30);
    let y: Vec<f64> = add_noise(&plant, &u, NoiseKind::Equation, 30.0, &mut rng)
        .iter()
        .map(|v| v + 20.0)
        .collect();
    let r = run(u, y, &plant);
    assert!(
        !kinds(&r).contains(&EffectKind::OutputOffset),
        "{:?}",
        kinds(&r)
    );
    let refused = r
        .implausible
        .iter()
        .find(|c| c.kind == EffectKind::OutputOffset)
        .expect("the offset is listed as implausible");
    assert!(refused.reason.contains("range"), "{}", refused.reason);
}

#[test]
fn a_gain_curve_no_named_kind_has_is_an_input_curve() {
    // drive = u + 0.4 u²: monotonic over ±1, and neither a deadband, a saturation nor play.
    let plant = Plant {
        a: vec![0.8],
        b: vec![1.0],
        nk: 1,
    };
    let mut rng = Rng::new(800);
    let u = random_steps(&mut rng, 3000, 1.0, 30);
    let drive: Vec<f64> = u.iter().map(|v| v + 0.4 * v * v).collect();
    let e: Vec<f64> = (0..u.len()).map(|_| 0.02 * rng.normal()).collect();
    let y = plant.response_equation_error(&drive, &e);
    let r = run(u, y, &plant);
    // The mean of 0.4 u² is also an output offset, a named kind, which comes first.
    assert!(
        kinds(&r).contains(&EffectKind::InputCurve),
        "{:?}",
        kinds(&r)
    );
    let quadratic = parameter(&r, EffectKind::InputCurve).expect("quadratic");
    assert!(within(quadratic, 0.4, 0.1), "quadratic {quadratic}");
    assert!(r.after.fit_percent > r.before.fit_percent + 5.0);
}

#[test]
fn a_shape_outside_the_catalogue_is_reported_as_unexplained() {
    // The plant's gain drifts from 1 to 1.6 over the record (a motor warming up): no effect
    // of the catalogue is time-dependent; the error follows time, and the report says so.
    let mut rng = Rng::new(801);
    let u = random_steps(&mut rng, 3000, 1.0, 30);
    let n = u.len() as f64;
    let mut y = vec![0.0; u.len()];
    for k in 1..u.len() {
        let gain = 1.0 + 0.6 * k as f64 / n;
        y[k] = 0.8 * y[k - 1] + gain * u[k - 1] + 0.02 * rng.normal();
    }
    let plant = Plant {
        a: vec![0.8],
        b: vec![1.0],
        nk: 1,
    };
    let r = run(u, y, &plant);
    let un = r
        .unexplained
        .as_ref()
        .unwrap_or_else(|| panic!("unexplained not reported: {:?}\n{}", kinds(&r), r.to_text()));
    let output = un
        .correlates_with
        .iter()
        .find(|c| c.signal == "abs_input" || c.signal == "output" || c.signal == "time")
        .filter(|c| c.significant);
    assert!(output.is_some() || !un.white || !un.independent, "{un:?}");
    let v: serde_json::Value = serde_json::from_str(&r.to_json()).expect("JSON");
    assert!(v["unexplained"]["ljung_box_p"].is_number());
    assert!(r.to_text().contains("Unexplained"), "{}", r.to_text());
    assert!(r.to_html().contains("Unexplained"));
    eprintln!("{:?}\n{}", kinds(&r), r.to_text());
}

#[test]
fn clean_data_leave_nothing_unexplained() {
    let plant = second_order();
    let mut rng = Rng::new(801);
    let u = random_steps(&mut rng, 3000, 1.0, 30);
    let y = add_noise(&plant, &u, NoiseKind::White, 30.0, &mut rng);
    let r = run(u, y, &plant);
    assert!(r.unexplained.is_none(), "{:?}", r.unexplained);
    assert_eq!(r.to_json().matches("\"unexplained\": null").count(), 1);
}
