//! Naming and unit differences between ODrive firmware 0.4.x and 0.5.x, in one place.
//!
//! Everything above this module asks for an [`AxisSignal`]; only here is it spelled out as the
//! endpoint name a given firmware uses. Types are not decided here: they come from the JSON
//! (e.g. `requested_state` is int32 in 0.4.x and uint8 in 0.5.x).

use super::endpoints::EndpointTable;

/// Axis state `AXIS_STATE_UNDEFINED` (same value in 0.4.x and 0.5.x).
pub const AXIS_STATE_UNDEFINED: u8 = 0;
/// Axis state `AXIS_STATE_IDLE`.
pub const AXIS_STATE_IDLE: u8 = 1;
/// Axis state `AXIS_STATE_STARTUP_SEQUENCE`.
pub const AXIS_STATE_STARTUP_SEQUENCE: u8 = 2;
/// Axis state `AXIS_STATE_FULL_CALIBRATION_SEQUENCE`.
pub const AXIS_STATE_FULL_CALIBRATION_SEQUENCE: u8 = 3;
/// Axis state `AXIS_STATE_MOTOR_CALIBRATION`.
pub const AXIS_STATE_MOTOR_CALIBRATION: u8 = 4;
/// Axis state `AXIS_STATE_ENCODER_INDEX_SEARCH`.
pub const AXIS_STATE_ENCODER_INDEX_SEARCH: u8 = 6;
/// Axis state `AXIS_STATE_ENCODER_OFFSET_CALIBRATION`.
pub const AXIS_STATE_ENCODER_OFFSET_CALIBRATION: u8 = 7;
/// Axis state `AXIS_STATE_CLOSED_LOOP_CONTROL`.
pub const AXIS_STATE_CLOSED_LOOP_CONTROL: u8 = 8;
/// The firmware's name of axis state `state` (the same numbers in 0.4.x and 0.5.x; 5 is
/// 0.4.x's sensorless control, 11 to 13 are 0.5.x's homing and Hall calibrations).
pub const fn axis_state_name(state: u8) -> Option<&'static str> {
    Some(match state {
        AXIS_STATE_UNDEFINED => "UNDEFINED",
        AXIS_STATE_IDLE => "IDLE",
        AXIS_STATE_STARTUP_SEQUENCE => "STARTUP_SEQUENCE",
        AXIS_STATE_FULL_CALIBRATION_SEQUENCE => "FULL_CALIBRATION_SEQUENCE",
        AXIS_STATE_MOTOR_CALIBRATION => "MOTOR_CALIBRATION",
        5 => "SENSORLESS_CONTROL",
        AXIS_STATE_ENCODER_INDEX_SEARCH => "ENCODER_INDEX_SEARCH",
        AXIS_STATE_ENCODER_OFFSET_CALIBRATION => "ENCODER_OFFSET_CALIBRATION",
        AXIS_STATE_CLOSED_LOOP_CONTROL => "CLOSED_LOOP_CONTROL",
        9 => "LOCKIN_SPIN",
        10 => "ENCODER_DIR_FIND",
        11 => "HOMING",
        12 => "ENCODER_HALL_POLARITY_CALIBRATION",
        13 => "ENCODER_HALL_PHASE_CALIBRATION",
        _ => return None,
    })
}

/// Control mode for torque (0.5.x `TORQUE_CONTROL`) or current (0.4.x `CURRENT_CONTROL`).
pub const CONTROL_MODE_TORQUE_OR_CURRENT: u8 = 1;
/// Axis error bit `INVALID_STATE`.
pub const AXIS_ERROR_INVALID_STATE: u32 = 0x0000_0001;
/// Axis error bit `WATCHDOG_TIMER_EXPIRED`.
pub const AXIS_ERROR_WATCHDOG_TIMER_EXPIRED: u32 = 0x0000_0800;

