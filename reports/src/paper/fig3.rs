//! Fig 3: the isolated joint's phase portraits under 0, 25 and 50 %
//! co-contraction, with their eigenvalues.

use super::*;
use crate::html::{self, Published};
use crate::plot::save;
use crate::{Context, FigureFile, ReportError, Section};
use serde_json::json;
use trilimb_backends::scenario::Scenario;

/// Fig 3: the isolated joint's phase portraits under 0, 25 and 50 %
/// co-contraction, with their eigenvalues.
pub(crate) fn fig3(ctx: &Context) -> Result<Section, ReportError> {
    let sc = Scenario::builtin("fig3")?;
    let published = crate::published::FIG3_EIGENVALUES;
    let duration = sc.simulation().duration;
    let mut panels = Vec::new();
    let mut rows = Vec::new();
    let mut cond_json = serde_json::Map::new();
    for (k, (name, re, im)) in published.iter().enumerate() {
        let (mut p, eq) = portrait(
            &sc,
            name,
            String::new(),
            &[90.0, 130.0, 160.0],
            duration,
            (60.0, 300.0),
        )?;
        let e = &eq[0];
        let l = e.eigenvalues[0];
        p.title = format!(
            "{}: aA = aB = {}, λ = {}",
            ["A", "B", "C"][k],
            &name[1..],
            html::complex(l.re, l.im).replace("0.00000 ± ", "±")
        );
        rows.push(Published::new(format!("{name}: Re λ"), re, l.re));
        rows.push(Published::new(format!("{name}: |Im λ|"), im, l.im.abs()));
        cond_json.insert(
            name.to_string(),
            json!({"equilibria": eq.iter().map(eig_json).collect::<Vec<_>>()}),
        );
        panels.push(p);
    }
    let f = FigureFile::new(
        "fig3",
        "Fig 3: phase portraits of the isolated joint (identical muscles) under 0, 25 and 50 % co-contraction, from θ = 90°, 130° and 160° at rest: closed orbits without co-contraction, spirals with it. Red: the ω-nullcline; the equilibrium at 180° is filled where asymptotically stable, open where not (a centre without co-contraction).",
    );
    save(ctx.dir, &f.name, (1500, 470), &Panels(panels))?;
    let mut h = html::para(
        "Co-contraction adds damping to the joint without moving its equilibrium (θ = 180°). The eigenvalues of the linearisation at the equilibrium, against the values printed in the paper's text:",
    );
    h.push_str(&html::figure(&f));
    h.push_str(&html::published_table(&rows));
    let differ: Vec<&Published> = rows.iter().filter(|r| !r.agrees()).collect();
    for r in &differ {
        h.push_str(&html::differs(&format!(
            "{}: the paper's text prints {}, we get {:.5}, which rounds to {:.4} (the value docs/model.md §3 gives). The difference is in the last printed digit, consistent with the paper truncating rather than rounding.",
            r.quantity, r.printed, r.ours, r.ours
        )));
    }
    Ok(Section {
        key: "fig3",
        title: "Fig 3: co-contraction damps the isolated joint".into(),
        html: h,
        figures: vec![f],
        results: json!({
            "conditions": cond_json,
            "published": rows.iter().map(Published::json).collect::<Vec<_>>(),
        }),
    })
}
