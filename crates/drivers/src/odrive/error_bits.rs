//! The error bitfields of an ODrive as firmware 0.4.x and 0.5.x name them, so that a bring-up
//! tool can say `DRV_FAULT` instead of `8`. The names and values are the firmware's own
//! (fw-v0.4.12 `axis.hpp`, `motor.hpp`, `encoder.hpp`, `controller.hpp`; fw-v0.5.x
//! `odrive-interface.yaml`, as its generated `ODriveEnums.h` spells them). They are not in the
//! endpoint JSON, so they cannot be looked up on the device; a bit this table does not know is
//! reported by its value.

use super::firmware::FirmwareVersion;

/// Which error field of the object tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorField {
    /// The board's own `error` (0.5.x only).
    Board,
    /// `axisN.error`.
    Axis,
    /// `axisN.motor.error`.
    Motor,
    /// `axisN.encoder.error`.
    Encoder,
    /// `axisN.controller.error`.
    Controller,
}

impl ErrorField {
    /// The per-axis fields, in the order a report lists them.
    pub const AXIS_FIELDS: [ErrorField; 4] = [
        ErrorField::Axis,
        ErrorField::Motor,
        ErrorField::Encoder,
        ErrorField::Controller,
    ];

    /// The endpoint name of this field (`axis` is ignored for [`ErrorField::Board`]).
    pub fn path(self, axis: usize) -> String {
        match self {
            ErrorField::Board => "error".to_owned(),
            ErrorField::Axis => format!("axis{axis}.error"),
            ErrorField::Motor => format!("axis{axis}.motor.error"),
            ErrorField::Encoder => format!("axis{axis}.encoder.error"),
            ErrorField::Controller => format!("axis{axis}.controller.error"),
        }
    }

    /// The field an endpoint name is, if it is one (`error`, `axis1.motor.error`, ...).
    pub fn from_path(path: &str) -> Option<Self> {
        if path == "error" {
            return Some(ErrorField::Board);
        }
        let rest = path.strip_prefix("axis")?;
        let (number, field) = rest.split_once('.')?;
        if number.is_empty() || !number.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        Some(match field {
            "error" => ErrorField::Axis,
            "motor.error" => ErrorField::Motor,
            "encoder.error" => ErrorField::Encoder,
            "controller.error" => ErrorField::Controller,
            _ => return None,
        })
    }

    /// The field's bits and their names in `firmware`.
    pub const fn bits(self, firmware: FirmwareVersion) -> &'static [(u64, &'static str)] {
        match (firmware, self) {
            (FirmwareVersion::V0_4, ErrorField::Board) => &[],
            (FirmwareVersion::V0_4, ErrorField::Axis) => AXIS_0_4,
            (FirmwareVersion::V0_4, ErrorField::Motor) => MOTOR_0_4,
            (FirmwareVersion::V0_4, ErrorField::Encoder) => ENCODER_0_4,
            (FirmwareVersion::V0_4, ErrorField::Controller) => CONTROLLER_0_4,
            (FirmwareVersion::V0_5, ErrorField::Board) => BOARD_0_5,
            (FirmwareVersion::V0_5, ErrorField::Axis) => AXIS_0_5,
            (FirmwareVersion::V0_5, ErrorField::Motor) => MOTOR_0_5,
            (FirmwareVersion::V0_5, ErrorField::Encoder) => ENCODER_0_5,
            (FirmwareVersion::V0_5, ErrorField::Controller) => CONTROLLER_0_5,
        }
    }
}

/// The names of the bits set in `value` of `field`, lowest bit first; a set bit the table does
/// not know appears as its hexadecimal value (`0x10000`).
pub fn decode(firmware: FirmwareVersion, field: ErrorField, value: u64) -> Vec<String> {
    (0..64)
        .map(|bit| 1u64 << bit)
        .filter(|mask| value & mask != 0)
        .map(|mask| {
            field
                .bits(firmware)
                .iter()
                .find(|(known, _)| *known == mask)
                .map_or_else(|| format!("{mask:#x}"), |(_, name)| (*name).to_owned())
        })
        .collect()
}

