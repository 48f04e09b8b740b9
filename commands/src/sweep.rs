//! `trilimb sweep` and `trilimb merge`: a large sweep split into
//! deterministic shards for a cluster's job array, and the shards combined.
//!
//! A sweep's jobs are every (parameter point, condition, initial posture) of
//! a scenario, numbered in that order (the last `--param` varies fastest).
//! Shard `K/N` runs the jobs whose number is `K − 1` modulo `N`
//! (round-robin, so that slow and fast conditions spread over the shards).
//! A shard file holds its records in job order and nothing that varies from
//! run to run (no wall times), so merging all `N` shards gives the same
//! bytes as the unsharded sweep. The CLI writes them through a temporary
//! file and a rename: a killed job leaves no partial file under its final
//! name.

use crate::shard::{Shard, ShardFile, checksum, hash_of, read_one_run};
use crate::{CommandError, Progress, Result, degrees};
use serde::{Deserialize, Serialize};
use std::path::Path;
use trilimb_analysis::distinct_postures;
use trilimb_backends::Run;
use trilimb_backends::scenario::Scenario;

/// The file format's name and version.
pub const FORMAT: &str = "trilimb-sweep-2";

/// One swept parameter: a scenario field over evenly spaced values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Param {
    /// Dotted path into the scenario file (`muscles.A.x0`, `model.mass[1]`).
    pub field: String,
    /// Its values, in order.
    pub values: Vec<f64>,
}

/// One job's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepRecord {
    /// Job number in the whole sweep.
    pub index: usize,
    /// The parameter values, one per `--param`.
    pub params: Vec<f64>,
    /// The condition's name.
    pub condition: String,
    /// Index of the initial posture.
    pub posture: usize,
    /// Initial joint angles (°).
    pub initial_deg: Vec<f64>,
    /// Final joint angles; `null` if the run could not start.
    pub final_deg: Option<Vec<f64>>,
    /// `finished`, `joint_limit`, …, or `error`.
    pub status: String,
    /// Simulated time reached (s).
    pub t_end_s: f64,
    /// Steps or right-hand sides.
    pub rhs_evals: u64,
}

/// Distinct final postures at one parameter point under one condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSummary {
    /// The parameter point.
    pub params: Vec<f64>,
    /// The condition's name.
    pub condition: String,
    /// Runs at this point and condition.
    pub runs: usize,
    /// Of them, those that finished.
    pub finished: usize,
    /// Distinct final postures of the finished runs (every joint within 1°),
    /// with their run counts.
    pub postures: Vec<(Vec<f64>, usize)>,
}

/// A sweep file: one shard, or the whole sweep (`shard: null`, with the
/// summary).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// [`FORMAT`].
    pub format: String,
    /// The scenario's name.
    pub scenario: String,
    /// FNV-1a 64-bit hash of the scenario file's text, in hex: shards of
    /// different scenario files do not merge.
    pub scenario_hash: String,
    /// The scenario's `initial.random.seed` (random initial postures), if any.
    pub seed: Option<f64>,
    /// The backend's name.
    pub backend: String,
    /// The integration method of every run (adaptive backends; `null` on
    /// fixed-step ones).
    pub method: Option<String>,
    /// The swept parameters.
    pub params: Vec<Param>,
    /// Jobs in the whole sweep.
    pub jobs_total: usize,
    /// FNV-1a 64 of the fields above: what was swept (see [`crate::shard`]).
    pub definition_hash: String,
    /// The shard this file holds; `None`: all of the sweep.
    pub shard: Option<Shard>,
    /// This file's jobs, in job order.
    pub records: Vec<SweepRecord>,
    /// Only in a complete sweep.
    pub summary: Option<Vec<SweepSummary>>,
    /// FNV-1a 64 of the definition hash, the shard, the records and the
    /// summary: `merge` refuses a file whose records were edited.
    pub checksum: String,
}

impl SweepFile {
    fn definition_hash(&self) -> String {
        hash_of(&(
            &self.format,
            &self.scenario,
            &self.scenario_hash,
            self.seed,
            &self.backend,
            &self.method,
            &self.params,
            self.jobs_total,
        ))
    }

    fn checksum(&self) -> String {
        checksum(
            &self.definition_hash,
            self.shard,
            &(&self.records, &self.summary),
        )
    }

    /// Sets the two hashes from the contents.
    fn sealed(mut self) -> Self {
        self.definition_hash = self.definition_hash();
        self.checksum = self.checksum();
        self
    }
}

impl ShardFile for SweepFile {
    const KIND: &'static str = "sweep";
    const RUNS: &'static str = "sweeps";
    const DEFINED_BY: &'static str = "scenario, seed, backend, method, parameters or shard count";

    fn stored_hashes(&self) -> (&str, &str) {
        (&self.definition_hash, &self.checksum)
    }

