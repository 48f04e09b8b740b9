//! Ending a run early once it has settled: a [`SettleStop`] holds capture
//! regions (ellipsoids in joint-coordinate state space around stable
//! equilibria); a backend checks its state against them after every accepted
//! step and ends the run with [`RunStatus::Settled`](crate::RunStatus::Settled)
//! as soon as the state is inside one.

use crate::BackendError;
use nalgebra::DMatrix;

/// An ellipsoid `{x : (x − c)ᵀ P (x − c) ≤ level}` in the joint-coordinate
/// state space `x = [θ, ω, s]` (rad, rad/s, the muscles' states as laid out
/// by [`LimbModel::muscle_state_layout`](crate::LimbModel::muscle_state_layout)).
///
/// Meant to lie inside the region of attraction of the stable equilibrium
/// `c`, so that a state inside it is known to end there; computing such a
/// region is the caller's job (`trilimb-analysis` estimates one from a
/// quadratic Lyapunov function).
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureRegion {
    centre: Vec<f64>,
    /// `P`, row-major, `dim × dim`.
    metric: Vec<f64>,
    level: f64,
    /// The bounding box's half-widths `√(level (P⁻¹)_ii)`: a cheap test
    /// before the quadratic form.
    half_widths: Vec<f64>,
}

impl CaptureRegion {
    /// The ellipsoid around `centre` with symmetric positive definite
    /// `metric` `P` and `level > 0`.
    pub fn new(centre: Vec<f64>, metric: &DMatrix<f64>, level: f64) -> Result<Self, BackendError> {
        let d = centre.len();
        if metric.nrows() != d || metric.ncols() != d {
            return Err(BackendError::SizeMismatch {
                what: format!(
                    "a capture region's metric ({}×{})",
                    metric.nrows(),
                    metric.ncols()
                ),
                got: metric.nrows().max(metric.ncols()),
                expected: d,
                rule: "rows and columns, one per value of the centre",
            });
        }
        if !(level.is_finite() && level > 0.0) {
            return Err(BackendError::InvalidParameter {
                field: "capture region level".into(),
                value: level,
                allowed: "> 0 and finite",
            });
        }
        let not_spd = || BackendError::Invalid {
            what: "a capture region",
            rule: "it needs a finite centre and a positive definite metric",
        };
        if centre.iter().chain(metric.iter()).any(|v| !v.is_finite()) {
            return Err(not_spd());
        }
        let inverse = metric.clone().cholesky().ok_or_else(not_spd)?.inverse();
        Ok(Self {
            centre,
            metric: metric.transpose().as_slice().to_vec(),
            level,
            half_widths: (0..d).map(|i| (level * inverse[(i, i)]).sqrt()).collect(),
        })
    }

    /// Dimension of the state space.
    pub fn dim(&self) -> usize {
        self.centre.len()
    }

    /// The centre `c` (the equilibrium).
    pub fn centre(&self) -> &[f64] {
        &self.centre
    }

    /// The metric `P`.
    pub fn metric(&self) -> DMatrix<f64> {
        let d = self.centre.len();
        DMatrix::from_row_slice(d, d, &self.metric)
    }

    /// The level: the region is `V(x) ≤ level`.
    pub fn level(&self) -> f64 {
        self.level
    }

    /// `V(x) = (x − c)ᵀ P (x − c)`. Allocates nothing.
    pub fn value(&self, x: &[f64]) -> f64 {
        let d = self.centre.len();
        let mut v = 0.0;
        for i in 0..d {
            let di = x[i] - self.centre[i];
            let row = &self.metric[i * d..(i + 1) * d];
            let mut s = 0.0;
            for j in 0..d {
                s += row[j] * (x[j] - self.centre[j]);
            }
            v += di * s;
        }
        v
    }

    /// Whether `x` is inside.
    pub fn contains(&self, x: &[f64]) -> bool {
        let in_box = x
            .iter()
            .zip(&self.centre)
            .zip(&self.half_widths)
            .all(|((x, c), h)| (x - c).abs() <= *h);
        in_box && self.value(x) <= self.level
    }
}

/// The stop condition of a run: end as soon as the state is inside one of
/// `regions` (checked after every accepted step of the adaptive backends and
/// every step of the fixed-step ones).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SettleStop {
    /// The capture regions; a run reports the index of the one it entered.
    pub regions: Vec<CaptureRegion>,
}

impl SettleStop {
    /// The first region containing `x`.
    pub fn region_containing(&self, x: &[f64]) -> Option<usize> {
        self.regions.iter().position(|r| r.contains(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_ellipsoid_contains_what_its_quadratic_form_says() {
        let p = DMatrix::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 2.0]);
        let r = CaptureRegion::new(vec![1.0, -1.0], &p, 1.0).unwrap();
        // δ = (0.4, 0.2): 4·0.16 + 2·0.08 + 2·0.04 = 0.88
        assert!((r.value(&[1.4, -0.8]) - 0.88).abs() < 1e-12);
        assert!(r.contains(&[1.4, -0.8]));
        assert!(!r.contains(&[1.5, -0.5]));
        let stop = SettleStop {
            regions: vec![CaptureRegion::new(vec![5.0, 5.0], &p, 1.0).unwrap(), r],
        };
        assert_eq!(stop.region_containing(&[1.0, -1.0]), Some(1));
        assert_eq!(stop.region_containing(&[3.0, 3.0]), None);
    }

    #[test]
    fn a_region_needs_a_positive_definite_metric_of_its_size() {
        let indefinite = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(CaptureRegion::new(vec![0.0; 2], &indefinite, 1.0).is_err());
        assert!(CaptureRegion::new(vec![0.0; 3], &DMatrix::identity(2, 2), 1.0).is_err());
        assert!(CaptureRegion::new(vec![0.0; 2], &DMatrix::identity(2, 2), f64::NAN).is_err());
    }
}
