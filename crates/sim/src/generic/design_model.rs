//! The design model of a plant whose motors rapier solves implicitly: the mechanics from the
//! simulation, each motor's linear model added analytically, sampled at the loop rate by a
//! zero-order hold.
//!
//! Why not sample the running simulation: a servo's back-EMF on a light wheel is a very fast
//! electrical mode (Bbot: −1591 1/s, 1.6 per 1 ms step), which the plant runs as rapier's
//! implicit joint motor so that it stays stable. One physics step of that motor is the solver's
//! discretization of the damping, not the damping: a sampled period decays the mode as if it
//! were −1364 1/s. The motor's damping and voltage lag are known in closed form, so they are
//! added to the continuous mechanics instead, and the whole held over the period exactly.
//!
//! The mechanics are probed as one continuing simulation from the settled rest, each probe
//! placed where the last one ended (its contacts' impulses the next one's warm start), as the
//! mechanics of a wheeled pendulum were always probed here. On Bbot that gives a tilt mode of
//! 6.485 1/s with the servos' damping, the closed-form wheeled pendulum's 6.48 and MuJoCo's
//! 6.48; probing each from the same rest snapshot, where the wheels' friction starts unloaded,
//! reads the torque response 1.7 % low (4205 against 4277 rad/s² per N·m; 4331 in closed form
//! on a rigid contact) and, the tilt mode being a small difference of large terms, 6.37 1/s.
//! Sampling the running plant with its implicit motor gives 6.32.

use nalgebra::DMatrix;

use super::plant::{FilePlant, Role};
use crate::linearize::{DiscreteLinearModel, LinearModel};
use crate::robot_world::WorldSnapshot;

/// Position perturbation (rad or m): large enough to dominate the contact solver's noise, small
/// enough to stay linear (0.01 rad is 0.6°).
const POSITION_STEP: f64 = 1e-2;
/// Effort perturbation (N·m or N).
const EFFORT_STEP: f64 = 1e-2;

/// The continuous model x' = A x + B u about the zero state, x in `[[states]]` order and u the
/// model inputs, each actuator's command `k·u[j]` for its `(j, k)` in `input_map`. The probes
/// start from `rest` (its contacts and cached solver impulses).
///
/// The mechanics' velocity Jacobian is taken as zero: about an equilibrium at rest the
/// Coriolis and centripetal terms are quadratic in the rates, and probing them on contacts only
/// measures solver noise, which the slow tilt mode (a small difference of large back-EMF
/// terms) cannot afford. The motors' damping, the rate terms that matter, are analytic.
pub(crate) fn continuous_model(
    plant: &mut FilePlant,
    rest: &WorldSnapshot,
    input_map: &[(usize, f64)],
    inputs: usize,
) -> LinearModel {
    let roles = plant.roles();
    let Mechanics {
        mut a,
        per_effort,
        joint_rate,
    } = mechanics(plant, rest, input_map);
    let mut b = DMatrix::zeros(roles.len(), inputs);
    add_motors(
        plant,
        &roles,
        input_map,
        &joint_rate,
        &per_effort,
        &mut a,
        &mut b,
    );
    LinearModel { a, b }
}

/// The mechanics alone about the zero state, every motor off, as [`continuous_model`] probes
/// them.
pub(crate) struct Mechanics {
    /// The positions' rates per velocity, the velocities' accelerations per position (the
    /// internal states' rows and columns zero).
    pub a: DMatrix<f64>,
    /// The velocities' accelerations per unit of each actuator's effort (one column per
    /// actuator, see [`effort_columns`]).
    pub per_effort: DMatrix<f64>,
    /// Each actuator's joint rate per unit of each velocity entry.
    pub joint_rate: DMatrix<f64>,
}

