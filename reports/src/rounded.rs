//! `serialize_with` helpers for the typed section results: each value
//! rounded to ten significant digits ([`sig`]), as `results.json` writes
//! every measured number, so that a change below round-off does not change
//! its bytes. The figures draw the unrounded values.

use crate::{sig, sigs};
use serde::{Serialize, Serializer};

/// One value.
pub(crate) fn value<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    sig(*v).serialize(s)
}

/// A value that may be absent.
pub(crate) fn option<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    v.map(sig).serialize(s)
}

/// Every value of a list.
pub(crate) fn values<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    sigs(v).serialize(s)
}

/// Any record, every floating-point number in it rounded: a command's or
/// an analysis' record written into `results.json` as it is, rather than
/// copied into a parallel struct. Integers stay as they are.
pub(crate) fn all<T: Serialize, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    fn round(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Number(n) if n.is_f64() => {
                if let Some(x) = n
                    .as_f64()
                    .and_then(|x| serde_json::Number::from_f64(sig(x)))
                {
                    *n = x;
                }
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(round),
            serde_json::Value::Object(m) => m.values_mut().for_each(round),
            _ => {}
        }
    }
    let mut value = serde_json::to_value(v).map_err(serde::ser::Error::custom)?;
    round(&mut value);
    value.serialize(s)
}

/// Every value of a list whose values may be absent.
pub(crate) fn options<S: Serializer>(v: &[Option<f64>], s: S) -> Result<S::Ok, S::Error> {
    v.iter()
        .map(|x| x.map(sig))
        .collect::<Vec<_>>()
        .serialize(s)
}

#[cfg(test)]
mod tests {
    use serde::Serialize;

    #[derive(Serialize)]
    struct Inner {
        count: usize,
        share: f64,
        ci95: [f64; 2],
    }

    #[derive(Serialize)]
    struct Outer {
        #[serde(serialize_with = "super::all")]
        rows: Vec<Inner>,
        #[serde(serialize_with = "super::value")]
        alone: f64,
    }

    #[test]
    fn a_whole_record_rounds_as_its_fields_would_and_keeps_integers() {
        let x = 0.123_456_789_012_345;
        let v = serde_json::to_value(Outer {
            rows: vec![Inner {
                count: 12_345_678_901,
                share: x,
                ci95: [x / 3.0, 2.0 * x],
            }],
            alone: x,
        })
        .unwrap();
        let row = &v["rows"][0];
        assert_eq!(row["count"], 12_345_678_901_u64);
        assert_eq!(row["share"], v["alone"]);
        assert_eq!(row["share"], 0.1234567890);
        assert_eq!(row["ci95"][0], crate::sig(x / 3.0));
        assert_eq!(row["ci95"][1], crate::sig(2.0 * x));
    }
}