    fn computed_hashes(&self) -> (String, String) {
        (self.definition_hash(), self.checksum())
    }

    fn shard(&self) -> Option<Shard> {
        self.shard
    }
}

/// The most jobs (parameter points × conditions × initial postures) one
/// sweep may have, sharded or not.
pub const MAX_JOBS: usize = 1_000_000;

/// ` at FIELD = V, …` for a grid point (empty with no parameters).
fn point_label(params: &[Param], point: &[f64]) -> String {
    params
        .iter()
        .zip(point)
        .enumerate()
        .map(|(k, (p, v))| format!("{} {} = {v}", if k == 0 { " at" } else { "," }, p.field))
        .collect()
}

/// Parses `FIELD=LO:HI:COUNT` (or `FIELD=VALUE`), as `--param` takes it.
pub fn parse_param(spec: &str) -> Result<Param> {
    let err = |why: &str| {
        CommandError::input(format!(
            "--param `{spec}`: {why} (expected FIELD=LO:HI:COUNT, e.g. muscles.A.x0=2.0:3.0:11)"
        ))
    };
    let (field, range) = spec.split_once('=').ok_or_else(|| err("no `=`"))?;
    let parts: Vec<&str> = range.split(':').collect();
    let num = |s: &str| -> Result<f64> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| err(&format!("`{s}` is not a number")))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(err("values must be finite"))
        }
    };
    let values = match parts.as_slice() {
        [v] => vec![num(v)?],
        [lo, hi, count] => {
            let (lo, hi) = (num(lo)?, num(hi)?);
            let n: usize = count
                .trim()
                .parse()
                .map_err(|_| err("COUNT must be a whole number"))?;
            if !(1..=100_000).contains(&n) {
                return Err(err("COUNT must be in [1, 100000]"));
            }
            if n == 1 {
                vec![lo]
            } else {
                (0..n)
                    .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
                    .collect()
            }
        }
        _ => return Err(err("give one value or LO:HI:COUNT")),
    };
    Ok(Param {
        field: field.trim().to_string(),
        values,
    })
}

/// Every point of the parameter grid, the last parameter fastest.
fn grid(params: &[Param]) -> Vec<Vec<f64>> {
    params.iter().fold(vec![Vec::new()], |acc, p| {
        acc.iter()
            .flat_map(|prefix| {
                p.values.iter().map(move |&v| {
                    let mut x = prefix.clone();
                    x.push(v);
                    x
                })
            })
            .collect()
    })
}

fn summarise(records: &[SweepRecord]) -> Vec<SweepSummary> {
    let mut keys: Vec<(Vec<f64>, String)> = Vec::new();
    for r in records {
        if !keys
            .iter()
            .any(|(p, c)| p == &r.params && c == &r.condition)
        {
            keys.push((r.params.clone(), r.condition.clone()));
        }
    }
    keys.into_iter()
        .map(|(params, condition)| {
            let mine: Vec<&SweepRecord> = records
                .iter()
                .filter(|r| r.params == params && r.condition == condition)
                .collect();
            let finals: Vec<Vec<f64>> = mine
                .iter()
                .filter(|r| r.status == "finished")
                .filter_map(|r| r.final_deg.as_ref())
                .map(|d| d.iter().map(|x| x.to_radians()).collect())
                .collect();
            let groups = distinct_postures(&finals, 1f64.to_radians());
            SweepSummary {
                runs: mine.len(),
                finished: finals.len(),
                postures: groups
                    .iter()
                    .map(|g| (degrees(&g.representative), g.members.len()))
                    .collect(),
                params,
                condition,
            }
        })
        .collect()
}

/// `sweep`'s options ([`crate::options`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, clap::Args)]
#[serde(default, deny_unknown_fields)]
pub struct SweepOptions {
    /// Backend name.
    #[arg(long, default_value_t = SweepOptions::default().backend)]
    pub backend: String,
    /// A parameter grid axis, FIELD=LO:HI:COUNT or FIELD=VALUE (repeatable;
    /// the last varies fastest), e.g. muscles.A.x0=2.0:3.0:11; COUNT in
    /// [1, 100000], and at most 1e6 jobs (points × conditions × postures)
    /// in all.
    #[arg(long = "param", value_name = "PARAM", allow_hyphen_values = true)]
    pub params: Vec<String>,
    /// Run only shard K of N (1-based): jobs K−1, K−1+N, K−1+2N, …
    #[arg(long)]
    pub shard: Option<String>,
    /// Integration method of the adaptive backends, overriding the
    /// scenario's (as for `simulate`).
    #[arg(long)]
    pub method: Option<trilimb_backends::Method>,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            backend: trilimb_backends::REFERENCE.into(),
            params: Vec::new(),
            shard: None,
            method: None,
        }
    }
}

impl crate::options::Options for SweepOptions {
    const COMMAND: &'static str = "sweep";
}

