//! Doggo's leg bent at the knee (one side of its five-bar: a 0.162 m lower link from the foot to
//! the knee, a 0.09 m upper link from the knee to the hip), against a hand-derived Lagrangian
//! model of the same three-link chain pinned at the foot: the torque that holds the body, and
//! the linearization's unstable poles, printed beside the report's printed model (15.2 and
//! 4.3 rad/s).
//!
//! The URDF is written here with the bend in its joint origins, so the zero state is the bent
//! posture with the body upright and the centre of mass over the foot: only the knee then needs
//! a torque, the weight above it times the knee's offset from the line foot–hip.

use nalgebra::{DMatrix, Matrix3};
use upright_sim::doggo_model::{doggo_holding_torque, doggo_linearization_at, REPORT_A};
use upright_sim::{Doggo, DoggoConfig};

const G: f64 = 9.81;
/// Foot to knee and knee to hip (m): Doggo's five-bar links (robots/README.md).
const LENGTHS: [f64; 2] = [0.162, 0.09];
/// Shank, thigh, body (kg): the embedded doggo.urdf's.
const MASSES: [f64; 3] = [0.12, 0.16, 2.5];
/// The body's centre of mass above the hip (m) and its inertia about it (kg·m²).
const BODY_COM: f64 = 0.15;
const BODY_IYY: f64 = 0.0354;
/// The report's A-matrix conversion, A per N·m.
const AMPS_PER_NM: f64 = 39.5388;

/// Absolute link angles from vertical (shank, thigh; the body is upright) that put the knee
/// `knee_x` ahead of the foot and the whole centre of mass over it.
fn posture(knee_x: f64) -> [f64; 2] {
    let [l1, l2] = LENGTHS;
    let [m1, m2, m3] = MASSES;
    let shank = (knee_x / l1).asin();
    let k1 = m1 * l1 / 2.0 + l1 * (m2 + m3);
    let k2 = m2 * l2 / 2.0 + l2 * m3;
    [shank, (-shank.sin() * k1 / k2).asin()]
}

/// The URDF of the bent leg: the joint origins' pitch puts each link at its posture angle.
fn bent_urdf(knee_x: f64) -> String {
    let [l1, l2] = LENGTHS;
    let [m1, m2, m3] = MASSES;
    let [a1, a2] = posture(knee_x);
    let rod = |m: f64, l: f64| m * l * l / 12.0;
    let (i1, i2) = (rod(m1, l1), rod(m2, l2));
    let link = |name: &str, z: f64, m: f64, iyy: f64| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0 0 {z}"/><mass value="{m}"/>
<inertia ixx="{iyy}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="0.00001"/></inertial></link>"#
        )
    };
    let joint = |name: &str, kind: &str, parent: &str, child: &str, z: f64, pitch: f64| {
        format!(
            r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
<origin xyz="0 0 {z}" rpy="0 {pitch} 0"/><axis xyz="0 1 0"/>
<limit lower="-2.0" upper="2.0" effort="1.0117" velocity="30"/></joint>"#
        )
    };
    [
        r#"<?xml version="1.0"?><robot name="doggo"><link name="world"/>"#.to_string(),
        link("shank", l1 / 2.0, m1, i1),
        link("thigh", l2 / 2.0, m2, i2),
        link("body", BODY_COM, m3, BODY_IYY),
        joint("foot", "continuous", "world", "shank", 0.0, a1),
        joint("knee", "revolute", "shank", "thigh", l1, a2 - a1),
        joint("hip", "revolute", "thigh", "body", l2, -a2),
        "</robot>".to_string(),
    ]
    .concat()
}

/// Hand-derived truth: (knee holding torque, unstable poles fastest first) of the chain in
/// absolute angles q = (shank, thigh, body), V = g Σ m z, generalized joint torques constant.
fn lagrangian(knee_x: f64) -> (f64, Vec<f64>) {
    let [l1, l2] = LENGTHS;
    let [m1, m2, m3] = MASSES;
    let [a1, a2] = posture(knee_x);
    let angle = [a1, a2, 0.0];
    let length = [l1, l2, 0.0];
    let com = [l1 / 2.0, l2 / 2.0, BODY_COM];
    let mass = MASSES;
    let own = [m1 * l1 * l1 / 12.0, m2 * l2 * l2 / 12.0, BODY_IYY];
    let beyond = [m2 + m3, m3, 0.0];
    // First moment each link's angle carries: its own mass at its CoM plus all mass beyond it.
    let k: [f64; 3] = std::array::from_fn(|j| mass[j] * com[j] + length[j] * beyond[j]);
    let m = Matrix3::from_fn(|i, j| {
        if i == j {
            own[i] + mass[i] * com[i] * com[i] + length[i] * length[i] * beyond[i]
        } else {
            let (lo, hi) = (i.min(j), i.max(j));
            length[lo] * k[hi] * (angle[lo] - angle[hi]).cos()
        }
    });
    // Stiffness: −∂²V/∂q² (V's Hessian is diagonal, −g cos q_j k_j).
    let stiffness = Matrix3::from_fn(|i, j| {
        if i == j {
            G * angle[i].cos() * k[i]
        } else {
            0.0
        }
    });
    let system = m.try_inverse().expect("mass matrix") * stiffness;
    let mut poles: Vec<f64> = system
        .complex_eigenvalues()
        .iter()
        .filter(|l| l.re > 0.0)
        .map(|l| l.re.sqrt())
        .collect();
    poles.sort_by(|a, b| b.total_cmp(a));
    (G * a1.sin() * k[0], poles)
}

