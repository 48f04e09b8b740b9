//! Conformance grades: each backend variant of a [`Comparison`], on each
//! measure, against tolerance bands around the `reduced` reference.
//!
//! A measure's value `v` against its tolerance `t` grades **pass** when
//! `v ≤ t`, **warn** when `v ≤ warn_factor · t`, and **fail** beyond, so a
//! user can put a backend's conformance in their own CI (`trilimb compare
//! --check`). The measures, each `≥ 0` with 0 perfect:
//!
//! | measure | value |
//! |---|---|
//! | `max_dev_deg` | largest joint-angle difference from the reference over time (°) |
//! | `final_dev_deg` | largest final-posture difference (°) |
//! | `other_posture` | fraction of runs that end in another posture than the reference's run from the same start |
//! | `decay_rate_rel` | relative difference of the fitted decay rate, where both settle |
//! | `max_gap_m` | largest joint gap (m), for backends with joints that can open |
//! | `energy_rel` | a passive undamped run's energy error over its initial energy |
//! | `unfinished` | fraction of runs that stopped early where the reference finished |

use crate::AnalysisError;
use crate::compare::Comparison;
use serde::{Deserialize, Serialize};
use trilimb_backends::Num;

/// Tolerance bands. `Default` holds the documented defaults; a TOML file
/// with any subset of the fields overrides them (unknown keys are errors).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tolerances {
    /// Largest joint-angle difference over time (°). Default 1.
    pub max_dev_deg: f64,
    /// Largest final-posture difference (°). Default 0.1.
    pub final_dev_deg: f64,
    /// Fraction of runs ending elsewhere. Default 0.01.
    pub other_posture: f64,
    /// Relative decay-rate difference. Default 0.05.
    pub decay_rate_rel: f64,
    /// Largest joint gap (m). Default 1e-3.
    pub max_gap_m: f64,
    /// Relative energy error of the passive run. Default 0.01.
    pub energy_rel: f64,
    /// Fraction of runs stopped early. Default 0.
    pub unfinished: f64,
    /// `warn` up to this multiple of a tolerance, `fail` beyond. Default 10.
    pub warn_factor: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            max_dev_deg: 1.0,
            final_dev_deg: 0.1,
            other_posture: 0.01,
            decay_rate_rel: 0.05,
            max_gap_m: 1e-3,
            energy_rel: 0.01,
            unfinished: 0.0,
            warn_factor: 10.0,
        }
    }
}

impl Tolerances {
    /// Reads a TOML file's text (`origin` names it in errors) and validates
    /// every field: finite and `≥ 0`, `warn_factor ≥ 1`.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, AnalysisError> {
        let in_file = |e: AnalysisError| AnalysisError::InFile {
            origin: origin.to_string(),
            problem: Box::new(e),
        };
        let t: Tolerances = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| text[..s.start].lines().count().max(1));
            in_file(AnalysisError::Malformed {
                text: line.map_or("the file".into(), |l| format!("line {l}")),
                problem: e.message().trim().to_string(),
            })
        })?;
        t.validate().map_err(in_file)?;
        Ok(t)
    }

    fn validate(&self) -> Result<(), AnalysisError> {
        for (name, v) in self.fields() {
            if !(v.is_finite() && v >= 0.0) {
                return Err(AnalysisError::out_of_range(name, Num(v), "finite and ≥ 0"));
            }
        }
        if self.warn_factor < 1.0 {
            return Err(AnalysisError::out_of_range(
                "warn_factor",
                Num(self.warn_factor),
                "≥ 1",
            ));
        }
        Ok(())
    }

    fn fields(&self) -> [(&'static str, f64); 8] {
        [
            ("max_dev_deg", self.max_dev_deg),
            ("final_dev_deg", self.final_dev_deg),
            ("other_posture", self.other_posture),
            ("decay_rate_rel", self.decay_rate_rel),
            ("max_gap_m", self.max_gap_m),
            ("energy_rel", self.energy_rel),
            ("unfinished", self.unfinished),
            ("warn_factor", self.warn_factor),
        ]
    }
}

/// A grade.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Grade {
    /// Within the tolerance.
    Pass,
    /// Within `warn_factor` tolerances.
    Warn,
    /// Beyond.
    Fail,
}

impl Grade {
    /// `pass`, `warn` or `fail`.
    pub fn as_str(self) -> &'static str {
        match self {
            Grade::Pass => "pass",
            Grade::Warn => "warn",
            Grade::Fail => "fail",
        }
    }

    fn of(value: f64, tolerance: f64, warn_factor: f64) -> Self {
        if value.is_nan() {
            Grade::Fail
        } else if value <= tolerance {
            Grade::Pass
        } else if value <= warn_factor * tolerance {
            Grade::Warn
        } else {
            Grade::Fail
        }
    }
}

/// A conformance measure: the table of the module docs, in its order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// Largest joint-angle difference from the reference over time (°).
    MaxDevDeg,
    /// Largest final-posture difference (°).
    FinalDevDeg,
    /// Fraction of runs ending in another posture than the reference's.
    OtherPosture,
    /// Relative difference of the fitted decay rate.
    DecayRateRel,
    /// Largest joint gap (m).
    MaxGapM,
    /// A passive undamped run's energy error over its initial energy.
    EnergyRel,
    /// Fraction of runs stopped early where the reference finished.
    Unfinished,
}

impl Measure {
    /// Every measure, in the table's order.
    pub const ALL: [Measure; 7] = [
        Self::MaxDevDeg,
        Self::FinalDevDeg,
        Self::OtherPosture,
        Self::DecayRateRel,
        Self::MaxGapM,
        Self::EnergyRel,
        Self::Unfinished,
    ];