/// Root property holding the firmware major version (same name in 0.4.x and 0.5.x).
pub const FW_VERSION_MAJOR: &str = "fw_version_major";
/// Root property holding the firmware minor version.
pub const FW_VERSION_MINOR: &str = "fw_version_minor";
/// A read-only root property every firmware has, read to test a cached JSON CRC.
pub const PROBE_PROPERTY: &str = "vbus_voltage";

/// The firmware families whose naming differs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FirmwareVersion {
    /// fw 0.4.x: current commands in A, positions in encoder counts.
    V0_4,
    /// fw 0.5.x: torque commands in N·m, positions in turns.
    V0_5,
}

/// What an axis command means physically.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandUnit {
    /// Motor torque in N·m (0.5.x `input_torque`).
    NewtonMetres,
    /// Motor current in A (0.4.x `current_setpoint`).
    Amperes,
}

/// The unit of `encoder.pos_estimate` (and per second, of `vel_estimate`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PositionUnit {
    /// Turns (0.5.x).
    Turns,
    /// Encoder counts (0.4.x); divide by `encoder.config.cpr` for turns.
    Counts,
}

/// Per-axis quantities a balancing controller needs, independent of firmware naming.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AxisSignal {
    /// `error` (axis error bits).
    Error,
    /// `current_state`.
    CurrentState,
    /// `requested_state`; writing it drives the state machine.
    RequestedState,
    /// The motor command: 0.5 `controller.input_torque`, 0.4 `controller.current_setpoint`.
    TorqueCommand,
    /// `controller.config.control_mode`.
    ControlMode,
    /// `encoder.pos_estimate`.
    PosEstimate,
    /// `encoder.vel_estimate`.
    VelEstimate,
    /// `encoder.config.cpr`.
    EncoderCpr,
    /// `motor.current_control.Iq_setpoint` (A).
    IqSetpoint,
    /// `motor.config.torque_constant` (N·m/A); 0.5.x only.
    TorqueConstant,
    /// `config.enable_watchdog`; 0.5.x only (0.4.x enables it by a non-zero timeout).
    EnableWatchdog,
    /// `config.watchdog_timeout` (s).
    WatchdogTimeout,
    /// The `watchdog_feed()` function.
    WatchdogFeed,
}

impl core::fmt::Display for AxisSignal {
    /// The signal as an error message names it (`current_state`, `the torque command`).
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Error => "error",
            Self::CurrentState => "current_state",
            Self::RequestedState => "requested_state",
            Self::TorqueCommand => "the torque command",
            Self::ControlMode => "control_mode",
            Self::PosEstimate => "pos_estimate",
            Self::VelEstimate => "vel_estimate",
            Self::EncoderCpr => "encoder cpr",
            Self::IqSetpoint => "Iq_setpoint",
            Self::TorqueConstant => "torque_constant",
            Self::EnableWatchdog => "enable_watchdog",
            Self::WatchdogTimeout => "watchdog_timeout",
            Self::WatchdogFeed => "watchdog_feed()",
        })
    }
}

impl FirmwareVersion {
    /// The family of a `fw_version_major.fw_version_minor` pair, if it is one of the two.
    pub const fn from_version(major: u8, minor: u8) -> Option<Self> {
        match (major, minor) {
            (0, 4) => Some(FirmwareVersion::V0_4),
            (0, 5) => Some(FirmwareVersion::V0_5),
            _ => None,
        }
    }

    /// Infers the family from the names a table has: only 0.5.x has `input_torque`.
    pub fn infer(table: &EndpointTable) -> Self {
        if table.contains(
            &Self::V0_5
                .axis_path(0, AxisSignal::TorqueCommand)
                .unwrap_or_default(),
        ) {
            FirmwareVersion::V0_5
        } else {
            FirmwareVersion::V0_4
        }
    }

    /// The unit of [`AxisSignal::TorqueCommand`].
    pub const fn command_unit(self) -> CommandUnit {
        match self {
            FirmwareVersion::V0_4 => CommandUnit::Amperes,
            FirmwareVersion::V0_5 => CommandUnit::NewtonMetres,
        }
    }

