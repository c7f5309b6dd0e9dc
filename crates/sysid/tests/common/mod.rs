//! Shared helpers for the integration tests: a seeded RNG and a first-order plant into which
//! effects are injected without telling the model.
#![allow(dead_code)]

use upright_sysid::{Dataset, EffectKind, Report};

/// xorshift64* with a Box-Muller normal: small, seeded, reproducible.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Random steps: a level uniform in [-amplitude, amplitude] held for 3..=max_hold samples.
pub fn random_steps(rng: &mut Rng, n: usize, amplitude: f64, max_hold: usize) -> Vec<f64> {
    let mut u = Vec::with_capacity(n);
    while u.len() < n {
        let level = amplitude * (2.0 * rng.uniform() - 1.0);
        let hold = 3 + (rng.uniform() * (max_hold - 2) as f64) as usize;
        u.extend(std::iter::repeat_n(level, hold));
    }
    u.truncate(n);
    u
}

/// What is injected into the plant.
#[derive(Debug, Clone, Copy, Default)]
pub struct Injected {
    pub deadband: Option<f64>,
    pub saturation: Option<f64>,
    pub backlash: Option<f64>,
    pub extra_delay: usize,
    pub coulomb: Option<f64>,
    pub offset: Option<f64>,
}

/// y[k] = a y[k-1] + b f(u[k-1-d]) - c sign(y[k-1]) + e[k], plus an output offset.
pub fn first_order_plant(
    u: &[f64],
    a: f64,
    b: f64,
    noise: f64,
    inj: Injected,
    rng: &mut Rng,
) -> Vec<f64> {
    let mut drive: Vec<f64> = u.to_vec();
    if let Some(s) = inj.saturation {
        drive.iter_mut().for_each(|v| *v = v.clamp(-s, s));
    }
    if let Some(d) = inj.deadband {
        drive.iter_mut().for_each(|v| {
            *v = if v.abs() <= d {
                0.0
            } else {
                *v - d * v.signum()
            }
        });
    }
    if let Some(w) = inj.backlash {
        let mut state = 0.0f64;
        drive.iter_mut().for_each(|v| {
            state = state.max(*v - w / 2.0).min(*v + w / 2.0);
            *v = state;
        });
    }
    let mut x = vec![0.0; u.len()];
    for k in 1..u.len() {
        let input = k.checked_sub(1 + inj.extra_delay).map_or(0.0, |i| drive[i]);
        let friction = inj.coulomb.map_or(0.0, |c| {
            c * if x[k - 1] > 0.0 {
                1.0
            } else if x[k - 1] < 0.0 {
                -1.0
            } else {
                0.0
            }
        });
        x[k] = a * x[k - 1] + b * input - friction + noise * rng.normal();
    }
    let offset = inj.offset.unwrap_or(0.0);
    x.iter().map(|v| v + offset).collect()
}

pub fn dataset(u: Vec<f64>, y: Vec<f64>, dt: f64) -> Dataset {
    Dataset::from_columns(vec!["u".into(), "y".into()], vec![u, y], dt).expect("valid columns")
}

/// The parameter of the first effect of `kind` in the report.
pub fn parameter(report: &Report, kind: EffectKind) -> Option<f64> {
    report
        .effects
        .iter()
        .find(|e| e.kind == kind)
        .and_then(|e| e.parameters.get(kind.parameter_name()).copied())
}

pub fn kinds(report: &Report) -> Vec<EffectKind> {
    report.effects.iter().map(|e| e.kind).collect()
}

pub fn within(value: f64, expected: f64, tolerance: f64) -> bool {
    ((value - expected) / expected).abs() <= tolerance
}

/// A linear plant y[k] = Σ aᵢ y[k-i] + Σ bⱼ u[k-nk-j+1] (the ARX convention of the crate).
#[derive(Debug, Clone)]
pub struct Plant {
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub nk: usize,
}

impl Plant {
    /// The noise-free response to `u`, from rest.
    pub fn response(&self, u: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; u.len()];
        for k in 0..u.len() {
            let past = |s: &[f64], lag: usize| k.checked_sub(lag).map_or(0.0, |i| s[i]);
            let ar: f64 = self
                .a
                .iter()
                .enumerate()
                .map(|(i, a)| a * past(&x, i + 1))
                .sum();
            let ma: f64 = self
                .b
                .iter()
                .enumerate()
                .map(|(j, b)| b * past(u, self.nk + j))
                .sum();
            x[k] = ar + ma;
        }
        x
    }

    /// The response with equation-error noise e[k] entering the difference equation.
    pub fn response_equation_error(&self, u: &[f64], e: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; u.len()];
        for k in 0..u.len() {
            let past = |s: &[f64], lag: usize| k.checked_sub(lag).map_or(0.0, |i| s[i]);
            let ar: f64 = self
                .a
                .iter()
                .enumerate()
                .map(|(i, a)| a * past(&x, i + 1))
                .sum();
            let ma: f64 = self
                .b
                .iter()
                .enumerate()
                .map(|(j, b)| b * past(u, self.nk + j))
                .sum();
            x[k] = ar + ma + e[k];
        }
        x
    }
}

