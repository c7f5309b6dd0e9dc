//! Optional real-time priority, CPU pinning and awake idle CPUs, with a clear warning for
//! what is not permitted.

use std::time::Duration;

use thread_priority::{ThreadPriority, ThreadPriorityValue};
use upright_drivers::cpu_wake_latency::CpuWakeLatency;

/// What to ask of the OS for the loop thread.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct RealtimeOptions {
    /// Ask for the highest real-time priority (SCHED_FIFO on Linux).
    pub priority: bool,
    /// Pin the loop thread to this CPU.
    pub cpu: Option<usize>,
    /// Keep idle CPUs awake for the run (a CPU wake-up latency bound of 0 through Linux's PM
    /// QoS), so that neither the pacer's wake-up nor a device's reply waits for a CPU to
    /// leave an idle state.
    pub cpus_awake: bool,
}

/// What the OS granted.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct RealtimeReport {
    /// Real-time priority is in effect.
    pub priority: bool,
    /// The thread is pinned to this CPU.
    pub pinned: Option<usize>,
    /// Idle CPUs are held awake.
    pub cpus_awake: bool,
    /// Warnings for what was asked and refused, with what to do about it.
    pub warnings: Vec<String>,
}

impl RealtimeReport {
    /// Anything was granted or refused (otherwise nothing was asked).
    pub fn any(&self) -> bool {
        self.priority || self.pinned.is_some() || self.cpus_awake || !self.warnings.is_empty()
    }
}

impl std::fmt::Display for RealtimeReport {
    /// `priority SCHED_FIFO, pinned to CPU 1, idle CPUs held awake` (the warnings are not
    /// included: print them on their own lines).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "priority {}, {}, idle CPUs {}",
            if self.priority {
                "SCHED_FIFO"
            } else {
                "normal"
            },
            self.pinned
                .map_or("not pinned".to_string(), |c| format!("pinned to CPU {c}")),
            if self.cpus_awake {
                "held awake"
            } else {
                "may sleep"
            }
        )
    }
}

/// What must stay alive for the grants to last: dropping it lets the CPUs sleep again.
#[derive(Debug, Default)]
pub struct RealtimeHold {
    _awake: Option<CpuWakeLatency>,
}

/// Applies `options` to the calling thread (and, for `cpus_awake`, to the machine until the
/// returned hold is dropped).
pub fn apply(options: RealtimeOptions) -> (RealtimeReport, RealtimeHold) {
    let mut report = RealtimeReport::default();
    let mut hold = RealtimeHold::default();
    if options.cpus_awake {
        match CpuWakeLatency::hold(Duration::ZERO) {
            Ok(awake) => {
                report.cpus_awake = true;
                hold._awake = Some(awake);
            }
            Err(e) => report.warnings.push(format!(
                "idle CPUs not held awake ({e}); replies and deadlines may wait for a CPU to wake"
            )),
        }
    }
    if options.priority {
        let max = ThreadPriorityValue::try_from(99u8).map(ThreadPriority::Crossplatform);
        match max.map(|p| p.set_for_current()) {
            Ok(Ok(())) => report.priority = true,
            Ok(Err(e)) => report.warnings.push(format!(
                "real-time priority refused ({e}): run as root, or grant it with `setcap cap_sys_nice+ep <binary>` or an rtprio limit in /etc/security/limits.conf; the loop runs at normal priority"
            )),
            Err(e) => report.warnings.push(format!("real-time priority: {e}")),
        }
    }
    if let Some(cpu) = options.cpu {
        let ids = core_affinity::get_core_ids().unwrap_or_default();
        match ids.into_iter().find(|c| c.id == cpu) {
            Some(id) if core_affinity::set_for_current(id) => report.pinned = Some(cpu),
            Some(_) => report.warnings.push(format!(
                "could not pin the loop to CPU {cpu}; it may migrate"
            )),
            None => report.warnings.push(format!(
                "CPU {cpu} does not exist or is not allowed; the loop is not pinned"
            )),
        }
    }
    (report, hold)
}
