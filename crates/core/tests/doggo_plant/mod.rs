//! Doggo's linearized balance (the report's matrices) sampled at 200 Hz with its LQR weights:
//! the plant the constrained-MPC suites (plain and rate-limited) are checked on.
#![allow(dead_code)]

use nalgebra::{SMatrix, SVector};
use upright_core::zoh;

/// A 6×6 matrix (Doggo's state transition and state weight).
pub type A6 = SMatrix<f64, 6, 6>;
/// A 6×2 matrix (Doggo's input matrix).
pub type B6 = SMatrix<f64, 6, 2>;

/// `(A, B, Q, R)`: Doggo's linearization sampled at its 200 Hz (ZOH), with its weights.
pub fn doggo() -> (A6, B6, A6, SMatrix<f64, 2, 2>) {
    #[rustfmt::skip]
    let a = A6::from_row_slice(&[
        0., 0., 0., 1., 0., 0.,
        0., 0., 0., 0., 1., 0.,
        0., 0., 0., 0., 0., 1.,
        125., 125., -33., 0., 0., 0.,
        125., 125., -33., 0., 0., 0.,
        64., 64., 0., 0., 0., 0.,
    ]);
    #[rustfmt::skip]
    let b = B6::from_row_slice(&[0., 0., 0., 0., 0., 0., 41., 39., 39., 41., 22., 22.]);
    let (ad, bd) = zoh(&a, &b, 0.005).expect("zoh");
    let q = A6::from_diagonal(&SVector::<f64, 6>::from_row_slice(&[
        1000., 1., 1., 1., 1., 1.,
    ]));
    (ad, bd, q, SMatrix::<f64, 2, 2>::identity() * 100.0)
}
