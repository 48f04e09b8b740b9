//! `trilimb compare`: a scenario on every backend variant, each measured
//! against the `reduced` reference. Schema in docs/json.md.

use crate::InputError;
use crate::batch::progress;
use crate::output::{degrees, print_json};
use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use trilimb_analysis::compare::{Comparison, Variant, compare};
use trilimb_analysis::conformance::{Grade, GradeRow, Tolerances, grade, worst};
use trilimb_backends::all_backends;

/// The most variants one `compare` runs.
const MAX_VARIANTS: usize = 64;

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

#[derive(Serialize)]
struct PostureRecord {
    angles_deg: Vec<f64>,
    runs: usize,
}

#[derive(Serialize)]
struct ConditionRecord {
    /// The integration method (`null` on fixed-step backends).
    method: Option<String>,
    /// One list for a single initial posture, a list per run otherwise.
    final_deg: serde_json::Value,
    /// Runs per status (`finished`, `joint_limit`, …).
    statuses: BTreeMap<&'static str, usize>,
    max_dev_deg: f64,
    final_dev_deg: f64,
    distinct_postures: Vec<PostureRecord>,
    /// Fraction of runs ending in the reference's posture (1° rule).
    same_as_reference: f64,
    /// Median decay rate of the settling motion (1/s).
    decay_rate: Option<f64>,
    max_gap_m: Option<f64>,
    gap_fraction_below_1mm: Option<f64>,
    energy_drift: Option<f64>,
    wall_s: f64,
    /// Steps (fixed-step backends) or right-hand sides (adaptive), summed.
    rhs_evals: u64,
}

#[derive(Serialize)]
struct PassiveRecord {
    energy_drift: f64,
    initial_energy: f64,
    relative: f64,
    duration_s: f64,
    /// `finished`, or why the passive run stopped early.
    status: &'static str,
}

#[derive(Serialize)]
struct CompareRecord {
    scenario: String,
    reference: String,
    duration_s: f64,
    backends: BTreeMap<String, BTreeMap<String, ConditionRecord>>,
    /// A passive run (all activations 0) from the first initial posture.
    passive: BTreeMap<String, PassiveRecord>,
    /// The reference's slowest mode at each condition's final posture:
    /// `−max Re λ` (1/s), to set beside the fitted decay rates.
    eigen_decay_rate: BTreeMap<String, Option<f64>>,
    /// The tolerance bands used.
    tolerances: Tolerances,
    /// Every variant's grade on every measure.
    grades: Vec<GradeRow>,
    /// The worst grade: `pass`, `warn` or `fail`.
    conformance: Grade,
}

fn record(c: &Comparison, duration: f64, tolerances: &Tolerances) -> CompareRecord {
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

fn fmt_opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or("—".into(), f)
}

/// `trilimb compare`.
pub fn run(
    scenario: &str,
    backends: Option<&str>,
    duration: Option<f64>,
    tolerances: Option<&std::path::Path>,
    check: bool,
    json: bool,
) -> Result<()> {
    let tolerances = match tolerances {
        None => Tolerances::default(),
        Some(p) => {
            let text = crate::paths::read_text(p, "--tolerances", 1 << 20)?;
            Tolerances::from_toml(&text, &p.display().to_string())
                .map_err(|e| InputError(e.to_string()))?
        }
    };
    let mut sc = crate::stamp::load(scenario).map_err(InputError::from)?;
    if let Some(d) = duration {
        sc = sc
            .with_duration(d)
            .map_err(|e| InputError(format!("--duration = {d}: {e}")))?;
    }
    let specs: Vec<String> = match backends {
        Some(list) => split_variants(list),
        None if !sc.compare_backends().is_empty() => sc.compare_variants(),
        None => all_backends()
            .iter()
            .map(|b| b.name().to_string())
            .collect(),
    };
    if specs.len() > MAX_VARIANTS {
        return Err(InputError(format!(
            "--backends: {} variants, at most {MAX_VARIANTS}",
            specs.len()
        ))
        .into());
    }
    let variants = specs
        .iter()
        .map(|s| Variant::parse(s).map_err(|e| InputError(format!("--backends: {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    let runs_per_variant = sc.conditions().len() * sc.initial_states().len() + 1;
    let count = (variants.iter().filter(|v| v.name != "reduced").count() + 1) * runs_per_variant;
    let bar = progress(count as u64, sc.name());
    let c = compare(&sc, &variants, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let rec = record(&c, sc.simulation().duration, &tolerances);
    let verdict = || -> Result<()> {
        let fails: Vec<String> = rec
            .grades
            .iter()
            .filter(|g| g.grade == Grade::Fail)
            .map(|g| format!("{} {} {}", g.backend, g.condition, g.measure))
            .collect();
        if check && !fails.is_empty() {
            return Err(crate::CheckFailed(format!(
                "conformance check failed: {} grade(s) beyond {}× tolerance ({}{})",
                fails.len(),
                tolerances.warn_factor,
                fails.iter().take(3).cloned().collect::<Vec<_>>().join("; "),
                if fails.len() > 3 { "; …" } else { "" }
            ))
            .into());
        }
        Ok(())
    };
    if json {
        print_json(&rec)?;
        return verdict();
    }
    println!(
        "{} against {} ({} s simulated)",
        rec.scenario, rec.reference, rec.duration_s
    );
    println!(
        "{:<42} {:<10} {:>10} {:>10} {:>8} {:>9} {:>10} {:>11} {:>8} {:>10}",
        "backend",
        "condition",
        "max dev °",
        "final dev°",
        "same ref",
        "distinct",
        "decay 1/s",
        "max gap m",
        "wall s",
        "steps/rhs"
    );
    for (name, conds) in &rec.backends {
        for (cond, r) in conds {
            println!(
                "{:<42} {:<10} {:>10.2e} {:>10.2e} {:>8.3} {:>9} {:>10} {:>11} {:>8.3} {:>10}",
                name,
                cond,
                r.max_dev_deg,
                r.final_dev_deg,
                r.same_as_reference,
                r.distinct_postures.len(),
                fmt_opt(r.decay_rate, |x| format!("{x:.4}")),
                fmt_opt(r.max_gap_m, |x| format!("{x:.2e}")),
                r.wall_s,
                r.rhs_evals
            );
        }
    }
    println!("passive run (all activations 0), energy error:");
    for (name, p) in &rec.passive {
        println!(
            "  {:<42} {:.3e} J of {:.3e} J ({:.2e} relative) over {} s, {}",
            name, p.energy_drift, p.initial_energy, p.relative, p.duration_s, p.status
        );
    }
    for (cond, r) in &rec.eigen_decay_rate {
        println!(
            "  slowest mode at {cond}'s final posture: {}",
            fmt_opt(*r, |x| format!("{x:.4} 1/s"))
        );
    }
    println!(
        "conformance (pass ≤ 1×, warn ≤ {}× tolerance, fail beyond): {}",
        tolerances.warn_factor,
        rec.conformance.as_str()
    );
    for g in rec.grades.iter().filter(|g| g.grade != Grade::Pass) {
        println!(
            "  {:<5} {:<42} {:<10} {:<15} {:.3e} (tolerance {:.3e})",
            g.grade.as_str(),
            g.backend,
            g.condition,
            g.measure,
            g.value,
            g.tolerance
        );
    }
    verdict()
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
