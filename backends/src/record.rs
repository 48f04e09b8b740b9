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
    pub(crate) fn new(n: usize, has_gaps: bool, store_every: usize) -> Self {
        Self {
            traj: Trajectory {
                n,
                time: Vec::new(),
                theta: Vec::new(),
                omega: Vec::new(),
                tips: Vec::new(),
                gaps: Vec::new(),
                energy: Vec::new(),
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
