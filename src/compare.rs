//! `trilimb compare`: a scenario on every backend variant, each measured
//! against the `reduced` reference. Schema in docs/json.md.

use crate::output::print_json;
use crate::progress::progress;
use anyhow::Result;
use trilimb_analysis::conformance::Grade;
use trilimb_commands::compare::{self, CompareOptions};

fn fmt_opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or("—".into(), f)
}

/// `trilimb compare`.
pub fn run(scenario: &str, options: &CompareOptions, check: bool, json: bool) -> Result<()> {
    let tolerances = options.tolerances()?;
    let sc = crate::stamp::load(scenario)?;
    let backends = options.backends.as_deref();
    let count = compare::variants(&sc, backends).map_or(0, |v| compare::run_count(&sc, &v));
    let bar = progress(count as u64, sc.name());
    let rec = compare::record(&sc, backends, options.duration, &tolerances, &|d| {
        bar.inc(d)
    });
    bar.finish_and_clear();
    let rec = rec?;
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
