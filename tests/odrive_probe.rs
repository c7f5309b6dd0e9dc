//! `upright odrive probe`'s logic in one process, on an emulated board over an in-memory link
//! whose clock the test turns (a fixed step per request), so every outcome is exact whatever
//! the machine's load: the direction of a right and of a reversed encoder on both firmware
//! families; and the axis left idle with zero command and its settings restored when a signal
//! stops the pulse, when one request fails mid-pulse, and, when the link dies for good, the
//! probe's own watchdog stopping the motor.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use upright::app::odrive_probe::{probe_axis, ProbeError, ProbeSettings, WATCHDOG_TIMEOUT_S};
use upright_drivers::odrive::device::DeviceConfig;
use upright_drivers::odrive::firmware::{
    AXIS_ERROR_WATCHDOG_TIMER_EXPIRED, AXIS_STATE_CLOSED_LOOP_CONTROL, AXIS_STATE_IDLE,
};
use upright_drivers::odrive::{
    AxisSignal, Client, ClientConfig, EmulatedOdrive, FirmwareVersion, Framing, Link,
    LoopbackTransport, OdriveError, Transport, Value,
};

/// Device time per request: the board's clock runs only as the host talks to it, and one look
/// at the encoder (three requests) already turns a motor well past the probe's threshold.
const STEP_S: f32 = 0.02;

/// What the link does, beyond carrying bytes.
#[derive(Default)]
struct Faults {
    /// Raised once the motor is driven (a signal arriving mid-pulse).
    stop_when_driven: Option<Arc<AtomicBool>>,
    /// Writes to fail while the motor is driven: `Some(n)` fails the next n, then works.
    fail_when_driven: Option<u32>,
    /// Seconds of device time per request while the motor is driven, instead of [`STEP_S`].
    driven_step_s: Option<f32>,
}

/// An in-memory link to an emulated board that advances the board's clock per request.
struct SteppedLink {
    inner: LoopbackTransport,
    axis: usize,
    faults: Faults,
}

impl SteppedLink {
    fn device(&self) -> &EmulatedOdrive {
        self.inner.device()
    }

    /// In closed loop with a torque commanded: the pulse is on.
    fn driven(&self) -> bool {
        self.device()
            .commanded_torque(self.axis)
            .is_ok_and(|torque| torque != 0.0)
    }
}