impl SweepOptions {
    /// The sweep these options ask for, checked and laid out on `sc`: the
    /// method applied, every `--param` and the shard parsed.
    pub fn plan(&self, sc: &Scenario) -> Result<(Scenario, Vec<Param>, Option<Shard>)> {
        let mut sc = sc.clone();
        if let Some(m) = self.method {
            sc = sc.with_method(m);
        }
        let params = self
            .params
            .iter()
            .map(|p| parse_param(p))
            .collect::<Result<Vec<_>>>()?;
        let shard = self
            .shard
            .as_deref()
            .map(crate::shard::parse_shard)
            .transpose()?;
        Ok((sc, params, shard))
    }

    /// Runs the sweep on `sc`: [`run`] with these options.
    pub fn run(&self, sc: &Scenario, progress: Progress) -> Result<SweepFile> {
        let (sc, params, shard) = self.plan(sc)?;
        run(&sc, &self.backend, params, shard, progress)
    }
}

/// `trilimb sweep`: the jobs of `params`' grid (every point × condition ×
/// initial posture of `sc`) on `backend`, or those of `shard`, as the file
/// the CLI writes. `progress` is called once per finished job.
pub fn run(
    sc: &Scenario,
    backend: &str,
    params: Vec<Param>,
    shard: Option<Shard>,
    progress: Progress,
) -> Result<SweepFile> {
    plan(sc, backend, params, shard)?.run(progress)
}

/// One sweep's job.
struct Job {
    index: usize,
    point: usize,
    condition: String,
    posture: usize,
}

/// A sweep checked and laid out, nothing run yet ([`plan`]).
pub struct Plan<'s> {
    sc: &'s Scenario,
    b: Box<dyn trilimb_backends::Backend>,
    params: Vec<Param>,
    shard: Option<Shard>,
    points: Vec<Vec<f64>>,
    scenarios: Vec<Scenario>,
    jobs: Vec<Job>,
}

/// The sweep [`run`] runs, with every grid point's scenario built and every
/// run checked on the backend: an error here names the parameter or the
/// run at fault before anything starts.
pub fn plan<'s>(
    sc: &'s Scenario,
    backend: &str,
    params: Vec<Param>,
    shard: Option<Shard>,
) -> Result<Plan<'s>> {
    let b = crate::backend_option(backend, &[])?;
    // The job count before anything is built for it.
    let per_point = sc.conditions().len() * sc.initial_states().len();
    let job_count = params
        .iter()
        .fold(per_point as f64, |n, p| n * p.values.len() as f64);
    if job_count > MAX_JOBS as f64 {
        return Err(CommandError::input(format!(
            "--param: {} grid points × {per_point} runs each is {job_count:.3e} jobs, beyond the limit of {MAX_JOBS} jobs per sweep (fewer points, or split the grid into sweeps)",
            params
                .iter()
                .map(|p| p.values.len().to_string())
                .collect::<Vec<_>>()
                .join(" × ")
        )));
    }
    // Each field alone first, so that an error names the one at fault.
    for p in &params {
        for &v in &p.values {
            sc.with_overrides(&[(p.field.as_str(), v)])
                .map_err(|e| CommandError::input(format!("--param {} = {v}: {e}", p.field)))?;
        }
    }
    // The scenario at every grid point, validated before anything runs.
    let points = grid(&params);
    let scenarios = points
        .iter()
        .map(|p| {
            let overrides: Vec<(&str, f64)> = params
                .iter()
                .zip(p)
                .map(|(q, &v)| (q.field.as_str(), v))
                .collect();
            if overrides.is_empty() {
                Ok(sc.clone())
            } else {
                sc.with_overrides(&overrides)
                    .map_err(|e| CommandError::input(format!("--param: {e}")))
            }
        })
        .collect::<Result<Vec<_>>>()?;
    // Every run checked before any starts.
    for (s, p) in scenarios.iter().zip(&points) {
        for c in s.conditions() {
            for run in s.runs(&c.name)? {
                b.check(s.model(), &run).map_err(|e| {
                    CommandError::input(format!("{}{}: {e}", b.name(), point_label(&params, p)))
                })?;
            }
        }
    }
    let mut jobs = Vec::new();
    for (point, s) in scenarios.iter().enumerate() {
        for c in s.conditions() {
            for posture in 0..s.initial_states().len() {
                jobs.push(Job {
                    index: jobs.len(),
                    point,
                    condition: c.name.clone(),
                    posture,
                });
            }
        }
    }
    Ok(Plan {
        sc,
        b,
        params,
        shard,
        points,
        scenarios,
        jobs,
    })
}