/// A random stable plant of `order` poles (real, or a complex pair, radius 0.3..0.93) with
/// nb = order and nk = 1, scaled to unit static gain.
pub fn random_plant(rng: &mut Rng, order: usize) -> Plant {
    // Polynomial 1 - Σ aᵢ z^-i as the product of its factors.
    let mut poly = vec![1.0];
    let mut left = order;
    let times = |p: &[f64], f: &[f64]| -> Vec<f64> {
        let mut out = vec![0.0; p.len() + f.len() - 1];
        for (i, x) in p.iter().enumerate() {
            for (j, y) in f.iter().enumerate() {
                out[i + j] += x * y;
            }
        }
        out
    };
    while left > 0 {
        let r = 0.3 + 0.63 * rng.uniform();
        if left >= 2 && rng.uniform() < 0.5 {
            let angle = 0.1 + 0.9 * rng.uniform();
            poly = times(&poly, &[1.0, -2.0 * r * angle.cos(), r * r]);
            left -= 2;
        } else {
            poly = times(&poly, &[1.0, -r]);
            left -= 1;
        }
    }
    let a: Vec<f64> = poly[1..].iter().map(|c| -c).collect();
    let mut b: Vec<f64> = (0..order)
        .map(|j| {
            if j == 0 {
                1.0
            } else {
                0.6 * rng.uniform() - 0.2
            }
        })
        .collect();
    let gain = b.iter().sum::<f64>() / (1.0 - a.iter().sum::<f64>());
    b.iter_mut().for_each(|v| *v /= gain);
    Plant { a, b, nk: 1 }
}

/// The kinds of measurement noise of the battery.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseKind {
    /// Equation error: white Gaussian noise entering the difference equation.
    Equation,
    /// White Gaussian noise on the measured output.
    White,
    /// Output noise through a first-order low-pass (pole 0.8).
    Coloured,
    /// Laplace output noise.
    Laplace,
    /// Student-t output noise with 3 degrees of freedom.
    StudentT3,
}

impl Rng {
    /// Laplace of unit variance.
    pub fn laplace(&mut self) -> f64 {
        let u = self.uniform() - 0.5;
        let scale = 1.0 / 2f64.sqrt();
        -scale * u.signum() * (1.0 - 2.0 * u.abs()).max(1e-300).ln()
    }
    /// Student-t with 3 degrees of freedom, scaled to unit variance (its variance is 3).
    pub fn student_t3(&mut self) -> f64 {
        let z = self.normal();
        let chi: f64 = (0..3).map(|_| self.normal().powi(2)).sum();
        z / (chi / 3.0).sqrt() / 3f64.sqrt()
    }
}

/// Root mean square.
pub fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// `clean` (the noise-free response to u) measured with noise of kind `kind` at `snr_db`
/// (signal RMS over noise RMS); equation error needs the plant and input.
pub fn add_noise(
    plant: &Plant,
    u: &[f64],
    kind: NoiseKind,
    snr_db: f64,
    rng: &mut Rng,
) -> Vec<f64> {
    let clean = plant.response(u);
    let sigma = rms(&clean) / 10f64.powf(snr_db / 20.0);
    match kind {
        NoiseKind::Equation => {
            let e: Vec<f64> = (0..u.len()).map(|_| sigma * rng.normal()).collect();
            // Scale so the output noise (e through 1/A) has the requested RMS.
            let through = Plant {
                a: plant.a.clone(),
                b: vec![1.0],
                nk: 0,
            }
            .response(&e);
            let scale = sigma / rms(&through).max(1e-300);
            let e: Vec<f64> = e.iter().map(|v| v * scale).collect();
            plant.response_equation_error(u, &e)
        }
        NoiseKind::White => clean.iter().map(|v| v + sigma * rng.normal()).collect(),
        NoiseKind::Coloured => {
            let mut state = 0.0;
            let gain = (1.0f64 - 0.64).sqrt();
            clean
                .iter()
                .map(|v| {
                    state = 0.8 * state + gain * rng.normal();
                    v + sigma * state
                })
                .collect()
        }
        NoiseKind::Laplace => clean.iter().map(|v| v + sigma * rng.laplace()).collect(),
        NoiseKind::StudentT3 => clean.iter().map(|v| v + sigma * rng.student_t3()).collect(),
    }
}

/// The declared ARX spec of a plant.
pub fn spec_of(plant: &Plant) -> upright_sysid::ModelSpec {
    format!(
        "arx:na={},nb={},nk={}",
        plant.a.len(),
        plant.b.len(),
        plant.nk
    )
    .parse()
    .expect("valid spec")
}
