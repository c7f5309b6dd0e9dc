//! The hardware node: owns the backend, paces the loop, screens every command with the safety
//! layer, and logs. Written once against [`HardwareLink`]: the same loop, watchdog and safety
//! layer over every transport.

use super::link::{HardwareLink, OpenError, TransportError};
use super::messages::{event_kind, CommandMsg, EventMsg, StateMsg, HELLO};
use super::shm_link::ShmHardware;
use super::WATCHDOG_CYCLES;
use crate::log::record::{fill, MAX_CHANNELS};
use crate::log::LogHandle;
use crate::runner::{cycle_record, run_cycle, CycleError, CycleOutput, CycleTiming, Pace, Pacer};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use upright_core::{CommandFrame, Hardware, Safety, SensorFrame, TripReason};

/// How the hardware node runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HardwareNodeOptions {
    /// Real time or lockstep.
    pub pace: Pace,
    /// Control period.
    pub period: Duration,
    /// Cycles to run.
    pub cycles: u64,
    /// How long to wait for a controller's hello.
    pub connect_timeout: Duration,
    /// Lockstep only: how long (wall clock) a controller that is still alive may take over one
    /// command before the cycle counts as missed (a hung controller). Lockstep waits for every
    /// command of a live controller, so a slow or descheduled controller never changes the
    /// trajectory; a controller that died is noticed at once, whatever this is.
    pub lockstep_command_timeout: Duration,
    /// End the run this many cycles after the command watchdog tripped (the safe state is
    /// latched and the controller is gone; the log keeps the aftermath); `None`: run all cycles.
    pub stop_after_trip: Option<u64>,
}

/// What a hardware node run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HardwareNodeOutcome {
    /// Cycles run.
    pub cycles: u64,
    /// The accepted controller.
    pub controller_id: u64,
    /// Cycle at which the command watchdog tripped, if it did.
    pub watchdog_trip_cycle: Option<u64>,
    /// Cycle of the last command received.
    pub last_command_cycle: Option<u64>,
    /// Commands ignored (foreign identity or stale sequence).
    pub ignored_commands: u64,
    /// Cycles on which the safety layer was tripped (the safe command went out).
    pub tripped_cycles: u64,
    /// Whether the stop flag ended the run.
    pub stopped: bool,
    /// Wall-clock time from the first cycle to the end of the run, seconds.
    pub wall_s: f64,
}

/// Why the hardware node stopped.
#[derive(Debug, thiserror::Error)]
pub enum HardwareNodeError<E: std::fmt::Debug + std::fmt::Display> {
    /// Shared memory failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// No controller said hello in time.
    #[error("no controller connected within {:.1} s", .0.as_secs_f64())]
    NoController(Duration),
    /// Another hardware node already serves this session.
    #[error(
        "session `{0}` already has a hardware node: stop it, or give this one another --session"
    )]
    SessionTaken(String),
    /// The backend failed (the safe command was sent if possible).
    #[error("hardware error at cycle {cycle}: {error}")]
    Hardware {
        /// The cycle.
        cycle: u64,
        /// The backend's error.
        error: E,
    },
}

impl<E: std::fmt::Debug + std::fmt::Display> From<OpenError> for HardwareNodeError<E> {
    fn from(e: OpenError) -> Self {
        match e {
            OpenError::SessionTaken(s) => Self::SessionTaken(s),
            OpenError::Transport(t) => Self::Transport(t),
        }
    }
}

/// The accepted controller: its hello, and whether it is known to be gone.
struct Peer {
    id: u64,
    hello: CommandMsg,
    gone: bool,
}

/// How often a lockstep node waiting for its peer asks the transport whether the peer still
/// lives (and how often a wait looks at the stop flag).
pub(crate) const LIVENESS_POLL: Duration = Duration::from_millis(20);

/// Runs the hardware side of session `session` over iceoryx2 against `hardware`.
pub fn run_hardware_node<H, const NY: usize, const NU: usize>(
    hardware: &mut H,
    safety: &mut Safety<NY, NU>,
    session: &str,
    options: &HardwareNodeOptions,
    stop: &AtomicBool,
    log: Option<&mut LogHandle>,
) -> Result<HardwareNodeOutcome, HardwareNodeError<H::Error>>
where
    H: Hardware<NY, NU>,
    H::Error: std::fmt::Display,
{
    run_hardware_node_tuned(hardware, safety, session, options, stop, log, None)
}

/// What a hardware node may do to its safety layer between cycles (the live view's changes):
/// called with each cycle's sensor time before the cycle's command is screened; `true` when
/// the stop latch was applied, which makes this cycle the run's last.
pub type BetweenCycles<'a, const NY: usize, const NU: usize> =
    dyn FnMut(u64, &mut Safety<NY, NU>) -> bool + 'a;

