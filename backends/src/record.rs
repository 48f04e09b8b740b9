//! Samples of a run and the statistics over all of them, shared by every
//! backend: each backend turns its state into an [`Observation`], the
//! [`Recorder`] stores every `store_every`-th one and keeps gap and energy
//! statistics over all.

use crate::{Cost, Diagnostics, LimbState, RunStatus, Trajectory};

/// What one sample shows of a state.
#[derive(Debug, Clone)]
pub(crate) struct Observation {
    pub theta: Vec<f64>,
    pub omega: Vec<f64>,
    pub tips: Vec<[f64; 2]>,
    /// `|g_j|` per joint; empty for exact joints.
    pub gaps: Vec<f64>,
    pub energy: f64,
}

impl Observation {
    pub(crate) fn new(n: usize, has_gaps: bool) -> Self {
        Self {
            theta: vec![0.0; n],
            omega: vec![0.0; n],
            tips: vec![[0.0; 2]; n],
            gaps: if has_gaps { vec![0.0; n] } else { Vec::new() },
            energy: 0.0,
        }
    }
}

/// Collects samples and the statistics over all of them.
pub(crate) struct Recorder {
    traj: Trajectory,
    store_every: usize,
    seen: usize,
    gaps_below: usize,
    gaps_total: usize,
}

impl Recorder {
    /// A recorder for `run` on a limb of `n` joints, its storage reserved
    /// for the samples the run keeps (so that recording does not move it).
    pub(crate) fn new(n: usize, has_gaps: bool, run: &crate::Run) -> Self {
        let store_every = run.store_every;
        // At most 10⁵ up front: a run that ends early (a joint limit, a
        // capture region) does not hold the storage of its whole duration.
        let kept =
            crate::stored_samples(run.duration, run.sample_interval, store_every).min(1e5) as usize;
        Self {
            traj: Trajectory {
                n,
                time: Vec::with_capacity(kept),
                theta: Vec::with_capacity(kept * n),
                omega: Vec::with_capacity(kept * n),
                tips: Vec::with_capacity(kept * n),
                gaps: Vec::with_capacity(if has_gaps { kept * n } else { 0 }),
                energy: Vec::with_capacity(kept),
                final_state: LimbState::at_rest(vec![0.0; n]),
                status: RunStatus::Finished,
                diagnostics: Diagnostics {
                    max_gap: has_gaps.then_some(0.0),
                    ..Diagnostics::default()
                },
                cost: Cost::default(),
                method: None,
            },
            store_every,
            seen: 0,
            gaps_below: 0,
            gaps_total: 0,
        }
    }

    /// Time of the last stored sample.
    pub(crate) fn last_time(&self) -> Option<f64> {
        self.traj.time.last().copied()
    }

    /// Counts `o` into the statistics and stores it if it is a kept sample
    /// or the `last`.
    pub(crate) fn record(&mut self, t: f64, o: &Observation, last: bool) {
        let d = &mut self.traj.diagnostics;
        if self.seen == 0 {
            d.initial_energy = o.energy;
        }
        d.max_energy_error = d.max_energy_error.max((o.energy - d.initial_energy).abs());
        if let Some(m) = d.max_gap.as_mut() {
            for &g in &o.gaps {
                *m = m.max(g);
                self.gaps_below += usize::from(g < 1e-3);
            }
            self.gaps_total += o.gaps.len();
        }
        d.samples += 1;
        if self.seen.is_multiple_of(self.store_every) || last {
            let tr = &mut self.traj;
            tr.time.push(t);
            tr.theta.extend_from_slice(&o.theta);
            tr.omega.extend_from_slice(&o.omega);
            tr.tips.extend_from_slice(&o.tips);
            tr.gaps.extend_from_slice(&o.gaps);
            tr.energy.push(o.energy);
        }
        self.seen += 1;
    }

    /// The trajectory, with the gap fraction filled in.
    pub(crate) fn finish(mut self) -> Trajectory {
        if self.traj.diagnostics.max_gap.is_some() && self.gaps_total > 0 {
            self.traj.diagnostics.gap_fraction_below_1mm =
                Some(self.gaps_below as f64 / self.gaps_total as f64);
        }
        self.traj
    }
}

