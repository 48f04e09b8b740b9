//! Figure plumbing shared by every section: each figure is drawn once by a
//! function generic over the plotters backend and written as SVG and PNG;
//! common chart styling; the zero contour of a sampled field (nullclines).

use crate::ReportError;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;
use std::sync::Once;

/// A line segment between two points.
pub(crate) use trilimb_analysis::nullcline::Segment;

/// A labelled polyline.
pub(crate) type Series = (String, Vec<(f64, f64)>);

/// What a figure's drawing function returns.
pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// A plain 2-D chart with `f64` axes.
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Something that can be drawn as a figure on any plotters backend.
pub(crate) trait Draw {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Implements [`Draw`] for `$t` with the generic function `$f(root, &$t)`.
macro_rules! drawable {
    ($($t:ty => $f:ident),* $(,)?) => {$(
        impl $crate::plot::Draw for $t {
            fn draw<DB: plotters::prelude::DrawingBackend>(
                &self,
                root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
            ) -> $crate::plot::DrawResult
            where
                DB::ErrorType: 'static,
            {
                $f(root, self)
            }
        }
    )*};
}
pub(crate) use drawable;

/// The font every figure uses, shipped in the repository so that PNG text
/// needs no system font library (Bitstream Vera licence, `assets/`).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
pub(crate) const FAMILY: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font: a failure here is a build bug.
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| ())
            .expect("the shipped font parses");
    });
}

/// A figure written to `dir` as `<name>.svg` and `<name>.png`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FigureFile {
    /// File stem.
    pub name: String,
    /// One-sentence caption.
    pub caption: String,
}

impl FigureFile {
    /// A figure's file stem and caption.
    pub(crate) fn new(name: &str, caption: &str) -> Self {
        Self {
            name: name.to_string(),
            caption: caption.to_string(),
        }
    }
}

/// Draws `data` into `dir/<name>.svg` and `dir/<name>.png`.
pub(crate) fn save(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    data: &impl Draw,
) -> Result<(), ReportError> {
    register_font();
    let fail = |e: Box<dyn std::error::Error + Send + Sync>| ReportError::Plot {
        figure: name.to_string(),
        message: e.to_string(),
    };
    let svg = dir.join(format!("{name}.svg"));
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.into()))?;
        data.draw(&root).map_err(fail)?;
        root.present().map_err(|e| fail(e.into()))?;
    }
    let png = dir.join(format!("{name}.png"));
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.into()))?;
        data.draw(&root).map_err(fail)?;
        root.present().map_err(|e| fail(e.into()))?;
    }
    Ok(())
}

/// Title, label and tick fonts.
pub(crate) fn font(size: u32) -> TextStyle<'static> {
    (FAMILY, size).into_font().into()
}

/// How an axis labels its ticks.
#[derive(Clone, Copy)]
pub(crate) enum Axis {
    /// The values themselves ([`tick`]).
    Linear,
    /// The values are `log10` of the quantity, labelled `1e-k` ([`power_of_ten`]).
    Log10,
    /// The values are `log10` of the quantity, labelled with the quantity ([`tick`]).
    Log10Plain,
}

impl Axis {
    fn label(self, v: f64) -> String {
        match self {
            Axis::Linear => tick(v),
            Axis::Log10 => power_of_ten(v),
            Axis::Log10Plain => tick(10f64.powf(v)),
        }
    }
}

/// A titled chart over `x × y` with labelled axes and a light mesh, ticks
/// labelled per [`Axis`].
pub(crate) fn chart_with<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
    (x, y): (Range<f64>, Range<f64>),
    labels: (&str, &str),
    axes: (Axis, Axis),
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut c = ChartBuilder::on(area)
        .caption(title, font(22))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(74)
        .build_cartesian_2d(x, y)?;
    c.configure_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .label_style(font(16))
        .axis_desc_style(font(17))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .x_labels(7)
        .y_labels(if matches!(axes.1, Axis::Linear) { 6 } else { 8 })
        .x_label_formatter(&|v| axes.0.label(*v))
        .y_label_formatter(&|v| axes.1.label(*v))
        .draw()?;
    Ok(c)
}

/// A linear chart ([`chart_with`]).
pub(crate) fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
    x: Range<f64>,
    y: Range<f64>,
    labels: (&str, &str),
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    chart_with(area, title, (x, y), labels, (Axis::Linear, Axis::Linear))
}