/// [`run_hardware_node`] with `between` run before each cycle's screening.
pub fn run_hardware_node_tuned<H, const NY: usize, const NU: usize>(
    hardware: &mut H,
    safety: &mut Safety<NY, NU>,
    session: &str,
    options: &HardwareNodeOptions,
    stop: &AtomicBool,
    log: Option<&mut LogHandle>,
    between: Option<&mut BetweenCycles<'_, NY, NU>>,
) -> Result<HardwareNodeOutcome, HardwareNodeError<H::Error>>
where
    H: Hardware<NY, NU>,
    H::Error: std::fmt::Display,
{
    let mut link = ShmHardware::open(session)?;
    run_hardware_node_tuned_on(&mut link, hardware, safety, options, stop, log, between)
}

/// Runs the hardware side of a session over `link` against `hardware`.
pub fn run_hardware_node_on<L, H, const NY: usize, const NU: usize>(
    link: &mut L,
    hardware: &mut H,
    safety: &mut Safety<NY, NU>,
    options: &HardwareNodeOptions,
    stop: &AtomicBool,
    log: Option<&mut LogHandle>,
) -> Result<HardwareNodeOutcome, HardwareNodeError<H::Error>>
where
    L: HardwareLink,
    H: Hardware<NY, NU>,
    H::Error: std::fmt::Display,
{
    run_hardware_node_tuned_on(link, hardware, safety, options, stop, log, None)
}

/// [`run_hardware_node_on`] with `between` run before each cycle's screening.
pub fn run_hardware_node_tuned_on<L, H, const NY: usize, const NU: usize>(
    link: &mut L,
    hardware: &mut H,
    safety: &mut Safety<NY, NU>,
    options: &HardwareNodeOptions,
    stop: &AtomicBool,
    mut log: Option<&mut LogHandle>,
    mut between: Option<&mut BetweenCycles<'_, NY, NU>>,
) -> Result<HardwareNodeOutcome, HardwareNodeError<H::Error>>
where
    L: HardwareLink,
    H: Hardware<NY, NU>,
    H::Error: std::fmt::Display,
{
    let Some(mut peer) = wait_for_hello(link, options.connect_timeout, stop)? else {
        if stop.load(Ordering::Relaxed) {
            return Ok(HardwareNodeOutcome {
                stopped: true,
                ..HardwareNodeOutcome::default()
            });
        }
        return Err(HardwareNodeError::NoController(options.connect_timeout));
    };
    let mut out = HardwareNodeOutcome {
        cycles: 0,
        controller_id: peer.id,
        watchdog_trip_cycle: None,
        last_command_cycle: None,
        ignored_commands: 0,
        tripped_cycles: 0,
        stopped: false,
        wall_s: 0.0,
    };
    let wall = Instant::now();
    let mut pacer = Pacer::new(options.period);
    let mut sensors = SensorFrame::<NY>::default();
    let mut held = Held::<NU>::default();
    let mut last_start = Instant::now();
    for cycle in 0..options.cycles {
        if stop.load(Ordering::Relaxed) {
            out.stopped = true;
            break;
        }
        if lingered_enough(out.watchdog_trip_cycle, options.stop_after_trip, cycle) {
            break;
        }
        let (start, deadline) = match options.pace {
            Pace::RealTime { .. } => {
                let start = pacer.wait().start;
                (start, command_deadline(&pacer, start, options.period))
            }
            Pace::Lockstep => {
                let now = Instant::now();
                (now, now + options.lockstep_command_timeout)
            }
        };
        let period_ns = duration_ns(start - last_start);
        last_start = start;
        let wait = Wait {
            cycle,
            deadline,
            lockstep: options.pace == Pace::Lockstep,
            stop,
        };
        let mut latched = false;
        let decided = run_cycle(hardware, &mut sensors, |s| {
            // Before the state goes out: a latched stop makes it the last one (`done`), so
            // the controller ends cleanly.
            latched = between.as_mut().is_some_and(|f| f(s.stamp_ns, safety));
            let done = cycle + 1 == options.cycles || latched;
            publish_state(link, cycle, s, done, peer.id)?;
            let command = match out.watchdog_trip_cycle {
                None => receive_command(link, &mut peer, &wait, &mut out)?,
                Some(_) => None, // latched safe: nobody's command matters any more
            };
            held.take(command.as_ref(), cycle, &mut out);
            if held.missed >= watchdog_limit(&out, options, peer.gone)
                && out.watchdog_trip_cycle.is_none()
            {
                safety.trip(TripReason::CommandTimeout {
                    missed_cycles: held.missed,
                });
                out.watchdog_trip_cycle = Some(cycle);
                send_event(link, cycle, event_kind::COMMAND_TIMEOUT, peer.id);
            }
            Ok(held.screen(safety, s, command.as_ref()))
        });
        let decided = match decided {
            Ok(d) => d,
            Err(CycleError::Hardware(error)) => {
                return Err(HardwareNodeError::Hardware { cycle, error })
            }
            Err(CycleError::Decide(e)) => return Err(HardwareNodeError::Transport(e)),
        };
        out.tripped_cycles += u64::from(decided.trip.is_some());
        if log.is_some() || link.wants_telemetry() {
            let timing = CycleTiming {
                period_ns,
                compute_ns: duration_ns(start.elapsed()),
                overrun: matches!(options.pace, Pace::RealTime { .. })
                    && Instant::now() > deadline + options.period / 10,
            };
            let record = cycle_record(cycle, &sensors, &decided, timing);
            link.telemetry(&record);
            if let Some(log) = log.as_deref_mut() {
                log.push(record);
            }
        }
        out.cycles += 1;
        if latched {
            break;
        }
    }
    let _ = hardware.write(&CommandFrame::SAFE);
    out.wall_s = wall.elapsed().as_secs_f64();
    Ok(out)
}