/// Watches a fixed-step run's samples for rest
/// ([`FixedStepSettings::rest_tolerance`](crate::FixedStepSettings::rest_tolerance)):
/// the run is at rest once every coordinate it is shown (joint angles and
/// muscle states) has stayed within a band `tolerance` wide over at least
/// [`AT_REST_WINDOW`](crate::AT_REST_WINDOW) of samples. It keeps each
/// coordinate's band since an anchor sample, and moves the anchor to the
/// current sample when a band grows too wide: O(coordinates) per sample.
pub(crate) struct RestWatch {
    tolerance: f64,
    window: f64,
    /// Whether the current piece of the schedule can end at rest.
    armed: bool,
    anchor: Option<f64>,
    low: Vec<f64>,
    high: Vec<f64>,
}

impl RestWatch {
    /// The watch a run asks for, over `dim` coordinates; `None` if it asks
    /// for none.
    pub(crate) fn of(run: &crate::Run, dim: usize) -> Option<Self> {
        run.solver.fixed.rest_tolerance.map(|tolerance| Self {
            tolerance,
            window: crate::AT_REST_WINDOW.max(run.sample_interval),
            armed: false,
            anchor: None,
            low: vec![0.0; dim],
            high: vec![0.0; dim],
        })
    }

    /// A new piece of the schedule begins, `seg` of a run that ends at
    /// `end`: the samples so far are forgotten, and only the last piece,
    /// and only a constant one, can end at rest.
    pub(crate) fn begin_piece(&mut self, seg: &crate::schedule::Segment, end: f64) {
        self.armed = seg.t1 >= end && seg.slope.iter().all(|s| *s == 0.0);
        self.anchor = None;
    }

    /// Takes the sample `x` at `t`: is the run at rest there? Never in a
    /// piece that cannot end at rest.
    pub(crate) fn at_rest(&mut self, t: f64, x: &[f64]) -> bool {
        if !self.armed {
            return false;
        }
        let within = self.anchor.is_some()
            && x.iter()
                .zip(self.low.iter_mut().zip(self.high.iter_mut()))
                .all(|(&v, (lo, hi))| {
                    *lo = lo.min(v);
                    *hi = hi.max(v);
                    *hi - *lo <= self.tolerance
                });
        match self.anchor {
            Some(t0) if within => t - t0 >= self.window * (1.0 - 1e-9),
            _ => {
                self.anchor = Some(t);
                self.low.copy_from_slice(x);
                self.high.copy_from_slice(x);
                false
            }
        }
    }
}

/// The sample times a run held at rest from `t` still records (its state
/// again at each): from sample number `next` to the run's end, as the
/// fixed-step loops place them.
pub(crate) fn held_samples(run: &crate::Run, next: u64, t: f64) -> impl Iterator<Item = f64> {
    let end = run.duration;
    (next..)
        .map(move |k| (k as f64 * run.sample_interval).min(end))
        .scan(t, move |t, sample| {
            crate::tolerance::before_end(*t, end).then(|| {
                *t = sample;
                sample
            })
        })
}

#[cfg(test)]
mod tests {
    use super::RestWatch;

    fn watch(tolerance: f64) -> RestWatch {
        RestWatch {
            tolerance,
            window: 1.0,
            armed: true,
            anchor: None,
            low: vec![0.0; 2],
            high: vec![0.0; 2],
        }
    }

    #[test]
    fn a_state_within_the_band_for_the_window_is_at_rest() {
        let mut w = watch(1e-6);
        let at = |w: &mut RestWatch, k: usize, x: f64| w.at_rest(k as f64 * 0.1, &[1.0, x]);
        // Moving: never at rest.
        for k in 0..20 {
            assert!(!at(&mut w, k, k as f64 * 1e-5));
        }
        // Still (within the band) from sample 20: at rest 1 s later, not
        // before.
        for k in 20..30 {
            assert!(!at(&mut w, k, 2e-4 + (k % 2) as f64 * 5e-7), "{k}");
        }
        assert!(at(&mut w, 30, 2e-4));
        // A jump restarts the window.
        assert!(!at(&mut w, 31, 3e-4));
        w.anchor = None;
        assert!(!at(&mut w, 32, 3e-4));
    }

    #[test]
    fn a_slow_drift_is_not_at_rest() {
        // 1.5e-7 per sample: the band exceeds 1e-6 within the window.
        let mut w = watch(1e-6);
        for k in 0..200 {
            assert!(!w.at_rest(k as f64 * 0.1, &[k as f64 * 1.5e-7, 0.0]), "{k}");
        }
    }
}
