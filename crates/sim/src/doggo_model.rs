//! Doggo's linearization about its standing posture, from finite differences on the
//! simulation, beside the report's printed A and B.
//!
//! x = [θ1, θ2, φ, θ̇1, θ̇2, φ̇] as in the report; u = knee and hip torques (N·m). Multiply B by
//! 1/39.5388 (see [`per_amp`]) for current inputs.

use core::fmt;

use nalgebra::DMatrix;

use crate::doggo::{DoggoPlant, DoggoState};
use crate::linearize::{linearize, linearize_discrete, DiscreteLinearModel, LinearModel, Steps};

/// The report's A (6 × 6, row-major).
pub const REPORT_A: [[f64; 6]; 6] = [
    [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    [125.0, 125.0, -33.0, 0.0, 0.0, 0.0],
    [125.0, 125.0, -33.0, 0.0, 0.0, 0.0],
    [64.0, 64.0, 0.0, 0.0, 0.0, 0.0],
];

/// The report's B (6 × 2, row-major).
pub const REPORT_B: [[f64; 2]; 6] = [
    [0.0, 0.0],
    [0.0, 0.0],
    [0.0, 0.0],
    [41.0, 39.0],
    [39.0, 41.0],
    [22.0, 22.0],
];

/// 0.01 rad and 0.01 N·m: linear, yet far above f32 round-off of one physics step.
const STEPS: Steps = Steps {
    position: 1e-2,
    velocity: None,
    input: 1e-2,
};

/// Linearizes the pinned-foot plant about its standing posture (the zero state) under its
/// holding torque ([`DoggoPlant::holding_torque`]), with torque inputs on top of it.
pub fn doggo_linearization(plant: &mut DoggoPlant) -> LinearModel {
    let hold = plant.holding_torque();
    doggo_linearization_at(plant, hold)
}

/// Linearizes the plant about the zero state (the URDF's posture) under the constant motor
/// torques `torque` (N·m): about a bent leg's equilibrium, `torque` is the holding torque of
/// [`doggo_holding_torque`] (the Jacobian depends on it through the configuration-dependent
/// mass matrix, so linearizing a bent leg about zero torque would be wrong).
pub fn doggo_linearization_at(plant: &mut DoggoPlant, torque: [f64; 2]) -> LinearModel {
    let model = linearize(&[0.0; 3], &torque, STEPS, |q, qd, u| {
        let state = DoggoState {
            theta: [q[0], q[1]],
            phi: q[2],
            theta_rate: [qd[0], qd[1]],
            phi_rate: qd[2],
        };
        plant.accelerations(&state, [u[0], u[1]]).to_vec()
    });
    plant.set_state(&DoggoState::default());
    model
}

/// Torque step of the holding-torque solve (N·m): the accelerations are affine in the torques,
/// so any step well above f32 round-off and below the effort limit gives the same slope.
const HOLD_STEP: f64 = 0.05;

/// Newton iterations of the holding-torque solve; the second already lands on f32 round-off.
const HOLD_ITERATIONS: usize = 4;

/// The knee and hip torques (N·m) that hold the plant at rest in its zero state (the URDF's
/// posture), and the accelerations [θ̈1, θ̈2, φ̈] left at them (rad/s²).
///
/// A straight leg needs none; a bent knee carries the weight above it. With two motors for three
/// accelerations the solve is least squares: the residual is zero only if the posture is an
/// equilibrium at all (the centre of mass over the foot), so a caller checks it.
pub fn doggo_holding_torque(plant: &mut DoggoPlant) -> ([f64; 2], [f64; 3]) {
    let rest = DoggoState::default();
    let mut torque = [0.0; 2];
    for _ in 0..HOLD_ITERATIONS {
        let base = plant.accelerations(&rest, torque);
        let slope = DMatrix::from_fn(3, 2, |i, j| {
            let mut probe = torque;
            probe[j] += HOLD_STEP;
            (plant.accelerations(&rest, probe)[i] - base[i]) / HOLD_STEP
        });
        let rhs = nalgebra::DVector::from_fn(3, |i, _| -base[i]);
        let normal = slope.transpose() * &slope;
        let Some(inverse) = normal.try_inverse() else {
            break;
        };
        let step = inverse * slope.transpose() * rhs;
        torque = [torque[0] + step[0], torque[1] + step[1]];
    }
    let residual = plant.accelerations(&rest, torque);
    plant.set_state(&rest);
    (torque, residual)
}

/// The sampled model over one control period `dt`, inputs in current (A): what a controller at
/// that rate sees, solver substeps included, about the plant's holding current (which the plant
/// adds to every command itself). x as in [`doggo_linearization`].
pub fn doggo_discrete_model(
    plant: &mut DoggoPlant,
    dt: f64,
    amps_per_nm: f64,
) -> DiscreteLinearModel {
    let hold = plant.holding_torque();
    doggo_discrete_model_at(plant, dt, amps_per_nm, hold)
}

/// [`doggo_discrete_model`] about the zero state under the constant torques `hold` (N·m), a
/// bent leg's [`doggo_holding_torque`]: B is the response to currents on top of `hold`.
pub fn doggo_discrete_model_at(
    plant: &mut DoggoPlant,
    dt: f64,
    amps_per_nm: f64,
    hold: [f64; 2],
) -> DiscreteLinearModel {
    let hx = [1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2];
    let u0 = [hold[0] * amps_per_nm, hold[1] * amps_per_nm];
    let model = linearize_discrete(&[0.0; 6], &u0, &hx, 0.1, dt, |x, u| {
        let state = DoggoState {
            theta: [x[0], x[1]],
            phi: x[2],
            theta_rate: [x[3], x[4]],
            phi_rate: x[5],
        };
        let torque = [u[0] / amps_per_nm, u[1] / amps_per_nm];
        let s = plant.advance_state(&state, torque, dt);
        vec![
            s.theta[0],
            s.theta[1],
            s.phi,
            s.theta_rate[0],
            s.theta_rate[1],
            s.phi_rate,
        ]
    });
    plant.set_state(&DoggoState::default());
    model
}

/// The same model with current inputs (A): B divided by `amps_per_nm`.
pub fn per_amp(model: &LinearModel, amps_per_nm: f64) -> LinearModel {
    LinearModel {
        a: model.a.clone(),
        b: &model.b / amps_per_nm,
    }
}

/// The sim's linearization next to the report's matrices.
#[derive(Clone, Debug, PartialEq)]
pub struct DoggoComparison {
    /// From the simulation (torque inputs).
    pub sim: LinearModel,
    /// The report's A.
    pub report_a: DMatrix<f64>,
    /// The report's B.
    pub report_b: DMatrix<f64>,
}

impl DoggoComparison {
    /// Linearizes `plant` and pairs it with the report's matrices.
    pub fn new(plant: &mut DoggoPlant) -> Self {
        Self {
            sim: doggo_linearization(plant),
            report_a: DMatrix::from_fn(6, 6, |i, j| REPORT_A[i][j]),
            report_b: DMatrix::from_fn(6, 2, |i, j| REPORT_B[i][j]),
        }
    }
}

impl fmt::Display for DoggoComparison {
    /// Rows θ̈1, θ̈2, φ̈ (the others are the identity), sim | report.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "row     | sim A [θ1 θ2 φ]            sim B [u1 u2]     | report A [θ1 θ2 φ]   report B"
        )?;
        for (r, name) in ["θ̈1", "θ̈2", "φ̈"].iter().enumerate() {
            let i = r + 3;
            writeln!(
                f,
                "{name:<7} | {:8.2} {:8.2} {:8.2}   {:7.2} {:7.2}   | {:6.0} {:6.0} {:6.0}   {:4.0} {:4.0}",
                self.sim.a[(i, 0)],
                self.sim.a[(i, 1)],
                self.sim.a[(i, 2)],
                self.sim.b[(i, 0)],
                self.sim.b[(i, 1)],
                self.report_a[(i, 0)],
                self.report_a[(i, 1)],
                self.report_a[(i, 2)],
                self.report_b[(i, 0)],
                self.report_b[(i, 1)],
            )?;
        }
        Ok(())
    }
}
