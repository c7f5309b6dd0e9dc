//! `upright odrive probe`: does a positive command turn an axis's encoder positive? A small
//! current for a short time, bounded by [`MAX_CURRENT_A`], [`MAX_DURATION_S`] and
//! [`MAX_TRAVEL_TURNS`], with the encoder watched throughout. The axis is armed with its own
//! watchdog set (so that a host that dies mid-pulse, or a cable pulled, stops the motor within
//! [`WATCHDOG_TIMEOUT_S`]), and it is left idle with zero command and its settings restored
//! whatever happens: done, failed, or stopped by a signal.
//!
//! Generic over the [`Transport`], so the same code runs on a serial port and, in tests, on an
//! in-memory emulated board whose time the test controls.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use upright_drivers::odrive::error_bits::{decode, ErrorField};
use upright_drivers::odrive::firmware::{
    axis_state_name, CommandUnit, PositionUnit, AXIS_STATE_CLOSED_LOOP_CONTROL, AXIS_STATE_IDLE,
    CONTROL_MODE_TORQUE_OR_CURRENT,
};
use upright_drivers::odrive::{AxisSignal, Client, FirmwareVersion, OdriveError, Transport, Value};

use super::odrive_values::value_bits;

/// Default probe current (A).
pub const DEFAULT_CURRENT_A: f64 = 2.0;
/// Largest probe current accepted (A): a push, not a drive.
pub const MAX_CURRENT_A: f64 = 5.0;
/// Default pulse length (s).
pub const DEFAULT_DURATION_S: f64 = 0.3;
/// Longest pulse accepted (s).
pub const MAX_DURATION_S: f64 = 2.0;
/// The pulse ends as soon as the motor has turned this far (turns of the motor shaft).
pub const MAX_TRAVEL_TURNS: f64 = 0.25;
/// Less encoder motion than this (turns) says nothing about the direction.
pub const MIN_TRAVEL_TURNS: f64 = 0.005;
/// The axis watchdog's timeout during the probe (s), fed at every look at the encoder.
pub const WATCHDOG_TIMEOUT_S: f64 = 1.0;
/// How often the encoder is read during the pulse.
const POLL: Duration = Duration::from_millis(10);
/// How long the axis may take to enter closed loop control.
const ARM_WAIT: Duration = Duration::from_millis(500);
/// `INPUT_MODE_PASSTHROUGH` (0.5.x): the torque command applies as written.
const INPUT_MODE_PASSTHROUGH: f64 = 1.0;

/// What to probe and how hard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeSettings {
    /// The axis on the board.
    pub axis: usize,
    /// Motor current of the pulse (A), positive.
    pub current_a: f64,
    /// Length of the pulse.
    pub duration: Duration,
}

impl ProbeSettings {
    /// Checks the current and duration against the probe's maximums.
    pub fn new(axis: usize, current_a: f64, duration_s: f64) -> Result<Self, ProbeError> {
        if !(current_a > 0.0 && current_a <= MAX_CURRENT_A) {
            return Err(ProbeError::Current(current_a));
        }
        if !(duration_s > 0.0 && duration_s <= MAX_DURATION_S) {
            return Err(ProbeError::Duration(duration_s));
        }
        Ok(Self {
            axis,
            current_a,
            duration: Duration::from_secs_f64(duration_s),
        })
    }
}

/// What a probe measured.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeOutcome {
    /// The axis.
    pub axis: usize,
    /// The board's firmware family.
    pub firmware: FirmwareVersion,
    /// Motor current of the pulse (A).
    pub current_a: f64,
    /// The command written, in the firmware's unit (N·m on 0.5.x, A on 0.4.x).
    pub command: f64,
    /// Encoder motion during the pulse, in motor turns (positive: the encoder counted up).
    pub travel_turns: f64,
    /// How long the pulse lasted.
    pub elapsed: Duration,
    /// Why the pulse ended before its duration, if it did.
    pub cut_short: Option<String>,
}

impl ProbeOutcome {
    /// +1 when the positive command turned the encoder positive, -1 when negative.
    pub fn encoder_sign(&self) -> i8 {
        if self.travel_turns < 0.0 {
            -1
        } else {
            1
        }
    }