/// Unstable poles of a continuous A, fastest first.
fn unstable(a: &DMatrix<f64>) -> Vec<f64> {
    let mut poles: Vec<f64> = a
        .clone()
        .complex_eigenvalues()
        .iter()
        .filter(|l| l.re > 1e-6)
        .map(|l| l.re)
        .collect();
    poles.sort_by(|a, b| b.total_cmp(a));
    poles
}

/// The simulated bent leg: its holding torque, residual accelerations and unstable poles.
fn simulated(knee_x: f64, tag: &str) -> ([f64; 2], [f64; 3], Vec<f64>) {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("doggo_{tag}.urdf"));
    std::fs::write(&path, bent_urdf(knee_x)).expect("write the bent URDF");
    let config = DoggoConfig {
        urdf: Some(path),
        ..DoggoConfig::default()
    };
    let mut doggo = Doggo::doggo(&config).expect("bent Doggo builds");
    let plant = doggo.plant_mut();
    let (torque, residual) = doggo_holding_torque(plant);
    let model = doggo_linearization_at(plant, torque);
    (torque, residual, unstable(&model.a))
}

#[test]
fn the_bent_leg_holds_its_body_with_the_knee_torque_and_linearizes_as_its_lagrangian() {
    let report = unstable(&DMatrix::from_fn(6, 6, |i, j| REPORT_A[i][j]));
    println!("report's printed model: unstable poles {report:.2?} rad/s");
    for (knee_x, tag) in [(0.0, "straight"), (0.01, "bent10"), (0.03, "bent31")] {
        let (torque, residual, poles) = simulated(knee_x, tag);
        let (knee_truth, truth) = lagrangian(knee_x);
        println!(
            "knee {knee_x:.3} m ahead of the foot: hold {:.4} N·m ({:.2} A) knee, {:.1e} hip; \
             sim poles {poles:.2?}, Lagrangian {truth:.2?}",
            torque[0],
            torque[0] * AMPS_PER_NM,
            torque[1],
        );
        // The posture is an equilibrium: the two torques cancel all three accelerations.
        assert!(residual.iter().all(|r| r.abs() < 1e-3), "{residual:?}");
        assert!((torque[0] - knee_truth).abs() <= 0.005 * knee_truth.abs() + 1e-6);
        assert!(
            torque[1].abs() < 1e-4,
            "the upright body needs no hip torque"
        );
        assert_eq!(poles.len(), 3, "three unstable modes: {poles:?}");
        for (s, t) in poles.iter().zip(&truth) {
            assert!((s - t).abs() < 0.01 * t, "sim {s} against Lagrangian {t}");
        }
    }
}

