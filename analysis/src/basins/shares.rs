//! Counting outcomes and their Wilson 95 % intervals, for the Monte-Carlo
//! shares of the basins.

use super::Outcome;

/// How many of `outcomes` fall on each outcome of `k` attractors, in
/// [`Outcome::index`] order.
pub fn tally(outcomes: &[Outcome], k: usize) -> Vec<usize> {
    let mut counts = vec![0usize; k + 3];
    for o in outcomes {
        counts[o.index(k)] += 1;
    }
    counts
}

/// The Wilson score interval at 95 % for `count` successes in `n` trials.
pub fn wilson95(count: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054_f64;
    let (k, n) = (count as f64, n as f64);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z / denom * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    let lo = if count == 0 { 0.0 } else { centre - half };
    let hi = if count as f64 == n {
        1.0
    } else {
        centre + half
    };
    [lo.max(0.0), hi.min(1.0)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_matches_a_worked_example() {
        // 81 of 263 (Wilson 1927 style worked example): 0.2553 … 0.3662.
        let [lo, hi] = wilson95(81, 263);
        assert!(
            (lo - 0.2553).abs() < 5e-4 && (hi - 0.3662).abs() < 5e-4,
            "{lo} {hi}"
        );
        let [lo, hi] = wilson95(0, 100);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.0370).abs() < 5e-4, "{hi}");
    }
}

/// One outcome's share of the Monte-Carlo samples, as every output writes
/// it (`basins --json`'s `monte_carlo.shares`, the basins file, the
/// report's `results.json`): the [`Share`](super::Share) with its outcome
/// by label.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShareRecord {
    /// The outcome's label (`E1`, …, `joint_limit`, `unsettled`, `failed`).
    pub outcome: String,
    /// Samples with this outcome.
    pub count: usize,
    /// Their fraction of the samples.
    pub share: f64,
    /// The 95 % Wilson interval of the share.
    pub ci95: [f64; 2],
}

impl From<&super::Share> for ShareRecord {
    fn from(s: &super::Share) -> Self {
        Self {
            outcome: s.outcome.label(),
            count: s.count,
            share: s.share,
            ci95: s.ci95,
        }
    }
}