    /// Whether command and encoder agree on this axis.
    pub fn agrees(&self) -> bool {
        self.encoder_sign() == 1
    }
}

/// Why a probe gave no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProbeError {
    /// The current is out of bounds.
    #[error("--current {0} A: give a current above 0 and at most {MAX_CURRENT_A} A")]
    Current(f64),
    /// The duration is out of bounds.
    #[error("--duration {0} s: give a duration above 0 and at most {MAX_DURATION_S} s")]
    Duration(f64),
    /// The board has no such axis.
    #[error("axis {axis}: the board has {available} axes (0 to {})", .available.saturating_sub(1))]
    NoAxis {
        /// Axis asked for.
        axis: usize,
        /// Axes the board has.
        available: usize,
    },
    /// The board lacks an endpoint the probe needs.
    #[error("axis {axis}: the board has no {what}")]
    Missing {
        /// The axis.
        axis: usize,
        /// What is missing.
        what: String,
    },
    /// The axis is not idle: something else may be driving it.
    #[error(
        "axis {axis} is in {state}, not IDLE: another program may be driving it; stop it first \
         (write 1 to axis{axis}.requested_state)"
    )]
    NotIdle {
        /// The axis.
        axis: usize,
        /// Its state, named.
        state: String,
    },
    /// Errors are latched on the axis, so it would refuse closed loop.
    #[error(
        "axis {axis} has errors latched ({errors}); clear them first: upright odrive errors \
         --port PORT --clear"
    )]
    Latched {
        /// The axis.
        axis: usize,
        /// The errors, named.
        errors: String,
    },
    /// A configuration value the probe needs is unusable.
    #[error("axis {axis}: {name} is {value}; {fix}")]
    BadSetting {
        /// The axis.
        axis: usize,
        /// The endpoint.
        name: String,
        /// Its value.
        value: String,
        /// What to do.
        fix: &'static str,
    },
    /// The axis did not enter closed loop control.
    #[error(
        "axis {axis} did not enter closed loop control (it is in {state}{errors}); is the motor \
         calibrated and the encoder ready (requested_state 3 runs the full calibration)?"
    )]
    NotArmed {
        /// The axis.
        axis: usize,
        /// Its state, named.
        state: String,
        /// Its errors, named, with a leading separator (or empty).
        errors: String,
    },
    /// The encoder did not move enough to tell a direction.
    #[error(
        "axis {axis}: the encoder moved {travel:+.4} turn in {elapsed:.2} s under {current} A, \
         less than {MIN_TRAVEL_TURNS} turn, so the direction cannot be told{cut_short}: is the \
         motor free to turn, is the current above its friction, is the encoder connected?"
    )]
    DidNotMove {
        /// The axis.
        axis: usize,
        /// Encoder motion (turns).
        travel: f64,
        /// Pulse length (s).
        elapsed: f64,
        /// Probe current (A).
        current: f64,
        /// Why the pulse ended early, with a leading separator (or empty).
        cut_short: String,
    },
    /// Talking to the board failed.
    #[error("{0}")]
    Odrive(#[from] OdriveError),
    /// SIGINT or SIGTERM arrived; the axis was made safe.
    #[error("stopped by a signal; axis {axis} is idle with zero command")]
    Interrupted {
        /// The axis.
        axis: usize,
    },
    /// The axis is safe but its settings were not all put back.
    #[error(
        "{outcome}; axis {axis} is idle with zero command, but its settings could not all be \
         restored ({error}): check controller.config.control_mode and config.watchdog_timeout"
    )]
    NotRestored {
        /// The axis.
        axis: usize,
        /// What the probe itself came to.
        outcome: String,
        /// The failure.
        error: OdriveError,
    },
    /// The axis could not be put back to idle.
    #[error(
        "{outcome}; then axis {axis} could not be made safe ({error}): it may still be driven \
         until its watchdog stops it within {WATCHDOG_TIMEOUT_S} s; if not, power the board off"
    )]
    Unsafe {
        /// The axis.
        axis: usize,
        /// What the probe itself came to.
        outcome: String,
        /// The failure.
        error: OdriveError,
    },
}

