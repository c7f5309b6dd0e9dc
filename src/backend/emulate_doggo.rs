//! `upright emulate odrive --physics doggo`: the simulated Doggo of a robot config behind its
//! emulated ODrive boards (one pseudo-terminal each, stream framing) and its emulated MoCap
//! radio (one more pseudo-terminal, 32-byte packets). [`DoggoEmulator`] runs it in the
//! background (tests, examples); [`emulate_doggo`] prints the terminals' paths, one per line
//! (the boards in order, then the MoCap stream), and serves until a stop flag is set. Every
//! complete set of axis commands steps the simulation by one control period (see
//! [`super::doggo_emulated_odrives`]).

use super::doggo_emulated_odrives::{
    doggo_boards, lock_physics, DoggoOdrivePhysics, DoggoPhysicsHook,
};
use super::doggo_odrive_config::DoggoOdriveConfig;
use super::doggo_odrive_error::DoggoOdriveError;
use super::doggo_sim::doggo_sim;
use super::mocap_emitter::MocapEmission;
use crate::config::RobotConfig;
use std::io::Write;
use std::os::fd::OwnedFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use upright_drivers::odrive::{OdriveError, PtyServer, PtyServerStats, StreamPty};
use upright_sim::Doggo;

/// How often [`emulate_doggo`] looks at the stop flag.
const STOP_POLL: Duration = Duration::from_millis(20);

/// Why the emulator could not run.
#[derive(Debug, thiserror::Error)]
pub enum EmulateDoggoError {
    /// The config does not describe Doggo's boards.
    #[error(transparent)]
    Boards(#[from] DoggoOdriveError),
    /// The simulation could not be built.
    #[error("simulation: {0}")]
    Sim(#[from] upright_sim::SimError),
    /// An emulated board or a pseudo-terminal failed.
    #[error("emulator: {0}")]
    Serve(#[from] OdriveError),
    /// The paths could not be printed.
    #[error("print pseudo-terminal paths: {0}")]
    Print(std::io::Error),
}

/// What a finished emulation did.
#[derive(Debug)]
pub struct EmulateDoggoReport {
    /// Bytes served on the boards' terminals.
    pub stats: PtyServerStats,
    /// Control periods simulated.
    pub steps: u64,
    /// MoCap packets sampled, lost on purpose, delivered.
    pub mocap: super::mocap_emitter::MocapEmitterStats,
    /// Why the simulation stopped stepping (it diverged), if it did.
    pub failure: Option<String>,
}

/// The boards and the radio, served in the background.
pub struct DoggoEmulator {
    server: PtyServer,
    mocap_path: PathBuf,
    /// Held open so the MoCap terminal stays usable while no client has it open.
    _mocap_slave: OwnedFd,
    physics: Arc<Mutex<DoggoOdrivePhysics>>,
}

impl DoggoEmulator {
    /// Serves `bot` (built at the loop's rate) behind the boards `boards` names, with a
    /// symbolic link to board `i`'s terminal at `links[i]` where given.
    pub fn start(
        bot: Doggo,
        boards: &DoggoOdriveConfig,
        mocap: MocapEmission,
        links: &[PathBuf],
    ) -> Result<Self, EmulateDoggoError> {
        let mut devices = doggo_boards(boards)?;
        let mut physics = DoggoOdrivePhysics::new(bot, boards, mocap, &devices)?;
        let pty = StreamPty::open()?;
        physics.set_mocap_output(pty.master);
        physics.publish(&mut devices);
        let physics = Arc::new(Mutex::new(physics));
        let hook = Box::new(DoggoPhysicsHook(Arc::clone(&physics)));
        let server = PtyServer::spawn_with_hook(devices, links, hook)?;
        Ok(Self {
            server,
            mocap_path: pty.path,
            _mocap_slave: pty.slave,
            physics,
        })
    }

    /// The terminal of board `board`.
    pub fn board_path(&self, board: usize) -> Option<&Path> {
        self.server.path(board)
    }

    /// Board `board`'s emulated device (lock it with `lock_device`).
    pub fn device(&self, board: usize) -> Option<upright_drivers::odrive::SharedOdrive> {
        self.server.device(board)
    }

    /// The MoCap terminal.
    pub fn mocap_path(&self) -> &Path {
        &self.mocap_path
    }

    /// The physics (lock it with [`lock_physics`]).
    pub fn physics(&self) -> &Arc<Mutex<DoggoOdrivePhysics>> {
        &self.physics
    }

    /// Whether the serving thread still runs.
    pub fn is_running(&self) -> bool {
        self.server.is_running()
    }

    /// Stops serving; returns the report.
    pub fn stop(self) -> Result<EmulateDoggoReport, EmulateDoggoError> {
        let stats = self.server.stop()?;
        let physics = lock_physics(&self.physics);
        Ok(EmulateDoggoReport {
            stats,
            steps: physics.steps(),
            mocap: physics.mocap_stats(),
            failure: physics.failure().map(ToString::to_string),
        })
    }
}

/// Serves the simulated Doggo of `config` with the MoCap radio `mocap` until `stop` is set;
/// the first lines of `out` are the boards' terminals, then the MoCap terminal.
pub fn emulate_doggo(
    config: &RobotConfig,
    mocap: MocapEmission,
    links: &[PathBuf],
    stop: &AtomicBool,
    out: &mut dyn Write,
) -> Result<EmulateDoggoReport, EmulateDoggoError> {
    let boards = DoggoOdriveConfig::from_robot(config)?;
    let (bot, _, _) = doggo_sim(config)?;
    let emulator = DoggoEmulator::start(bot, &boards, mocap, links)?;
    let mut lines = String::new();
    for board in 0..boards.boards() {
        let path = emulator.board_path(board).map(Path::display);
        lines.push_str(&path.map(|p| p.to_string()).unwrap_or_default());
        lines.push('\n');
    }
    lines.push_str(&format!("{}\n", emulator.mocap_path().display()));
    out.write_all(lines.as_bytes())
        .and_then(|()| out.flush())
        .map_err(EmulateDoggoError::Print)?;
    while !stop.load(Ordering::Acquire) && emulator.is_running() {
        std::thread::sleep(STOP_POLL);
    }
    emulator.stop()
}
