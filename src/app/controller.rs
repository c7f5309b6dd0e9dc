//! The controller node of a two-process run: the controller designed from the robot config (as
//! in one process), answering the hardware node's states over iceoryx2.

use super::error::AppError;
use super::file_controller::file_controller;
use super::robot_size::with_robot_size;
use super::settings::LoadedRobot;
use crate::runner::{realtime, RealtimeOptions, RealtimeReport};
use crate::transport::shm_link::ShmController;
use crate::transport::zenoh_link::{ZenohController, ZenohEndpoints};
use crate::transport::{run_controller_node_on, ControllerLink, ControllerNodeOutcome};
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
    /// `--transport zenoh`: where to connect (and listen); `None` for shared memory.
    pub zenoh: Option<ZenohEndpoints>,
}

/// Runs the controller node of `settings.session` for `robot`; says what real time the OS
/// granted its loop.
pub fn run_controller(
    robot: &LoadedRobot,
    settings: &ControllerSettings,
    stop: &AtomicBool,
) -> Result<(ControllerNodeOutcome, RealtimeReport), AppError> {
    with_robot_size!(robot, run_file_robot_controller(robot, settings, stop))
}

/// The controller of a robot simulated from its files (Bbot, Doggo, or one that is files only),
/// designed on its simulation's sampled model as in one process.
fn run_file_robot_controller<const NY: usize, const NU: usize>(
    robot: &LoadedRobot,
    settings: &ControllerSettings,
    stop: &AtomicBool,
) -> Result<(ControllerNodeOutcome, RealtimeReport), AppError> {
    let mut sim = crate::robot::setup_stop::robot_sim(&robot.config)?;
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
    match &settings.zenoh {
        None => {
            let id = u64::from(std::process::id());
            let mut link = ShmController::open(&settings.session)?;
            serve_on::<_, _, NY, NU>(&mut link, controller, id, settings, stop)
        }
        Some(endpoints) => {
            // Across hosts a process id may repeat: the identity comes from the Zenoh session.
            let mut link = ZenohController::open_unique(&settings.session, endpoints)?;
            let id = link.id();
            serve_on::<_, _, NY, NU>(&mut link, controller, id, settings, stop)
        }
    }
}

/// [`serve`] over `link`.
fn serve_on<L, C, const NY: usize, const NU: usize>(
    link: &mut L,
    controller: &mut C,
    id: u64,
    settings: &ControllerSettings,
    stop: &AtomicBool,
) -> Result<(ControllerNodeOutcome, RealtimeReport), AppError>
where
    L: ControllerLink,
    C: crate::runner::LoopController<NY, NU>,
{
    if !wait_for_hardware(link, settings.connect_timeout, stop) {
        return Err(AppError::HardwareNode(format!(
            "no hardware node in session `{}` within {:.1} s",
            settings.session,
            settings.connect_timeout.as_secs_f64()
        )));
    }
    // On this thread, which runs the node's loop; held until the loop is done.
    let (granted, _hold) = realtime::apply(settings.realtime);
    let outcome = run_controller_node_on::<_, _, NY, NU>(
        link,
        controller,
        id,
        settings.silence_timeout,
        stop,
    )?;
    Ok((outcome, granted))
}

/// Waits until the session has a hardware node (it is set up), or a stop request.
fn wait_for_hardware<L: ControllerLink>(
    link: &mut L,
    timeout: Duration,
    stop: &AtomicBool,
) -> bool {
    let until = Instant::now() + timeout;
    while Instant::now() < until && !stop.load(Ordering::Relaxed) {
        if link.hardware_alive() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    stop.load(Ordering::Relaxed)
}
