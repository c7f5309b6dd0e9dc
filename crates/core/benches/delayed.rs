//! Per-cycle cost of the delayed-measurement filter for Doggo (6 states, 2 inputs, 5 channels,
//! full covariance with the per-channel gate), MoCap 100 Hz and 50 ms late, at 200 Hz (10
//! cycles of lag) and 1 kHz (50 cycles), beside the plain on-time filter and the alternative
//! it was chosen over: the same filter augmented with a delay line of MoCap's output.
//!
//! `cargo bench -p upright-core --bench delayed`

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Const, DefaultAllocator, OMatrix, SMatrix, SVector, U2, U5, U6};
use std::hint::black_box;
use upright_core::delayed::{Channel, DelayedKalman};
use upright_core::dims::SquareDim;
use upright_core::kalman::KalmanAlloc;
use upright_core::kalman::CHI2_1DOF_999;
use upright_core::{
    zoh, ActuatorMap, Controller, Gate, Kalman, Safety, SafetyLimits, SensorFrame, Window,
};

type A = SMatrix<f64, 6, 6>;

/// Doggo's printed model, sampled at `dt`.
fn doggo(dt: f64) -> (A, SMatrix<f64, 6, 2>) {
    #[rustfmt::skip]
    let a = A::from_row_slice(&[
        0., 0., 0., 1., 0., 0.,
        0., 0., 0., 0., 1., 0.,
        0., 0., 0., 0., 0., 1.,
        125., 125., -33., 0., 0., 0.,
        125., 125., -33., 0., 0., 0.,
        64., 64., 0., 0., 0., 0.,
    ]);
    #[rustfmt::skip]
    let b = SMatrix::<f64, 6, 2>::from_row_slice(&[
        0., 0., 0., 0., 0., 0., 41., 39., 39., 41., 22., 22.,
    ]);
    zoh(&a, &b, dt).expect("Doggo discretizes")
}

/// Doggo's channels: MoCap body angle, two leg angles, two leg rates.
fn output() -> SMatrix<f64, 5, 6> {
    SMatrix::from_fn(|r, c| f64::from(u8::from([2, 0, 1, 3, 4][r] == c)))
}

fn noise() -> (A, SMatrix<f64, 5, 5>) {
    let q = A::from_diagonal(&SVector::from_row_slice(&[
        1e-5, 1e-5, 1e-5, 1e-4, 1e-4, 1e-4,
    ]));
    let r = SMatrix::<f64, 5, 5>::from_diagonal(&SVector::from_row_slice(&[
        0.0016, 0.001, 0.001, 0.01, 0.01,
    ]));
    (q, r)
}

fn plain(dt: f64) -> Kalman<U6, nalgebra::U2, nalgebra::U5> {
    let (a, b) = doggo(dt);
    let (q, r) = noise();
    Kalman::new(a, b, output(), q, r, SVector::zeros(), A::identity() * 1e-3)
        .expect("filter")
        .with_gate(Gate::PerChannel(CHI2_1DOF_999))
}

fn delayed<const L: usize>(hz: f64) -> DelayedKalman<U6, 2, 5, L> {
    let mut channels = [Channel::ON_TIME; 5];
    channels[0] = Channel::from_seconds(0, 0.05, 100.0, hz).expect("MoCap timing");
    DelayedKalman::new(plain(1.0 / hz), channels).expect("delayed filter")
}

/// Small readings about upright, different every cycle.
fn frame(k: u32, mocap: bool) -> SensorFrame<5> {
    let mut f = SensorFrame::<5> {
        values: [0.0; 5],
        fresh: [true; 5],
        stamp_ns: 0,
    };
    for (i, v) in f.values.iter_mut().enumerate() {
        *v = 1e-4 * (f64::from((k + i as u32 * 7) % 17) - 8.0);
    }
    f.fresh[0] = mocap;
    f
}

/// Whether MoCap delivers in cycle `k`: every `period` cycles, 1.5 % lost (a fixed pattern).
fn mocap_arrives(k: u32, period: u32) -> bool {
    k % period == 0 && (k / period) % 67 != 0
}

fn bench_delayed<const L: usize>(c: &mut Criterion, hz: f64, name: &str) {
    let period = (100.0f64.recip() * hz) as u32;
    let u = SVector::<f64, 2>::zeros(); // about upright: the estimate stays with the readings
    for (case, pattern) in [
        ("no_mocap_cycle", 0u8),
        ("mocap_cycle", 1),
        ("average_cycle", 2),
    ] {
        let mut f = delayed::<L>(hz);
        let mut k = 0u32;
        c.bench_function(&format!("delayed_{name}_{case}"), |bench| {
            bench.iter(|| {
                k = k.wrapping_add(1);
                let mocap = match pattern {
                    0 => false,
                    1 => true,
                    _ => mocap_arrives(k, period),
                };
                black_box(f.step_frame(&u, black_box(&frame(k, mocap))).expect("step"))
            })
        });
    }
}