impl Plan<'_> {
    /// This shard's jobs (all of them, unsharded).
    pub fn len(&self) -> usize {
        self.mine().count()
    }

    /// Whether this shard has no job.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn mine(&self) -> impl Iterator<Item = &Job> {
        self.jobs
            .iter()
            .filter(|j| self.shard.is_none_or(|s| s.holds(j.index)))
    }

    /// Runs this shard's jobs, in parallel; `progress` is called once per
    /// finished job.
    pub fn run(self, progress: Progress) -> Result<SweepFile> {
        let Plan {
            sc,
            b,
            params,
            shard,
            points,
            scenarios,
            jobs,
        } = &self;
        let (sc, shard) = (*sc, *shard);
        let jobs_total = jobs.len();
        let mine: Vec<&Job> = self.mine().collect();
        // Each job's run, then all of them in batches (SIMD lanes where
        // the engine has them), consecutive jobs of one point together.
        let runs = mine
            .iter()
            .map(|j| {
                Ok(scenarios[j.point]
                    .runs(&j.condition)?
                    .swap_remove(j.posture))
            })
            .collect::<Result<Vec<Run>, trilimb_backends::BackendError>>()?;
        let batch: Vec<_> = mine
            .iter()
            .zip(&runs)
            .map(|(j, r)| (b.as_ref(), scenarios[j.point].model(), r))
            .collect();
        let records: Vec<SweepRecord> = trilimb_backends::simulate_all(&batch, progress)
            .into_iter()
            .zip(mine.iter().zip(&runs))
            .map(|(t, (j, run))| {
                let mut r = SweepRecord {
                    index: j.index,
                    params: points[j.point].clone(),
                    condition: j.condition.clone(),
                    posture: j.posture,
                    initial_deg: degrees(&run.initial.theta),
                    final_deg: None,
                    status: "error".into(),
                    t_end_s: 0.0,
                    rhs_evals: 0,
                };
                if let Ok(t) = t {
                    r.final_deg = Some(degrees(&t.final_state.theta));
                    r.status = t.status.as_str().to_string();
                    r.t_end_s = t.time.last().copied().unwrap_or(0.0);
                    r.rhs_evals = t.cost.rhs_evals;
                }
                r
            })
            .collect();
        let complete = shard.is_none();
        let file = SweepFile {
            format: FORMAT.into(),
            scenario: sc.name().to_string(),
            scenario_hash: crate::stamp::content_hash(sc.text()),
            seed: sc.field_value("initial.random.seed").ok(),
            backend: b.name().to_string(),
            method: b.method_for(&sc.simulation().solver).map(|m| m.to_string()),
            params: params.clone(),
            jobs_total,
            definition_hash: String::new(),
            shard,
            summary: complete.then(|| summarise(&records)),
            records,
            checksum: String::new(),
        }
        .sealed();
        Ok(file)
    }
}

/// The shards of one sweep (path and text each, their formats checked)
/// merged into the file the unsharded sweep writes.
pub(crate) fn merge(texts: &[(&Path, String)]) -> Result<SweepFile> {
    let shards: Vec<(&Path, SweepFile)> = read_one_run(texts)?;
    let first = &shards[0].1;
    let mut records: Vec<SweepRecord> =
        shards.iter().flat_map(|(_, s)| s.records.clone()).collect();
    records.sort_by_key(|r| r.index);
    let total = first.jobs_total;
    let in_order = records.iter().enumerate().all(|(i, r)| r.index == i);
    if records.len() != total || !in_order {
        return Err(CommandError::input(format!(
            "merge: the shards hold {} records, not jobs 0 … {} once each",
            records.len(),
            total.saturating_sub(1)
        )));
    }
    Ok(SweepFile {
        shard: None,
        summary: Some(summarise(&records)),
        records,
        ..first.clone()
    }
    .sealed())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_parse_and_bad_ones_are_named() {
        let p = parse_param("muscles.A.x0=2:3:3").unwrap();
        assert_eq!(p.field, "muscles.A.x0");
        assert_eq!(p.values, vec![2.0, 2.5, 3.0]);
        assert_eq!(parse_param("model.mass=2").unwrap().values, vec![2.0]);
        for bad in ["x", "x=a", "x=1:2", "x=1:2:0", "x=nan", "x=1:2:1.5"] {
            assert!(
                parse_param(bad).unwrap_err().to_string().contains(bad),
                "{bad}"
            );
        }
    }

    #[test]
    fn the_grid_varies_the_last_parameter_fastest() {
        let p = [
            Param {
                field: "a".into(),
                values: vec![1.0, 2.0],
            },
            Param {
                field: "b".into(),
                values: vec![10.0, 20.0, 30.0],
            },
        ];
        let g = grid(&p);
        assert_eq!(g.len(), 6);
        assert_eq!(g[1], vec![1.0, 20.0]);
        assert_eq!(g[3], vec![2.0, 10.0]);
        assert_eq!(grid(&[]), vec![Vec::<f64>::new()]);
    }
}
