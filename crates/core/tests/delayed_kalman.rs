//! The delayed-measurement filter (issue #15) against the plain filter run from scratch with
//! every sample that has arrived placed at the cycle it was taken in: same estimate and
//! covariance to 1e-12 after every cycle, with losses, jitter that reorders packets, duplicates,
//! samples older than the buffer and gated spikes, over several seeds; the counts of each kind
//! against the schedule that produced them; bad input refused with a typed error.

use nalgebra::{SMatrix, SVector, U6};
use upright_core::delayed::{Channel, DelayError, DelayedKalman, Measurement};
use upright_core::kalman::{CHI2_1DOF_999, CHI2_999};
use upright_core::{Gate, Kalman, SensorFrame};

const NX: usize = 6;
const NU: usize = 2;
const NY: usize = 5;
/// Buffer length of the randomized runs: MoCap's 10 cycles plus up to 5 of jitter fit, a
/// sample delayed by 16 or more does not.
const L: usize = 16;

type Plain = Kalman<U6, nalgebra::U2, nalgebra::U5>;
type Delayed = DelayedKalman<U6, NU, NY, L>;

/// xorshift64*: deterministic, seeded, enough for test schedules.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Roughly standard normal (sum of 12 uniforms).
    fn normal(&mut self) -> f64 {
        (0..12).map(|_| self.unit()).sum::<f64>() - 6.0
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// Doggo-shaped: three angles and their rates at 200 Hz, two inputs; MoCap sees the body angle
/// (state 2), encoders the two leg angles and rates (Doggo's channel order).
fn plain(gate: Gate) -> Plain {
    filter(gate, false)
}

/// The plain filter, with full covariance or the steady-state gain.
fn filter(gate: Gate, steady: bool) -> Plain {
    let dt = 0.005;
    let mut a = SMatrix::<f64, NX, NX>::identity();
    for i in 0..3 {
        a[(i, i + 3)] = dt;
    }
    a[(5, 2)] = 0.02; // a little coupling so the body angle is not a pure integrator chain
    let b = SMatrix::<f64, NX, NU>::from_fn(|r, c| {
        if r >= 3 {
            dt * (1.0 + (r + c) as f64 * 0.1)
        } else {
            0.0
        }
    });
    let mut c = SMatrix::<f64, NY, NX>::zeros();
    for (row, state) in [2, 0, 1, 3, 4].into_iter().enumerate() {
        c[(row, state)] = 1.0;
    }
    let q = SMatrix::<f64, NX, NX>::from_diagonal(&SVector::from_row_slice(&[
        1e-6, 1e-6, 1e-6, 1e-4, 1e-4, 1e-4,
    ]));
    let r = SMatrix::<f64, NY, NY>::from_diagonal(&SVector::from_row_slice(&[
        1e-4, 1e-4, 1e-4, 1e-2, 1e-2,
    ]));
    let f = if steady {
        Plain::steady_state(a, b, c, q, r, SVector::zeros())
    } else {
        Plain::new(a, b, c, q, r, SVector::zeros(), SMatrix::identity() * 1e-2)
    };
    f.unwrap().with_gate(gate)
}

/// Per channel: latency (cycles), period (cycles), largest extra jitter, loss probability.
const TIMING: [(u32, u64, u64, f64); NY] = [
    (10, 2, 5, 0.15), // MoCap: 100 Hz at 200 Hz, 50 ms late, Wi-Fi jitter and losses
    (0, 1, 0, 0.0),   // encoders, read every cycle
    (0, 1, 0, 0.02),
    (1, 1, 1, 0.05), // velocities one cycle late, sometimes two
    (2, 3, 0, 0.05), // a slower channel
];

fn channels() -> [Channel; NY] {
    core::array::from_fn(|i| Channel {
        latency: TIMING[i].0,
        period: TIMING[i].1 as f64,
    })
}

/// One sample and the cycle it arrives in.
#[derive(Clone, Copy, Debug)]
struct Packet {
    m: Measurement,
    arrives: u64,
    /// A resent copy of an earlier packet.
    copy: bool,
}

/// A run: the inputs applied after each cycle and every packet that was sent.
struct Run {
    inputs: Vec<SVector<f64, NU>>,
    packets: Vec<Packet>,
    /// Per channel, the taken cycles that were scheduled (sampled) but dropped.
    dropped: Vec<Vec<u64>>,
}

fn schedule(seed: u64, cycles: u64) -> Run {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let f = plain(Gate::Off);
    let (a, b, c) = model(&f);
    let mut x = SVector::<f64, NX>::from_fn(|_, _| 0.02 * rng.normal());
    let mut run = Run {
        inputs: vec![SVector::zeros()],
        packets: vec![],
        dropped: vec![vec![]; NY],
    };
    for k in 1..=cycles {
        let y = c * x;
        for (i, &(latency, period, jitter, loss)) in TIMING.iter().enumerate() {
            if k % period != 0 {
                continue;
            }
            if rng.unit() < loss {
                run.dropped[i].push(k);
                continue;
            }
            let noise = if i == 0 { 1e-2 } else { 1e-1 } * rng.normal().clamp(-3.0, 3.0);
            // A rare spike on one encoder, for the gate to reject.
            let spike = if i == 1 && rng.unit() < 0.03 {
                1.0
            } else {
                0.0
            };
            let mut extra = if jitter > 0 { rng.below(jitter + 1) } else { 0 };
            // Now and then a packet far too late for the buffer.
            if rng.unit() < 0.03 {
                extra += L as u64;
            }
            let m = Measurement {
                channel: i,
                value: y[i] + 0.01 * noise + spike,
                taken: k,
            };
            let arrives = k + u64::from(latency) + extra;
            run.packets.push(Packet {
                m,
                arrives,
                copy: false,
            });
            if rng.unit() < 0.02 {
                run.packets.push(Packet {
                    m,
                    arrives: arrives + rng.below(3),
                    copy: true,
                });
            }
        }
        let u = SVector::<f64, NU>::from_fn(|_, _| 0.5 * rng.normal());
        x = a * x + b * u + SVector::<f64, NX>::from_fn(|r, _| 1e-4 * r as f64 * rng.normal());
        run.inputs.push(u);
    }
    run
}

/// The model matrices, recovered by probing the plain filter (so the schedule's truth and the
/// filters share one definition).
fn model(
    f: &Plain,
) -> (
    SMatrix<f64, NX, NX>,
    SMatrix<f64, NX, NU>,
    SMatrix<f64, NY, NX>,
) {
    let mut a = SMatrix::<f64, NX, NX>::zeros();
    let mut b = SMatrix::<f64, NX, NU>::zeros();
    for j in 0..NX {
        let mut g = f.clone();
        g.set_state(SVector::from_fn(|r, _| f64::from(u8::from(r == j))));
        g.predict(&SVector::zeros());
        a.set_column(j, g.state());
    }
    for j in 0..NU {
        let mut g = f.clone();
        g.set_state(SVector::zeros());
        g.predict(&SVector::from_fn(|r, _| f64::from(u8::from(r == j))));
        b.set_column(j, g.state());
    }
    let mut c = SMatrix::<f64, NY, NX>::zeros();
    for (row, state) in [2, 0, 1, 3, 4].into_iter().enumerate() {
        c[(row, state)] = 1.0;
    }
    (a, b, c)
}

/// Whether the delayed filter can still use a packet: it arrives by `now` and its cycle is
/// within the buffer when it arrives.
fn usable(p: &Packet, now: u64) -> bool {
    p.arrives <= now && p.arrives - p.m.taken < L as u64
}

/// The first usable copy of each sample arrived by `now`, by (cycle, channel): what the plain
/// filter gets when every sample is placed at its true time.
fn known_by(run: &Run, now: u64) -> Vec<(u64, usize, f64)> {
    let mut seen = std::collections::BTreeMap::new();
    let mut packets: Vec<&Packet> = run.packets.iter().filter(|p| usable(p, now)).collect();
    packets.sort_by_key(|p| p.arrives);
    for p in packets {
        seen.entry((p.m.taken, p.m.channel)).or_insert(p.m.value);
    }
    seen.into_iter().map(|((k, i), v)| (k, i, v)).collect()
}

/// The plain filter from cycle 1 to `now` with the given samples at their true cycles.
fn brute_force(run: &Run, now: u64, gate: Gate, steady: bool) -> Plain {
    let known = known_by(run, now);
    let mut f = filter(gate, steady);
    for k in 1..=now {
        f.predict(&run.inputs[(k - 1) as usize]);
        let mut y = SVector::<f64, NY>::zeros();
        let mut fresh = [false; NY];
        for &(_, i, v) in known.iter().filter(|s| s.0 == k) {
            y[i] = v;
            fresh[i] = true;
        }
        f.update(&y, &fresh).unwrap();
    }
    f
}

fn max_diff<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    (a - b).amax()
}

