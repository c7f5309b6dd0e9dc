//! The battery of issue 13: random stable plants of order 1 to 3, declared correctly, with the
//! noise real measurements have. On clean data no effect may be named (false-positive rate at
//! most 1 %); with one injected effect, the tracer should name it first with its parameter
//! within 10 %. Deterministic seeds; the tables go to BENCHMARKS.md (`--nocapture` prints them).

mod common;

use common::*;
use upright_sysid::{identify, IdentifyOptions, Report};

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
    // Measured 6 of 204: two slow order-3 models that do not explain their data (free-run fit
    // negative in closed loop), four single tests at the 0.1 % level.
    assert!(
        unexplained_total <= 8,
        "unexplained on {unexplained_total} clean data sets"
    );
    // Measured 2 of 204 (1.0 %, the target): none under equation error, white
    // (10-40 dB) or coloured output noise or in closed loop; 1 Laplace, 1 Student-t(3)
    // (BENCHMARKS.md).
    assert!(rate <= 0.01, "false-positive rate {rate}: {positives:#?}");
}
