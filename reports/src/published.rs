//! The values the paper printed, as it printed them: the one list that the
//! report's "paper vs trilimb" tables and the known-answer tests read.
//! docs/model.md §8 says where trilimb's values differ and why.
//!
//! Each is the printed text, so that the digits the paper gave decide how
//! close a value must be to agree with it ([`agrees`]).

/// Fig 3: the eigenvalue of the joint's equilibrium under each condition,
/// `(condition, Re λ, |Im λ|)`.
pub const FIG3_EIGENVALUES: [(&str, &str, &str); 3] = [
    ("a0", "0", "0.174"),
    ("a0.25", "-0.0657", "0.161"),
    ("a0.5", "-0.1314", "0.114"),
];

/// Fig 4A: the balanced joint's equilibria (°), in increasing angle.
pub const FIG4_BALANCED_EQUILIBRIA_DEG: [&str; 3] = ["76", "180", "284"];

/// Fig 4D: the one equilibrium of the imbalanced joint (°).
pub const FIG4_IMBALANCED_EQUILIBRIUM_DEG: &str = "292";

/// Fig 4C: the co-contraction `a = aA = aB` of the pitchfork.
pub const FIG4_BRANCH_POINT: &str = "0.17";

/// Fig 4F: the flexor activations of the two folds at `aB = 0.5`.
pub const FIG4_LIMIT_POINTS: [&str; 2] = ["0.338", "0.998"];

/// Fig 5B: the cusp's co-contraction at `x0 = π − 1`.
pub const FIG5_CUSP_AT_PI_MINUS_1: &str = "0.171";

/// Fig 5B, point A: the cusp reaches `a = 1` at `x0 = 3.00`, as `(x0, a)`.
pub const FIG5_POINT_A: (&str, &str) = ("3.00", "1");

/// Fig 5B, point B: the cusp is at `a = 0.5` at `x0 = 2.86`, as `(x0, a)`.
pub const FIG5_POINT_B: (&str, &str) = ("2.86", "0.5");

/// Fig 7 (Exp 2): the number of distinct final postures per condition.
pub const FIG7_DISTINCT_POSTURES: [(&str, &str); 3] =
    [("medium", "1"), ("strong", "2"), ("extreme", "6")];

/// The printed value as a number.
pub fn value(printed: &str) -> f64 {
    printed.parse().unwrap_or(f64::NAN)
}

/// Digits after the decimal point of the printed value.
pub fn decimals(printed: &str) -> i32 {
    printed
        .split_once('.')
        .map_or(0, |(_, frac)| frac.len() as i32)
}

/// Whether `ours` rounds to the printed value: within half a unit of its
/// last printed digit.
pub fn agrees(printed: &str, ours: f64) -> bool {
    (ours - value(printed)).abs() <= 0.5 * 10f64.powi(-decimals(printed)) * (1.0 + 1e-9)
}
