//! Inverse statics: worked examples verified on every backend, and the
//! posture map.

use super::*;
use crate::rounded;
use serde::Serialize;
use trilimb_analysis::statics::{StaticsSolution, Verification};
use trilimb_backends::schedule::in_pairs;

plot::drawable!(Map => draw_map);

struct Map {
    cells: Vec<MapCell>,
    grid: usize,
    x: (f64, f64),
    y: (f64, f64),
    examples: Vec<(f64, f64, bool)>,
}

fn draw_map<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, m: &Map) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let dx = (m.x.1 - m.x.0) / (m.grid - 1) as f64;
    let dy = (m.y.1 - m.y.0) / (m.grid - 1) as f64;
    let (plot_area, key) = root.split_horizontally(root.dim_in_pixel().0 * 3 / 4);
    let mut c = plot::chart(
        &plot_area,
        "Exp 1 limb: targets over joints 1–2 (joint 3 at 180°)",
        m.x.0 - dx / 2.0..m.x.1 + dx / 2.0,
        m.y.0 - dy / 2.0..m.y.1 + dy / 2.0,
        ("joint 1 target (°)", "joint 2 target (°)"),
    )?;
    let kinds = [
        ("unreachable", RGBColor(235, 235, 235)),
        ("held, not stably", RGBColor(250, 200, 140)),
        ("stable, not unique", RGBColor(150, 195, 235)),
        ("stable and unique", RGBColor(40, 110, 180)),
    ];
    let kind = |cell: &MapCell| match (cell.feasible, cell.stable, cell.unique) {
        (_, true, true) => 3,
        (_, true, false) => 2,
        (true, false, _) => 1,
        _ => 0,
    };
    c.draw_series(m.cells.iter().map(|cell| {
        let (x, y) = (cell.theta[0].to_degrees(), cell.theta[1].to_degrees());
        Rectangle::new(
            [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
            kinds[kind(cell)].1.filled(),
        )
    }))?;
    c.draw_series(m.examples.iter().map(|&(x, y, solved)| {
        Cross::new((x, y), 8, if solved { BLACK } else { RED }.stroke_width(3))
    }))?;
    let rows = key.split_evenly((8, 1));
    for (k, (label, col)) in kinds.iter().enumerate() {
        let a = &rows[k + 1];
        a.draw(&Rectangle::new([(10, 8), (34, 28)], col.filled()))?;
        a.draw(&Text::new(*label, (42, 10), plot::font(14)))?;
    }
    rows[6].draw(&Text::new("× examples below", (10, 10), plot::font(14)))?;
    Ok(())
}

/// One worked example: its target, the solve, and the forward check.
#[derive(Serialize)]
struct ExampleRecord {
    example: &'static str,
    target_deg: [f64; 3],
    status: &'static str,
    /// Why it has no answer (the infeasibility or the solver's failure).
    reason: Option<String>,
    #[serde(serialize_with = "rounded_pairs")]
    activation: Vec<[f64; 2]>,
    #[serde(serialize_with = "rounded::option")]
    stiffness_min_eig: Option<f64>,
    cuts: usize,
    verification: Option<VerificationRecord>,
}

/// How a solution behaved on the backends.
#[derive(Serialize)]
struct VerificationRecord {
    max_dev_deg: Vec<BackendDeviation>,
    stable_equilibria: usize,
    unique: bool,
    returns_from_perturbation: bool,
}

#[derive(Serialize)]
struct BackendDeviation {
    backend: String,
    #[serde(serialize_with = "rounded::value")]
    max_dev_deg: f64,
}

/// The posture map's counts and cells.
#[derive(Serialize)]
struct MapRecord {
    grid: usize,
    fixed_deg: Vec<f64>,
    joint1_deg: Vec<f64>,
    joint2_deg: Vec<f64>,
    feasible: usize,
    stable: usize,
    unique: usize,
    /// `[feasible, stable, unique, least co-contraction]` per cell.
    #[serde(serialize_with = "rounded_cells")]
    cells: Vec<MapCell>,
}

/// The section's results: `results.json`'s `statics`.
#[derive(Serialize)]
struct StaticsResults {
    scenario: &'static str,
    #[serde(serialize_with = "rounded::value")]
    margin: f64,
    examples: Vec<ExampleRecord>,
    map: MapRecord,
}