/// The endpoint names of one axis, in its firmware's naming.
struct AxisNames {
    axis: usize,
    firmware: FirmwareVersion,
    error: String,
    current_state: String,
    requested_state: String,
    command: String,
    control_mode: String,
    input_mode: Option<String>,
    position: String,
    counts_per_turn: Option<String>,
    torque_constant: Option<String>,
    watchdog_timeout: String,
    enable_watchdog: Option<String>,
    watchdog_feed: String,
}

impl AxisNames {
    fn resolve<T: Transport>(client: &Client<T>, axis: usize) -> Result<Self, ProbeError> {
        let table = client.table()?;
        let firmware = client
            .firmware()
            .unwrap_or_else(|| FirmwareVersion::infer(table));
        let available = (0..)
            .take_while(|n| table.contains(&format!("axis{n}.current_state")))
            .count();
        if axis >= available {
            return Err(ProbeError::NoAxis { axis, available });
        }
        let path = |signal| {
            firmware
                .axis_path(axis, signal)
                .filter(|p| table.contains(p))
        };
        let need = |signal| {
            path(signal).ok_or_else(|| ProbeError::Missing {
                axis,
                what: firmware
                    .axis_path(axis, signal)
                    .unwrap_or_else(|| format!("axis{axis} torque command")),
            })
        };
        let input_mode = format!("axis{axis}.controller.config.input_mode");
        Ok(Self {
            axis,
            firmware,
            error: need(AxisSignal::Error)?,
            current_state: need(AxisSignal::CurrentState)?,
            requested_state: need(AxisSignal::RequestedState)?,
            command: need(AxisSignal::TorqueCommand)?,
            control_mode: need(AxisSignal::ControlMode)?,
            input_mode: table.contains(&input_mode).then_some(input_mode),
            position: need(AxisSignal::PosEstimate)?,
            counts_per_turn: path(AxisSignal::EncoderCpr),
            torque_constant: path(AxisSignal::TorqueConstant),
            watchdog_timeout: need(AxisSignal::WatchdogTimeout)?,
            enable_watchdog: path(AxisSignal::EnableWatchdog),
            watchdog_feed: need(AxisSignal::WatchdogFeed)?,
        })
    }
}

/// The settings the probe changes, as found, to put back afterwards.
struct Saved(Vec<(String, Value)>);

impl Saved {
    fn read<T: Transport>(client: &mut Client<T>, names: &AxisNames) -> Result<Self, OdriveError> {
        let changed = [
            Some(&names.control_mode),
            names.input_mode.as_ref(),
            Some(&names.watchdog_timeout),
            names.enable_watchdog.as_ref(),
        ];
        let mut saved = Vec::new();
        for name in changed.into_iter().flatten() {
            saved.push((name.clone(), client.read(name)?));
        }
        Ok(Self(saved))
    }

    fn restore<T: Transport>(&self, client: &mut Client<T>) -> Result<(), OdriveError> {
        // Every setting is tried; the first failure is reported.
        let mut first = Ok(());
        for (name, value) in &self.0 {
            let written = client.write(name, *value);
            if first.is_ok() {
                first = written;
            }
        }
        first
    }
}