impl Transport for SteppedLink {
    fn write(&mut self, bytes: &[u8]) -> Result<(), OdriveError> {
        let driven = self.driven();
        if driven {
            if let Some(stop) = &self.faults.stop_when_driven {
                stop.store(true, Ordering::Relaxed);
            }
            if let Some(left) = self.faults.fail_when_driven.as_mut().filter(|n| **n > 0) {
                *left -= 1;
                return Err(OdriveError::TransportIo {
                    message: "the cable was pulled".into(),
                });
            }
        }
        let step = match self.faults.driven_step_s {
            Some(step) if driven => step,
            _ => STEP_S,
        };
        self.inner.device_mut().advance(step);
        self.inner.write(bytes)
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, OdriveError> {
        self.inner.read(buf, timeout)
    }
}

/// A connected client to a board of `firmware` with unloaded motors, axis 1's encoder
/// reversed, the probed axis in position control (so its restoration shows).
fn board(firmware: FirmwareVersion, axis: usize, faults: Faults) -> Client<SteppedLink> {
    let mut device = EmulatedOdrive::new(DeviceConfig::new(firmware)).expect("device");
    device.attach_free_rotor(0, false).expect("axis 0 motor");
    device.attach_free_rotor(1, true).expect("axis 1 motor");
    let control_mode = firmware
        .axis_path(axis, AxisSignal::ControlMode)
        .expect("control mode");
    let ty = device
        .table()
        .property(&control_mode)
        .expect("mode")
        .value_type;
    device
        .set_value(
            &control_mode,
            Value::from_f64(ty, 3.0).expect("position control"),
        )
        .expect("set mode");
    let link = SteppedLink {
        inner: LoopbackTransport::new(device, Link::Stream),
        axis,
        faults,
    };
    let mut client = Client::new(link, ClientConfig::new(Framing::Stream));
    client.connect().expect("connect");
    client
}

fn settings(axis: usize) -> ProbeSettings {
    ProbeSettings::new(axis, 2.0, 0.05).expect("settings")
}

/// The axis is idle, commands nothing, and has its control mode and watchdog as before.
fn assert_left_safe(client: &mut Client<SteppedLink>, firmware: FirmwareVersion, axis: usize) {
    let device = client.transport_mut().device().clone();
    let value = |signal| {
        let name = firmware.axis_path(axis, signal).expect("name");
        device.value(&name).expect("value").as_f64()
    };
    assert_eq!(device.current_state(axis), Ok(AXIS_STATE_IDLE));
    assert_eq!(value(AxisSignal::TorqueCommand), 0.0);
    assert_eq!(device.commanded_torque(axis), Ok(0.0));
    assert_eq!(value(AxisSignal::ControlMode), 3.0, "control mode restored");
    assert_eq!(value(AxisSignal::WatchdogTimeout), 0.0, "watchdog restored");
    if firmware == FirmwareVersion::V0_5 {
        assert_eq!(value(AxisSignal::EnableWatchdog), 0.0, "watchdog off again");
    }
}

#[test]
fn a_right_and_a_reversed_encoder_on_both_firmware_families() {
    let stop = AtomicBool::new(false);
    for firmware in [FirmwareVersion::V0_5, FirmwareVersion::V0_4] {
        for (axis, agrees) in [(0, true), (1, false)] {
            let mut client = board(firmware, axis, Faults::default());
            let outcome = probe_axis(&mut client, &settings(axis), &stop)
                .unwrap_or_else(|e| panic!("{firmware} axis {axis}: {e}"));
            assert_eq!(
                outcome.agrees(),
                agrees,
                "{firmware} axis {axis}: {outcome:?}"
            );
            assert!(outcome.travel_turns.abs() > 0.005, "{outcome:?}");
            assert_left_safe(&mut client, firmware, axis);
        }
    }
}

#[test]
fn a_signal_mid_pulse_leaves_the_axis_safe() {
    for firmware in [FirmwareVersion::V0_5, FirmwareVersion::V0_4] {
        let stop = Arc::new(AtomicBool::new(false));
        let faults = Faults {
            stop_when_driven: Some(Arc::clone(&stop)),
            ..Faults::default()
        };
        let mut client = board(firmware, 0, faults);
        let slow = ProbeSettings::new(0, 2.0, 2.0).expect("settings");
        let error = probe_axis(&mut client, &slow, &stop).expect_err("stopped");
        assert_eq!(error, ProbeError::Interrupted { axis: 0 });
        assert_eq!(
            error.to_string(),
            "stopped by a signal; axis 0 is idle with zero command"
        );
        assert_left_safe(&mut client, firmware, 0);
    }
}

#[test]
fn a_request_failing_mid_pulse_leaves_the_axis_safe() {
    let stop = AtomicBool::new(false);
    let faults = Faults {
        fail_when_driven: Some(1),
        ..Faults::default()
    };
    let mut client = board(FirmwareVersion::V0_5, 1, faults);
    let error = probe_axis(&mut client, &settings(1), &stop).expect_err("failed");
    assert!(
        error.to_string().contains("the cable was pulled"),
        "{error}"
    );
    assert_left_safe(&mut client, FirmwareVersion::V0_5, 1);
}

#[test]
fn a_dead_link_is_said_and_the_watchdog_stops_the_motor() {
    let stop = AtomicBool::new(false);
    let faults = Faults {
        fail_when_driven: Some(u32::MAX),
        ..Faults::default()
    };
    let mut client = board(FirmwareVersion::V0_5, 0, faults);
    let error = probe_axis(&mut client, &settings(0), &stop).expect_err("failed");
    let message = error.to_string();
    assert!(
        matches!(error, ProbeError::Unsafe { axis: 0, .. }),
        "{message}"
    );
    assert!(message.contains("could not be made safe"), "{message}");
    assert!(message.contains("power the board off"), "{message}");
    // The host can do nothing more; the board's own watchdog, set by the probe, ends it.
    let device = client.transport_mut().inner.device_mut();
    assert_eq!(device.current_state(0), Ok(AXIS_STATE_CLOSED_LOOP_CONTROL));
    device.advance(WATCHDOG_TIMEOUT_S as f32 * 1.5);
    assert_eq!(device.current_state(0), Ok(AXIS_STATE_IDLE));
    assert_eq!(device.commanded_torque(0), Ok(0.0));
    let error = device.axis_error(0).expect("error bits");
    assert_ne!(error & AXIS_ERROR_WATCHDOG_TIMER_EXPIRED, 0);
}

#[test]
fn a_host_too_slow_for_the_watchdog_still_gets_its_direction() {
    // Each request takes longer than the watchdog: it stops the axis during the pulse, after
    // the motor ran, and the probe says so beside its verdict.
    let stop = AtomicBool::new(false);
    let faults = Faults {
        driven_step_s: Some(WATCHDOG_TIMEOUT_S as f32 * 2.0),
        ..Faults::default()
    };
    let mut client = board(FirmwareVersion::V0_5, 1, faults);
    let outcome = probe_axis(&mut client, &settings(1), &stop).expect("a direction");
    assert!(!outcome.agrees(), "{outcome:?}");
    let why = outcome.cut_short.expect("cut short");
    assert!(why.contains("left closed loop"), "{why}");
    assert!(why.contains("WATCHDOG_TIMER_EXPIRED"), "{why}");
}