/// The [`Mechanics`] of `plant`, probed from `rest` (its contacts and cached solver impulses).
pub(crate) fn mechanics(
    plant: &mut FilePlant,
    rest: &WorldSnapshot,
    input_map: &[(usize, f64)],
) -> Mechanics {
    let roles = plant.roles();
    let n = roles.len();
    let actuators = input_map.len();
    let mut a = DMatrix::zeros(n, n);
    // Kinematics, exact and linear in the velocities: the positions' rates and each actuator's
    // joint rate per unit of each velocity entry.
    let mut joint_rate = DMatrix::zeros(actuators, n);
    // A position whose rate is itself an entry has exactly that rate (read back, it went
    // through the physics' single precision: 0.99999994).
    let exact = plant.rate_entries();
    for k in (0..n).filter(|&k| roles[k] == Role::Velocity) {
        plant.set_state(&unit(n, k, 1.0));
        for (i, r) in plant.position_rates().into_iter().enumerate() {
            if roles[i] == Role::Position {
                a[(i, k)] = exact[i].map_or(r, |rate| f64::from(u8::from(rate == k)));
            }
        }
        for (i, r) in plant.actuator_rates().into_iter().enumerate() {
            joint_rate[(i, k)] = r;
        }
    }
    // Mechanics: the velocities' accelerations per position and per actuator effort.
    plant.restore(rest, &vec![0.0; n]);
    let zero_efforts = vec![0.0; actuators];
    for k in (0..n).filter(|&k| roles[k] == Role::Position) {
        let column = central(POSITION_STEP, |h| {
            accelerations(plant, &roles, &unit(n, k, h), &zero_efforts)
        });
        set_velocity_rows(&mut a, &roles, k, &column);
    }
    let per_effort = effort_columns(plant, &roles, input_map);
    Mechanics {
        a,
        per_effort,
        joint_rate,
    }
}

/// The velocities' accelerations per unit of each actuator's effort. The actuators that share a
/// model input are perturbed together, in the proportions the controller drives them (Bbot's
/// wheels in common mode, one model input: a wheel alone would also turn the robot about its
/// yaw, which that input never does). Each actuator gets its share of the group's column, exact
/// along the direction the group moves in.
fn effort_columns(
    plant: &mut FilePlant,
    roles: &[Role],
    input_map: &[(usize, f64)],
) -> DMatrix<f64> {
    let n = roles.len();
    let actuators = input_map.len();
    let drives = plant.linear_drives();
    // Steady-state effort per unit of model input, the proportions of a group.
    let weight: Vec<f64> = drives
        .iter()
        .zip(input_map)
        .map(|(d, &(_, scale))| {
            let lag = d.pole.map_or(0.0, |p| d.per_internal * d.lag_gain / -p);
            scale * (d.per_command + lag)
        })
        .collect();
    let mut columns = DMatrix::zeros(n, actuators);
    let mut inputs: Vec<usize> = input_map.iter().map(|&(j, _)| j).collect();
    inputs.sort_unstable();
    inputs.dedup();
    for input in inputs {
        let group: Vec<usize> = (0..actuators)
            .filter(|&i| input_map[i].0 == input)
            .collect();
        let mut w: Vec<f64> = group.iter().map(|&i| weight[i]).collect();
        let largest = w.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if largest > 0.0 && largest.is_finite() {
            w.iter_mut().for_each(|v| *v /= largest);
        } else {
            w.iter_mut().for_each(|v| *v = 1.0);
        }
        let column = central(EFFORT_STEP, |h| {
            let mut efforts = vec![0.0; actuators];
            for (&i, &wi) in group.iter().zip(&w) {
                efforts[i] = h * wi;
            }
            accelerations(plant, roles, &vec![0.0; n], &efforts)
        });
        let norm: f64 = w.iter().map(|v| v * v).sum();
        for (&i, &wi) in group.iter().zip(&w) {
            let share: Vec<f64> = column.iter().map(|c| c * wi / norm).collect();
            set_velocity_rows(&mut columns, roles, i, &share);
        }
    }
    columns
}