/// Probes `settings.axis` on a connected board: pulses it, watches its encoder, and leaves it
/// idle with zero command and its settings restored. `stop` (SIGINT/SIGTERM) ends the pulse
/// at the next look at the encoder.
pub fn probe_axis<T: Transport>(
    client: &mut Client<T>,
    settings: &ProbeSettings,
    stop: &AtomicBool,
) -> Result<ProbeOutcome, ProbeError> {
    let names = AxisNames::resolve(client, settings.axis)?;
    check_ready(client, &names)?;
    let command = command_for(client, &names, settings.current_a)?;
    let units_per_turn = units_per_turn(client, &names)?;
    let saved = Saved::read(client, &names)?;
    let pulse = pulse(client, &names, settings, command, units_per_turn, stop);
    let outcome = || match &pulse {
        Ok(outcome) => format!("the probe measured {:+.4} turn", outcome.travel_turns),
        Err(error) => error.to_string(),
    };
    if let Err(error) = make_idle(client, &names) {
        return Err(ProbeError::Unsafe {
            axis: names.axis,
            outcome: outcome(),
            error,
        });
    }
    if let Err(error) = saved.restore(client) {
        return Err(ProbeError::NotRestored {
            axis: names.axis,
            outcome: outcome(),
            error,
        });
    }
    let outcome = pulse?;
    if outcome.travel_turns.abs() < MIN_TRAVEL_TURNS {
        return Err(ProbeError::DidNotMove {
            axis: outcome.axis,
            travel: outcome.travel_turns,
            elapsed: outcome.elapsed.as_secs_f64(),
            current: outcome.current_a,
            cut_short: outcome
                .cut_short
                .map_or_else(String::new, |why| format!(" ({why})")),
        });
    }
    Ok(outcome)
}

/// The axis must be idle and free of errors before anything is written.
fn check_ready<T: Transport>(client: &mut Client<T>, names: &AxisNames) -> Result<(), ProbeError> {
    let state = state_of(client, names)?;
    if state != AXIS_STATE_IDLE {
        return Err(ProbeError::NotIdle {
            axis: names.axis,
            state: state_text(state),
        });
    }
    let errors = axis_errors(client, names)?;
    if !errors.is_empty() {
        return Err(ProbeError::Latched {
            axis: names.axis,
            errors,
        });
    }
    Ok(())
}

/// The command for `current_a`: the current itself on 0.4.x, times the torque constant on 0.5.x.
fn command_for<T: Transport>(
    client: &mut Client<T>,
    names: &AxisNames,
    current_a: f64,
) -> Result<f64, ProbeError> {
    if names.firmware.command_unit() == CommandUnit::Amperes {
        return Ok(current_a);
    }
    let name = names.torque_constant.as_ref().ok_or(ProbeError::Missing {
        axis: names.axis,
        what: format!("axis{}.motor.config.torque_constant", names.axis),
    })?;
    let constant = client.read(name)?.as_f64();
    if !(constant.is_finite() && constant > 0.0) {
        return Err(ProbeError::BadSetting {
            axis: names.axis,
            name: name.clone(),
            value: constant.to_string(),
            fix: "set the motor's torque constant (N·m/A, 8.27 / KV) first",
        });
    }
    Ok(current_a * constant)
}

/// Encoder units per motor turn: 1 on 0.5.x (turns), `encoder.config.cpr` on 0.4.x (counts).
fn units_per_turn<T: Transport>(
    client: &mut Client<T>,
    names: &AxisNames,
) -> Result<f64, ProbeError> {
    if names.firmware.position_unit() == PositionUnit::Turns {
        return Ok(1.0);
    }
    let name = names.counts_per_turn.as_ref().ok_or(ProbeError::Missing {
        axis: names.axis,
        what: format!("axis{}.encoder.config.cpr", names.axis),
    })?;
    let cpr = client.read(name)?.as_f64();
    if cpr > 0.0 {
        Ok(cpr)
    } else {
        Err(ProbeError::BadSetting {
            axis: names.axis,
            name: name.clone(),
            value: cpr.to_string(),
            fix: "set the encoder's counts per turn first",
        })
    }
}

