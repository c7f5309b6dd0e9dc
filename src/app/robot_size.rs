//! The sizes a robot that is files only may have, and the one place that turns its runtime
//! sensor and actuator counts into the loop's compile-time frame sizes.
//!
//! The loop's frames are fixed-size arrays (they cross shared memory as they are, and the core
//! allocates nothing), so each size a robot file may have is one instantiation of the loop.

/// Most sensors of a robot run from its files.
pub const MAX_FILE_SENSORS: usize = 8;
/// Most actuators of a robot run from its files.
pub const MAX_FILE_ACTUATORS: usize = 2;

/// Calls `$f::<NY, NU>($args)` for the sensor and actuator counts of `$robot` (a
/// `LoadedRobot`), or returns the error that the robot is larger than any instantiation.
macro_rules! with_robot_size {
    ($robot:expr, $f:ident ( $($arg:expr),* $(,)? )) => {{
        let robot: &$crate::app::LoadedRobot = $robot;
        let (ny, nu) = (robot.config.sensors.len(), robot.config.actuators.len());
        match (ny, nu) {
            (1, 1) => $f::<1, 1>($($arg),*),
            (1, 2) => $f::<1, 2>($($arg),*),
            (2, 1) => $f::<2, 1>($($arg),*),
            (2, 2) => $f::<2, 2>($($arg),*),
            (3, 1) => $f::<3, 1>($($arg),*),
            (3, 2) => $f::<3, 2>($($arg),*),
            (4, 1) => $f::<4, 1>($($arg),*),
            (4, 2) => $f::<4, 2>($($arg),*),
            (5, 1) => $f::<5, 1>($($arg),*),
            (5, 2) => $f::<5, 2>($($arg),*),
            (6, 1) => $f::<6, 1>($($arg),*),
            (6, 2) => $f::<6, 2>($($arg),*),
            (7, 1) => $f::<7, 1>($($arg),*),
            (7, 2) => $f::<7, 2>($($arg),*),
            (8, 1) => $f::<8, 1>($($arg),*),
            (8, 2) => $f::<8, 2>($($arg),*),
            _ => Err($crate::app::robot_size::too_large(robot)),
        }
    }};
}
pub(crate) use with_robot_size;

/// The error for a robot file with more sensors or actuators than the loop is built for.
pub(crate) fn too_large(robot: &super::LoadedRobot) -> super::AppError {
    super::AppError::Unsupported {
        path: robot.path.clone(),
        message: format!(
            "{} sensor(s) and {} actuator(s): a robot run from its files has at most \
             {MAX_FILE_SENSORS} sensors and {MAX_FILE_ACTUATORS} actuators",
            robot.config.sensors.len(),
            robot.config.actuators.len()
        ),
    }
}
