//! Doggo's leg bent at the knee (one side of its five-bar: a 0.162 m lower link from the foot to
//! the knee, a 0.09 m upper link from the knee to the hip), against a hand-derived Lagrangian
//! model of the same three-link chain pinned at the foot: the torque that holds the body, and
//! the linearization's unstable poles, printed beside the report's printed model (15.2 and
//! 4.3 rad/s).
//!
//! The URDF is written here with the bend in its joint origins, so the zero state is the bent
//! posture with the body upright and the centre of mass over the foot: only the knee then needs
//! a torque, the weight above it times the knee's offset from the line foot–hip.
//!
//! Each leg is a robot file in the test's temporary folder: robots/doggo.toml pointed at the
//! bent URDF, run by the generic simulation.

mod support;

use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, Matrix3};
use upright_robot::RobotConfig;
use upright_sim::{FilePlant, RobotSim};

/// The report's A (6 × 6, row-major), printed beside the simulation's poles.
const REPORT_A: [[f64; 6]; 6] = [
    [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    [125.0, 125.0, -33.0, 0.0, 0.0, 0.0],
    [125.0, 125.0, -33.0, 0.0, 0.0, 0.0],
    [64.0, 64.0, 0.0, 0.0, 0.0, 0.0],
];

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

/// A robot file for the URDF text `urdf`, in the test's temporary folder as `doggo_<tag>`:
/// robots/doggo.toml pointed at it, with no holding current and the drives' current limit out of
/// the way (the tests below add the hold and clip the current themselves).
struct TempRobot {
    urdf: PathBuf,
    config: RobotConfig,
}

impl TempRobot {
    fn new(urdf: &str, tag: &str) -> Self {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
        let path = dir.join(format!("doggo_{tag}.urdf"));
        std::fs::write(&path, urdf).expect("write the bent URDF");
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/doggo.toml");
        let text = std::fs::read_to_string(file).expect("robots/doggo.toml reads");
        let from = "urdf = \"doggo.urdf\"";
        assert!(text.contains(from));
        let text = text.replacen(from, &format!("urdf = \"doggo_{tag}.urdf\""), 1);
        let at = dir.join(format!("doggo_{tag}.toml"));
        let config = RobotConfig::from_str_at(&text, &at).unwrap_or_else(|e| panic!("{e}"));
        let mut robot = Self { urdf: path, config };
        for a in &mut robot.config.actuators {
            a.hold_current = 0.0;
            a.limit = 1e6;
        }
        robot
    }

    /// The file with each actuator's `hold_current` the current of `torque` (N·m).
    fn holding(&self, torque: [f64; 2]) -> RobotConfig {
        let mut config = self.config.clone();
        for (a, t) in config.actuators.iter_mut().zip(torque) {
            a.hold_current = t * AMPS_PER_NM;
        }
        config
    }
}

impl Drop for TempRobot {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.urdf);
    }
}

/// The physics step the simulation of `config` runs at its loop rate (s).
fn physics_dt(config: &RobotConfig) -> f64 {
    let rate = *config.loop_.rate_hz.get_ref();
    upright_sim::Timing::new(rate, 1e-3)
        .expect("timing")
        .physics_dt
}

/// Unstable poles (1/s, fastest first) of a sampled model: ln|λ| / dt of each mode that grows.
fn unstable_sampled(model: &upright_sim::DiscreteLinearModel) -> Vec<f64> {
    let mut poles: Vec<f64> = model
        .ad
        .complex_eigenvalues()
        .iter()
        .map(|l| l.norm().ln() / model.dt)
        .filter(|p| *p > 1e-3)
        .collect();
    poles.sort_by(|a, b| b.total_cmp(a));
    poles
}

