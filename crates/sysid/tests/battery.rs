//! The battery of issue 13: random stable plants of order 1 to 3, declared correctly, with the
//! noise real measurements have. On clean data no effect may be named (false-positive rate at
//! most 1 %); with one injected effect, the tracer should name it first with its parameter
//! within 10 %. Deterministic seeds; the tables go to BENCHMARKS.md (`--nocapture` prints them).

mod common;

use common::*;
use upright_sysid::{identify, EffectKind, IdentifyOptions, Report};

/// Samples per data set.
const N: usize = 1500;
/// Data sets per noise kind in the clean battery (6 kinds: 204 data sets).
const CLEAN_PER_KIND: u64 = 34;

/// The noise of one data set of the battery.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Case {
    Open(NoiseKind),
    /// Equation-error noise, the input from a P controller on the measured output.
    ClosedLoop,
}

fn identify_plant(plant: &Plant, u: Vec<f64>, y: Vec<f64>) -> Report {
    let options = IdentifyOptions {
        model: spec_of(plant),
        ..IdentifyOptions::default()
    };
    identify(&dataset(u, y, 0.01), &options).expect("identify")
}

/// A closed loop u = kp (r - y) around `plant` with equation-error noise of std `sigma`.
fn closed_loop(plant: &Plant, rng: &mut Rng, sigma: f64) -> (Vec<f64>, Vec<f64>) {
    let r = random_steps(rng, N, 1.0, 40);
    let e: Vec<f64> = (0..N).map(|_| sigma * rng.normal()).collect();
    let dither: Vec<f64> = (0..N).map(|_| 0.2 * rng.normal()).collect();
    let mut kp = 0.8;
    loop {
        let (mut u, mut y) = (vec![0.0; N], vec![0.0; N]);
        for k in 0..N {
            let past = |s: &[f64], lag: usize| k.checked_sub(lag).map_or(0.0, |i| s[i]);
            let ar: f64 = plant
                .a
                .iter()
                .enumerate()
                .map(|(i, a)| a * past(&y, i + 1))
                .sum();
            let ma: f64 = plant
                .b
                .iter()
                .enumerate()
                .map(|(j, b)| b * past(&u, plant.nk + j))
                .sum();
            y[k] = ar + ma + e[k];
            u[k] = kp * (r[k] - y[k]) + dither[k];
        }
        if y.iter().all(|v| v.abs() < 10.0) || kp < 0.05 {
            return (u, y);
        }
        kp *= 0.5;
    }
}

fn clean_case(case: Case, seed: u64) -> (Plant, Report) {
    let mut rng = Rng::new(seed);
    let order = 1 + (seed % 3) as usize;
    let plant = random_plant(&mut rng, order);
    let (u, y) = match case {
        Case::Open(kind) => {
            let snr = if kind == NoiseKind::White {
                10.0 + 30.0 * rng.uniform()
            } else {
                20.0 + 20.0 * rng.uniform()
            };
            let u = random_steps(&mut rng, N, 1.0, 30);
            let y = add_noise(&plant, &u, kind, snr, &mut rng);
            (u, y)
        }
        Case::ClosedLoop => closed_loop(&plant, &mut rng, 0.02),
    };
    let r = identify_plant(&plant, u, y);
    (plant, r)
}

#[test]
fn clean_battery_names_no_effect() {
    let cases = [
        Case::Open(NoiseKind::Equation),
        Case::Open(NoiseKind::White),
        Case::Open(NoiseKind::Coloured),
        Case::Open(NoiseKind::Laplace),
        Case::Open(NoiseKind::StudentT3),
        Case::ClosedLoop,
    ];
    let mut total = 0;
    let mut positives = Vec::new();
    let mut unexplained_total = 0;
    eprintln!("| noise | data sets | with an effect named | rate | with `unexplained` |");
    eprintln!("|---|---:|---:|---:|---:|");
    for (c, case) in cases.iter().enumerate() {
        let mut named = 0;
        let mut unexplained = 0;
        for i in 0..CLEAN_PER_KIND {
            let seed = 10_000 + 1000 * c as u64 + i;
            let (plant, r) = clean_case(*case, seed);
            total += 1;
            unexplained += usize::from(r.unexplained.is_some());
            if !r.effects.is_empty() {
                named += 1;
                positives.push(format!(
                    "{case:?} seed {seed} order {}: {:?}",
                    plant.a.len(),
                    kinds(&r)
                ));
            }
        }
        eprintln!(
            "| {case:?} | {CLEAN_PER_KIND} | {named} | {:.1} % | {unexplained} |",
            100.0 * named as f64 / CLEAN_PER_KIND as f64
        );
        unexplained_total += unexplained;
    }
    let rate = positives.len() as f64 / total as f64;
    eprintln!(
        "| all | {total} | {} | {:.1} % | {unexplained_total} |",
        positives.len(),
        100.0 * rate
    );
    for p in &positives {
        eprintln!("  {p}");
    }
    assert!(total >= 200);
    // Measured 7 of 204: two slow order-3 models that do not explain their data (free-run fit
    // negative in closed loop), the rest single tests at the 0.1 % level (6 before the first
    // validation samples were scored too; a coloured-noise data set joined).
    assert!(
        unexplained_total <= 8,
        "unexplained on {unexplained_total} clean data sets"
    );
    // Measured 0 of 204 (the target is 1 %, two data sets); BENCHMARKS.md has the
    // history.
    assert!(rate <= 0.01, "false-positive rate {rate}: {positives:#?}");
}

