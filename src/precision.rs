//! `trilimb compare --work-precision`: every adaptive backend × method ×
//! rtol against a tight reference of the same backend
//! (`trilimb_analysis::precision`), as a table or JSON.

use crate::InputError;
use crate::output::print_json;
use anyhow::Result;
use trilimb_backends::all_backends;

/// `compare --work-precision`: every adaptive backend × method × rtol
/// (1e-3 … 1e-9) against a rtol 1e-11 reference of the same backend.
pub fn run(
    scenario: &str,
    backends: Option<&str>,
    postures: Option<usize>,
    json: bool,
) -> Result<()> {
    let sc = crate::stamp::load(scenario).map_err(InputError::from)?;
    let chosen: Vec<Box<dyn trilimb_backends::Backend>> = match backends {
        None => all_backends()
            .into_iter()
            .filter(|b| !b.capabilities().methods().is_empty())
            .collect(),
        Some(list) => list
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|name| {
                trilimb_commands::backend_option(name, &[]).and_then(|b| {
                    if !b.capabilities().methods().is_empty() {
                        Ok(b)
                    } else {
                        Err(trilimb_commands::CommandError::input(format!(
                            "--backends: {name} takes none of trilimb's methods; the work-precision study varies the tolerance and method of the adaptive backends that do"
                        )))
                    }
                })
            })
            .collect::<Result<_, _>>()?,
    };
    if chosen.is_empty() {
        return Err(InputError("--backends: no backend given".into()).into());
    }
    let settings = trilimb_analysis::precision::PrecisionSettings {
        max_postures: postures,
        ..Default::default()
    };
    let refs: Vec<&dyn trilimb_backends::Backend> = chosen.iter().map(|b| b.as_ref()).collect();
    let study = trilimb_analysis::precision::work_precision(&sc, &refs, &settings)?;
    if json {
        return print_json(&serde_json::json!({ "work_precision": study }));
    }
    print!("{}", precision_table(&study));
    Ok(())
}

/// The study as a plain-text table.
pub fn precision_table(w: &trilimb_analysis::precision::WorkPrecision) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "work-precision on {} ({} runs per point; reference {} at rtol {:e}; errors in degrees)",
        w.scenario, w.runs, w.reference_method, w.reference_rtol
    );
    let _ = writeln!(
        s,
        "{:<14} {:<9} {:>7} {:>10} {:>10} {:>10} {:>9} {:>8} {:>9}  outcome",
        "backend",
        "method",
        "rtol",
        "transient",
        "final",
        "at probe",
        "rhs/run",
        "jac/run",
        "ms/run"
    );
    let runs = w.runs.max(1) as f64;
    for p in &w.points {
        let e = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.2e}"));
        let outcome = match &p.outcome {
            trilimb_analysis::precision::PointOutcome::Finished => "finished".to_string(),
            trilimb_analysis::precision::PointOutcome::Failed {
                failed,
                runs,
                first,
            } => {
                format!("{failed} of {runs} runs did not finish: {first}")
            }
        };
        let _ = writeln!(
            s,
            "{:<14} {:<9} {:>7.0e} {:>10} {:>10} {:>10} {:>9.0} {:>8.1} {:>9.3}  {outcome}",
            p.backend,
            p.method.as_str(),
            p.rtol,
            e(p.transient_deg),
            e(p.final_deg),
            e(p.probe_deg),
            p.rhs_evals as f64 / runs,
            p.jacobians as f64 / runs,
            p.wall_s / runs * 1e3,
        );
    }
    s
}