fn rounded_pairs<S: serde::Serializer>(v: &[[f64; 2]], s: S) -> Result<S::Ok, S::Error> {
    use serde::Serialize;
    v.iter()
        .map(|a| [sig(a[0]), sig(a[1])])
        .collect::<Vec<_>>()
        .serialize(s)
}

fn rounded_cells<S: serde::Serializer>(cells: &[MapCell], s: S) -> Result<S::Ok, S::Error> {
    use serde::Serialize;
    cells
        .iter()
        .map(|c| (c.feasible, c.stable, c.unique, c.min_cocontraction.map(sig)))
        .collect::<Vec<_>>()
        .serialize(s)
}

/// Inverse statics: worked examples with their verification, and the map.
pub(crate) fn statics(ctx: &Context, runs: &Runs) -> Result<Section, ReportError> {
    let sc = &runs.exp1;
    let model = sc.model();
    let settings = StaticsSettings::for_model(model);
    let examples = examples();
    let mut solver = StaticsSolver::new();
    let mut rows = Vec::new();
    let mut out = Vec::new();
    let mut marks = Vec::new();
    for (label, target_deg, aims) in &examples {
        let theta: Vec<f64> = target_deg.iter().map(|d| d.to_radians()).collect();
        let s = solver.solve(model, &theta, aims, &settings)?;
        ctx.time(format!("statics.{label}"), s.solve_s);
        let solved = s.status == StaticsStatus::Solved;
        marks.push((target_deg[0], target_deg[1], solved));
        let v = if solved {
            Some(verify(model, &theta, &s.activation, 3.0)?)
        } else {
            None
        };
        let reason = match &s.status {
            StaticsStatus::Solved => String::new(),
            StaticsStatus::Infeasible(why) => why.to_string(),
            StaticsStatus::NumericalError(m) => m.to_string(),
        };
        rows.push(example_row(label, target_deg, &s, v.as_ref(), &reason));
        out.push(example_record(label, target_deg, &s, v.as_ref(), reason));
    }
    let grid = if ctx.options.quick { 12 } else { 40 };
    let (xs, ys) = (map_axis(model, 0, grid), map_axis(model, 1, grid));
    let fixed = vec![std::f64::consts::PI; model.n()];
    let t = Instant::now();
    let cells = posture_map(
        model,
        &fixed,
        [(0, xs.clone()), (1, ys.clone())],
        settings.margin,
    )?;
    ctx.time("statics.map", t.elapsed().as_secs_f64());
    let count = |f: fn(&MapCell) -> bool| cells.iter().filter(|c| f(c)).count();
    let (feasible, stable, unique) = (
        count(|c| c.feasible),
        count(|c| c.stable),
        count(|c| c.unique),
    );
    let map = Map {
        grid,
        x: (xs[0].to_degrees(), xs[grid - 1].to_degrees()),
        y: (ys[0].to_degrees(), ys[grid - 1].to_degrees()),
        examples: marks
            .into_iter()
            .filter(|m| m.0 >= xs[0].to_degrees())
            .collect(),
        cells,
    };
    let f = FigureFile::new(
        "statics_map",
        &format!(
            "Inverse statics over a {grid} × {grid} grid of targets for joints 1 and 2 (joint 3 at 180°) on Exp 1's limb: unreachable (no activations in [0, 1] balance gravity), held but not stably, held stably by several equilibria, or as the only stable equilibrium with the least-effort activations."
        ),
    );
    save(ctx.dir, &f.name, (1100, 640), &map)?;
    let mut h = html::para(
        "Which activations hold a target posture, stably: a convex program (Clarabel) over the 2n activations with the torque balance as equality constraints and the stiffness matrix kept positive definite (cutting planes). Each solution is checked on every backend: held from rest at the target for 3 s (largest drift), the equilibrium search at those activations, and ±5° perturbations of each joint.",
    );
    h.push_str(&html::table(
        &[
            "aim",
            "target (°)",
            "status",
            "aA/aB per joint, or why not",
            "λmin(K) (N·m/rad)",
            "max drift on any backend (°)",
            "verification",
        ],
        &rows,
    ));
    h.push_str(&html::figure(&f));
    h.push_str(&html::para(&format!(
        "Of {} targets: {feasible} can be held, {stable} stably, {unique} as the only stable equilibrium.",
        grid * grid
    )));
    Ok(Section {
        key: "statics",
        title: "Inverse statics: holding a posture, stably".into(),
        html: h,
        figures: vec![f],
        results: crate::results_value(&StaticsResults {
            scenario: "exp1",
            margin: settings.margin,
            examples: out,
            map: MapRecord {
                grid,
                fixed_deg: degs(&fixed),
                joint1_deg: degs(&xs),
                joint2_deg: degs(&ys),
                feasible,
                stable,
                unique,
                cells: map.cells,
            },
        }),
    })
}