/// Each motor's effort (its damping on its joint's rate, its internal state, its command)
/// through the mechanics' effort columns, and each internal state's own lag.
fn add_motors(
    plant: &FilePlant,
    roles: &[Role],
    input_map: &[(usize, f64)],
    joint_rate: &DMatrix<f64>,
    per_effort: &DMatrix<f64>,
    a: &mut DMatrix<f64>,
    b: &mut DMatrix<f64>,
) {
    let internal_of = |actuator: usize| {
        roles
            .iter()
            .position(|r| matches!(r, Role::Internal(list) if list.contains(&actuator)))
    };
    for (i, drive) in plant.linear_drives().into_iter().enumerate() {
        let (input, scale) = input_map[i];
        let effort = per_effort.column(i).into_owned();
        // Effort per unit of state: the back-EMF damping through the joint's rate, the voltage.
        let mut per_state = joint_rate.row(i) * drive.per_rate;
        let mut per_command = drive.per_command;
        match (drive.pole, internal_of(i)) {
            (Some(_), Some(s)) => per_state[s] += drive.per_internal,
            // A lag no state carries: its steady state, the command's effort through it.
            (Some(pole), None) => per_command += drive.per_internal * drive.lag_gain / -pole,
            (None, _) => {}
        }
        *a += &effort * per_state;
        let mut column = b.column_mut(input);
        column += &effort * (per_command * scale);
    }
    // An internal entry is the mean of its actuators' states, all set to it.
    for (s, role) in roles.iter().enumerate() {
        let Role::Internal(list) = role else { continue };
        let share = 1.0 / list.len().max(1) as f64;
        let drives = plant.linear_drives();
        for &i in list {
            let (input, scale) = input_map[i];
            a[(s, s)] += share * drives[i].pole.unwrap_or(0.0);
            b[(s, input)] += share * drives[i].lag_gain * scale;
        }
    }
}

/// The model of [`continuous_model`] held over one control period of `dt`.
pub(crate) fn sampled(model: &LinearModel, dt: f64) -> DiscreteLinearModel {
    // A zero-order hold of a finite model always exists; a failure would be a NaN from the
    // physics, which the caller's diverged check reports.
    let (ad, bd) = upright_core::zoh::<nalgebra::Dyn, nalgebra::Dyn>(&model.a, &model.b, dt)
        .unwrap_or_else(|_| {
            let n = model.a.nrows();
            (
                DMatrix::from_element(n, n, f64::NAN),
                DMatrix::from_element(n, model.b.ncols(), f64::NAN),
            )
        });
    DiscreteLinearModel { ad, bd, dt }
}

/// The velocity entries' accelerations over one physics step from state `x` with `efforts` on
/// the actuators' joints on top of their holding efforts, the motors otherwise off (0 for the
/// other entries). About a posture the motors hold (a bent knee), the holding effort belongs in
/// every probe: the mass matrix depends on the posture, so without it the position columns
/// would hold the derivative of the unheld fall.
fn accelerations(plant: &mut FilePlant, roles: &[Role], x: &[f64], efforts: &[f64]) -> Vec<f64> {
    plant.set_state(x);
    let start = plant.state();
    let held: Vec<f64> = efforts
        .iter()
        .zip(plant.hold_efforts())
        .map(|(e, h)| e + h)
        .collect();
    plant.step_with_efforts(&held);
    let dt = plant.world().dt();
    let end = plant.state();
    roles
        .iter()
        .enumerate()
        .map(|(i, r)| match r {
            Role::Velocity => (end[i] - start[i]) / dt,
            _ => 0.0,
        })
        .collect()
}

fn set_velocity_rows(mat: &mut DMatrix<f64>, roles: &[Role], col: usize, values: &[f64]) {
    for (i, v) in values.iter().enumerate() {
        if roles[i] == Role::Velocity {
            mat[(i, col)] = *v;
        }
    }
}

fn unit(n: usize, i: usize, value: f64) -> Vec<f64> {
    let mut v = vec![0.0; n];
    v[i] = value;
    v
}

fn central(h: f64, mut f: impl FnMut(f64) -> Vec<f64>) -> Vec<f64> {
    let plus = f(h);
    let minus = f(-h);
    plus.iter()
        .zip(&minus)
        .map(|(p, m)| (p - m) / (2.0 * h))
        .collect()
}
