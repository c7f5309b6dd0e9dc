//! `upright odrive errors [--clear]`: every error field of a board (its own on 0.5.x, and each
//! axis's, motor's, encoder's and controller's), decoded into the names its firmware gives the
//! bits; and clearing them, with `clear_errors()` on 0.5.x or by writing 0 to each field on
//! 0.4.x (which has no such function), then reading them again to show what stays set.

use upright_drivers::odrive::error_bits::{decode, ErrorField};
use upright_drivers::odrive::{Client, FirmwareVersion, OdriveError, Transport};

use super::odrive_values::value_bits;

/// One error field as read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldErrors {
    /// The endpoint, e.g. `axis0.motor.error`.
    pub name: String,
    /// Its bits.
    pub bits: u64,
    /// The names of the set bits.
    pub names: Vec<String>,
}

impl FieldErrors {
    /// `axis0.motor.error = 0x8 (DRV_FAULT)`.
    pub fn describe(&self) -> String {
        format!(
            "{} = {:#x} ({})",
            self.name,
            self.bits,
            self.names.join(", ")
        )
    }
}

/// The error fields a board has: its own (0.5.x), then per axis.
pub fn error_fields<T: Transport>(
    client: &Client<T>,
) -> Result<Vec<(String, ErrorField)>, OdriveError> {
    let table = client.table()?;
    let mut fields = Vec::new();
    if table.contains(&ErrorField::Board.path(0)) {
        fields.push((ErrorField::Board.path(0), ErrorField::Board));
    }
    let axes = (0..).take_while(|n| table.contains(&format!("axis{n}.current_state")));
    for axis in axes {
        for field in ErrorField::AXIS_FIELDS {
            let name = field.path(axis);
            if table.contains(&name) {
                fields.push((name, field));
            }
        }
    }
    Ok(fields)
}

/// Reads and decodes every error field.
pub fn read_errors<T: Transport>(client: &mut Client<T>) -> Result<Vec<FieldErrors>, OdriveError> {
    let firmware = firmware_of(client)?;
    let mut read = Vec::new();
    for (name, field) in error_fields(client)? {
        let bits = value_bits(&client.read(&name)?).unwrap_or(0);
        read.push(FieldErrors {
            names: decode(firmware, field, bits),
            name,
            bits,
        });
    }
    Ok(read)
}

/// Clears every error: `clear_errors()` where the firmware has it, else a 0 written to each
/// field that is set.
pub fn clear_errors<T: Transport>(
    client: &mut Client<T>,
    set: &[FieldErrors],
) -> Result<(), OdriveError> {
    let firmware = firmware_of(client)?;
    if let Some(function) = firmware
        .clear_errors_function()
        .filter(|f| client.table().is_ok_and(|t| t.contains(f)))
    {
        client.call(function, &[])?;
        return Ok(());
    }
    for field in set.iter().filter(|f| f.bits != 0) {
        client.write_number(&field.name, 0.0)?;
    }
    Ok(())
}

/// The report: one line per field, the set bits by name.
pub fn report(port: &str, firmware: FirmwareVersion, fields: &[FieldErrors]) -> String {
    let width = fields.iter().map(|f| f.name.len()).max().unwrap_or(0);
    let mut out = format!("{port} (firmware {firmware}):\n");
    for field in fields {
        let names = if field.names.is_empty() {
            "none".to_owned()
        } else {
            field.names.join(", ")
        };
        out.push_str(&format!(
            "  {:<width$}  {:#x}  {names}\n",
            field.name, field.bits
        ));
    }
    let set: usize = fields.iter().map(|f| f.names.len()).sum();
    out.push_str(&match set {
        0 => "no errors\n".to_owned(),
        n => format!("{n} error bit(s) set\n"),
    });
    out
}

/// The board's firmware family, as the client found it.
pub fn firmware_of<T: Transport>(client: &Client<T>) -> Result<FirmwareVersion, OdriveError> {
    let table = client.table()?;
    Ok(client
        .firmware()
        .unwrap_or_else(|| FirmwareVersion::infer(table)))
}