/// The steady-state discrete LQR gain by Riccati iteration (the report's Q and R).
fn dlqr(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> DMatrix<f64> {
    let gain = |p: &DMatrix<f64>| {
        let s = r + b.transpose() * p * b;
        s.try_inverse().expect("R + BᵀPB invertible") * b.transpose() * p * a
    };
    let mut p = q.clone();
    for _ in 0..100_000 {
        let next = q + a.transpose() * &p * (a - b * gain(&p));
        let done = (&next - &p).norm() < 1e-10 * next.norm();
        p = next;
        if done {
            break;
        }
    }
    gain(&p)
}

/// The state vector [θ1 θ2 φ θ̇1 θ̇2 φ̇].
fn vector(s: &upright_sim::DoggoState) -> nalgebra::DVector<f64> {
    nalgebra::DVector::from_vec(vec![
        s.theta[0],
        s.theta[1],
        s.phi,
        s.theta_rate[0],
        s.theta_rate[1],
        s.phi_rate,
    ])
}

/// Largest initial body tilt (rad, to 0.0002) the report's LQR on exact state, no delay, brings
/// back with each motor's total current (holding plus feedback) within `limit` A.
fn recoverable_tilt(knee_x: f64, tag: &str, limit: f64) -> f64 {
    use upright_sim::DoggoState;
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("doggo_{tag}.urdf"));
    std::fs::write(&path, bent_urdf(knee_x)).expect("write the bent URDF");
    let config = DoggoConfig {
        urdf: Some(path),
        ..DoggoConfig::default()
    };
    let mut doggo = Doggo::doggo(&config).expect("bent Doggo builds");
    let plant = doggo.plant_mut();
    let (hold, _) = doggo_holding_torque(plant);
    let dt = 1.0 / config.control_hz;
    let model = upright_sim::doggo_model::doggo_discrete_model_at(plant, dt, AMPS_PER_NM, hold);
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
        1000.0, 1.0, 1.0, 1.0, 1.0, 1.0,
    ]));
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![100.0, 100.0]));
    let k = dlqr(&model.ad, &model.bd, &q, &r);
    let mut balances = |tilt: f64| {
        let mut s = DoggoState {
            phi: tilt,
            ..DoggoState::default()
        };
        for _ in 0..600 {
            let amps = -(&k * vector(&s));
            let torque: [f64; 2] = std::array::from_fn(|i| {
                (hold[i] * AMPS_PER_NM + amps[i]).clamp(-limit, limit) / AMPS_PER_NM
            });
            s = plant.advance_state(&s, torque, dt);
            let fallen = s.phi.abs() > 0.4 || s.theta.iter().any(|t| t.abs() > 1.0);
            if fallen || !s.phi.is_finite() {
                return false;
            }
        }
        vector(&s).norm() < 0.01
    };
    let (mut lo, mut hi) = (0.0, 0.2);
    while hi - lo > 2e-4 {
        let mid = 0.5 * (lo + hi);
        if balances(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn a_knee_bent_past_what_the_current_limit_holds_cannot_stand_and_none_recovers_a_twentieth_radian()
{
    for (knee_x, tag) in [
        (0.0, "t_straight"),
        (0.01, "t_bent10"),
        (0.02, "t_bent21"),
        (0.03, "t_bent31"),
    ] {
        let tilts = [20.0, 40.0].map(|limit| recoverable_tilt(knee_x, tag, limit));
        println!(
            "knee {knee_x:.3} m: recoverable tilt {:.4} rad at 20 A, {:.4} rad at 40 A",
            tilts[0], tilts[1]
        );
        let (hold, _) = lagrangian(knee_x);
        if hold * AMPS_PER_NM > 20.0 {
            assert_eq!(
                tilts[0],
                0.0,
                "a {:.1} A hold is beyond 20 A",
                hold * AMPS_PER_NM
            );
        } else {
            assert!(tilts[0] > 0.0, "holdable within 20 A, it stands");
        }
        assert!(tilts.iter().all(|t| *t < 0.05), "{tilts:?}");
    }
}

#[test]
fn the_shipped_doggo_is_the_ten_degree_bend_and_its_poles_print_beside_the_reports() {
    // robots/doggo.urdf: the shank leans 0.060170 rad, the knee 9.74 mm ahead of the foot.
    let knee_x = LENGTHS[0] * 0.060170_f64.sin();
    let mut doggo = Doggo::doggo(&DoggoConfig::default()).expect("default Doggo builds");
    let plant = doggo.plant_mut();
    let hold = plant.holding_torque();
    let poles = unstable(&upright_sim::doggo_linearization(plant).a);
    let (knee_truth, truth) = lagrangian(knee_x);
    let report = unstable(&DMatrix::from_fn(6, 6, |i, j| REPORT_A[i][j]));
    println!(
        "robots/doggo.urdf: hold {:.4} N·m = {:.2} A (Lagrangian {knee_truth:.4} N·m); \
         unstable poles {poles:.2?} rad/s (Lagrangian {truth:.2?}); report's {report:.2?}",
        hold[0],
        plant.holding_current()[0],
    );
    assert!((hold[0] - knee_truth).abs() < 0.005 * knee_truth);
    assert_eq!((poles.len(), report.len()), (3, 2));
    for (s, t) in poles.iter().zip(&truth) {
        assert!((s - t).abs() < 0.01 * t, "sim {s} against Lagrangian {t}");
    }
}

#[test]
fn a_urdf_whose_posture_tilts_the_body_is_refused_by_name() {
    let tilted =
        upright_sim::doggo::DOGGO_URDF.replace(r#"rpy="0 0.114363 0""#, r#"rpy="0 0.2 0""#);
    assert_ne!(
        tilted,
        upright_sim::doggo::DOGGO_URDF,
        "the hip origin's pitch was found"
    );
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("doggo_tilted.urdf");
    std::fs::write(&path, tilted).expect("write the tilted URDF");
    let config = DoggoConfig {
        urdf: Some(path),
        ..DoggoConfig::default()
    };
    let err = Doggo::doggo(&config).err().expect("refused");
    assert!(err.to_string().contains("pitch"), "{err}");
}