#[test]
fn every_cycle_matches_the_plain_filter_rerun_with_samples_at_their_true_times() {
    const CYCLES: u64 = 120;
    // Every mode of the plain filter: no gate, the per-channel gate with re-admission, the
    // joint gate (whose memory an empty update resets), and the steady-state gain.
    let variants = [
        (Gate::Off, false),
        (Gate::PerChannel(CHI2_1DOF_999), false),
        (Gate::Joint(CHI2_999[NY - 1]), false),
        (Gate::PerChannel(CHI2_1DOF_999), true),
    ];
    for seed in [1, 2, 3, 5] {
        for (gate, steady) in variants {
            let run = schedule(seed, CYCLES);
            let mut d = Delayed::new(filter(gate, steady), channels()).unwrap();
            let mut replays = 0;
            for k in 1..=CYCLES {
                let arrived: Vec<Measurement> = run
                    .packets
                    .iter()
                    .filter(|p| p.arrives == k)
                    .map(|p| p.m)
                    .collect();
                let report = d.step(&run.inputs[(k - 1) as usize], &arrived).unwrap();
                replays += u64::from(report.replayed > 0);
                assert_eq!(d.now(), k);
                let truth = brute_force(&run, k, gate, steady);
                let dx = max_diff(d.state(), truth.state());
                let dp = max_diff(d.covariance(), truth.covariance());
                assert!(
                    dx <= 1e-12 && dp <= 1e-12,
                    "seed {seed} {gate:?} steady {steady} cycle {k}: |dx| {dx:e}, |dP| {dp:e}"
                );
                assert_eq!(
                    d.filter().rejections(),
                    truth.rejections(),
                    "seed {seed} cycle {k}"
                );
                assert_eq!(d.filter().readmissions(), truth.readmissions());
            }
            assert_eq!(d.stats().replays, replays);
            assert!(replays > 0);
            if matches!(gate, Gate::PerChannel(_)) && !steady {
                assert!(
                    d.filter().rejections()[1] > 0,
                    "seed {seed}: no spike was gated"
                );
            }
        }
    }
}