const AXIS_0_4: &[(u64, &str)] = &[
    (0x01, "INVALID_STATE"),
    (0x02, "DC_BUS_UNDER_VOLTAGE"),
    (0x04, "DC_BUS_OVER_VOLTAGE"),
    (0x08, "CURRENT_MEASUREMENT_TIMEOUT"),
    (0x10, "BRAKE_RESISTOR_DISARMED"),
    (0x20, "MOTOR_DISARMED"),
    (0x40, "MOTOR_FAILED"),
    (0x80, "SENSORLESS_ESTIMATOR_FAILED"),
    (0x100, "ENCODER_FAILED"),
    (0x200, "CONTROLLER_FAILED"),
    (0x400, "POS_CTRL_DURING_SENSORLESS"),
    (0x800, "WATCHDOG_TIMER_EXPIRED"),
];

const MOTOR_0_4: &[(u64, &str)] = &[
    (0x0001, "PHASE_RESISTANCE_OUT_OF_RANGE"),
    (0x0002, "PHASE_INDUCTANCE_OUT_OF_RANGE"),
    (0x0004, "ADC_FAILED"),
    (0x0008, "DRV_FAULT"),
    (0x0010, "CONTROL_DEADLINE_MISSED"),
    (0x0020, "NOT_IMPLEMENTED_MOTOR_TYPE"),
    (0x0040, "BRAKE_CURRENT_OUT_OF_RANGE"),
    (0x0080, "MODULATION_MAGNITUDE"),
    (0x0100, "BRAKE_DEADTIME_VIOLATION"),
    (0x0200, "UNEXPECTED_TIMER_CALLBACK"),
    (0x0400, "CURRENT_SENSE_SATURATION"),
    (0x0800, "INVERTER_OVER_TEMP"),
    (0x1000, "CURRENT_UNSTABLE"),
];

const ENCODER_0_4: &[(u64, &str)] = &[
    (0x01, "UNSTABLE_GAIN"),
    (0x02, "CPR_OUT_OF_RANGE"),
    (0x04, "NO_RESPONSE"),
    (0x08, "UNSUPPORTED_ENCODER_MODE"),
    (0x10, "ILLEGAL_HALL_STATE"),
    (0x20, "INDEX_NOT_FOUND_YET"),
    (0x40, "ABS_SPI_TIMEOUT"),
    (0x80, "ABS_SPI_COM_FAIL"),
    (0x100, "ABS_SPI_NOT_READY"),
];

const CONTROLLER_0_4: &[(u64, &str)] = &[(0x01, "OVERSPEED")];

const BOARD_0_5: &[(u64, &str)] = &[
    (0x01, "CONTROL_ITERATION_MISSED"),
    (0x02, "DC_BUS_UNDER_VOLTAGE"),
    (0x04, "DC_BUS_OVER_VOLTAGE"),
    (0x08, "DC_BUS_OVER_REGEN_CURRENT"),
    (0x10, "DC_BUS_OVER_CURRENT"),
    (0x20, "BRAKE_DEADTIME_VIOLATION"),
    (0x40, "BRAKE_DUTY_CYCLE_NAN"),
    (0x80, "INVALID_BRAKE_RESISTANCE"),
];

const AXIS_0_5: &[(u64, &str)] = &[
    (0x01, "INVALID_STATE"),
    (0x800, "WATCHDOG_TIMER_EXPIRED"),
    (0x1000, "MIN_ENDSTOP_PRESSED"),
    (0x2000, "MAX_ENDSTOP_PRESSED"),
    (0x4000, "ESTOP_REQUESTED"),
    (0x20000, "HOMING_WITHOUT_ENDSTOP"),
    (0x40000, "OVER_TEMP"),
    (0x80000, "UNKNOWN_POSITION"),
];

