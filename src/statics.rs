//! `trilimb statics` and `trilimb statics-map`: inverse statics, verified by
//! the forward model. Schema in docs/json.md.

use crate::output::print_json;
use anyhow::Result;
use trilimb_commands::statics::{StaticsMapOptions, StaticsOptions};

/// `trilimb statics`.
pub fn statics(scenario: &str, options: &StaticsOptions, json: bool) -> Result<()> {
    let sc = crate::stamp::load(scenario)?;
    let rec = options.record(&sc)?;
    if json {
        return print_json(&rec);
    }
    println!(
        "{} at [{}]°: {}",
        rec.scenario,
        fmt(&rec.target_deg),
        rec.status
    );
    if let Some(r) = &rec.reason {
        println!("  {r}");
    }
    if rec.status == "solved" {
        if rec.activations_a.is_empty() {
            // Muscles that span joints: each by name.
            let each: Vec<String> = rec
                .muscles
                .iter()
                .zip(&rec.activations)
                .map(|(m, a)| format!("{m} = {a:.4}"))
                .collect();
            println!("  {}", each.join(", "));
        } else {
            println!(
                "  aA = [{}], aB = [{}]",
                fmt(&rec.activations_a),
                fmt(&rec.activations_b)
            );
        }
        println!(
            "  λmin(K) = {:.4} N·m/rad, {} cuts, solved in {:.0} µs",
            rec.stiffness_min_eig, rec.cuts, rec.solve_us
        );
        if let Some(z) = rec.damping_ratio_min {
            println!("  least damping ratio over the modes: {z:.4}");
        }
        if let Some(e) = rec.hand.as_ref().and_then(|h| h.ellipse) {
            println!(
                "  hand stiffness: {:.1} to {:.1} N/m, major axis at {:.1}° ({:.1}° from the shoulder line)",
                e.minor_n_per_m, e.major_n_per_m, e.orientation_deg, e.to_shoulder_line_deg
            );
        }
        for (b, v) in &rec.verified {
            println!("  held on {b}: max deviation {:.2e}°", v.max_dev_deg);
        }
        println!(
            "  stable equilibria at these activations: {} ({}); returns from ±5°: {}",
            rec.stable_equilibria.unwrap_or(0),
            if rec.unique == Some(true) {
                "unique"
            } else {
                "NOT unique: the limb is multistable here"
            },
            rec.returns_from_perturbation == Some(true)
        );
    }
    if let Some(le) = &rec.least_effort {
        println!(
            "least effort, {} against trilimb's effort-only QP:",
            le.engine
        );
        let pair = |a: &Option<Vec<f64>>, b: &Option<Vec<f64>>| match (a, b) {
            (Some(a), Some(b)) => format!("aA = [{}], aB = [{}]", fmt(a), fmt(b)),
            _ => "no answer".to_string(),
        };
        println!(
            "  {:<9} {}  ({:.3} s)",
            le.engine,
            pair(&le.activations_a, &le.activations_b),
            le.engine_s
        );
        println!(
            "  {:<9} {}  ({:.4} s)",
            "QP",
            pair(&le.qp_activations_a, &le.qp_activations_b),
            le.qp_s
        );
        if let Some(d) = le.max_difference {
            println!("  largest difference {d:.2e}");
        }
        if let (Some(stable), Some(z), Some(back)) = (le.stable, le.damping_ratio, le.settles_back)
        {
            println!(
                "  at {}'s answer: {}, least damping ratio {z:.4}; released 1° off, {}",
                le.engine,
                if stable { "stable" } else { "UNSTABLE" },
                if back {
                    "settles back"
                } else {
                    "does NOT settle back"
                }
            );
        }
    }
    Ok(())
}

fn fmt(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `trilimb statics-map`.
pub fn map(scenario: &str, options: &StaticsMapOptions, json: bool) -> Result<()> {
    let sc = crate::stamp::load(scenario)?;
    let rec = options.record(&sc)?;
    let grid = options.grid;
    if json {
        return print_json(&rec);
    }
    println!(
        "{}: joints 1–2 over a {grid}×{grid} grid, others at [{}]°: {} feasible, {} stable, {} unique ({:.2} s)",
        rec.scenario,
        fmt(&rec.fixed_deg),
        rec.feasible,
        rec.stable,
        rec.unique,
        rec.wall_s
    );
    // A character map: '.' infeasible, 'x' unstable, 'b' multistable, 'U' unique.
    for row in rec.cells.chunks(grid).rev() {
        let line: String = row
            .iter()
            .map(|c| match (c.feasible, c.stable, c.unique) {
                (false, _, _) => '.',
                (true, false, _) => 'x',
                (true, true, false) => 'b',
                (true, true, true) => 'U',
            })
            .collect();
        println!("  {line}");
    }
    println!(
        "  (joint 1 → right, joint 2 ↑; '.' infeasible, 'x' unstable, 'b' stable but multistable, 'U' unique)"
    );
    if let Some(le) = &rec.least_effort {
        println!(
            "least effort, {} against trilimb's effort-only QP: both hold {}, only the QP {}, only {} {}; largest activation difference {:.2e}",
            le.engine, le.both, le.qp_only, le.engine, le.engine_only, le.max_difference
        );
        println!(
            "  {}'s {} answers in trilimb's forward model: {} unstable, {} do not settle back from 1° off; {} {:.2} s, QP {:.3} s",
            le.engine,
            le.answered,
            le.unstable,
            le.not_settling_back,
            le.engine,
            le.engine_s,
            le.qp_s
        );
    }
    Ok(())
}
