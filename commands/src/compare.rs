//! `compare`: a scenario on every backend variant, each measured against
//! the `reduced` reference and graded against tolerance bands
//! (`compare --json`, docs/json.md).

use crate::{CommandError, Progress, Result, degrees};
use serde::Serialize;
use std::collections::BTreeMap;
use trilimb_analysis::compare::{Comparison, Variant, compare};
use trilimb_analysis::conformance::{Grade, GradeRow, Tolerances, grade, worst};
use trilimb_backends::REFERENCE;
use trilimb_backends::all_backends;
use trilimb_backends::scenario::Scenario;

/// The most variants one `compare` runs.
pub const MAX_VARIANTS: usize = 64;

/// Splits `a,b@x=1,y=2,c` into variants: a bare `key=value` belongs to the
/// variant before it.
pub fn split_variants(list: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for tok in list.split(',').map(str::trim).filter(|t| !t.is_empty()) {
        match out.last_mut() {
            Some(prev) if tok.contains('=') && !tok.contains('@') && prev.contains('@') => {
                prev.push(',');
                prev.push_str(tok);
            }
            _ => out.push(tok.to_string()),
        }
    }
    out
}

/// A distinct final posture.
#[derive(Serialize)]
pub struct PostureRecord {
    /// Joint angles (°).
    pub angles_deg: Vec<f64>,
    /// Runs.
    pub runs: usize,
}

/// One variant under one condition, against the reference.
#[derive(Serialize)]
pub struct ConditionRecord {
    /// The integration method (`null` on fixed-step backends).
    pub method: Option<String>,
    /// One list for a single initial posture, a list per run otherwise.
    pub final_deg: serde_json::Value,
    /// Runs per status (`finished`, `joint_limit`, …).
    pub statuses: BTreeMap<&'static str, usize>,
    /// Largest deviation from the reference over the run (°).
    pub max_dev_deg: f64,
    /// Deviation of the final posture from the reference's (°).
    pub final_dev_deg: f64,
    /// The distinct final postures.
    pub distinct_postures: Vec<PostureRecord>,
    /// Fraction of runs ending in the reference's posture (1° rule).
    pub same_as_reference: f64,
    /// Median decay rate of the settling motion (1/s).
    pub decay_rate: Option<f64>,
    /// Largest joint gap (m); `null` for exact joints.
    pub max_gap_m: Option<f64>,
    /// Fraction of sampled joint gaps below 1 mm.
    pub gap_fraction_below_1mm: Option<f64>,
    /// `max |E(t) − E(0)|` (J) where energy is conserved, else `null`.
    pub energy_drift: Option<f64>,
    /// Wall time (s).
    pub wall_s: f64,
    /// Steps (fixed-step backends) or right-hand sides (adaptive), summed.
    pub rhs_evals: u64,
}

/// The passive run's energy error.
#[derive(Serialize)]
pub struct PassiveRecord {
    /// `max |E(t) − E(0)|` (J) where energy is conserved, else `null`.
    pub energy_drift: f64,
    /// The energy at the start (J).
    pub initial_energy: f64,
    /// `energy_drift / max(|E(0)|, 1 J)`.
    pub relative: f64,
    /// Simulated time (s).
    pub duration_s: f64,
    /// `finished`, or why the passive run stopped early.
    pub status: &'static str,
}

/// `compare --json` (without the stamp).
#[derive(Serialize)]
pub struct CompareRecord {
    /// The scenario's name.
    pub scenario: String,
    /// The reference backend.
    pub reference: String,
    /// Simulated time (s).
    pub duration_s: f64,
    /// Per variant, per condition.
    pub backends: BTreeMap<String, BTreeMap<String, ConditionRecord>>,
    /// A passive run (all activations 0) from the first initial posture.
    pub passive: BTreeMap<String, PassiveRecord>,
    /// The reference's slowest mode at each condition's final posture:
    /// `−max Re λ` (1/s), to set beside the fitted decay rates.
    pub eigen_decay_rate: BTreeMap<String, Option<f64>>,
    /// The tolerance bands used.
    pub tolerances: Tolerances,
    /// Every variant's grade on every measure.
    pub grades: Vec<GradeRow>,
    /// The worst grade: `pass`, `warn` or `fail`.
    pub conformance: Grade,
}

fn comparison_record(c: &Comparison, duration: f64, tolerances: &Tolerances) -> CompareRecord {
    let mut backends = BTreeMap::new();
    for (name, conds) in &c.variants {
        let mut m = BTreeMap::new();
        for r in conds {
            let mut statuses = BTreeMap::new();
            for s in &r.statuses {
                *statuses.entry(s.as_str()).or_insert(0) += 1;
            }
            let final_deg = if r.finals.len() == 1 {
                serde_json::json!(degrees(&r.finals[0]))
            } else {
                serde_json::json!(r.finals.iter().map(|f| degrees(f)).collect::<Vec<_>>())
            };
            m.insert(
                r.condition.clone(),
                ConditionRecord {
                    method: r.method.map(|m| m.to_string()),
                    final_deg,
                    statuses,
                    max_dev_deg: r.max_dev.to_degrees(),
                    final_dev_deg: r.final_dev.to_degrees(),
                    distinct_postures: r
                        .distinct
                        .iter()
                        .map(|g| PostureRecord {
                            angles_deg: degrees(&g.representative),
                            runs: g.members.len(),
                        })
                        .collect(),
                    same_as_reference: r.same_as_reference,
                    decay_rate: r.decay_rate,
                    max_gap_m: r.max_gap,
                    gap_fraction_below_1mm: r.gap_fraction_below_1mm,
                    energy_drift: r.energy_drift,
                    wall_s: r.wall_s,
                    rhs_evals: r.rhs_evals,
                },
            );
        }
        backends.insert(name.clone(), m);
    }
    CompareRecord {
        scenario: c.scenario.clone(),
        reference: c.reference.clone(),
        duration_s: duration,
        backends,
        passive: c
            .passive
            .iter()
            .map(|(n, p)| {
                (
                    n.clone(),
                    PassiveRecord {
                        energy_drift: p.energy_drift,
                        initial_energy: p.initial_energy,
                        relative: p.energy_drift / p.initial_energy.abs().max(1.0),
                        duration_s: p.duration,
                        status: p.status.as_str(),
                    },
                )
            })
            .collect(),
        eigen_decay_rate: c.eigen_decay_rate.iter().cloned().collect(),
        tolerances: *tolerances,
        grades: grade(c, tolerances),
        conformance: worst(&grade(c, tolerances)),
    }
}