    /// The unit of encoder positions.
    pub const fn position_unit(self) -> PositionUnit {
        match self {
            FirmwareVersion::V0_4 => PositionUnit::Counts,
            FirmwareVersion::V0_5 => PositionUnit::Turns,
        }
    }

    /// The value to write to [`AxisSignal::TorqueCommand`] for a motor torque in N·m, given the
    /// motor torque constant in N·m/A (Doggo: 1 / 39.5388 A/N·m).
    pub fn torque_command(self, torque_nm: f32, torque_constant_nm_per_a: f32) -> f32 {
        match self.command_unit() {
            CommandUnit::NewtonMetres => torque_nm,
            CommandUnit::Amperes => torque_nm / torque_constant_nm_per_a,
        }
    }

    /// The motor torque in N·m that a [`AxisSignal::TorqueCommand`] value means.
    pub fn command_torque(self, command: f32, torque_constant_nm_per_a: f32) -> f32 {
        match self.command_unit() {
            CommandUnit::NewtonMetres => command,
            CommandUnit::Amperes => command * torque_constant_nm_per_a,
        }
    }

    /// The endpoint name of `signal` on axis `axis`, or `None` where this firmware has none.
    pub fn axis_path(self, axis: usize, signal: AxisSignal) -> Option<String> {
        self.axis_suffix(signal)
            .map(|suffix| format!("axis{axis}.{suffix}"))
    }

    fn axis_suffix(self, signal: AxisSignal) -> Option<&'static str> {
        let v05 = self == FirmwareVersion::V0_5;
        Some(match signal {
            AxisSignal::Error => "error",
            AxisSignal::CurrentState => "current_state",
            AxisSignal::RequestedState => "requested_state",
            AxisSignal::TorqueCommand if v05 => "controller.input_torque",
            AxisSignal::TorqueCommand => "controller.current_setpoint",
            AxisSignal::ControlMode => "controller.config.control_mode",
            AxisSignal::PosEstimate => "encoder.pos_estimate",
            AxisSignal::VelEstimate => "encoder.vel_estimate",
            AxisSignal::EncoderCpr => "encoder.config.cpr",
            AxisSignal::IqSetpoint => "motor.current_control.Iq_setpoint",
            AxisSignal::TorqueConstant if v05 => "motor.config.torque_constant",
            AxisSignal::EnableWatchdog if v05 => "config.enable_watchdog",
            AxisSignal::TorqueConstant | AxisSignal::EnableWatchdog => return None,
            AxisSignal::WatchdogTimeout => "config.watchdog_timeout",
            AxisSignal::WatchdogFeed => "watchdog_feed",
        })
    }

    /// The root function that clears all errors; 0.4.x has none (write 0 to each error field).
    pub const fn clear_errors_function(self) -> Option<&'static str> {
        match self {
            FirmwareVersion::V0_4 => None,
            FirmwareVersion::V0_5 => Some("clear_errors"),
        }
    }

    /// Largest response payload the device sends per request (spec §4): 0.4.x answers 30 bytes
    /// on every link; 0.5.x is bounded by the link MTU.
    pub const fn max_response_payload(self, link_is_usb: bool) -> usize {
        match (self, link_is_usb) {
            (FirmwareVersion::V0_4, _) => 30,
            (FirmwareVersion::V0_5, true) => 61,
            (FirmwareVersion::V0_5, false) => 125,
        }
    }

    /// Whether an endpoint-0 read at offset 0xFFFFFFFF returns the JSON version id.
    pub const fn has_json_version_id(self) -> bool {
        matches!(self, FirmwareVersion::V0_5)
    }
}

impl core::fmt::Display for FirmwareVersion {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            FirmwareVersion::V0_4 => "0.4.x",
            FirmwareVersion::V0_5 => "0.5.x",
        })
    }
}
