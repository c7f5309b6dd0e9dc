//! The body IMU of a robot file on ODrive boards (`backend.imu_id`), emulated beside its boards:
//! the Dynamixel-bus IMU (`EmulatedImu`, the same device a Dynamixel robot's bus carries) alone
//! on one more pseudo-terminal. [`ImuFeed`] takes the IMU's sensors from the simulation's own
//! sensor channels after every control period the boards' physics steps (so they carry the
//! file's rate, latency and, with `[sim] sensor_noise`, its noise drawn from `[sim] seed`, as the
//! in-process simulation's do) and hands the state block to the IMU's server, which writes it
//! into the device just before it answers the host's next read: a host reading the IMU after
//! the boards reads the period the boards' physics just simulated.

use super::file_bus::ImuReading;
use super::file_odrive::{FileOdriveBus, OdriveSource};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use upright_drivers::dynamixel::device::{BusHook, EmulatedBus, EmulatedImu};
use upright_drivers::dynamixel::{ImuState, InstructionPacket, PtyServer};

/// The IMU's latest state block, shared by the boards' physics and the IMU's server.
type Shared = Arc<Mutex<ImuState>>;

/// What the simulation gives the IMU each period.
pub(crate) struct ImuFeed {
    shared: Shared,
    /// Per IMU sensor: its index among the file's sensors and what it reads.
    readings: Vec<(usize, ImuReading)>,
    samples: u16,
}

impl ImuFeed {
    /// The feed of `bus`'s IMU sensors, if any sensor reads the IMU.
    pub(crate) fn of(bus: &FileOdriveBus) -> Option<Self> {
        let readings: Vec<(usize, ImuReading)> = bus
            .sensors
            .iter()
            .enumerate()
            .filter_map(|(i, s)| match s {
                OdriveSource::Imu(which) => Some((i, *which)),
                _ => None,
            })
            .collect();
        (!readings.is_empty()).then(|| Self {
            shared: Arc::new(Mutex::new(ImuState::default())),
            readings,
            samples: 0,
        })
    }

    /// The state block the server serves.
    pub(crate) fn shared(&self) -> Shared {
        Arc::clone(&self.shared)
    }

    /// Takes what the simulation's channels delivered by now (`values`, `fresh`: one entry per
    /// sensor); a new sample (the Sample Count moves) when any IMU channel delivered one.
    pub(crate) fn update(&mut self, values: &[f64], fresh: &[bool]) {
        if !self.readings.iter().any(|&(i, _)| fresh[i]) {
            return;
        }
        let (mut pitch, mut rates) = (0.0, [0.0; 3]);
        for &(i, which) in &self.readings {
            match which {
                ImuReading::Pitch => pitch = values[i],
                ImuReading::Gyro(axis) => {
                    if let Some(rate) = rates.get_mut(axis) {
                        *rate = values[i];
                    }
                }
            }
        }
        let state = ImuState::of_body(pitch, rates, self.samples);
        self.samples = self.samples.wrapping_add(1);
        *self.shared.lock().unwrap_or_else(PoisonError::into_inner) = state;
    }
}

/// Writes the shared state block into the IMU before each batch of packets is executed.
struct Hook {
    shared: Shared,
    id: u8,
}

impl BusHook for Hook {
    fn after_packet(&mut self, _: &mut EmulatedBus, _: &InstructionPacket<'_>) {}

    fn before_packets(&mut self, bus: &mut EmulatedBus) {
        let state = *self.shared.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(imu) = bus.imu_mut(self.id) {
            imu.set_state(&state);
        }
    }

    /// The IMU lives in the boards' sim time: nothing of it runs on the wall clock.
    fn keeps_time(&self) -> bool {
        true
    }
}

/// The IMU served on its own pseudo-terminal in the background.
pub(crate) struct ImuServer {
    path: PathBuf,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<(), String>>>,
}

impl ImuServer {
    /// Serves IMU `id` with the state blocks of `shared`.
    pub(crate) fn start(id: u8, shared: Shared) -> Result<Self, String> {
        let mut bus = EmulatedBus::new();
        bus.add_imu(EmulatedImu::new(id));
        let mut server = PtyServer::open(bus, None).map_err(|e| format!("the IMU's bus: {e}"))?;
        let path = server.path().to_path_buf();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let mut hook = Hook { shared, id };
        let thread = std::thread::Builder::new()
            .name("imu-pty".into())
            .spawn(move || {
                server
                    .serve_with(&flag, &mut hook)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            })
            .map_err(|e| format!("the IMU's server thread: {e}"))?;
        Ok(Self {
            path,
            stop,
            thread: Some(thread),
        })
    }

    /// The IMU bus's terminal.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }

    /// Stops serving.
    pub(crate) fn stop(mut self) -> Result<(), String> {
        self.stop.store(true, Ordering::Relaxed);
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err("the IMU's server panicked".into()),
            None => Ok(()),
        }
    }
}

impl Drop for ImuServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
