//! The controller node: answers every state with a command until the hardware node says done,
//! and reports the hardware node's death instead of waiting forever. Written once against
//! [`ControllerLink`], for every transport.

use super::hardware_node::LIVENESS_POLL;
use super::link::{ControllerLink, TransportError};
use super::messages::{CommandMsg, HELLO};
use super::services::split_id;
use super::shm_link::ShmController;
use crate::log::record::{fill, MAX_ACTUATORS, MAX_CHANNELS};
use crate::runner::LoopController;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use upright_core::SensorFrame;

/// What a controller node run did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ControllerNodeOutcome {
    /// States answered.
    pub cycles: u64,
    /// Whether the stop flag ended the run.
    pub stopped: bool,
    /// States left unanswered because a newer one had already arrived.
    pub skipped: u64,
}

/// Why the controller node stopped.
#[derive(Debug, thiserror::Error)]
pub enum ControllerNodeError {
    /// The transport failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The hardware node stopped publishing (it died, or hung).
    #[error(
        "hardware node {} after {}: it stopped or died",
        silence(waited),
        after(last_cycle)
    )]
    HardwareLost {
        /// The last state received.
        last_cycle: Option<u64>,
        /// How long the controller waited.
        waited: Duration,
    },
    /// The session's hardware node accepted another controller; this one's commands would be
    /// ignored.
    #[error("session `{session}` already has a controller (identity {accepted}); this one (identity {id}) was refused")]
    Refused {
        /// The session.
        session: String,
        /// The controller the hardware node accepted.
        accepted: u64,
        /// This controller's identity.
        id: u64,
    },
    /// The controller faulted.
    #[error("controller fault at cycle {cycle}: {message}")]
    Controller {
        /// The cycle.
        cycle: u64,
        /// What it said.
        message: String,
    },
}

fn silence(waited: &Duration) -> String {
    if waited.is_zero() {
        "gone".into()
    } else {
        format!("silent for {:.2} s", waited.as_secs_f64())
    }
}

fn after(last_cycle: &Option<u64>) -> String {
    last_cycle.map_or("before its first state".into(), |c| format!("cycle {c}"))
}

/// How often a controller that has no state yet repeats its hello.
const HELLO_EVERY: Duration = Duration::from_millis(20);

/// Runs `controller` as the controller of `session` over iceoryx2 with identity `id`.
pub fn run_controller_node<C, const NY: usize, const NU: usize>(
    controller: &mut C,
    session: &str,
    id: u64,
    silence_timeout: Duration,
    stop: &AtomicBool,
) -> Result<ControllerNodeOutcome, ControllerNodeError>
where
    C: LoopController<NY, NU>,
{
    let mut link = ShmController::open(session)?;
    run_controller_node_on::<_, _, NY, NU>(&mut link, controller, id, silence_timeout, stop)
}

/// Runs `controller` as the controller of `link`'s session with identity `id`.
pub fn run_controller_node_on<L, C, const NY: usize, const NU: usize>(
    link: &mut L,
    controller: &mut C,
    id: u64,
    silence_timeout: Duration,
    stop: &AtomicBool,
) -> Result<ControllerNodeOutcome, ControllerNodeError>
where
    L: ControllerLink,
    C: LoopController<NY, NU>,
{
    let hello = CommandMsg {
        controller_id: id,
        seq: HELLO,
        values: [0.0; MAX_ACTUATORS],
        estimate: [0.0; MAX_CHANNELS],
        enable: 0,
        rejected: 0,
        readmitted: 0,
        publisher: split_id(link.identity()),
        ..CommandMsg::default()
    };
    let mut out = ControllerNodeOutcome {
        cycles: 0,
        stopped: false,
        skipped: 0,
    };
    let mut last_cycle = None;
    let mut last_heard = Instant::now();
    let mut last_hello = None::<Instant>;
    let mut last_asked = Instant::now();
    let mut frame = SensorFrame::<NY>::default();
    loop {
        if stop.load(Ordering::Relaxed) {
            out.stopped = true;
            return Ok(out);
        }
        // Wake for the next hello, the silence timeout, the next liveness poll, the stop flag.
        let until = Instant::now() + HELLO_EVERY.min(LIVENESS_POLL);
        let Some(mut msg) = link.next_state(until.min(last_heard + silence_timeout))? else {
            if last_cycle.is_none() && last_hello.is_none_or(|t| t.elapsed() >= HELLO_EVERY) {
                link.send_command(&hello)?;
                last_hello = Some(Instant::now());
            }
            if last_heard.elapsed() > silence_timeout {
                return Err(ControllerNodeError::HardwareLost {
                    last_cycle,
                    waited: last_heard.elapsed(),
                });
            }
            // Once it has served states, a hardware node the transport says is gone has died or
            // stopped: no need to wait out the silence timeout.
            if last_cycle.is_some() && last_asked.elapsed() >= LIVENESS_POLL {
                last_asked = Instant::now();
                // A stop requested meanwhile wins: the hardware node may have stopped on it.
                if !link.hardware_alive() && !stop.load(Ordering::Relaxed) {
                    return Err(ControllerNodeError::HardwareLost {
                        last_cycle,
                        waited: Duration::ZERO,
                    });
                }
            }
            continue;
        };
        // Behind (states queued while this node was descheduled): answer only the newest; the
        // older ones' commands would arrive too late and be ignored as stale anyway.
        while let Some(newer) = link.next_state(Instant::now())? {
            msg = newer;
            out.skipped += 1;
        }
        if msg.controller_id != id {
            return Err(ControllerNodeError::Refused {
                session: link.session().to_string(),
                accepted: msg.controller_id,
                id,
            });
        }
        last_heard = Instant::now();
        last_cycle = Some(msg.seq);
        fill(&mut frame.values, &msg.values);
        for (f, m) in frame.fresh.iter_mut().zip(msg.fresh.iter()) {
            *f = *m != 0;
        }
        frame.stamp_ns = msg.stamp_ns;
        let cycle =
            controller
                .cycle(&frame)
                .map_err(|message| ControllerNodeError::Controller {
                    cycle: msg.seq,
                    message,
                })?;
        let mut reply = CommandMsg {
            seq: msg.seq,
            estimate: cycle.estimate,
            enable: u32::from(cycle.command.enable),
            rejected: cycle.rejected,
            readmitted: cycle.readmitted,
            ..hello
        };
        fill(&mut reply.values, &cycle.command.values);
        reply.set_solve(cycle.solver.as_ref());
        link.send_command(&reply)?;
        out.cycles += 1;
        if msg.done != 0 {
            return Ok(out);
        }
    }
}
