//! Reading numbers from the raw file: a TOML number or an expression string,
//! one value for every joint or one per joint, each checked against its
//! allowed range with the field's name in the error.

use super::error::{Built, FieldError};
use super::expr;
use toml::Value;

/// A number: TOML float or integer, or an expression string.
pub(super) fn number(v: &Value, field: &str) -> Built<f64> {
    let x = match v {
        Value::Float(f) => *f,
        Value::Integer(i) => *i as f64,
        Value::String(s) => expr::eval(s).map_err(|e| FieldError::invalid(field, e.to_string()))?,
        other => {
            return Err(FieldError::invalid(
                field,
                format!(
                    "expected a number or an expression string, found a {}",
                    other.type_str()
                ),
            ));
        }
    };
    if x.is_nan() {
        return Err(FieldError::out_of_range(field, x, "a number"));
    }
    Ok(x)
}

/// [`number`], or `default` where the field is absent.
pub(super) fn number_or(v: Option<&Value>, field: &str, default: f64) -> Built<f64> {
    v.map_or(Ok(default), |v| number(v, field))
}

/// One value for all `n` items, or an array of exactly `n`.
pub(super) fn per_item(v: Option<&Value>, field: &str, n: usize, default: f64) -> Built<Vec<f64>> {
    match v {
        None => Ok(vec![default; n]),
        Some(Value::Array(items)) => {
            if items.len() != n {
                return Err(FieldError::Length {
                    field: field.to_string(),
                    found: items.len(),
                    joints: n,
                });
            }
            items
                .iter()
                .enumerate()
                .map(|(i, x)| number(x, &format!("{field}[{i}]")))
                .collect()
        }
        Some(x) => Ok(vec![number(x, field)?; n]),
    }
}

/// Checks `pred` on every value, naming the failing one.
pub(super) fn check(
    field: &str,
    values: &[f64],
    pred: impl Fn(f64) -> bool,
    allowed: &str,
) -> Built<()> {
    for (i, &x) in values.iter().enumerate() {
        if !pred(x) {
            let name = if values.len() > 1 {
                format!("{field}[{i}]")
            } else {
                field.to_string()
            };
            return Err(FieldError::out_of_range(name, x, allowed));
        }
    }
    Ok(())
}

/// Finite and `> 0`.
pub(super) fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// Finite and `≥ 0`.
pub(super) fn non_negative(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}

/// An integer count in `[lo, hi]`.
pub(super) fn count(v: i64, field: &str, lo: i64, hi: i64) -> Built<usize> {
    if v < lo || v > hi {
        return Err(FieldError::out_of_range(
            field,
            v,
            format!("in [{lo}, {hi}]"),
        ));
    }
    Ok(v as usize)
}
