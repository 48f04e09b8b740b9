//! `trilimb linearize`: the exact continuous-time linearisation
//! `dx/dt ≈ A δx + B δa` of a scenario's limb at an equilibrium or a given
//! posture, with its modes. `A = ∂f/∂x` and `B = ∂f/∂a` are analytic (not
//! differences of a discrete step), muscle states included.

use crate::output::print_json;
use anyhow::Result;
use trilimb_commands::linearize::LinearizeOptions;

/// `trilimb linearize`.
pub fn linearize(scenario: &str, options: &LinearizeOptions, json: bool) -> Result<()> {
    let sc = crate::stamp::load(scenario)?;
    let rec = trilimb_commands::linearize::record(&sc, options.condition.as_deref(), &options.at)?;
    if json {
        return print_json(&rec);
    }
    println!(
        "{} {} at {} [{}]°: {}",
        rec.scenario,
        rec.condition,
        rec.at,
        rec.at_deg
            .iter()
            .map(|a| format!("{a:.3}"))
            .collect::<Vec<_>>()
            .join(", "),
        rec.stability
    );
    let show = |name: &str, m: &[Vec<f64>], cols: &[String]| {
        println!(
            "{name} ({} × {}), columns {}:",
            m.len(),
            cols.len(),
            cols.join(" ")
        );
        for (label, r) in rec.state.iter().zip(m) {
            let cells: Vec<String> = r.iter().map(|x| format!("{x:>11.4e}")).collect();
            println!("  {label:<14} {}", cells.join(" "));
        }
    };
    show("A", &rec.a, &rec.state);
    show("B", &rec.b, &rec.inputs);
    println!("modes:");
    for m in &rec.modes {
        println!(
            "  λ = {:+.5} {:+.5}i   {:.4} Hz   damping ratio {:.4}",
            m.eigenvalue[0], m.eigenvalue[1], m.frequency_hz, m.damping_ratio
        );
    }
    Ok(())
}
