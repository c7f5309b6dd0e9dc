//! The gate rejects spikes, never the truth (issue #14): isolated outliers are rejected; an
//! outlier that persists on one channel is re-admitted after `resync_after` rejections with the
//! covariance inflated, and the estimate converges to the new truth; a jump seen at once on
//! channels measuring different things is re-admitted at once; two channels measuring the same
//! thing spiking together are still rejected.

use nalgebra::{SMatrix, SVector, Vector1};
use proptest::prelude::*;
use upright_core::kalman::{CHI2_1DOF_999, CHI2_999, DEFAULT_RESYNC_AFTER};
use upright_core::{Gate, Kalman, UpdateReport};

/// Constant velocity at 100 Hz; position (σ 0.01) and velocity (σ 0.1) measured.
type Cv = Kalman<nalgebra::U2, nalgebra::U1, nalgebra::U2>;
/// Constant velocity with the velocity measured twice (two encoders on one wheel).
type Twin = Kalman<nalgebra::U2, nalgebra::U1, nalgebra::U3>;

const SIGMA_POS: f64 = 0.01;
const SIGMA_VEL: f64 = 0.1;

fn a() -> SMatrix<f64, 2, 2> {
    SMatrix::<f64, 2, 2>::new(1.0, 0.01, 0.0, 1.0)
}
fn b() -> SMatrix<f64, 2, 1> {
    SMatrix::<f64, 2, 1>::new(0.5e-4, 0.01)
}
fn q() -> SMatrix<f64, 2, 2> {
    SMatrix::from_diagonal(&SVector::<f64, 2>::new(1e-6, 1e-4))
}

fn cv(gate: Gate, steady: bool) -> Cv {
    let c = SMatrix::<f64, 2, 2>::identity();
    let r = SMatrix::from_diagonal(&SVector::<f64, 2>::new(
        SIGMA_POS * SIGMA_POS,
        SIGMA_VEL * SIGMA_VEL,
    ));
    let f = if steady {
        Cv::steady_state(a(), b(), c, q(), r, SVector::zeros())
    } else {
        Cv::new(
            a(),
            b(),
            c,
            q(),
            r,
            SVector::zeros(),
            SMatrix::identity() * 1e-2,
        )
    };
    settle(f.unwrap().with_gate(gate))
}

/// Runs `f` on noiseless zeros until its covariance has settled.
fn settle<const NY: usize>(
    mut f: Kalman<nalgebra::U2, nalgebra::U1, nalgebra::Const<NY>>,
) -> Kalman<nalgebra::U2, nalgebra::U1, nalgebra::Const<NY>> {
    for _ in 0..500 {
        step(&mut f, [0.0; NY]);
    }
    f
}

fn step<const NY: usize>(
    f: &mut Kalman<nalgebra::U2, nalgebra::U1, nalgebra::Const<NY>>,
    y: [f64; NY],
) -> UpdateReport {
    f.predict(&Vector1::zeros());
    f.update(&SVector::<f64, NY>::from(y), &[true; NY]).unwrap()
}

fn twin() -> Twin {
    let mut c = SMatrix::<f64, 3, 2>::zeros();
    c[(0, 0)] = 1.0;
    c[(1, 1)] = 1.0;
    c[(2, 1)] = 1.0;
    let r = SMatrix::from_diagonal(&SVector::<f64, 3>::new(
        SIGMA_POS * SIGMA_POS,
        SIGMA_VEL * SIGMA_VEL,
        SIGMA_VEL * SIGMA_VEL,
    ));
    let f = Twin::new(
        a(),
        b(),
        c,
        q(),
        r,
        SVector::zeros(),
        SMatrix::identity() * 1e-2,
    );
    settle(f.unwrap().with_gate(Gate::PerChannel(CHI2_1DOF_999)))
}

#[test]
fn a_spike_train_is_rejected_and_never_readmitted() {
    let mut f = cv(Gate::PerChannel(CHI2_1DOF_999), false);
    // A spike every other sample on the velocity channel, of either sign, for 200 cycles:
    // never `resync_after` in a row, so every one is a spike.
    let mut spikes = 0;
    for k in 0..200 {
        let spike = if k % 2 == 0 {
            0.0
        } else {
            50.0 * SIGMA_VEL * (-1f64).powi(k / 2)
        };
        let report = step(&mut f, [0.0, spike]);
        assert_eq!(report.readmitted, 0, "cycle {k}: {report:?}");
        if spike != 0.0 {
            spikes += 1;
            assert_eq!(report.rejected, 1, "cycle {k}: {report:?}");
        }
    }
    assert_eq!(f.rejections()[1], spikes);
    assert_eq!(f.readmissions().as_slice(), &[0, 0]);
    assert!(f.state().amax() < 1e-9, "spikes leaked: {}", f.state());
}

#[test]
fn a_step_one_channel_sees_is_readmitted_after_resync_after_rejections_and_converges() {
    for steady in [false, true] {
        let mut f = cv(Gate::PerChannel(CHI2_1DOF_999), steady);
        // The position jumps by 100 σ and stays there; the velocity sensor sees nothing.
        let reports: Vec<UpdateReport> = (0..40).map(|_| step(&mut f, [1.0, 0.0])).collect();
        let n = DEFAULT_RESYNC_AFTER as usize;
        for (k, r) in reports.iter().take(n).enumerate() {
            assert_eq!(
                (r.rejected, r.readmitted),
                (1, 0),
                "steady {steady}, cycle {k}"
            );
        }
        assert_eq!(
            (reports[n].rejected, reports[n].readmitted, reports[n].used),
            (0, 1, 2),
            "steady {steady}: the sample after {n} rejections"
        );
        // Inflated, the filter believes the re-admitted sample at once, and then stays with
        // the truth: nothing is rejected again.
        assert!(
            reports[n + 1..].iter().all(|r| r.rejected == 0),
            "steady {steady}: {reports:?}"
        );
        let error = (f.state()[0] - 1.0).abs();
        assert!(error < 3.0 * SIGMA_POS, "steady {steady}: off by {error}");
        assert_eq!(f.rejections()[0], DEFAULT_RESYNC_AFTER);
        assert!(f.readmissions()[0] >= 1);
        if !steady {
            assert!(f.covariance().iter().all(|p| p.is_finite()));
        }
    }
}