/// Data sets per effect kind in the injected battery.
const INJECTED_PER_KIND: u64 = 15;

/// One effect injected into a random plant, its parameter drawn log-uniformly over a decade.
fn injected_case(kind: EffectKind, seed: u64) -> (f64, Report) {
    let mut rng = Rng::new(seed);
    let order = 1 + (seed % 3) as usize;
    let plant = random_plant(&mut rng, order);
    let decade = |rng: &mut Rng, lo: f64| lo * 10f64.powf(rng.uniform());
    let u = random_steps(&mut rng, N, 1.0, 30);
    let output_noise = seed % 2 == 0;
    let mut drive = u.clone();
    let mut delay = 0;
    let mut friction = 0.0;
    let truth = match kind {
        EffectKind::Deadband => {
            let w = decade(&mut rng, 0.05);
            drive = u
                .iter()
                .map(|v| {
                    if v.abs() <= w {
                        0.0
                    } else {
                        v - w * v.signum()
                    }
                })
                .collect();
            w
        }
        EffectKind::Saturation => {
            let l = decade(&mut rng, 0.09);
            drive = u.iter().map(|v| v.clamp(-l, l)).collect();
            l
        }
        EffectKind::Backlash => {
            let w = decade(&mut rng, 0.05);
            let mut state = 0.0f64;
            drive = u
                .iter()
                .map(|v| {
                    state = state.max(v - w / 2.0).min(v + w / 2.0);
                    state
                })
                .collect();
            w
        }
        EffectKind::InputDelay => {
            delay = 1 + (rng.uniform() * 10.0) as usize;
            delay as f64
        }
        EffectKind::InputCurve => {
            // An expanding gain curve u + c u³ (monotonic for any c > 0).
            let c = decade(&mut rng, 0.05);
            drive = u.iter().map(|v| v + c * v * v * v).collect();
            c
        }
        EffectKind::CoulombFriction => {
            // As an input-side level: the equation's term is level · Σb.
            friction = decade(&mut rng, 0.02) * plant.b.iter().sum::<f64>();
            friction
        }
        _ => decade(&mut rng, 0.05),
    };
    let drive: Vec<f64> = (0..N)
        .map(|k| k.checked_sub(delay).map_or(0.0, |i| drive[i]))
        .collect();
    // The plant with the effect, noise-free, then the measurement.
    let mut x = vec![0.0; N];
    let sigma_e = 0.005;
    for k in 0..N {
        let past = |s: &[f64], lag: usize| k.checked_sub(lag).map_or(0.0, |i| s[i]);
        let ar: f64 = plant
            .a
            .iter()
            .enumerate()
            .map(|(i, a)| a * past(&x, i + 1))
            .sum();
        let ma: f64 = plant
            .b
            .iter()
            .enumerate()
            .map(|(j, b)| b * past(&drive, plant.nk + j))
            .sum();
        let dry = friction * past(&x, 1).signum() * f64::from(past(&x, 1) != 0.0);
        let e = if output_noise {
            0.0
        } else {
            sigma_e * rng.normal()
        };
        x[k] = ar + ma - dry + e;
    }
    let sigma = 0.01;
    let mut y: Vec<f64> = x
        .iter()
        .map(|v| {
            if output_noise {
                v + sigma * rng.normal()
            } else {
                *v
            }
        })
        .collect();
    let truth = match kind {
        EffectKind::OutputOffset => {
            y.iter_mut().for_each(|v| *v += truth);
            truth
        }
        EffectKind::Outliers => {
            let count = (5.0 * 10f64.powf(rng.uniform())).round() as usize;
            let mut at: Vec<usize> = Vec::new();
            while at.len() < count {
                let k = 20 + (rng.uniform() * (N - 40) as f64) as usize;
                if at.iter().all(|j| j.abs_diff(k) >= 5) {
                    at.push(k);
                }
            }
            for k in at {
                let size = 0.2 + 0.8 * rng.uniform();
                y[k] += if rng.uniform() < 0.5 { size } else { -size };
            }
            count as f64
        }
        EffectKind::OutputSaturation => {
            // A sensor's full scale between half and 95 % of the largest output.
            let top = y.iter().fold(f64::NEG_INFINITY, |m, v| m.max(*v));
            let rail = top * (0.5 + 0.45 * rng.uniform());
            y.iter_mut().for_each(|v| *v = v.min(rail));
            rail
        }
        _ => truth,
    };
    (truth, identify_plant(&plant, u, y))
}

