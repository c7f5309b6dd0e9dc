//! The controller node of a two-process run: the controller designed from the robot config (as
//! in one process), answering the hardware node's states over iceoryx2.

use super::bbot_setup::bbot_with_controller;
use super::error::AppError;
use super::file_controller::file_controller;
use super::robot_size::with_robot_size;
use super::settings::{LoadedRobot, RobotKind};
use crate::runner::{realtime, RealtimeOptions, RealtimeReport};
use crate::transport::services::Session;
use crate::transport::{run_controller_node, ControllerNodeOutcome};
use iceoryx2::prelude::PortFactory;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The controller node's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSettings {
    /// Real-time priority, idle CPUs and pinning for the controller's loop thread.
    pub realtime: RealtimeOptions,
    /// The session both nodes share.
    pub session: String,
    /// How long to wait for the hardware node to appear.
    pub connect_timeout: Duration,
    /// How long the hardware node may stay silent once running before it counts as lost.
    pub silence_timeout: Duration,
}

/// Runs the controller node of `settings.session` for `robot`; says what real time the OS
/// granted its loop.
pub fn run_controller(
    robot: &LoadedRobot,
    settings: &ControllerSettings,
    stop: &AtomicBool,
) -> Result<(ControllerNodeOutcome, RealtimeReport), AppError> {
    match robot.kind {
        RobotKind::FromFiles => {
            return with_robot_size!(robot, run_file_robot_controller(robot, settings, stop))
        }
        RobotKind::Doggo => {
            let (_, mut controller, _) = super::doggo_setup::doggo_with_controller(robot)?;
            return serve::<_, 5, 2>(&mut controller, settings, stop);
        }
        RobotKind::Bbot => {}
    }
    let (_, mut controller, _) = bbot_with_controller(robot)?;
    serve::<_, 5, 2>(&mut controller, settings, stop)
}

/// The controller of a robot that is files only, designed on its simulation's sampled model as
/// in one process.
fn run_file_robot_controller<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &ControllerSettings,
    stop: &AtomicBool,
) -> Result<(ControllerNodeOutcome, RealtimeReport), AppError> {
    let mut sim = upright_sim::RobotSim::new(&robot.config)?;
    let (mut controller, _) = file_controller::<NY, NU>(robot, &mut sim)?;
    serve::<_, NY, NU>(&mut controller, settings, stop)
}

/// Waits for the hardware node, then answers its states with `controller` until done.
fn serve<C, const NY: usize, const NU: usize>(
    controller: &mut C,
    settings: &ControllerSettings,
    stop: &AtomicBool,
) -> Result<(ControllerNodeOutcome, RealtimeReport), AppError>
where
    C: crate::runner::LoopController<NY, NU>,
{
    if !wait_for_hardware(&settings.session, settings.connect_timeout, stop)? {
        return Err(AppError::HardwareNode(format!(
            "no hardware node in session `{}` within {:.1} s",
            settings.session,
            settings.connect_timeout.as_secs_f64()
        )));
    }
    let id = u64::from(std::process::id());
    // On this thread, which runs the node's loop; held until the loop is done.
    let (granted, _hold) = realtime::apply(settings.realtime);
    let outcome = run_controller_node::<_, NY, NU>(
        controller,
        &settings.session,
        id,
        settings.silence_timeout,
        stop,
    )?;
    Ok((outcome, granted))
}

/// Waits until the session's state service has a publisher (the hardware node is set up).
fn wait_for_hardware(
    session: &str,
    timeout: Duration,
    stop: &AtomicBool,
) -> Result<bool, AppError> {
    let s = Session::open(session)?;
    let until = Instant::now() + timeout;
    while Instant::now() < until && !stop.load(Ordering::Relaxed) {
        if s.state.dynamic_config().number_of_publishers() > 0 {
            return Ok(true);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(stop.load(Ordering::Relaxed))
}