    /// The name in tolerance files and JSON (`max_dev_deg`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::MaxDevDeg => "max_dev_deg",
            Self::FinalDevDeg => "final_dev_deg",
            Self::OtherPosture => "other_posture",
            Self::DecayRateRel => "decay_rate_rel",
            Self::MaxGapM => "max_gap_m",
            Self::EnergyRel => "energy_rel",
            Self::Unfinished => "unfinished",
        }
    }

    /// A column heading, with the unit (`max dev (°)`).
    pub fn label(self) -> &'static str {
        match self {
            Self::MaxDevDeg => "max dev (°)",
            Self::FinalDevDeg => "final dev (°)",
            Self::OtherPosture => "other posture",
            Self::DecayRateRel => "decay rate (rel)",
            Self::MaxGapM => "max gap (m)",
            Self::EnergyRel => "passive energy (rel)",
            Self::Unfinished => "unfinished",
        }
    }
}

impl std::fmt::Display for Measure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // `pad`, so that a column width (`{:<15}`) applies.
        f.pad(self.as_str())
    }
}

/// One backend variant's grade on one measure under one condition
/// (`condition` is `passive` for the energy measure).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GradeRow {
    /// The variant (`newton-euler@ks=0`).
    pub backend: String,
    /// The condition, or `passive`.
    pub condition: String,
    /// What is measured.
    pub measure: Measure,
    /// The measured value (`≥ 0`, 0 perfect).
    pub value: f64,
    /// The tolerance it is graded against.
    pub tolerance: f64,
    /// The grade.
    pub grade: Grade,
}

/// Grades every non-reference variant of `c` on every measure that applies.
pub fn grade(c: &Comparison, tol: &Tolerances) -> Vec<GradeRow> {
    let reference = c.reference_results();
    let mut rows = Vec::new();
    for (name, results) in &c.variants {
        if *name == c.reference {
            continue;
        }
        let mut push = |condition: &str, measure, value: f64, tolerance| {
            rows.push(GradeRow {
                backend: name.clone(),
                condition: condition.to_string(),
                measure,
                value,
                tolerance,
                grade: Grade::of(value, tolerance, tol.warn_factor),
            });
        };
        for (r, base) in results.iter().zip(reference) {
            push(
                &r.condition,
                Measure::MaxDevDeg,
                r.max_dev.to_degrees(),
                tol.max_dev_deg,
            );
            push(
                &r.condition,
                Measure::FinalDevDeg,
                r.final_dev.to_degrees(),
                tol.final_dev_deg,
            );
            push(
                &r.condition,
                Measure::OtherPosture,
                1.0 - r.same_as_reference,
                tol.other_posture,
            );
            if let (Some(a), Some(b)) = (r.decay_rate, base.decay_rate)
                && b.abs() > 0.0
            {
                push(
                    &r.condition,
                    Measure::DecayRateRel,
                    (a - b).abs() / b.abs(),
                    tol.decay_rate_rel,
                );
            }
            if let Some(g) = r.max_gap {
                push(&r.condition, Measure::MaxGapM, g, tol.max_gap_m);
            }
            let stopped = |s: &[trilimb_backends::RunStatus], b: &[trilimb_backends::RunStatus]| {
                s.iter()
                    .zip(b)
                    .filter(|(x, y)| !x.is_finished() && y.is_finished())
                    .count() as f64
                    / s.len().max(1) as f64
            };
            push(
                &r.condition,
                Measure::Unfinished,
                stopped(&r.statuses, &base.statuses),
                tol.unfinished,
            );
        }
        if let Some(p) = c.passive_of(name)
            && p.initial_energy.abs() > 0.0
        {
            let finished = p.status.is_finished();
            let value = if finished {
                p.energy_drift / p.initial_energy.abs()
            } else {
                f64::INFINITY
            };
            push("passive", Measure::EnergyRel, value, tol.energy_rel);
        }
    }
    rows
}

/// The worst grade of `rows` (pass if empty).
pub fn worst(rows: &[GradeRow]) -> Grade {
    rows.iter().map(|r| r.grade).max().unwrap_or(Grade::Pass)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_grade_pass_warn_fail() {
        assert_eq!(Grade::of(0.5, 1.0, 10.0), Grade::Pass);
        assert_eq!(Grade::of(1.0, 1.0, 10.0), Grade::Pass);
        assert_eq!(Grade::of(5.0, 1.0, 10.0), Grade::Warn);
        assert_eq!(Grade::of(11.0, 1.0, 10.0), Grade::Fail);
        assert_eq!(Grade::of(f64::NAN, 1.0, 10.0), Grade::Fail);
        assert_eq!(Grade::of(0.0, 0.0, 10.0), Grade::Pass);
        assert_eq!(Grade::of(0.1, 0.0, 10.0), Grade::Fail);
    }

    #[test]
    fn a_tolerance_file_overrides_and_is_validated() {
        let t = Tolerances::from_toml("max_dev_deg = 2.5\nwarn_factor = 3", "tol.toml").unwrap();
        assert_eq!(t.max_dev_deg, 2.5);
        assert_eq!(t.final_dev_deg, Tolerances::default().final_dev_deg);
        let e = Tolerances::from_toml("max_dev = 1", "tol.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("tol.toml") && e.contains("max_dev"), "{e}");
        let e = Tolerances::from_toml("max_gap_m = -1", "tol.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("max_gap_m = -1") && e.contains("≥ 0"), "{e}");
        let e = Tolerances::from_toml("warn_factor = 0.5", "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("warn_factor"), "{e}");
    }
}
