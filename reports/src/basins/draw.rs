//! The basins' figure: the slices as colour maps side by side, the
//! equilibria projected onto them, one key.

use crate::plot::{self, DrawResult, colour, drawable, okabe_ito};
use plotters::coord::Shift;
use plotters::prelude::*;
use trilimb_analysis::basins::BasinSlice;

/// Basin maps side by side (one per fixed joint-3 angle), with the
/// equilibria projected onto them and one key.
pub(crate) struct BasinMaps {
    pub(crate) panels: Vec<BasinPanel>,
    /// Outcome names, in [`Outcome::index`] order.
    pub(crate) names: Vec<String>,
    /// Stable equilibria `(x°, y°)`, labelled.
    pub(crate) attractors: Vec<(f64, f64, String)>,
    /// Unstable equilibria `(x°, y°)`.
    pub(crate) saddles: Vec<(f64, f64)>,
}

pub(crate) struct BasinPanel {
    pub(crate) title: String,
    pub(crate) slice: BasinSlice,
}

drawable!(BasinMaps => draw_basin_maps);

/// Basin colours (Okabe–Ito, colour-blind safe; neighbouring basins of Exp 2
/// get distinct hues).
const BASIN_COLOURS: [RGBColor; 6] = [
    okabe_ito::BLUE,
    okabe_ito::ORANGE,
    okabe_ito::GREEN,
    okabe_ito::PURPLE,
    okabe_ito::VERMILLION,
    okabe_ito::YELLOW,
];

/// Marker colour of attractor `i`.
fn attractor_colour(i: usize) -> RGBColor {
    if i < BASIN_COLOURS.len() {
        BASIN_COLOURS[i]
    } else {
        colour(i)
    }
}

/// Cell colour of outcome `i` of `k` attractors.
fn outcome_colour(i: usize, k: usize) -> RGBColor {
    match i {
        i if i < k => {
            let RGBColor(r, g, b) = attractor_colour(i);
            // Lightened so that the markers stand out.
            let l = |c: u8| (c as f64 + 0.4 * (255.0 - c as f64)).round() as u8;
            RGBColor(l(r), l(g), l(b))
        }
        i if i == k => RGBColor(200, 200, 200),
        i if i == k + 1 => RGBColor(60, 60, 60),
        _ => RGBColor(220, 30, 30),
    }
}

fn draw_basin_maps<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, m: &BasinMaps) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let k = m.attractors.len();
    let width = root.dim_in_pixel().0;
    let (maps, key) = root.split_horizontally(width - 190);
    let areas = maps.split_evenly((1, m.panels.len()));
    for (area, p) in areas.iter().zip(&m.panels) {
        let s = &p.slice;
        let g = s.spec.grid;
        let deg = |v: &[f64]| -> Vec<f64> { v.iter().map(|t| t.to_degrees()).collect() };
        let (x, y) = (deg(&s.x), deg(&s.y));
        let half = |v: &[f64]| {
            if v.len() > 1 {
                0.5 * (v[1] - v[0])
            } else {
                1.0
            }
        };
        let (hx, hy) = (half(&x), half(&y));
        let mut c = plot::chart(
            area,
            &p.title,
            x[0] - hx..x[g - 1] + hx,
            y[0] - hy..y[g - 1] + hy,
            ("joint 1 at release (°)", "joint 2 at release (°)"),
        )?;
        // One rectangle per run of equal cells in a row (a 1.7 MB SVG of
        // single cells shrinks ~20×, and shows no seams between them).
        let mut runs = Vec::new();
        for (row, cells) in s.outcomes.chunks(g).enumerate() {
            let mut start = 0;
            for col in 1..=g {
                if col == g || cells[col] != cells[start] {
                    runs.push((row, start, col - 1, cells[start].index(k)));
                    start = col;
                }
            }
        }
        c.draw_series(runs.iter().map(|&(row, first, last, i)| {
            Rectangle::new(
                [(x[first] - hx, y[row] - hy), (x[last] + hx, y[row] + hy)],
                outcome_colour(i, k).filled(),
            )
        }))?;
        c.draw_series(
            m.saddles
                .iter()
                .map(|&(a, b)| Cross::new((a, b), 6, BLACK.stroke_width(2))),
        )?;
        let span = (x[g - 1] - x[0]).max(1.0);
        for (i, (a, b, label)) in m.attractors.iter().enumerate() {
            c.draw_series([Circle::new((*a, *b), 8, attractor_colour(i).filled())])?;
            c.draw_series([Circle::new((*a, *b), 8, BLACK.stroke_width(2))])?;
            // Of near-coincident projections, the upper one is labelled
            // above, the others below.
            let near = |o: &&(f64, f64, String)| {
                (o.0 - a).abs() < 0.04 * span && (o.1 - b).abs() < 0.04 * span
            };
            let upper = m.attractors.iter().filter(near).all(|o| o.1 <= *b);
            let dy = if upper { 0.035 } else { -0.015 } * span;
            c.draw_series([Text::new(
                label.clone(),
                (*a + 0.02 * span, *b + dy),
                plot::font(17),
            )])?;
        }
    }
    // The key: every outcome that occurs, then the markers.
    let present: Vec<usize> = (0..m.names.len())
        .filter(|&i| {
            i < k
                || m.panels
                    .iter()
                    .any(|p| p.slice.outcomes.iter().any(|o| o.index(k) == i))
        })
        .collect();
    let rows = key.split_evenly((present.len() + 4, 1));
    for (row, &i) in present.iter().enumerate() {
        let a = &rows[row + 1];
        a.draw(&Rectangle::new(
            [(8, 6), (32, 26)],
            outcome_colour(i, k).filled(),
        ))?;
        a.draw(&Text::new(m.names[i].clone(), (40, 6), plot::font(18)))?;
    }
    let a = &rows[present.len() + 1];
    a.draw(&Circle::new((20, 16), 7, BLACK.stroke_width(2)))?;
    a.draw(&Text::new("stable (projected)", (36, 6), plot::font(16)))?;
    let a = &rows[present.len() + 2];
    a.draw(&Cross::new((20, 16), 6, BLACK.stroke_width(2)))?;
    a.draw(&Text::new("unstable (projected)", (36, 6), plot::font(16)))?;
    Ok(())
}