const MOTOR_0_5: &[(u64, &str)] = &[
    (0x1, "PHASE_RESISTANCE_OUT_OF_RANGE"),
    (0x2, "PHASE_INDUCTANCE_OUT_OF_RANGE"),
    (0x8, "DRV_FAULT"),
    (0x10, "CONTROL_DEADLINE_MISSED"),
    (0x80, "MODULATION_MAGNITUDE"),
    (0x400, "CURRENT_SENSE_SATURATION"),
    (0x1000, "CURRENT_LIMIT_VIOLATION"),
    (0x1_0000, "MODULATION_IS_NAN"),
    (0x2_0000, "MOTOR_THERMISTOR_OVER_TEMP"),
    (0x4_0000, "FET_THERMISTOR_OVER_TEMP"),
    (0x8_0000, "TIMER_UPDATE_MISSED"),
    (0x10_0000, "CURRENT_MEASUREMENT_UNAVAILABLE"),
    (0x20_0000, "CONTROLLER_FAILED"),
    (0x40_0000, "I_BUS_OUT_OF_RANGE"),
    (0x80_0000, "BRAKE_RESISTOR_DISARMED"),
    (0x100_0000, "SYSTEM_LEVEL"),
    (0x200_0000, "BAD_TIMING"),
    (0x400_0000, "UNKNOWN_PHASE_ESTIMATE"),
    (0x800_0000, "UNKNOWN_PHASE_VEL"),
    (0x1000_0000, "UNKNOWN_TORQUE"),
    (0x2000_0000, "UNKNOWN_CURRENT_COMMAND"),
    (0x4000_0000, "UNKNOWN_CURRENT_MEASUREMENT"),
    (0x8000_0000, "UNKNOWN_VBUS_VOLTAGE"),
    (0x1_0000_0000, "UNKNOWN_VOLTAGE_COMMAND"),
    (0x2_0000_0000, "UNKNOWN_GAINS"),
    (0x4_0000_0000, "CONTROLLER_INITIALIZING"),
    (0x8_0000_0000, "UNBALANCED_PHASES"),
];

const ENCODER_0_5: &[(u64, &str)] = &[
    (0x01, "UNSTABLE_GAIN"),
    (0x02, "CPR_POLEPAIRS_MISMATCH"),
    (0x04, "NO_RESPONSE"),
    (0x08, "UNSUPPORTED_ENCODER_MODE"),
    (0x10, "ILLEGAL_HALL_STATE"),
    (0x20, "INDEX_NOT_FOUND_YET"),
    (0x40, "ABS_SPI_TIMEOUT"),
    (0x80, "ABS_SPI_COM_FAIL"),
    (0x100, "ABS_SPI_NOT_READY"),
    (0x200, "HALL_NOT_CALIBRATED_YET"),
];

const CONTROLLER_0_5: &[(u64, &str)] = &[
    (0x01, "OVERSPEED"),
    (0x02, "INVALID_INPUT_MODE"),
    (0x04, "UNSTABLE_GAIN"),
    (0x08, "INVALID_MIRROR_AXIS"),
    (0x10, "INVALID_LOAD_ENCODER"),
    (0x20, "INVALID_ESTIMATE"),
    (0x40, "INVALID_CIRCULAR_RANGE"),
    (0x80, "SPINOUT_DETECTED"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_firmware_family() {
        let v04 = FirmwareVersion::V0_4;
        let v05 = FirmwareVersion::V0_5;
        assert_eq!(
            decode(v04, ErrorField::Axis, 0x802),
            ["DC_BUS_UNDER_VOLTAGE", "WATCHDOG_TIMER_EXPIRED"]
        );
        // 0x02 is no axis error in 0.5.x: it is reported by value.
        assert_eq!(
            decode(v05, ErrorField::Axis, 0x802),
            ["0x2", "WATCHDOG_TIMER_EXPIRED"]
        );
        assert_eq!(decode(v04, ErrorField::Encoder, 2), ["CPR_OUT_OF_RANGE"]);
        assert_eq!(
            decode(v05, ErrorField::Encoder, 2),
            ["CPR_POLEPAIRS_MISMATCH"]
        );
        assert_eq!(
            decode(v05, ErrorField::Motor, 0x8_0000_0008),
            ["DRV_FAULT", "UNBALANCED_PHASES"]
        );
        assert!(decode(v05, ErrorField::Controller, 0).is_empty());
    }

    #[test]
    fn paths_name_their_field() {
        for field in std::iter::once(ErrorField::Board).chain(ErrorField::AXIS_FIELDS) {
            assert_eq!(ErrorField::from_path(&field.path(12)), Some(field));
        }
        assert_eq!(ErrorField::from_path("axis0.encoder.pos_estimate"), None);
        assert_eq!(ErrorField::from_path("axis.error"), None);
        assert_eq!(ErrorField::from_path("can.error"), None);
    }

    #[test]
    fn every_table_has_single_distinct_bits() {
        for firmware in [FirmwareVersion::V0_4, FirmwareVersion::V0_5] {
            for field in std::iter::once(ErrorField::Board).chain(ErrorField::AXIS_FIELDS) {
                let bits = field.bits(firmware);
                for (i, (mask, _)) in bits.iter().enumerate() {
                    assert_eq!(mask.count_ones(), 1, "{field:?} {mask:#x}");
                    assert!(bits.iter().skip(i + 1).all(|(other, _)| other != mask));
                }
            }
        }
    }
}