/// The last command received, held until the next one, and the cycles missed since.
struct Held<const NU: usize> {
    values: [f64; NU],
    enable: bool,
    missed: u32,
}

impl<const NU: usize> Default for Held<NU> {
    fn default() -> Self {
        Self {
            values: [0.0; NU],
            enable: false,
            missed: 0,
        }
    }
}

impl<const NU: usize> Held<NU> {
    /// Takes this cycle's command, or counts it missed.
    fn take(&mut self, command: Option<&CommandMsg>, cycle: u64, out: &mut HardwareNodeOutcome) {
        match command {
            Some(c) => {
                self.missed = 0;
                fill(&mut self.values, &c.values);
                self.enable = c.enable != 0;
                out.last_command_cycle = Some(cycle);
            }
            None => self.missed = self.missed.saturating_add(1),
        }
    }

    /// The held command through the safety layer, as the cycle's output (the estimate and the
    /// rejections are the controller's, when its command came).
    fn screen<const NY: usize>(
        &self,
        safety: &mut Safety<NY, NU>,
        sensors: &SensorFrame<NY>,
        command: Option<&CommandMsg>,
    ) -> CycleOutput<NU> {
        let (mut frame, status) = safety.check(sensors, &self.values);
        frame.enable &= self.enable;
        CycleOutput {
            command: frame,
            requested: self.values,
            estimate: command.map_or([0.0; MAX_CHANNELS], |c| c.estimate),
            trip: status.tripped,
            rejected: command.map_or(0, |c| c.rejected),
            readmitted: command.map_or(0, |c| c.readmitted),
            solver: command.and_then(CommandMsg::solve),
        }
    }
}

/// Missed cycles that trip the watchdog: [`WATCHDOG_CYCLES`] once the controller has commanded
/// (or is known to be gone); before its first command (the actuators are still disabled) it has
/// the connect timeout, so a controller that is slow to answer its first states is not mistaken
/// for a dead one.
fn watchdog_limit(out: &HardwareNodeOutcome, options: &HardwareNodeOptions, gone: bool) -> u32 {
    if out.last_command_cycle.is_some() || gone {
        return WATCHDOG_CYCLES;
    }
    let grace = options.connect_timeout.as_secs_f64() / options.period.as_secs_f64().max(1e-9);
    (grace as u32).max(WATCHDOG_CYCLES)
}

/// When the command of a real-time cycle that started at `start` must be in: the end of the
/// cycle on the pacer's grid less a tenth of a period for the write, and never less than 0.9
/// period after the state went out. A cycle that starts late (the node was descheduled) still
/// gives the controller its window: otherwise every late cycle would count as a missed command
/// and one 3-period hiccup of this node would trip the watchdog.
fn command_deadline(pacer: &Pacer, start: Instant, period: Duration) -> Instant {
    // After `wait`, the pacer's next deadline is one period past this cycle's end.
    let end = (pacer.deadline() - period).max(start + period);
    end - period / 10
}

/// Whether the run has gone on long enough after a watchdog trip.
fn lingered_enough(trip: Option<u64>, linger: Option<u64>, cycle: u64) -> bool {
    matches!((trip, linger), (Some(t), Some(n)) if cycle > t.saturating_add(n))
}