#[test]
fn every_kind_of_packet_is_counted_as_the_schedule_says() {
    const CYCLES: u64 = 400;
    for seed in [1, 2, 3, 5, 8, 13] {
        let run = schedule(seed, CYCLES);
        let mut d = Delayed::new(plain(Gate::Off), channels()).unwrap();
        for k in 1..=CYCLES {
            let arrived: Vec<Measurement> = run
                .packets
                .iter()
                .filter(|p| p.arrives == k)
                .map(|p| p.m)
                .collect();
            d.step(&run.inputs[(k - 1) as usize], &arrived).unwrap();
        }
        let arrived: Vec<&Packet> = run.packets.iter().filter(|p| p.arrives <= CYCLES).collect();
        let known = known_by(&run, CYCLES);
        for (i, &(_, period, ..)) in TIMING.iter().enumerate() {
            let s = d.stats().channels[i];
            let mine: Vec<&&Packet> = arrived.iter().filter(|p| p.m.channel == i).collect();
            let too_old = mine.iter().filter(|p| !usable(p, CYCLES)).count() as u64;
            let fused: Vec<u64> = known.iter().filter(|s| s.1 == i).map(|s| s.0).collect();
            assert_eq!(s.too_old, too_old, "seed {seed} channel {i}");
            assert_eq!(s.fused, fused.len() as u64, "seed {seed} channel {i}");
            assert_eq!(
                s.duplicates,
                mine.len() as u64 - too_old - fused.len() as u64,
                "seed {seed} channel {i}"
            );
            let delayed = fused.len() as u64
                - mine
                    .iter()
                    .filter(|p| !p.copy && usable(p, CYCLES) && p.arrives == p.m.taken)
                    .count() as u64;
            assert_eq!(s.delayed, delayed, "seed {seed} channel {i}");
            // Out of order: fused after a later-taken sample of the channel was fused.
            let mut order: Vec<&&Packet> =
                mine.iter().copied().filter(|p| usable(p, CYCLES)).collect();
            order.sort_by_key(|p| p.arrives); // stable: same-cycle packets keep sending order
            let (mut newest, mut ooo, mut filed) = (0, 0, std::collections::BTreeSet::new());
            for p in order {
                if filed.insert(p.m.taken) {
                    ooo += u64::from(p.m.taken < newest);
                    newest = newest.max(p.m.taken);
                }
            }
            assert_eq!(s.out_of_order, ooo, "seed {seed} channel {i}");
            // Lost: scheduled samples between the first and last fused samples whose cycles
            // have left the buffer, not fused (dropped, or arrived too late).
            let closed: Vec<u64> = fused
                .iter()
                .copied()
                .filter(|&c| c + L as u64 <= CYCLES)
                .collect();
            let lost = match (closed.first(), closed.last()) {
                (Some(&first), Some(&last)) => (first..last)
                    .filter(|c| c % period == 0 && !fused.contains(c))
                    .count() as u64,
                _ => 0,
            };
            let dropped_inside = run.dropped[i]
                .iter()
                .filter(|&&c| closed.first().is_some_and(|&f| c > f))
                .filter(|&&c| closed.last().is_some_and(|&l| c < l))
                .count() as u64;
            assert!(lost >= dropped_inside);
            assert_eq!(s.lost, lost, "seed {seed} channel {i}");
        }
        let t = d.stats().total();
        assert!(t.lost > 0 && t.too_old > 0 && t.out_of_order > 0 && t.duplicates > 0);
    }
}

