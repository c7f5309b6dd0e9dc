//! Endpoint values as a person types and reads them at the command line: a typed value parsed
//! from text for the type the endpoint JSON declares (so `300` is refused for a `uint8` before
//! anything is sent), and a value shown as text.

use upright_drivers::odrive::{Value, ValueType};

/// Why a value given for an endpoint was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("'{text}' is not a value for {name} ({value_type}): {expected}")]
pub struct ValueTextError {
    /// The endpoint.
    pub name: String,
    /// Its declared type.
    pub value_type: ValueType,
    /// The text given.
    pub text: String,
    /// What is accepted.
    pub expected: String,
}

/// Parses `text` as a value of `value_type` for endpoint `name`. Integers may be written in
/// hexadecimal (`0x800`), booleans as `true`/`false`/`1`/`0`, floats as Rust reads them
/// (`inf` and `-inf` included, NaN refused).
pub fn parse_value(name: &str, value_type: ValueType, text: &str) -> Result<Value, ValueTextError> {
    let refuse = |expected: String| ValueTextError {
        name: name.to_owned(),
        value_type,
        text: text.to_owned(),
        expected,
    };
    let trimmed = text.trim();
    match value_type {
        ValueType::Float => trimmed
            .parse::<f32>()
            .ok()
            .filter(|v| !v.is_nan())
            .map(Value::Float)
            .ok_or_else(|| refuse("expected a number such as 0.5, -2 or inf".into())),
        ValueType::Bool => match trimmed {
            "true" | "1" => Ok(Value::Bool(true)),
            "false" | "0" => Ok(Value::Bool(false)),
            _ => Err(refuse("expected true, false, 1 or 0".into())),
        },
        ValueType::EndpointRef => Err(refuse(
            "endpoint references cannot be written from the command line".into(),
        )),
        integer => {
            let (low, high) = integer_range(integer);
            let expected = || format!("expected a whole number from {low} to {high}");
            parse_integer(trimmed)
                .and_then(|number| integer_value(integer, number))
                .ok_or_else(|| refuse(expected()))
        }
    }
}

/// A value as text: the number, `true`/`false`, or an endpoint reference's id and CRC.
pub fn format_value(value: &Value) -> String {
    match *value {
        Value::Float(v) => format!("{v}"),
        Value::Bool(v) => v.to_string(),
        Value::U8(v) => v.to_string(),
        Value::U16(v) => v.to_string(),
        Value::U32(v) => v.to_string(),
        Value::U64(v) => v.to_string(),
        Value::I8(v) => v.to_string(),
        Value::I16(v) => v.to_string(),
        Value::I32(v) => v.to_string(),
        Value::I64(v) => v.to_string(),
        Value::EndpointRef { id, json_crc } => format!("endpoint {id} (JSON CRC {json_crc:#06x})"),
    }
}

/// The value as an unsigned bit pattern, for error fields (`None` for floats and references).
pub fn value_bits(value: &Value) -> Option<u64> {
    Some(match *value {
        Value::Bool(v) => u64::from(v),
        Value::U8(v) => u64::from(v),
        Value::U16(v) => u64::from(v),
        Value::U32(v) => u64::from(v),
        Value::U64(v) => v,
        // Signed error fields (0.4.x's int32 enums) carry the same bits.
        Value::I8(v) => u64::from(v as u8),
        Value::I16(v) => u64::from(v as u16),
        Value::I32(v) => u64::from(v as u32),
        Value::I64(v) => v as u64,
        Value::Float(_) | Value::EndpointRef { .. } => return None,
    })
}

fn parse_integer(text: &str) -> Option<i128> {
    let (negative, digits) = match text.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, text.strip_prefix('+').unwrap_or(text)),
    };
    let magnitude = match digits
        .strip_prefix("0x")
        .or_else(|| digits.strip_prefix("0X"))
    {
        Some(hex) => i128::from_str_radix(hex, 16).ok()?,
        None => digits.parse::<i128>().ok()?,
    };
    Some(if negative { -magnitude } else { magnitude })
}

fn integer_range(value_type: ValueType) -> (i128, i128) {
    match value_type {
        ValueType::U8 => (0, u8::MAX.into()),
        ValueType::U16 => (0, u16::MAX.into()),
        ValueType::U32 => (0, u32::MAX.into()),
        ValueType::U64 => (0, u64::MAX.into()),
        ValueType::I8 => (i8::MIN.into(), i8::MAX.into()),
        ValueType::I16 => (i16::MIN.into(), i16::MAX.into()),
        ValueType::I32 => (i32::MIN.into(), i32::MAX.into()),
        ValueType::I64 => (i64::MIN.into(), i64::MAX.into()),
        ValueType::Float | ValueType::Bool | ValueType::EndpointRef => (0, 0),
    }
}

/// `number` as a value of integer type `value_type`, if it fits.
fn integer_value(value_type: ValueType, number: i128) -> Option<Value> {
    Some(match value_type {
        ValueType::U8 => Value::U8(number.try_into().ok()?),
        ValueType::U16 => Value::U16(number.try_into().ok()?),
        ValueType::U32 => Value::U32(number.try_into().ok()?),
        ValueType::U64 => Value::U64(number.try_into().ok()?),
        ValueType::I8 => Value::I8(number.try_into().ok()?),
        ValueType::I16 => Value::I16(number.try_into().ok()?),
        ValueType::I32 => Value::I32(number.try_into().ok()?),
        ValueType::I64 => Value::I64(number.try_into().ok()?),
        ValueType::Float | ValueType::Bool | ValueType::EndpointRef => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_are_checked_against_their_type() {
        let parse = |ty, text| parse_value("x", ty, text);
        assert_eq!(parse(ValueType::U8, "255"), Ok(Value::U8(255)));
        assert_eq!(parse(ValueType::U32, "0x800"), Ok(Value::U32(0x800)));
        assert_eq!(parse(ValueType::I32, "-3"), Ok(Value::I32(-3)));
        assert_eq!(
            parse(ValueType::U64, "18446744073709551615"),
            Ok(Value::U64(u64::MAX))
        );
        let error = parse(ValueType::U8, "300").unwrap_err();
        assert_eq!(
            error.to_string(),
            "'300' is not a value for x (uint8): expected a whole number from 0 to 255"
        );
        assert!(parse(ValueType::U8, "1.5").is_err());
        assert!(parse(ValueType::U8, "-1").is_err());
    }

    #[test]
    fn floats_and_bools() {
        let parse = |ty, text| parse_value("x", ty, text);
        assert_eq!(parse(ValueType::Float, "-0.25"), Ok(Value::Float(-0.25)));
        assert_eq!(
            parse(ValueType::Float, "inf"),
            Ok(Value::Float(f32::INFINITY))
        );
        assert!(parse(ValueType::Float, "NaN").is_err());
        assert!(parse(ValueType::Float, "fast").is_err());
        assert_eq!(parse(ValueType::Bool, "true"), Ok(Value::Bool(true)));
        assert!(parse(ValueType::Bool, "yes").is_err());
        assert_eq!(format_value(&Value::Float(24.0)), "24");
        assert_eq!(value_bits(&Value::I32(-1)), Some(0xFFFF_FFFF));
    }
}
