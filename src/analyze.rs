//! `trilimb equilibria` and `trilimb continuation`: the stability analyses,
//! as JSON records (built by `trilimb_commands`, schema in docs/json.md) or
//! text.

use crate::output::print_json;
use anyhow::Result;
use trilimb_commands::continuation::{self, ContinuationRecord};
use trilimb_commands::equilibria::{EquilibriaOptions, EquilibriaOutput};

/// `trilimb equilibria`.
pub fn equilibria(scenario: &str, options: &EquilibriaOptions, json: bool) -> Result<()> {
    let sc = crate::stamp::load(scenario)?;
    let out = options.record(&sc)?;
    if json {
        return print_json(&out);
    }
    let records = match out {
        EquilibriaOutput::One(r) => vec![r],
        EquilibriaOutput::All(all) => all.conditions,
    };
    for r in &records {
        println!(
            "{} {}: {} stable, {} unstable ({})",
            r.scenario, r.condition, r.stable_count, r.unstable_count, r.method
        );
        for e in &r.equilibria {
            let angles = e
                .angles_deg
                .iter()
                .map(|a| format!("{a:8.3}"))
                .collect::<Vec<_>>()
                .join(" ");
            let lead = e.eigenvalues[0];
            println!(
                "  {angles}  {:<15} leading eigenvalue {:+.4} {:+.4}i",
                e.stability, lead[0], lead[1]
            );
        }
    }
    Ok(())
}

/// `trilimb continuation`.
pub fn continuation(scenario: &str, json: bool) -> Result<()> {
    let sc = crate::stamp::load(scenario)?;
    let record = continuation::record(&sc)?;
    if json {
        return print_json(&record);
    }
    match record {
        ContinuationRecord::Joint(rec) => {
            println!("{}: joint analysis", sc.name());
            for b in &rec.branch_points {
                println!(
                    "  branch point  a = {:.6} at {:.3}° ({})",
                    b.a.unwrap_or(0.5 * (b.a_a + b.a_b)),
                    b.angles_deg[0],
                    b.path
                );
            }
            for l in &rec.limit_points {
                println!(
                    "  limit point   aA = {:.6}, aB = {:.6} at {:.3}° ({})",
                    l.a_a, l.a_b, l.angles_deg[0], l.path
                );
            }
            match &rec.cusp {
                Some(c) => println!(
                    "  cusp          aA = {:.6}, aB = {:.6} at {:.3}°",
                    c.a_a, c.a_b, c.angles_deg[0]
                ),
                None => println!("  no cusp"),
            }
        }
        ContinuationRecord::Cusp(rec) => {
            println!("{}: cusp against {}", sc.name(), rec.parameters.join(", "));
            let step = (rec.cusp_vs_x0.len() / 12).max(1);
            for c in rec.cusp_vs_x0.iter().step_by(step) {
                println!("  x0 = {:.4}  a = {:.6}", c.x0, c.a);
            }
            if let Some(m) = &rec.cusp_min {
                println!("  lowest cusp: a = {:.6} at x0 = {:.6}", m.a, m.x0);
            }
        }
        ContinuationRecord::Path(rec) => {
            println!(
                "{}: equilibria along {} → {} ({} branches)",
                sc.name(),
                rec.from,
                rec.to,
                rec.branches.len()
            );
            for l in &rec.limit_points {
                let angles = l
                    .angles_deg
                    .iter()
                    .map(|a| format!("{a:.2}"))
                    .collect::<Vec<_>>()
                    .join(", ");
                println!(
                    "  fold at s = {:.6}: [{angles}]°, aA = {:?}, aB = {:?}",
                    l.s, l.a_a, l.a_b
                );
            }
            match rec.first_fold_s {
                Some(s) => println!("  the limb becomes multistable at s = {s:.6}"),
                None => println!("  no fold: one equilibrium branch all along"),
            }
        }
    }
    Ok(())
}