/// Arms the axis, applies the command and watches the encoder until the duration, the travel
/// limit, the axis leaving closed loop, or `stop`.
fn pulse<T: Transport>(
    client: &mut Client<T>,
    names: &AxisNames,
    settings: &ProbeSettings,
    command: f64,
    units_per_turn: f64,
    stop: &AtomicBool,
) -> Result<ProbeOutcome, ProbeError> {
    if stop.load(Ordering::Relaxed) {
        return Err(ProbeError::Interrupted { axis: names.axis });
    }
    prepare(client, names)?;
    let start = client.read(&names.position)?.as_f64();
    arm(client, names)?;
    client.write_number(&names.command, command)?;
    let began = Instant::now();
    let (travel, cut_short) = loop {
        if stop.load(Ordering::Relaxed) {
            return Err(ProbeError::Interrupted { axis: names.axis });
        }
        let remaining = settings.duration.saturating_sub(began.elapsed());
        std::thread::sleep(remaining.min(POLL));
        client.call(&names.watchdog_feed, &[])?;
        let travel = (client.read(&names.position)?.as_f64() - start) / units_per_turn;
        let state = state_of(client, names)?;
        if state != AXIS_STATE_CLOSED_LOOP_CONTROL {
            let errors = axis_errors(client, names)?;
            let why = format!(
                "the axis left closed loop for {}{}",
                state_text(state),
                if errors.is_empty() {
                    String::new()
                } else {
                    format!(", errors {errors}")
                }
            );
            break (travel, Some(why));
        }
        if travel.abs() >= MAX_TRAVEL_TURNS {
            let why = format!("stopped at the {MAX_TRAVEL_TURNS} turn travel limit");
            break (travel, Some(why));
        }
        if began.elapsed() >= settings.duration {
            break (travel, None);
        }
    };
    Ok(ProbeOutcome {
        axis: names.axis,
        firmware: names.firmware,
        current_a: settings.current_a,
        command,
        travel_turns: travel,
        elapsed: began.elapsed(),
        cut_short,
    })
}

/// Zero command, torque (current) control without input filtering, the watchdog armed and fed.
fn prepare<T: Transport>(client: &mut Client<T>, names: &AxisNames) -> Result<(), OdriveError> {
    client.write_number(&names.command, 0.0)?;
    client.write_number(&names.control_mode, CONTROL_MODE_TORQUE_OR_CURRENT.into())?;
    if let Some(name) = &names.input_mode {
        client.write_number(name, INPUT_MODE_PASSTHROUGH)?;
    }
    client.write_number(&names.watchdog_timeout, WATCHDOG_TIMEOUT_S)?;
    if let Some(name) = &names.enable_watchdog {
        client.write_number(name, 1.0)?;
    }
    client.call(&names.watchdog_feed, &[])?;
    Ok(())
}

/// Requests closed loop control and waits for the axis to report it.
fn arm<T: Transport>(client: &mut Client<T>, names: &AxisNames) -> Result<(), ProbeError> {
    client.write_number(
        &names.requested_state,
        AXIS_STATE_CLOSED_LOOP_CONTROL.into(),
    )?;
    let asked = Instant::now();
    loop {
        let state = state_of(client, names)?;
        if state == AXIS_STATE_CLOSED_LOOP_CONTROL {
            return Ok(());
        }
        // Idle again (refused) or still on its way after the wait: either way, not armed.
        if state == AXIS_STATE_IDLE || asked.elapsed() >= ARM_WAIT {
            let errors = axis_errors(client, names)?;
            return Err(ProbeError::NotArmed {
                axis: names.axis,
                state: state_text(state),
                errors: if errors.is_empty() {
                    String::new()
                } else {
                    format!(", errors {errors}")
                },
            });
        }
        client.call(&names.watchdog_feed, &[])?;
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Zero command, then idle; idle is what makes the axis safe, so it is asked for even when
/// the command could not be written.
fn make_idle<T: Transport>(client: &mut Client<T>, names: &AxisNames) -> Result<(), OdriveError> {
    let zero = client.write_number(&names.command, 0.0);
    client.write_number(&names.requested_state, AXIS_STATE_IDLE.into())?;
    zero
}

fn state_of<T: Transport>(client: &mut Client<T>, names: &AxisNames) -> Result<u8, OdriveError> {
    Ok(client.read(&names.current_state)?.as_f64() as u8)
}

fn state_text(state: u8) -> String {
    axis_state_name(state).map_or_else(|| format!("state {state}"), str::to_owned)
}

/// The axis error bits, named and comma-separated (empty when none).
fn axis_errors<T: Transport>(
    client: &mut Client<T>,
    names: &AxisNames,
) -> Result<String, OdriveError> {
    let bits = value_bits(&client.read(&names.error)?).unwrap_or(0);
    Ok(decode(names.firmware, ErrorField::Axis, bits).join(", "))
}
