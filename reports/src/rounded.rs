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

/// Every value of a list whose values may be absent.
pub(crate) fn options<S: Serializer>(v: &[Option<f64>], s: S) -> Result<S::Ok, S::Error> {
    v.iter()
        .map(|x| x.map(sig))
        .collect::<Vec<_>>()
        .serialize(s)
}
