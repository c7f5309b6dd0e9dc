//! Doggo is a triple pendulum pinned at the foot: held in its standing posture by the motors'
//! constant holding torques (which do not change its stiffness in absolute link angles), its
//! linearization must grow at the rate that pendulum's equations give from the URDF alone; with
//! its ODrive axes idle (zero current) its fall must neither gain nor lose mechanical energy.
//! Doggo is its files (robots/doggo.toml and doggo.urdf) in the generic simulation.

mod support;

use nalgebra::{DMatrix, DVector};
use upright_sim::{RobotDescription, RobotSim};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/doggo.urdf");
const G: f64 = 9.81;

/// The chain from the foot up: each link's mass, centre-of-mass height above its joint along
/// the link, pitch inertia about its centre of mass, the height of the next joint above its own,
/// and the link's absolute angle from vertical in the standing posture (the joint origins'
/// pitches summed from the foot: the bent knee is in them).
fn chain() -> Vec<(f64, f64, f64, f64, f64)> {
    let d = RobotDescription::load(URDF).expect("robots/doggo.urdf is valid");
    let joint_height = |name: &str| d.find_joint(name).expect("joint").origin.xyz.0[2];
    let pitch = |name: &str| d.find_joint(name).expect("joint").origin.rpy.0[1];
    let links = [
        ("shank", "foot", "knee"),
        ("thigh", "knee", "hip"),
        ("body", "hip", ""),
    ];
    let mut angle = 0.0;
    links
        .iter()
        .map(|(link, own, next)| {
            angle += pitch(own);
            let l = d
                .robot
                .links
                .iter()
                .find(|l| l.name == *link)
                .expect("link");
            let height = if next.is_empty() {
                0.0
            } else {
                joint_height(next)
            };
            let i = &l.inertial;
            (
                i.mass.value,
                i.origin.xyz.0[2],
                i.inertia.iyy,
                height,
                angle,
            )
        })
        .collect()
}

/// λ of the fastest mode of M a'' = K a about the standing posture, in absolute link angles a:
/// to first order link k's rotation moves link i's centre of mass by r_ik a_k across link k
/// (at link k's posture angle α_k), with r_ik the distance of the centre of mass from joint i
/// for k = i and link k's length for k < i, and lowers it by ½ r_ik cos α_k a_k², so
/// M_ab = Σ_i m_i r_ia r_ib cos(α_a − α_b) (+ the inertias) and K = diag(g cos α_k Σ_i m_i r_ik).
fn triple_pendulum_growth_rate() -> f64 {
    let links = chain();
    let n = links.len();
    let r = |i: usize, k: usize| match k.cmp(&i) {
        std::cmp::Ordering::Less => links[k].3,
        std::cmp::Ordering::Equal => links[i].1,
        std::cmp::Ordering::Greater => 0.0,
    };
    let mut m: DMatrix<f64> = DMatrix::zeros(n, n);
    let mut k: DVector<f64> = DVector::zeros(n);
    for (i, link) in links.iter().enumerate() {
        m[(i, i)] += link.2;
        for a in 0..n {
            k[a] += G * link.0 * r(i, a) * links[a].4.cos();
            for b in 0..n {
                m[(a, b)] += link.0 * r(i, a) * r(i, b) * (links[a].4 - links[b].4).cos();
            }
        }
    }
    let minv_k = m.try_inverse().expect("positive definite") * DMatrix::from_diagonal(&k);
    let fastest = minv_k
        .complex_eigenvalues()
        .iter()
        .map(|e| e.re)
        .fold(f64::NEG_INFINITY, f64::max);
    fastest.sqrt()
}

#[test]
fn linearization_grows_as_the_free_triple_pendulum() {
    let expected = triple_pendulum_growth_rate();
    let mut bot = RobotSim::new(&support::robot("doggo.toml")).expect("Doggo's files build");
    // About the standing posture under the file's holding current, sampled at the loop rate:
    // the fastest mode's growth ln|λ| / dt.
    let model = bot.linearize();
    let sim = model
        .ad
        .complex_eigenvalues()
        .iter()
        .map(|e| e.norm().ln() / model.dt)
        .fold(f64::NEG_INFINITY, f64::max);
    let err = (sim - expected).abs() / expected;
    println!(
        "growth rate: sim {sim:.3} 1/s, triple pendulum {expected:.3} 1/s ({:.2} %)",
        100.0 * err
    );
    assert!(err < 0.01, "sim {sim:.3} vs {expected:.3}");
}

#[test]
fn motors_off_fall_keeps_its_mechanical_energy() {
    let mut config = support::robot("doggo.toml");
    config.set_rate_hz(1000.0);
    config.sim.initial_pitch = 0.05;
    let mut bot = RobotSim::new(&config).expect("Doggo's files build");
    let start = bot.plant().world().mechanical_energy();
    let mut potential_lost = 0.0;
    let mut drift: f64 = 0.0;
    // Until the leg's tilt at the foot reaches 0.5 rad, before the knee meets its stop.
    while {
        let s = bot.plant().state();
        s[2] - s[0] - s[1] < 0.5
    } {
        bot.advance(&[0.0; 2], false).expect("stays finite");
        let world = bot.plant().world();
        let now = world.mechanical_energy();
        drift = drift.max((now - start).abs());
        potential_lost = start - (now - kinetic(world));
        assert!(bot.time() < 1.0, "the leg did not fall");
    }
    println!(
        "potential energy turned to motion {potential_lost:.4} J, largest drift {drift:.2e} J"
    );
    assert!(potential_lost > 0.1, "{potential_lost} J");
    assert!(drift < 0.01 * potential_lost, "drift {drift} J");
}

fn kinetic(world: &upright_sim::RobotWorld) -> f64 {
    world
        .physics
        .bodies
        .iter()
        .filter(|(_, b)| b.is_dynamic())
        .map(|(_, b)| b.kinetic_energy() as f64)
        .sum()
}
