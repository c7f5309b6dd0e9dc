//! Shared helpers of the integration tests: the robot files, LQR design through upright-core.

#![allow(dead_code)]

pub mod leg_chain;

use nalgebra::DMatrix;
use upright_sim::{FilePlant, LinearModel};

/// Discrete LQR gain for the continuous model sampled with ZOH at `hz`, and the closed-loop
/// spectral radius.
pub fn dlqr_gain(
    model: &LinearModel,
    hz: f64,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> (DMatrix<f64>, f64) {
    let (ad, bd) = upright_core::zoh(&model.a, &model.b, 1.0 / hz).expect("ZOH of a finite model");
    let sol = upright_core::dlqr(&ad, &bd, q, r).expect("the model is stabilizable");
    (sol.k, sol.stability)
}

/// u = −K x.
pub fn feedback(k: &DMatrix<f64>, x: &[f64]) -> Vec<f64> {
    let x = DMatrix::from_column_slice(x.len(), 1, x);
    (-(k * x)).iter().copied().collect()
}

/// The robot file `robots/<file>` of the repository.
pub fn robot(file: &str) -> upright_robot::RobotConfig {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(file);
    upright_robot::RobotConfig::from_path(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// A diagonal matrix.
pub fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(v))
}

/// Discrete LQR gain on a sampled model, and the closed-loop spectral radius.
pub fn dlqr_discrete(
    model: &upright_sim::DiscreteLinearModel,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> (DMatrix<f64>, f64) {
    let sol = upright_core::dlqr(&model.ad, &model.bd, q, r).expect("the model is stabilizable");
    (sol.k, sol.stability)
}

/// [θ̈1, θ̈2, φ̈] over one physics step of Doggo's files (state [θ1 θ2 φ θ̇1 θ̇2 φ̇], two
/// current drives of `amps_per_nm` and no holding current) from rest in the zero state with
/// knee and hip torques `torque` (N·m).
fn accelerations(plant: &mut FilePlant, torque: [f64; 2], amps_per_nm: f64) -> [f64; 3] {
    plant.set_state(&[0.0; 6]);
    plant.latch(Some(&torque.map(|t| t * amps_per_nm)));
    plant.substep();
    let dt = plant.world().dt();
    let x = plant.state();
    [x[3] / dt, x[4] / dt, x[5] / dt]
}

/// Torque step of the holding-torque solve (N·m): the accelerations are affine in the torques.
const HOLD_STEP: f64 = 0.05;

/// The knee and hip torques (N·m) that hold Doggo's plant at rest in its zero state, by Newton
/// iterations on the least-squares problem (two torques for three accelerations: the residual
/// is zero only if the posture is an equilibrium), and the accelerations left at them.
pub fn holding_torque(plant: &mut FilePlant, amps_per_nm: f64) -> ([f64; 2], [f64; 3]) {
    let mut torque = [0.0; 2];
    for _ in 0..4 {
        let base = accelerations(plant, torque, amps_per_nm);
        let slope = DMatrix::from_fn(3, 2, |i, j| {
            let mut probe = torque;
            probe[j] += HOLD_STEP;
            (accelerations(plant, probe, amps_per_nm)[i] - base[i]) / HOLD_STEP
        });
        let rhs = nalgebra::DVector::from_fn(3, |i, _| -base[i]);
        let Some(inverse) = (slope.transpose() * &slope).try_inverse() else {
            break;
        };
        let step = inverse * slope.transpose() * rhs;
        torque = [torque[0] + step[0], torque[1] + step[1]];
    }
    let residual = accelerations(plant, torque, amps_per_nm);
    plant.set_state(&[0.0; 6]);
    plant.latch(None);
    (torque, residual)
}

/// Bbot's masses and lengths as robots/bbot.urdf gives them: body mass m_b, wheel mass m_w,
/// wheel spin inertia I_w, body pitch inertia about its centre of mass I_b, centre of mass above
/// the axle l (kg, kg·m², m).
pub const BBOT_BODY: (f64, f64, f64, f64, f64) = (1.2, 0.05, 4e-5, 0.005, 0.10);

/// Bbot's mechanics in closed form on wheels of rolling radius `r` (m): the wheeled inverted
/// pendulum with φ the absolute wheel angle and ψ the pitch, M = [[(m_b + 2m_w) r² + 2I_w,
/// m_b r l], [m_b r l, I_b + m_b l²]], gravity m_b g l ψ, a torque τ on each wheel (−2τ on the
/// body). State [θ = φ − ψ, ψ, θ̇, ψ̇, V] (the voltage's row and column zero), input τ (N·m).
pub fn closed_form_bbot_mechanics(r: f64) -> LinearModel {
    let (mb, mw, iw, ib, l) = BBOT_BODY;
    let g = 9.81;
    let m = DMatrix::from_row_slice(
        2,
        2,
        &[
            (mb + 2.0 * mw) * r * r + 2.0 * iw,
            mb * r * l,
            mb * r * l,
            ib + mb * l * l,
        ],
    );
    let minv = m.try_inverse().expect("positive definite");
    let grav = &minv * DMatrix::from_column_slice(2, 1, &[0.0, mb * g * l]);
    let torque = &minv * DMatrix::from_column_slice(2, 1, &[2.0, -2.0]);
    let mut a = DMatrix::zeros(5, 5);
    let mut b = DMatrix::zeros(5, 1);
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    a[(2, 1)] = grav[0] - grav[1];
    a[(3, 1)] = grav[1];
    b[(2, 0)] = torque[0] - torque[1];
    b[(3, 0)] = torque[1];
    LinearModel { a, b }
}

/// Bbot's mechanics as the simulation of robots/bbot.toml probes them (`RobotSim::mechanics`):
/// state [θ, ψ, θ̇, ψ̇, V], input a torque τ on each wheel (the two wheels' columns together).
pub fn simulated_bbot_mechanics(sim: &mut upright_sim::RobotSim) -> LinearModel {
    let mechanics = sim.mechanics();
    let each = mechanics.b.column(0) + mechanics.b.column(1);
    LinearModel {
        a: mechanics.a,
        b: DMatrix::from_column_slice(5, 1, each.as_slice()),
    }
}

/// Bbot's `mechanics` (state [θ, ψ, θ̇, ψ̇, V], input τ on each wheel) with its two XM430 servos
/// appended in closed form, as the report appended one motor state per wheel: τ = (k_t/R)·V −
/// (k_t·k_e/R)·θ̇ and V̇ = (V_bus·u/885 − V)/τ_lag, input the Goal PWM on both wheels.
pub fn with_bbot_servos(mechanics: &LinearModel) -> LinearModel {
    let p = upright_sim::Xm430Params::default();
    let (c, k) = (p.electrical_damping(), p.torque_per_volt());
    let mut a = mechanics.a.clone();
    let mut b = DMatrix::zeros(5, 1);
    for row in 0..4 {
        let per_torque = mechanics.b[(row, 0)];
        // Back-EMF is a torque −c·θ̇ on each wheel; the voltage a torque k·V.
        a[(row, 2)] -= c * per_torque;
        a[(row, 4)] = k * per_torque;
    }
    a[(4, 4)] = -1.0 / p.time_constant;
    b[(4, 0)] = p.bus_voltage / (upright_sim::motor_xm430::PWM_FULL_SCALE * p.time_constant);
    LinearModel { a, b }
}

/// Bbot in closed form on wheels of rolling radius `r` (m): [`closed_form_bbot_mechanics`] with
/// [`with_bbot_servos`].
pub fn closed_form_bbot(r: f64) -> LinearModel {
    with_bbot_servos(&closed_form_bbot_mechanics(r))
}

/// The rolling radius of a simulated floating base on wheels: its wheel's axle height (m), the
/// soft contact sinking the wheel a little below the URDF's radius.
pub fn rolling_radius(sim: &upright_sim::RobotSim, wheel: &str) -> f64 {
    let world = sim.plant().world();
    world
        .body(world.link(wheel).expect("the wheel link"))
        .translation()
        .z as f64
}