fn wait_for_hello<L: HardwareLink>(
    link: &mut L,
    timeout: Duration,
    stop: &AtomicBool,
) -> Result<Option<Peer>, TransportError> {
    let until = Instant::now() + timeout;
    while Instant::now() < until && !stop.load(Ordering::Relaxed) {
        while let Some(msg) = link.next_command(Instant::now())? {
            if msg.seq == HELLO {
                return Ok(Some(Peer {
                    id: msg.controller_id,
                    hello: msg,
                    gone: false,
                }));
            }
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    Ok(None)
}

fn publish_state<L: HardwareLink, const NY: usize>(
    link: &mut L,
    cycle: u64,
    sensors: &SensorFrame<NY>,
    done: bool,
    controller_id: u64,
) -> Result<(), TransportError> {
    let mut msg = StateMsg {
        seq: cycle,
        stamp_ns: sensors.stamp_ns,
        values: [0.0; MAX_CHANNELS],
        fresh: [0; MAX_CHANNELS],
        count: NY as u32,
        done: u32::from(done),
        controller_id,
    };
    fill(&mut msg.values, &sensors.values);
    for (f, s) in msg.fresh.iter_mut().zip(sensors.fresh.iter()) {
        *f = u8::from(*s);
    }
    link.send_state(&msg)
}

/// One cycle's wait for its command.
struct Wait<'a> {
    cycle: u64,
    /// Real time: the end of the command window; lockstep: the hang limit.
    deadline: Instant,
    /// Lockstep waits for every command of a live controller.
    lockstep: bool,
    stop: &'a AtomicBool,
}

/// Waits for the command answering `wait.cycle`; ignores and reports others. Gives up at the
/// deadline, on a stop request, when the transport says the command is lost, or (lockstep) as
/// soon as the transport says the controller is gone.
fn receive_command<L: HardwareLink>(
    link: &mut L,
    peer: &mut Peer,
    wait: &Wait,
    out: &mut HardwareNodeOutcome,
) -> Result<Option<CommandMsg>, TransportError> {
    let mut asked = Instant::now();
    loop {
        // Wake at the deadline, and often enough to look at the stop flag and the peer.
        let until = wait.deadline.min(Instant::now() + LIVENESS_POLL);
        if let Some(msg) = take_command(link, peer.id, wait.cycle, until, out)? {
            return Ok(Some(msg));
        }
        if peer.gone
            || wait.stop.load(Ordering::Relaxed)
            || link.command_lost(wait.cycle)
            || Instant::now() >= wait.deadline
        {
            return Ok(None);
        }
        if wait.lockstep && asked.elapsed() >= LIVENESS_POLL {
            asked = Instant::now();
            if !link.controller_alive(&peer.hello) {
                peer.gone = true;
                // Its last command may have arrived just before it left.
                return take_command(link, peer.id, wait.cycle, Instant::now(), out);
            }
        }
    }
}

/// Takes commands until the one answering `cycle` from `controller_id` (waiting until `until`
/// at most); every other command is counted as ignored and reported as an event.
fn take_command<L: HardwareLink>(
    link: &mut L,
    controller_id: u64,
    cycle: u64,
    until: Instant,
    out: &mut HardwareNodeOutcome,
) -> Result<Option<CommandMsg>, TransportError> {
    while let Some(msg) = link.next_command(until)? {
        if msg.controller_id != controller_id {
            out.ignored_commands += 1;
            send_event(link, cycle, event_kind::FOREIGN_COMMAND, msg.controller_id);
        } else if msg.seq == cycle {
            return Ok(Some(msg));
        } else if msg.seq != HELLO {
            out.ignored_commands += 1;
            send_event(link, cycle, event_kind::STALE_COMMAND, msg.controller_id);
        }
    }
    Ok(None)
}

fn send_event<L: HardwareLink>(link: &mut L, cycle: u64, kind: u32, controller_id: u64) {
    // Events are advisory: a failure to publish one must not stop the loop.
    link.send_event(&EventMsg {
        cycle,
        kind,
        controller_id,
    });
}

fn duration_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> HardwareNodeOptions {
        HardwareNodeOptions {
            pace: Pace::RealTime { rate_hz: 100.0 },
            period: Duration::from_millis(10),
            cycles: 1000,
            connect_timeout: Duration::from_secs(2),
            lockstep_command_timeout: Duration::from_secs(10),
            stop_after_trip: None,
        }
    }

    #[test]
    fn a_controller_gets_the_connect_timeout_for_its_first_command() {
        let out = HardwareNodeOutcome::default();
        assert_eq!(watchdog_limit(&out, &options(), false), 200);
    }

    #[test]
    fn once_commanding_or_gone_three_missed_cycles_trip() {
        let commanding = HardwareNodeOutcome {
            last_command_cycle: Some(4),
            ..HardwareNodeOutcome::default()
        };
        assert_eq!(
            watchdog_limit(&commanding, &options(), false),
            WATCHDOG_CYCLES
        );
        let never = HardwareNodeOutcome::default();
        assert_eq!(watchdog_limit(&never, &options(), true), WATCHDOG_CYCLES);
    }
}