#[test]
fn a_sample_older_than_the_buffer_is_rejected_and_counted_never_fused() {
    let mut d = DelayedKalman::<U6, NU, NY, 8>::new(plain(Gate::Off), channels_fitting(8)).unwrap();
    let mut reference = plain(Gate::Off);
    let u = SVector::<f64, NU>::new(0.1, -0.2);
    for _ in 0..20 {
        d.step(&u, &[]).unwrap();
        reference.predict(&u);
        reference.update(&SVector::zeros(), &[false; NY]).unwrap();
    }
    // Taken in cycle 13, arriving in 21: 8 cycles late, one more than the buffer holds.
    let old = Measurement {
        channel: 0,
        value: 5.0,
        taken: 13,
    };
    let report = d.step(&u, &[old]).unwrap();
    reference.predict(&u);
    reference.update(&SVector::zeros(), &[false; NY]).unwrap();
    assert_eq!((report.fused, report.rejected, report.replayed), (0, 1, 0));
    assert_eq!(d.stats().channels[0].too_old, 1);
    assert_eq!(d.stats().channels[0].fused, 0);
    assert_eq!(d.state(), reference.state());
    assert_eq!(d.covariance(), reference.covariance());
    // Seven cycles late still fits: fused by rewinding seven cycles.
    let report = d.step(&u, &[Measurement { taken: 15, ..old }]).unwrap();
    assert_eq!((report.fused, report.rejected, report.replayed), (1, 0, 7));
    assert!(d.state()[2] > 0.1, "the sample moved the body angle");
}

fn channels_fitting(l: u32) -> [Channel; NY] {
    let mut c = channels();
    c[0].latency = l - 1;
    c
}

#[test]
fn a_frame_is_stamped_with_each_channels_latency() {
    let mut d = Delayed::new(plain(Gate::Off), channels()).unwrap();
    let mut by_hand = Delayed::new(plain(Gate::Off), channels()).unwrap();
    let u = SVector::<f64, NU>::new(0.3, 0.1);
    for k in 1..=40u64 {
        let frame = SensorFrame::<NY> {
            values: [0.01 * k as f64, -0.02, 0.03, 0.5, -0.4],
            fresh: [k % 2 == 0, true, true, k % 3 != 0, k % 3 == 0],
            stamp_ns: 0,
        };
        d.step_frame(&u, &frame).unwrap();
        let arrived: Vec<Measurement> = (0..NY)
            .filter(|&i| frame.fresh[i])
            .map(|i| Measurement {
                channel: i,
                value: frame.values[i],
                taken: k.saturating_sub(u64::from(TIMING[i].0)),
            })
            .collect();
        by_hand.step(&u, &arrived).unwrap();
        assert_eq!(d.state(), by_hand.state());
    }
    // MoCap fresh in cycles 2..=10 claimed samples from before the start: too old.
    assert_eq!(d.stats().channels[0].too_old, 5);
}