/// `compare`'s options ([`crate::options`]).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct CompareOptions {
    /// Comma-separated backend variants, `name[@key=value,…]` with keys
    /// rtol in [1e-14, 1), atol in [1e-300, inf), dt > 0, substeps a whole
    /// number in [1, 1000], ks and kd in [0, 1e12] (default: the
    /// scenario's `[compare] backends`, else every backend); at most 64
    /// variants. A fixed-step run may take at most max_steps (1e7) steps.
    #[arg(long)]
    #[serde(deserialize_with = "crate::options::optional_commas")]
    pub backends: Option<String>,
    /// Simulated time in seconds, overriding the scenario's (limits as for
    /// `simulate`).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Tolerance bands (a TOML file; defaults in docs/json.md).
    #[arg(long)]
    pub tolerances: Option<std::path::PathBuf>,
}

impl crate::options::Options for CompareOptions {
    const COMMAND: &'static str = "compare";
}

impl CompareOptions {
    /// The tolerance bands: the file's, or the defaults.
    pub fn tolerances(&self) -> Result<Tolerances> {
        match &self.tolerances {
            None => Ok(Tolerances::default()),
            Some(p) => tolerances_file(p),
        }
    }

    /// [`record`] with these options.
    pub fn record(&self, sc: &Scenario, progress: Progress<'_>) -> Result<CompareRecord> {
        let bands = self.tolerances()?;
        record(
            sc,
            self.backends.as_deref(),
            self.duration,
            &bands,
            progress,
        )
    }
}

/// Runs `sc` on the variants `backends` lists (`name[@key=value,…]`,
/// comma-separated; `None`: the scenario's `[compare] backends`, else every
/// backend) and grades them against `tolerances`. `duration` (s) overrides
/// the scenario's. `progress` is called once per finished run.
pub fn record(
    sc: &Scenario,
    backends: Option<&str>,
    duration: Option<f64>,
    tolerances: &Tolerances,
    progress: Progress<'_>,
) -> Result<CompareRecord> {
    let mut sc = sc.clone();
    if let Some(d) = duration {
        sc = sc
            .with_duration(d)
            .map_err(|e| CommandError::input(format!("--duration: {e}")))?;
    }
    let variants = variants(&sc, backends)?;
    let c = compare(&sc, &variants, &|| progress(1))?;
    Ok(comparison_record(&c, sc.simulation().duration, tolerances))
}

/// The variants `record` runs (see there), parsed.
pub fn variants(sc: &Scenario, backends: Option<&str>) -> Result<Vec<Variant>> {
    let specs: Vec<String> = match backends {
        Some(list) => split_variants(list),
        None => default_variants(sc),
    };
    if specs.len() > MAX_VARIANTS {
        return Err(CommandError::input(format!(
            "--backends: {} variants, at most {MAX_VARIANTS}",
            specs.len()
        )));
    }
    specs
        .iter()
        .map(|s| Variant::parse(s).map_err(|e| CommandError::input(format!("--backends: {e}"))))
        .collect()
}

/// The tolerance bands of a `--tolerances` file (TOML, at most 1 MiB;
/// docs/json.md).
pub fn tolerances_file(path: &std::path::Path) -> Result<Tolerances> {
    let text = crate::read_text(path, "--tolerances", 1 << 20)?;
    Tolerances::from_toml(&text, &path.display().to_string())
        .map_err(|e| CommandError::input(e.to_string()))
}

/// The variants `compare` runs on `sc` unless told: the scenario's
/// `[compare] backends` (with the optional backends this build has), else
/// every backend that takes the limb (an engine refuses muscle paths it
/// cannot take, `Capabilities::paths`).
pub fn default_variants(sc: &Scenario) -> Vec<String> {
    if sc.compare_backends().is_empty() {
        all_backends()
            .iter()
            .filter(|b| b.capabilities().check_model(sc.model()).is_ok())
            .map(|b| b.name().to_string())
            .chain(trilimb_backends::scenario::reference_variants())
            .collect()
    } else {
        sc.compare_variants()
    }
}

/// How many runs `record` makes with these variants (for a progress bar).
pub fn run_count(sc: &Scenario, variants: &[Variant]) -> usize {
    let runs_per_variant = sc.conditions().len() * sc.initial_states().len() + 1;
    (variants.iter().filter(|v| v.name != REFERENCE).count() + 1) * runs_per_variant
}

#[cfg(test)]
mod tests {
    use super::split_variants;

    #[test]
    fn settings_stay_with_their_variant() {
        assert_eq!(
            split_variants("reduced, newton-euler@ks=0,kd=0,rapier-impulse@dt=0.001"),
            vec![
                "reduced",
                "newton-euler@ks=0,kd=0",
                "rapier-impulse@dt=0.001"
            ]
        );
    }
}