/// The worked examples: a label, the target (°) and the aims.
fn examples() -> [(&'static str, [f64; 3], Vec<Aim>); 4] {
    [
        (
            "least effort",
            [150.0, 200.0, 160.0],
            vec![Aim::Effort { weight: 1.0 }],
        ),
        (
            "co-contraction 0.5",
            [150.0, 200.0, 160.0],
            vec![Aim::CoContraction {
                level: 0.5,
                weight: 1.0,
            }],
        ),
        (
            "least effort, stiffness ≥ 30 N·m/rad",
            [200.0, 160.0, 200.0],
            vec![Aim::Effort { weight: 1.0 }, Aim::MinStiffness { min: 30.0 }],
        ),
        (
            "least effort (out of reach)",
            [80.0, 180.0, 180.0],
            vec![Aim::Effort { weight: 1.0 }],
        ),
    ]
}

/// A worked example's row of the table: its aim, target, status, answer
/// (or why there is none), stiffness and verification.
fn example_row(
    label: &str,
    target_deg: &[f64; 3],
    s: &StaticsSolution,
    v: Option<&Verification>,
    reason: &str,
) -> Vec<String> {
    let solved = s.status == StaticsStatus::Solved;
    vec![
        esc(label),
        target_deg
            .iter()
            .map(|d| format!("{d:.0}"))
            .collect::<Vec<_>>()
            .join(", "),
        esc(s.status.as_str()),
        if solved {
            in_pairs(&s.activation)
                .iter()
                .map(|a| format!("{:.3}/{:.3}", a[0], a[1]))
                .collect::<Vec<_>>()
                .join(", ")
        } else {
            esc(reason)
        },
        if solved {
            format!("{:.1}", s.stiffness_min_eig)
        } else {
            "—".into()
        },
        v.map_or("—".into(), |v| {
            format!(
                "{:.1e}",
                v.max_dev
                    .iter()
                    .map(|d| d.1.to_degrees())
                    .fold(0.0, f64::max)
            )
        }),
        v.map_or("—".into(), |v| {
            format!(
                "{} stable{}, {}",
                v.stable_equilibria,
                if v.unique { " (unique)" } else { "" },
                if v.returns_from_perturbation {
                    "returns from ±5°"
                } else {
                    "does not return from ±5°"
                }
            )
        }),
    ]
}

/// A worked example's record in results.json.
fn example_record(
    label: &'static str,
    target_deg: &[f64; 3],
    s: &StaticsSolution,
    v: Option<&Verification>,
    reason: String,
) -> ExampleRecord {
    let solved = s.status == StaticsStatus::Solved;
    ExampleRecord {
        example: label,
        target_deg: *target_deg,
        status: s.status.as_str(),
        reason: (!reason.is_empty()).then_some(reason),
        activation: in_pairs(&s.activation),
        stiffness_min_eig: solved.then_some(s.stiffness_min_eig),
        cuts: s.cuts,
        verification: v.map(|v| VerificationRecord {
            max_dev_deg: v
                .max_dev
                .iter()
                .map(|(n, d)| BackendDeviation {
                    backend: n.to_string(),
                    max_dev_deg: d.to_degrees(),
                })
                .collect(),
            stable_equilibria: v.stable_equilibria,
            unique: v.unique,
            returns_from_perturbation: v.returns_from_perturbation,
        }),
    }
}