#[test]
fn bad_input_is_a_typed_error_and_changes_nothing() {
    let mut d = Delayed::new(plain(Gate::Off), channels()).unwrap();
    let u = SVector::<f64, NU>::new(0.1, 0.2);
    for _ in 0..5 {
        d.step(&u, &[]).unwrap();
    }
    let before = d.clone();
    let good = Measurement {
        channel: 1,
        value: 0.1,
        taken: 6,
    };
    let cases = [
        (
            d.step(&SVector::<f64, NU>::new(0.0, f64::NAN), &[good]),
            DelayError::NonFiniteInput { input: 1 },
        ),
        (
            d.step(
                &u,
                &[
                    good,
                    Measurement {
                        channel: 0,
                        value: f64::NAN,
                        taken: 3,
                    },
                ],
            ),
            DelayError::NonFiniteMeasurement {
                channel: 0,
                taken: 3,
            },
        ),
        (
            d.step(&u, &[Measurement { channel: 5, ..good }]),
            DelayError::UnknownChannel {
                channel: 5,
                channels: 5,
            },
        ),
        (
            d.step(&u, &[Measurement { taken: 7, ..good }]),
            DelayError::FromTheFuture {
                channel: 1,
                taken: 7,
                now: 6,
            },
        ),
    ];
    for (got, want) in cases {
        assert_eq!(got, Err(want));
    }
    assert_eq!(d, before, "a refused step changed the filter");
    let frame = SensorFrame::<NY> {
        values: [f64::INFINITY; NY],
        fresh: [false, false, true, false, false],
        stamp_ns: 0,
    };
    assert_eq!(
        d.step_frame(&u, &frame),
        Err(DelayError::NonFiniteMeasurement {
            channel: 2,
            taken: 6
        })
    );
    assert!(DelayError::NonFiniteInput { input: 1 }
        .to_string()
        .contains("input 1"));
}

#[test]
fn channels_are_built_from_seconds_and_must_fit_the_buffer() {
    // Doggo's MoCap: 100 Hz, 50 ms late.
    let mocap = Channel::from_seconds(0, 0.05, 100.0, 1000.0).unwrap();
    assert_eq!((mocap.latency, mocap.period), (50, 10.0));
    let mocap = Channel::from_seconds(0, 0.05, 100.0, 200.0).unwrap();
    assert_eq!((mocap.latency, mocap.period), (10, 2.0));
    // An IMU faster than the loop is read once a cycle.
    let imu = Channel::from_seconds(3, 0.0, 2000.0, 1000.0).unwrap();
    assert_eq!(imu, Channel::ON_TIME);
    assert_eq!(
        Channel::from_seconds(3, 0.05, 0.0, 1000.0),
        Err(DelayError::BadRate {
            channel: 3,
            hz: 0.0,
        })
    );
    assert!(matches!(
        Channel::from_seconds(1, -0.01, 100.0, 1000.0),
        Err(DelayError::BadLatency { channel: 1, .. })
    ));
    assert!(matches!(
        Channel::from_seconds(1, 0.01, 100.0, f64::NAN),
        Err(DelayError::BadLoopRate { .. })
    ));
    let mut c = channels();
    c[0].latency = L as u32;
    assert_eq!(
        Delayed::new(plain(Gate::Off), c).err(),
        Some(DelayError::BufferTooShort {
            channel: 0,
            latency: 16,
            capacity: 16
        })
    );
    let mut c = channels();
    c[4].period = 0.5;
    assert!(matches!(
        Delayed::new(plain(Gate::Off), c),
        Err(DelayError::BadPeriod { channel: 4, .. })
    ));
}
