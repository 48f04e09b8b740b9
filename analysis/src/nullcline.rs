//! The ω-nullcline of a one-joint model, `τ(θ, ω) = 0` at fixed
//! activations: where the joint's angular acceleration vanishes in the
//! phase plane (Figs 3 and 4, and the explorer's phase portrait). It is
//! traced as the zero contour of the torque sampled on a grid.

use crate::AnalysisError;
use trilimb_backends::LimbModel;

/// A line segment between two points of the plane.
pub type Segment = [(f64, f64); 2];

/// The ω-nullcline `τ(θ, ω) = 0` of joint 0 at activations `act =
/// [aA, aB]`, over `theta` (rad, clipped to just inside the joint's range)
/// × `omega` (rad/s), sampled on `grid = (nθ, nω)` points: segments in
/// `(θ rad, ω rad/s)`, in no particular order. Needs a one-joint model
/// whose muscles have no internal state (the torque at a phase-plane point
/// is then defined); `grid` needs at least 2 points per axis.
pub fn omega_nullcline(
    model: &LimbModel,
    act: [f64; 2],
    theta: (f64, f64),
    omega: (f64, f64),
    grid: (usize, usize),
) -> Result<Vec<Segment>, AnalysisError> {
    if model.n() != 1 {
        return Err(AnalysisError::NotApplicable {
            analysis: "the ω-nullcline",
            needs: "a one-joint model",
            found: format!("this one has {} joints", model.n()),
        });
    }
    let pair = model.pair(0).ok_or_else(|| AnalysisError::NotApplicable {
        analysis: "the ω-nullcline",
        needs: "a joint with an antagonist pair",
        found: "muscles that span the joint on other paths".into(),
    })?;
    if pair.flexor().state_dim() + pair.extensor().state_dim() > 0 {
        return Err(AnalysisError::NotApplicable {
            analysis: "the ω-nullcline",
            needs: "muscles without internal state",
            found: "a Hill tendon or activation dynamics has a state beside θ and ω".into(),
        });
    }
    if grid.0 < 2 || grid.1 < 2 || grid.0 > 4000 || grid.1 > 4000 {
        return Err(AnalysisError::out_of_range(
            "the ω-nullcline's grid",
            format!("{grid:?}"),
            "each axis in [2, 4000]",
        ));
    }
    let (lo, hi) = pair.joint_range();
    let eps = 1e-3 * (hi - lo);
    let ts = linspace(theta.0.max(lo + eps), theta.1.min(hi - eps), grid.0);
    let ws = linspace(omega.0, omega.1, grid.1);
    let f: Vec<Vec<f64>> = ws
        .iter()
        .map(|&w| {
            ts.iter()
                .map(|&t| pair.torque(t, w, act, [&[], &[]]))
                .collect()
        })
        .collect();
    Ok(zero_contour(&ts, &ws, &f))
}

/// Evenly spaced values from `lo` to `hi`, `n ≥ 2` of them.
fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
        .collect()
}