/// The simulated bent leg: its holding torque, residual accelerations and the unstable poles of
/// its model sampled about that holding torque.
fn simulated(knee_x: f64, tag: &str) -> ([f64; 2], [f64; 3], Vec<f64>) {
    let robot = TempRobot::new(&bent_urdf(knee_x), tag);
    let mut plant = FilePlant::new(&robot.config, physics_dt(&robot.config)).expect("builds");
    let (torque, residual) = support::holding_torque(&mut plant, AMPS_PER_NM);
    let mut sim = RobotSim::new(&robot.holding(torque)).expect("bent Doggo builds");
    (torque, residual, unstable_sampled(&sim.linearize()))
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

/// Largest initial body tilt (rad, to 0.0002) the report's LQR on exact state, no delay, brings
/// back with each motor's total current (holding plus feedback) within `limit` A.
fn recoverable_tilt(knee_x: f64, tag: &str, limit: f64) -> f64 {
    let robot = TempRobot::new(&bent_urdf(knee_x), tag);
    let mut plant = FilePlant::new(&robot.config, physics_dt(&robot.config)).expect("builds");
    let (hold, _) = support::holding_torque(&mut plant, AMPS_PER_NM);
    // The sampled model about the holding torque, its inputs (torques) turned into currents.
    let mut model = RobotSim::new(&robot.holding(hold))
        .expect("bent Doggo builds")
        .linearize();
    model.bd /= AMPS_PER_NM;
    let q = support::diag(&[1000.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
    let r = support::diag(&[100.0, 100.0]);
    let k = dlqr(&model.ad, &model.bd, &q, &r);
    // Without a holding current of its own: the commands below are the whole current.
    let mut sim = RobotSim::new(&robot.config).expect("bent Doggo builds");
    let mut balances = |tilt: f64| {
        sim.plant_mut().set_state(&[0.0, 0.0, tilt, 0.0, 0.0, 0.0]);
        for _ in 0..600 {
            let x = nalgebra::DVector::from_vec(sim.plant().state());
            let amps = -(&k * x);
            let current: [f64; 2] =
                std::array::from_fn(|i| (hold[i] * AMPS_PER_NM + amps[i]).clamp(-limit, limit));
            sim.advance(&current, true).expect("stays finite");
            let s = sim.plant().state();
            let fallen = s[2].abs() > 0.4 || s[..2].iter().any(|t| t.abs() > 1.0);
            if fallen || !s[2].is_finite() {
                return false;
            }
        }
        nalgebra::DVector::from_vec(sim.plant().state()).norm() < 0.01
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
    let config = support::robot("doggo.toml");
    let mut free = config.clone();
    for a in &mut free.actuators {
        a.hold_current = 0.0;
        a.limit = 1e6;
    }
    let mut plant = FilePlant::new(&free, physics_dt(&free)).expect("Doggo's files build");
    let (hold, _) = support::holding_torque(&mut plant, AMPS_PER_NM);
    // robots/doggo.toml's hold_current, the design's and the ODrive backend's, is that torque.
    let file_hold = config.actuators[0].hold_current / AMPS_PER_NM;
    let poles = unstable_sampled(&RobotSim::new(&config).expect("builds").linearize());
    let (knee_truth, truth) = lagrangian(knee_x);
    let report = unstable(&DMatrix::from_fn(6, 6, |i, j| REPORT_A[i][j]));
    println!(
        "robots/doggo.urdf: hold {:.4} N·m = {:.2} A (the file's {file_hold:.4} N·m; Lagrangian \
         {knee_truth:.4} N·m); unstable poles {poles:.3?} 1/s (Lagrangian {truth:.3?}); report's \
         {report:.2?}",
        hold[0],
        hold[0] * AMPS_PER_NM,
    );
    assert!((hold[0] - knee_truth).abs() < 0.005 * knee_truth);
    assert!((file_hold - knee_truth).abs() < 0.005 * knee_truth);
    assert_eq!((poles.len(), report.len()), (3, 2));
    for (s, t) in poles.iter().zip(&truth) {
        assert!((s - t).abs() < 0.01 * t, "sim {s} against Lagrangian {t}");
    }
}

/// φ is the body's own pitch in the files' state: a URDF whose joint origins tilt the body at
/// zero joint angles (the dedicated plant refused it, its φ being the joints' sum) is built,
/// and its zero state turns the passive foot so that the body stands upright.
#[test]
fn a_urdf_whose_posture_tilts_the_body_keeps_phi_the_bodys_pitch() {
    let shipped = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/doggo.urdf"
    ))
    .expect("robots/doggo.urdf reads");
    let tilted = shipped.replace(r#"rpy="0 0.114363 0""#, r#"rpy="0 0.2 0""#);
    assert_ne!(tilted, shipped, "the hip origin's pitch was found");
    let robot = TempRobot::new(&tilted, "tilted");
    let mut plant = FilePlant::new(&robot.config, physics_dt(&robot.config)).expect("builds");
    for phi in [0.0, 0.1] {
        plant.set_state(&[0.0, 0.0, phi, 0.0, 0.0, 0.0]);
        let (pitch, _) = plant.link_motion("body").expect("the body link");
        println!("φ = {phi}: the body's pitch {pitch:.6} rad");
        assert!((pitch - phi).abs() < 1e-5, "{pitch} for φ = {phi}");
        assert!((plant.state()[2] - phi).abs() < 1e-6, "{:?}", plant.state());
    }
}