#[test]
fn a_jump_on_channels_measuring_different_things_is_admitted_at_once() {
    let mut f = cv(Gate::PerChannel(CHI2_1DOF_999), false);
    let report = step(&mut f, [1.0, 20.0]);
    assert_eq!(
        report,
        UpdateReport {
            used: 2,
            rejected: 0,
            missing: 0,
            readmitted: 2
        }
    );
    assert!(
        (f.state()[0] - 1.0).abs() < 3.0 * SIGMA_POS,
        "{}",
        f.state()
    );
    assert!(
        (f.state()[1] - 20.0).abs() < 3.0 * SIGMA_VEL,
        "{}",
        f.state()
    );
    // The truth continues from there (velocity 20): the next sample is within the gate.
    let next = step(&mut f, [1.2, 20.0]);
    assert_eq!((next.rejected, next.readmitted), (0, 0), "{next:?}");
}

#[test]
fn two_channels_measuring_one_thing_spiking_together_are_rejected() {
    let mut f = twin();
    let report = step(&mut f, [0.0, 5.0, 5.0]);
    assert_eq!((report.rejected, report.readmitted), (2, 0), "{report:?}");
    assert!(f.state().amax() < 1e-9);
    // With a third, different witness it is a jump.
    let report = step(&mut f, [1.0, 5.0, 5.0]);
    assert_eq!((report.rejected, report.readmitted), (0, 3), "{report:?}");
}

#[test]
fn readmission_can_be_turned_off() {
    let mut f = cv(Gate::PerChannel(CHI2_1DOF_999), false)
        .with_resync_after(u32::MAX)
        .with_jump_channels(u32::MAX);
    for _ in 0..50 {
        let report = step(&mut f, [1.0, 20.0]);
        assert_eq!((report.rejected, report.readmitted), (2, 0));
    }
    assert!(f.state().amax() < 1e-9);
}

#[test]
fn the_joint_gate_readmits_a_persistent_jump() {
    let mut f = cv(Gate::Joint(CHI2_999[1]), false).with_resync_after(2);
    let reports: Vec<UpdateReport> = (0..10).map(|_| step(&mut f, [1.0, 0.0])).collect();
    assert_eq!(reports[0].rejected, 2);
    assert_eq!(reports[1].rejected, 2);
    assert_eq!((reports[2].rejected, reports[2].readmitted), (0, 2));
    assert!(reports[3..].iter().all(|r| r.rejected == 0), "{reports:?}");
    assert!(
        (f.state()[0] - 1.0).abs() < 3.0 * SIGMA_POS,
        "{}",
        f.state()
    );
}

/// The settled per-channel-gated filter, built once for all proptest cases.
fn settled() -> Cv {
    static SETTLED: std::sync::OnceLock<Cv> = std::sync::OnceLock::new();
    SETTLED
        .get_or_init(|| cv(Gate::PerChannel(CHI2_1DOF_999), false))
        .clone()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Spikes of any size beyond the gate, each followed by at least one normal sample, are
    /// all rejected and none is re-admitted; the estimate stays where the normal samples are.
    #[test]
    fn isolated_spikes_are_all_rejected(
        pattern in prop::collection::vec((prop::bool::ANY, 4.0f64..1e6, prop::bool::ANY), 1..40),
        channel in 0usize..2,
    ) {
        let mut f = settled();
        let sigma = [SIGMA_POS, SIGMA_VEL][channel];
        for (spiked, size, sign) in pattern {
            let mut y = [0.0; 2];
            if spiked {
                // At least 8 σ of the measurement noise alone, so well beyond the 3.29 σ gate.
                y[channel] = if sign { size } else { -size } * sigma * 2.0;
            }
            let report = step(&mut f, y);
            prop_assert_eq!(report.readmitted, 0);
            prop_assert_eq!(report.rejected, u32::from(spiked));
            if spiked {
                prop_assert_eq!(step(&mut f, [0.0; 2]).rejected, 0);
            }
        }
        prop_assert!(f.state().amax() < 1e-9);
    }

    /// A step of any size beyond the gate on one channel is rejected exactly `resync_after`
    /// times, then re-admitted, and the estimate reaches it.
    #[test]
    fn a_persistent_step_is_readmitted_after_resync_after(
        size in 10.0f64..1e6,
        sign in prop::bool::ANY,
        resync_after in 1u32..6,
    ) {
        let mut f = settled().with_resync_after(resync_after);
        let target = if sign { size } else { -size } * SIGMA_POS;
        let mut rejected = 0;
        for _ in 0..20 {
            rejected += step(&mut f, [target, 0.0]).rejected;
        }
        prop_assert_eq!(rejected, resync_after);
        let error = (f.state()[0] - target).abs();
        prop_assert!(error < 3.0 * SIGMA_POS, "off by {}", error);
    }
}
