//! `upright odrive scan`: which ports have an ODrive on them, and which one. Each port is
//! opened and its endpoint JSON downloaded (what every ODrive on the native protocol serves);
//! then what the tree has of the board's identity is read: serial number (as USB shows it),
//! hardware and firmware versions, bus voltage, and each axis's state and errors.

use std::path::{Path, PathBuf};
use upright_drivers::odrive::error_bits::ErrorField;
use upright_drivers::odrive::firmware::axis_state_name;
use upright_drivers::odrive::{Client, OdriveError, Transport};

use super::odrive_values::value_bits;

/// The ports `scan` tries when none is given: the USB CDC ports an ODrive shows up as.
pub fn likely_ports() -> Vec<PathBuf> {
    let mut ports: Vec<PathBuf> = std::fs::read_dir("/dev")
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().starts_with("ttyACM"))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default();
    ports.sort();
    ports
}

/// One line about the board a connected client talks to.
pub fn describe_board<T: Transport>(
    client: &mut Client<T>,
    port: &Path,
) -> Result<String, OdriveError> {
    let mut parts = Vec::new();
    if let Some(hw) = version(client, "hw_version", false)? {
        let variant = read_number(client, "hw_version_variant")?
            .map_or_else(String::new, |v| format!("-{v}V"));
        parts.push(format!("ODrive v{hw}{variant}"));
    }
    match version(client, "fw_version", true)? {
        Some(fw) => parts.push(format!("firmware {fw}")),
        None => parts.push(format!(
            "firmware {} (by its names)",
            super::odrive_errors::firmware_of(client)?
        )),
    }
    if client.table()?.contains("serial_number") {
        let serial = value_bits(&client.read("serial_number")?).unwrap_or(0);
        // USB shows the low 48 bits as 12 hexadecimal digits.
        parts.push(format!("serial {:012X}", serial & 0xFFFF_FFFF_FFFF));
    }
    if let Some(volts) = read_number(client, "vbus_voltage")? {
        parts.push(format!("{volts:.2} V"));
    }
    parts.push(axes_summary(client)?);
    Ok(format!("{}: {}", port.display(), parts.join(", ")))
}

/// `axis0 IDLE, axis1 IDLE` with `(errors)` after an axis whose error field is set.
fn axes_summary<T: Transport>(client: &mut Client<T>) -> Result<String, OdriveError> {
    let mut axes = Vec::new();
    for axis in 0.. {
        let Some(state) = read_number(client, &format!("axis{axis}.current_state"))? else {
            break;
        };
        let state =
            axis_state_name(state as u8).map_or_else(|| format!("state {state}"), str::to_owned);
        let error = read_number(client, &ErrorField::Axis.path(axis))?.unwrap_or(0.0);
        let flag = if error != 0.0 {
            " (errors: see upright odrive errors)"
        } else {
            ""
        };
        axes.push(format!("axis{axis} {state}{flag}"));
    }
    Ok(format!("{} axes ({})", axes.len(), axes.join(", ")))
}

/// `major.minor[.revision]` of `prefix_major`..., where the tree has them.
fn version<T: Transport>(
    client: &mut Client<T>,
    prefix: &str,
    revision: bool,
) -> Result<Option<String>, OdriveError> {
    let major = read_number(client, &format!("{prefix}_major"))?;
    let minor = read_number(client, &format!("{prefix}_minor"))?;
    let (Some(major), Some(minor)) = (major, minor) else {
        return Ok(None);
    };
    let mut text = format!("{major}.{minor}");
    if revision {
        if let Some(rev) = read_number(client, &format!("{prefix}_revision"))? {
            text.push_str(&format!(".{rev}"));
        }
    }
    Ok(Some(text))
}

/// The property `name` as a number, or `None` where the tree lacks it.
fn read_number<T: Transport>(
    client: &mut Client<T>,
    name: &str,
) -> Result<Option<f64>, OdriveError> {
    if !client.table()?.contains(name) {
        return Ok(None);
    }
    Ok(Some(client.read(name)?.as_f64()))
}