/// The alternative: Doggo's 6 states and `D` delayed copies of MoCap's body angle,
/// `z1 ← φ, z(j+1) ← z(j)`; MoCap measures `z(D)`; a full-covariance step every cycle.
fn augmented<const N: usize>(dt: f64) -> Kalman<Const<N>, U2, U5>
where
    Const<N>: SquareDim,
    DefaultAllocator: KalmanAlloc<Const<N>, U2, U5>,
{
    let (a6, b6) = doggo(dt);
    let (q6, r) = noise();
    let mut a = OMatrix::<f64, Const<N>, Const<N>>::zeros();
    let mut b = OMatrix::<f64, Const<N>, nalgebra::U2>::zeros();
    let mut q = OMatrix::<f64, Const<N>, Const<N>>::identity() * 1e-12;
    a.fixed_view_mut::<6, 6>(0, 0).copy_from(&a6);
    b.fixed_view_mut::<6, 2>(0, 0).copy_from(&b6);
    q.fixed_view_mut::<6, 6>(0, 0).copy_from(&q6);
    a[(6, 2)] = 1.0;
    for j in 7..N {
        a[(j, j - 1)] = 1.0;
    }
    let mut c = OMatrix::<f64, nalgebra::U5, Const<N>>::zeros();
    c[(0, N - 1)] = 1.0;
    for (row, state) in [(1, 0), (2, 1), (3, 3), (4, 4)] {
        c[(row, state)] = 1.0;
    }
    let p0 = OMatrix::<f64, Const<N>, Const<N>>::identity() * 1e-3;
    Kalman::new(
        a,
        b,
        c,
        q,
        r,
        OMatrix::<f64, Const<N>, nalgebra::U1>::zeros(),
        p0,
    )
    .expect("augmented filter")
    .with_gate(Gate::PerChannel(CHI2_1DOF_999))
}

fn bench_augmented<const N: usize>(c: &mut Criterion, hz: f64, name: &str)
where
    Const<N>: SquareDim,
    DefaultAllocator: KalmanAlloc<Const<N>, U2, U5>,
{
    let period = (100.0f64.recip() * hz) as u32;
    let mut f = augmented::<N>(1.0 / hz);
    let u = SVector::<f64, 2>::zeros(); // about upright: the estimate stays with the readings
    let mut k = 0u32;
    c.bench_function(&format!("augmented_{name}_average_cycle"), |bench| {
        bench.iter(|| {
            k = k.wrapping_add(1);
            let fr = frame(k, mocap_arrives(k, period));
            f.predict(&u);
            let y = SVector::<f64, 5>::from_row_slice(&fr.values);
            black_box(f.update(black_box(&y), &fr.fresh).expect("update"))
        })
    });
}

/// The loop's whole step (estimate, LQR, maps, safety) with the delayed filter at 1 kHz, MoCap
/// every 10th cycle.
fn bench_controller(c: &mut Criterion) {
    let (a, b) = doggo(0.001);
    let q = A::from_diagonal(&SVector::from_row_slice(&[1000., 1., 1., 1., 1., 1.]));
    let k = upright_core::dlqr(&a, &b, &q, &(SMatrix::<f64, 2, 2>::identity() * 100.0))
        .expect("Doggo dlqr")
        .k;
    let limits = SafetyLimits {
        command: [Window {
            min: -20.0,
            max: 20.0,
        }; 2],
        rate: [f64::INFINITY; 2],
        sensor: [Window::UNBOUNDED; 5],
        tilt: Some((0, 0.8)),
        max_stale_cycles: [50; 5],
    };
    let mut ctl = Controller::new(
        delayed::<64>(1000.0),
        k,
        [ActuatorMap::torque_to_current(39.5388).with_deadband_compensation(0.0241); 2],
        Safety::new(limits).expect("limits"),
    );
    let mut n = 0u32;
    c.bench_function("controller_step_delayed_1khz_average_cycle", |bench| {
        bench.iter(|| {
            n = n.wrapping_add(1);
            black_box(
                ctl.step(black_box(&frame(n, mocap_arrives(n, 10))))
                    .expect("step"),
            )
        })
    });
}

fn bench(c: &mut Criterion) {
    let mut f = plain(0.001);
    let u = SVector::<f64, 2>::zeros(); // about upright: the estimate stays with the readings
    let mut k = 0u32;
    c.bench_function("plain_kalman_on_time_cycle", |bench| {
        bench.iter(|| {
            k = k.wrapping_add(1);
            let fr = frame(k, mocap_arrives(k, 10));
            f.predict(&u);
            let y = SVector::<f64, 5>::from_row_slice(&fr.values);
            black_box(f.update(black_box(&y), &fr.fresh).expect("update"))
        })
    });
    // 200 Hz: 10 cycles of lag, a 16-cycle buffer; 1 kHz: 50 cycles, a 64-cycle buffer.
    bench_delayed::<16>(c, 200.0, "200hz");
    bench_delayed::<64>(c, 1000.0, "1khz");
    bench_controller(c);
    bench_augmented::<16>(c, 200.0, "200hz_16_states");
    bench_augmented::<56>(c, 1000.0, "1khz_56_states");
}

criterion_group!(benches, bench);
criterion_main!(benches);