#[test]
fn injected_battery_names_the_effect_first() {
    let cases = [
        EffectKind::Deadband,
        EffectKind::Saturation,
        EffectKind::InputDelay,
        EffectKind::CoulombFriction,
        EffectKind::Backlash,
        EffectKind::OutputOffset,
        EffectKind::Outliers,
        EffectKind::OutputSaturation,
        EffectKind::InputCurve,
    ];
    eprintln!(
        "| effect | data sets | named first | within 10 % | median parameter error | named at all |"
    );
    eprintln!("|---|---:|---:|---:|---:|---:|");
    let mut all_first = 0;
    let mut all_within = 0;
    let mut total = 0;
    // Measured (BENCHMARKS.md): named first, within 10 %, per kind, in the order of `cases`.
    let floors = [
        (15, 15),
        (14, 14),
        (14, 14),
        (14, 12),
        (15, 14),
        (15, 15),
        (15, 15),
        (15, 15),
        (13, 12),
    ];
    for (c, kind) in cases.iter().enumerate() {
        let (mut first, mut within_10, mut anywhere) = (0, 0, 0);
        let mut errors = Vec::new();
        for i in 0..INJECTED_PER_KIND {
            let seed = 50_000 + 1000 * c as u64 + i;
            let (truth, r) = injected_case(*kind, seed);
            if *kind != EffectKind::InputCurve {
                total += 1;
            }
            anywhere += usize::from(kinds(&r).contains(kind));
            if r.effects.first().map(|e| e.kind) != Some(*kind) {
                eprintln!(
                    "    miss: {kind:?} seed {seed} truth {truth:.4}: {:?}",
                    kinds(&r)
                );
                continue;
            }
            first += 1;
            let got = if *kind == EffectKind::InputCurve {
                r.effects[0].parameters.get("cubic").copied()
            } else {
                parameter(&r, *kind)
            }
            .unwrap_or(f64::NAN);
            let err = ((got - truth) / truth).abs();
            errors.push(err);
            within_10 += usize::from(err <= 0.10);
            if err > 0.1 {
                eprintln!("    off: {kind:?} seed {seed} truth {truth:.4} got {got:.4}");
            }
        }
        errors.sort_by(f64::total_cmp);
        let median = errors.get(errors.len() / 2).copied().unwrap_or(f64::NAN);
        eprintln!(
            "| {} | {INJECTED_PER_KIND} | {first} | {within_10} | {:.1} % | {anywhere} |",
            kind.name(),
            100.0 * median
        );
        // The input curve is tried after the named kinds by design (a deadband may take an
        // expanding curve's first place unless the curve fits far better): it is reported,
        // not counted in the target.
        if *kind != EffectKind::InputCurve {
            all_first += first;
            all_within += within_10;
        }
        let (first_floor, within_floor) = floors[c];
        assert!(
            first >= first_floor && within_10 >= within_floor,
            "{kind:?}: named first {first}, within 10 % {within_10}"
        );
    }
    eprintln!("| all named kinds | {total} | {all_first} | {all_within} | | |");
    // The target: at least 95 % named first and within 10 % (measured 117 and 114 of
    // 120).
    assert!(all_first as f64 >= 0.95 * total as f64);
    assert!(
        all_within >= 114 && all_within as f64 >= 0.95 * total as f64,
        "within 10 %: {all_within} of {total}"
    );
}
