//! The time tolerances every driver shares — the adaptive drivers (scalar
//! and lanes), the fixed-step driver and the OpenSim worker — with their
//! reasons. Each is relative, so that it holds at every time scale from a
//! 1-s pilot to a 24-h drift run.

/// A step that ends within this fraction of `max(|t|, 1)` of a sample time
/// is at the sample: the adaptive drivers then take the step's end as the
/// sample, so that a sample is not interpolated a rounding error before a
/// step that lands on it.
pub(crate) const SAMPLE: f64 = 1e-9;

/// A fixed step that would end within this fraction of `dt` before its
/// target (the next sample or breakpoint) is stretched to land on it, and
/// one that ends this close to it lands on it exactly: a sample falls on
/// its time, and no step of 1e-9·dt follows it.
pub(crate) const LANDING: f64 = 1e-9;

/// A piece of the schedule is done once `t` is within this fraction of
/// `max(t1, 1)` of its end `t1`: summed steps carry rounding of about
/// 1e-16 per step, so after up to 1e7 steps `t` may fall short of `t1` by
/// ~1e-13·t1, and without it the loop would take a step of that length.
/// The OpenSim worker (`engines/opensim/worker.py`, `END`) uses the same;
/// a test in `engines/opensim` holds the two together.
pub(crate) const END: f64 = 1e-12;

/// Whether `t` is still before the end `t1` of a piece (see [`END`]).
pub(crate) fn before_end(t: f64, t1: f64) -> bool {
    t < t1 - END * t1.max(1.0)
}

/// How near a step's end `t` a sample time must be to count as at it
/// (see [`SAMPLE`]).
pub(crate) fn sample_band(t: f64) -> f64 {
    SAMPLE * t.abs().max(1.0)
}