/// A tick label: at most 4 significant digits, no trailing zeros, no `-0`.
pub(crate) fn tick(v: f64) -> String {
    if v.abs() < 1e-9 {
        return "0".into();
    }
    let decimals = (3 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The label of `log10` value `v`: `1e-3` at integers, `2.5e-3` between.
pub(crate) fn power_of_ten(v: f64) -> String {
    let r = v.round();
    if (v - r).abs() < 1e-6 {
        format!("1e{r:.0}")
    } else {
        format!("{:.1e}", 10f64.powf(v))
    }
}

/// Line charts side by side (more than three: rows of two).
pub(crate) struct LinePanels(pub Vec<LinePanel>);

/// One line chart: labelled series, dashed reference levels.
pub(crate) struct LinePanel {
    pub title: String,
    pub labels: (&'static str, &'static str),
    pub series: Vec<Series>,
    /// Dashed reference lines (label, y), in the series' colours when
    /// `levels_match_series`, else black.
    pub levels: Vec<(String, f64)>,
    pub levels_match_series: bool,
    /// Dot every point.
    pub markers: bool,
    pub axes: (Axis, Axis),
    /// Where the legend goes (clear of the curves).
    pub legend_at: SeriesLabelPosition,
}

drawable!(LinePanels => draw_line_panels);

fn draw_line_panels<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, p: &LinePanels) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let n = p.0.len();
    let cols = if n <= 3 { n } else { 2 };
    let areas = root.split_evenly((n.div_ceil(cols), cols));
    for (a, q) in areas.iter().zip(&p.0) {
        let xr = range_of(q.series.iter().flat_map(|s| s.1.iter().map(|p| p.0)));
        let yr = range_of(
            q.series
                .iter()
                .flat_map(|s| s.1.iter().map(|p| p.1))
                .chain(q.levels.iter().map(|l| l.1)),
        );
        // A log axis spans whole decades.
        let yr = match q.axes.1 {
            Axis::Linear => yr,
            _ => yr.start.floor()..yr.end.ceil(),
        };
        let mut c = chart_with(a, &q.title, (xr.clone(), yr), q.labels, q.axes)?;
        for (i, (label, pts)) in q.series.iter().enumerate() {
            let col = colour(i);
            c.draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(2)))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
            if q.markers {
                c.draw_series(pts.iter().map(|&p| Circle::new(p, 3, col.filled())))?;
            }
        }
        for (k, (label, y)) in q.levels.iter().enumerate() {
            let col = if q.levels_match_series {
                colour(k)
            } else {
                BLACK
            };
            c.draw_series(DashedLineSeries::new(
                [(xr.start, *y), (xr.end, *y)],
                6,
                5,
                col.mix(0.8).stroke_width(1),
            ))?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(1)));
        }
        legend(&mut c, q.legend_at.clone())?;
    }
    Ok(())
}

/// A legend box in the upper right.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a>(
    c: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    c.configure_series_labels()
        .position(position)
        .label_font(font(15))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .draw()
}

/// The Okabe–Ito colours (colour-blind safe), named once; the line palette
/// and the basin palette order them differently.
pub(crate) mod okabe_ito {
    use plotters::style::RGBColor;
    pub const BLUE: RGBColor = RGBColor(0, 114, 178);
    pub const VERMILLION: RGBColor = RGBColor(213, 94, 0);
    pub const GREEN: RGBColor = RGBColor(0, 158, 115);
    pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
    pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
    pub const SKY: RGBColor = RGBColor(86, 180, 233);
    pub const YELLOW: RGBColor = RGBColor(240, 228, 66);
}

/// Distinguishable line colours (Okabe–Ito, then grey and black).
pub(crate) const PALETTE: [RGBColor; 8] = [
    okabe_ito::BLUE,
    okabe_ito::VERMILLION,
    okabe_ito::GREEN,
    okabe_ito::PURPLE,
    okabe_ito::ORANGE,
    okabe_ito::SKY,
    RGBColor(120, 120, 120),
    RGBColor(0, 0, 0),
];

/// Colour `i` of [`PALETTE`], cycling.
pub(crate) fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// A colour ramp from light blue (`u = 0`) to dark red (`u = 1`).
pub(crate) fn ramp(u: f64) -> RGBColor {
    let u = u.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * u).round() as u8;
    RGBColor(lerp(70.0, 190.0), lerp(150.0, 30.0), lerp(220.0, 45.0))
}

/// `log10` of `v`, floored at `floor` (zeros and round-off on log axes).
pub(crate) fn log10_floor(v: f64, floor: f64) -> f64 {
    v.max(floor).log10()
}

/// A range padded by 5 % on each side (a unit range around a constant).
pub(crate) fn padded(lo: f64, hi: f64) -> Range<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return 0.0..1.0;
    }
    let span = hi - lo;
    if span <= 0.0 {
        return lo - 0.5..hi + 0.5;
    }
    lo - 0.05 * span..hi + 0.05 * span
}

/// The range of finite `values`, padded.
pub(crate) fn range_of(values: impl IntoIterator<Item = f64>) -> Range<f64> {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    padded(lo, hi)
}

/// The upper envelope of a time series: the largest `y` in each of `bins`
/// equal spans of `x` (at the span's largest-`y` point), so that a long
/// oscillating record reads as its amplitude. Shorter series pass through.
pub(crate) fn envelope(points: &[(f64, f64)], bins: usize) -> Vec<(f64, f64)> {
    if points.len() <= 2 * bins || bins == 0 {
        return points.to_vec();
    }
    let (x0, x1) = (points[0].0, points[points.len() - 1].0);
    let width = (x1 - x0) / bins as f64;
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(bins + 1);
    let mut current: Option<(usize, (f64, f64))> = None;
    for &p in points {
        let b = (((p.0 - x0) / width) as usize).min(bins - 1);
        match current {
            Some((cb, best)) if cb == b => {
                if p.1 > best.1 {
                    current = Some((b, p));
                }
            }
            Some((_, best)) => {
                out.push(best);
                current = Some((b, p));
            }
            None => current = Some((b, p)),
        }
    }
    out.extend(current.map(|c| c.1));
    out
}

/// Evenly spaced values from `lo` to `hi`, `n ≥ 2` of them.
pub(crate) fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_envelope_keeps_each_bins_peak() {
        let pts: Vec<(f64, f64)> = (0..1000).map(|i| (i as f64, (i % 10) as f64)).collect();
        let e = envelope(&pts, 50);
        assert_eq!(e.len(), 50);
        assert!(e.iter().all(|p| p.1 == 9.0));
        assert_eq!(envelope(&pts[..20], 50).len(), 20);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(-0.0), "0");
        assert_eq!(tick(50.0), "50");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(-2.0), "-2");
        assert_eq!(tick(1e-7), "0");
        assert_eq!(power_of_ten(-3.0), "1e-3");
        assert_eq!(power_of_ten(0.5), "3.2e0");
    }
}
