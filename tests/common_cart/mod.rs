//! A cart measured in position, advanced one 10 ms period per write: a plant for loop tests.
#![allow(dead_code)]

pub mod lockstep;

use nalgebra::{Matrix1, Matrix2, Matrix2x1, RowVector2, Vector2, U2};
use upright_core::{
    ActuatorMap, CommandFrame, Controller, Hardware, Kalman, Safety, SafetyLimits, SensorFrame,
    Window,
};

/// Control period.
pub const DT: f64 = 0.01;

/// The plant.
pub struct Cart {
    pub x: Vector2<f64>,
    pub t_ns: u64,
    pub writes: Vec<CommandFrame<1>>,
    pub trajectory: Vec<f64>,
    pub fail_at: Option<usize>,
    pub on_write: Option<Box<dyn FnMut(usize) + Send>>,
}

impl Cart {
    pub fn new(x0: f64) -> Self {
        Self {
            x: Vector2::new(x0, 0.0),
            t_ns: 0,
            writes: vec![],
            trajectory: vec![],
            fail_at: None,
            on_write: None,
        }
    }
}

impl Hardware<1, 1> for Cart {
    type Error = &'static str;
    fn read(&mut self, s: &mut SensorFrame<1>) -> Result<(), Self::Error> {
        s.values = [self.x[0]];
        s.fresh = [true];
        s.stamp_ns = self.t_ns;
        Ok(())
    }
    fn write(&mut self, c: &CommandFrame<1>) -> Result<(), Self::Error> {
        self.writes.push(*c);
        if let Some(f) = self.on_write.as_mut() {
            f(self.writes.len());
        }
        if self.fail_at == Some(self.writes.len()) {
            return Err("link down");
        }
        let u = if c.enable { c.values[0] } else { 0.0 };
        self.x = Vector2::new(
            self.x[0] + DT * self.x[1] + 0.5 * DT * DT * u,
            self.x[1] + DT * u,
        );
        self.t_ns += 10_000_000;
        self.trajectory.push(self.x[0]);
        Ok(())
    }
}

pub fn cart_plant() -> (Matrix2<f64>, Matrix2x1<f64>) {
    (
        Matrix2::new(1.0, DT, 0.0, 1.0),
        Matrix2x1::new(0.5 * DT * DT, DT),
    )
}

pub fn cart_limits() -> SafetyLimits<1, 1> {
    SafetyLimits {
        command: [Window {
            min: -50.0,
            max: 50.0,
        }],
        rate: [f64::INFINITY],
        sensor: [Window {
            min: -5.0,
            max: 5.0,
        }],
        tilt: None,
        max_stale_cycles: [3],
    }
}

pub fn cart_controller() -> Controller<U2, 1, 1> {
    let (a, b) = cart_plant();
    let k = upright_core::dlqr(&a, &b, &Matrix2::identity(), &Matrix1::new(0.1))
        .unwrap()
        .k;
    let kalman = Kalman::new(
        a,
        b,
        RowVector2::new(1.0, 0.0),
        Matrix2::identity() * 1e-6,
        Matrix1::new(1e-6),
        Vector2::new(1.0, 0.0),
        Matrix2::identity() * 1e-3,
    )
    .unwrap();
    Controller::new(
        kalman,
        k,
        [ActuatorMap::IDENTITY],
        Safety::new(cart_limits()).unwrap(),
    )
}