/// Zero contour of `f` sampled on the grid `xs × ys` (`f[j][i]` at
/// `(xs[i], ys[j])`), by marching squares with linear interpolation along
/// cell edges: line segments, in no particular order. A cell with a
/// non-finite corner contributes nothing.
pub fn zero_contour(xs: &[f64], ys: &[f64], f: &[Vec<f64>]) -> Vec<Segment> {
    let mut out = Vec::new();
    for j in 0..ys.len().saturating_sub(1) {
        for i in 0..xs.len().saturating_sub(1) {
            // Corners counter-clockwise from (i, j).
            let c = [
                (xs[i], ys[j], f[j][i]),
                (xs[i + 1], ys[j], f[j][i + 1]),
                (xs[i + 1], ys[j + 1], f[j + 1][i + 1]),
                (xs[i], ys[j + 1], f[j + 1][i]),
            ];
            if c.iter().any(|p| !p.2.is_finite()) {
                continue;
            }
            let mut crossings = Vec::with_capacity(4);
            for k in 0..4 {
                let (a, b) = (c[k], c[(k + 1) % 4]);
                if (a.2 < 0.0) != (b.2 < 0.0) {
                    let t = a.2 / (a.2 - b.2);
                    crossings.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
                }
            }
            match crossings.len() {
                2 => out.push([crossings[0], crossings[1]]),
                4 => {
                    // A saddle cell: pair by the centre's sign.
                    let centre = c.iter().map(|p| p.2).sum::<f64>() / 4.0;
                    if (centre < 0.0) == (c[0].2 < 0.0) {
                        out.push([crossings[0], crossings[3]]);
                        out.push([crossings[1], crossings[2]]);
                    } else {
                        out.push([crossings[0], crossings[1]]);
                        out.push([crossings[2], crossings[3]]);
                    }
                }
                _ => {}
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_zero_contour_of_a_plane_is_its_zero_line() {
        // f = x + 2y − 1: every segment end lies on x + 2y = 1.
        let xs = linspace(-1.0, 1.0, 21);
        let ys = linspace(-1.0, 1.0, 17);
        let f: Vec<Vec<f64>> = ys
            .iter()
            .map(|&y| xs.iter().map(|&x| x + 2.0 * y - 1.0).collect())
            .collect();
        let segs = zero_contour(&xs, &ys, &f);
        assert!(segs.len() > 10);
        for s in &segs {
            for &(x, y) in s {
                assert!((x + 2.0 * y - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn the_zero_contour_of_a_circle_stays_near_it() {
        let xs = linspace(-2.0, 2.0, 81);
        let f: Vec<Vec<f64>> = xs
            .iter()
            .map(|&y| xs.iter().map(|&x| x * x + y * y - 1.0).collect())
            .collect();
        let segs = zero_contour(&xs, &xs, &f);
        for s in &segs {
            for &(x, y) in s {
                assert!(((x * x + y * y).sqrt() - 1.0).abs() < 2e-3);
            }
        }
        // A closed curve: every end point is shared by two segments.
        assert!(segs.len() > 50);
    }

    #[test]
    fn the_nullcline_of_fig3_at_rest_crosses_the_equilibrium() {
        // Identical muscles, no gravity: τ(π, 0) = 0, so the nullcline
        // passes through (π, 0), and every point on it has τ ≈ 0.
        let sc = trilimb_backends::scenario::Scenario::builtin("fig3").unwrap();
        let pair = sc.model().pair(0).unwrap();
        let act = [0.25, 0.25];
        let segs = omega_nullcline(sc.model(), act, (2.0, 4.3), (-0.5, 0.5), (121, 81)).unwrap();
        assert!(!segs.is_empty());
        let near = segs
            .iter()
            .flatten()
            .map(|&(t, w)| (t - std::f64::consts::PI).hypot(w))
            .fold(f64::INFINITY, f64::min);
        assert!(near < 0.02, "{near}");
        let scale = (0..50)
            .map(|k| {
                pair.torque(2.0 + 0.046 * k as f64, 0.5, act, [&[], &[]])
                    .abs()
            })
            .fold(0.0, f64::max);
        for &(t, w) in segs.iter().flatten() {
            assert!(pair.torque(t, w, act, [&[], &[]]).abs() < 1e-2 * scale);
        }
    }

    #[test]
    fn the_nullcline_refuses_a_limb_and_a_bad_grid() {
        let sc = trilimb_backends::scenario::Scenario::builtin("exp1").unwrap();
        assert!(
            omega_nullcline(sc.model(), [0.1, 0.1], (0.0, 6.0), (-1.0, 1.0), (10, 10)).is_err()
        );
        let sc = trilimb_backends::scenario::Scenario::builtin("fig3").unwrap();
        assert!(omega_nullcline(sc.model(), [0.1, 0.1], (0.0, 6.0), (-1.0, 1.0), (1, 10)).is_err());
    }
}
