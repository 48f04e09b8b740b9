//! `trilimb sweep` and `trilimb merge`: a large sweep split into
//! deterministic shards for a cluster's job array, and the shards combined.
//!
//! A sweep's jobs are every (parameter point, condition, initial posture) of
//! a scenario, numbered in that order (the last `--param` varies fastest).
//! Shard `K/N` runs the jobs whose number is `K − 1` modulo `N`
//! (round-robin, so that slow and fast conditions spread over the shards).
//! A shard file holds its records in job order and nothing that varies from
//! run to run (no wall times), so merging all `N` shards gives the same
//! bytes as the unsharded sweep. Files are written through a temporary file
//! and a rename: a killed job leaves no partial file under its final name.

use crate::InputError;
use crate::progress::progress;
use crate::shard::{Shard, ShardFile, checksum, hash_of, parse_shard, read_one_run};
use anyhow::Result;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use trilimb_analysis::distinct_postures;
use trilimb_backends::Method;
use trilimb_commands::degrees;

/// The file format's name and version.
const FORMAT: &str = "trilimb-sweep-2";

/// One swept parameter: a scenario field over evenly spaced values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Param {
    /// Dotted path into the scenario file (`muscles.A.x0`, `model.mass[1]`).
    pub field: String,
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
    pub condition: String,
    /// Index of the initial posture.
    pub posture: usize,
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
    pub params: Vec<f64>,
    pub condition: String,
    pub runs: usize,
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
    pub format: String,
    pub scenario: String,
    /// FNV-1a 64-bit hash of the scenario file's text, in hex: shards of
    /// different scenario files do not merge.
    pub scenario_hash: String,
    /// The scenario's `initial.random.seed` (random initial postures), if any.
    pub seed: Option<f64>,
    pub backend: String,
    /// The integration method of every run (adaptive backends; `null` on
    /// fixed-step ones).
    pub method: Option<String>,
    pub params: Vec<Param>,
    pub jobs_total: usize,
    /// FNV-1a 64 of the fields above: what was swept (see `crate::shard`).
    pub definition_hash: String,
    pub shard: Option<Shard>,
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

/// The largest shard file `merge` reads (bytes): a sweep of [`MAX_JOBS`]
/// jobs takes about 0.4 GB.
const MAX_SHARD_BYTES: u64 = 1 << 30;

/// ` at FIELD = V, …` for a grid point (empty with no parameters).
fn point_label(params: &[Param], point: &[f64]) -> String {
    params
        .iter()
        .zip(point)
        .enumerate()
        .map(|(k, (p, v))| format!("{} {} = {v}", if k == 0 { " at" } else { "," }, p.field))
        .collect()
}

/// Parses `FIELD=LO:HI:COUNT` (or `FIELD=VALUE`).
fn parse_param(spec: &str) -> Result<Param, InputError> {
    let err = |why: &str| {
        InputError(format!(
            "--param `{spec}`: {why} (expected FIELD=LO:HI:COUNT, e.g. muscles.A.x0=2.0:3.0:11)"
        ))
    };
    let (field, range) = spec.split_once('=').ok_or_else(|| err("no `=`"))?;
    let parts: Vec<&str> = range.split(':').collect();
    let num = |s: &str| -> Result<f64, InputError> {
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

/// Writes `value` as pretty JSON to `path`, atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let mut text = serde_json::to_vec_pretty(value)?;
    text.push(b'\n');
    crate::paths::write_file_atomic(path, "--out", &text)
}

/// `trilimb sweep`.
pub fn sweep(
    scenario: &str,
    backend: &str,
    params: &[String],
    shard: Option<&str>,
    method: Option<Method>,
    out: &Path,
) -> Result<()> {
    crate::paths::check_file(out, "--out")?;
    let mut sc = crate::stamp::load(scenario).map_err(InputError::from)?;
    if let Some(m) = method {
        sc = sc.with_method(m);
        crate::stamp::record(&sc);
    }
    let b = trilimb_commands::backend_option(backend, &[])?;
    let params = params
        .iter()
        .map(|p| parse_param(p))
        .collect::<Result<Vec<_>, _>>()?;
    let shard = shard.map(parse_shard).transpose()?;
    // The job count before anything is built for it.
    let per_point = sc.conditions().len() * sc.initial_states().len();
    let job_count = params
        .iter()
        .fold(per_point as f64, |n, p| n * p.values.len() as f64);
    if job_count > MAX_JOBS as f64 {
        return Err(InputError(format!(
            "--param: {} grid points × {per_point} runs each is {job_count:.3e} jobs, beyond the limit of {MAX_JOBS} jobs per sweep (fewer points, or split the grid into sweeps)",
            params.iter().map(|p| p.values.len().to_string()).collect::<Vec<_>>().join(" × ")
        ))
        .into());
    }
    // Each field alone first, so that an error names the one at fault.
    for p in &params {
        for &v in &p.values {
            sc.with_overrides(&[(p.field.as_str(), v)])
                .map_err(|e| InputError(format!("--param {} = {v}: {e}", p.field)))?;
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
                Ok::<_, InputError>(sc.clone())
            } else {
                sc.with_overrides(&overrides)
                    .map_err(|e| InputError(format!("--param: {e}")))
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    // Every run checked before any starts.
    for (s, p) in scenarios.iter().zip(&points) {
        for c in s.conditions() {
            for run in s.runs(&c.name)? {
                b.check(s.model(), &run).map_err(|e| {
                    InputError(format!("{}{}: {e}", b.name(), point_label(&params, p)))
                })?;
            }
        }
    }
    struct Job {
        index: usize,
        point: usize,
        condition: String,
        posture: usize,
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
    let jobs_total = jobs.len();
    let mine: Vec<&Job> = jobs
        .iter()
        .filter(|j| shard.is_none_or(|s| s.holds(j.index)))
        .collect();
    let bar = progress(mine.len() as u64, sc.name());
    let records = mine
        .par_iter()
        .map(|j| {
            let s = &scenarios[j.point];
            let run = s.runs(&j.condition)?.swap_remove(j.posture);
            let initial_deg = degrees(&run.initial.theta);
            let mut r = SweepRecord {
                index: j.index,
                params: points[j.point].clone(),
                condition: j.condition.clone(),
                posture: j.posture,
                initial_deg,
                final_deg: None,
                status: "error".into(),
                t_end_s: 0.0,
                rhs_evals: 0,
            };
            if let Ok(t) = b.simulate(s.model(), &run) {
                r.final_deg = Some(degrees(&t.final_state.theta));
                r.status = t.status.as_str().to_string();
                r.t_end_s = t.time.last().copied().unwrap_or(0.0);
                r.rhs_evals = t.cost.rhs_evals;
            }
            bar.inc(1);
            Ok(r)
        })
        .collect::<Result<Vec<_>, trilimb_backends::BackendError>>()?;
    bar.finish_and_clear();
    let complete = shard.is_none();
    let file = SweepFile {
        format: FORMAT.into(),
        scenario: sc.name().to_string(),
        scenario_hash: crate::stamp::content_hash(sc.text()),
        seed: sc.field_value("initial.random.seed").ok(),
        backend: b.name().to_string(),
        method: b.method_for(&sc.simulation().solver).map(|m| m.to_string()),
        params,
        jobs_total,
        definition_hash: String::new(),
        shard,
        summary: complete.then(|| summarise(&records)),
        records,
        checksum: String::new(),
    }
    .sealed();
    write_json(out, &file)?;
    eprintln!(
        "{} of {jobs_total} jobs written to {}",
        file.records.len(),
        out.display()
    );
    Ok(())
}

/// The format a shard file declares, read without its records.
#[derive(Deserialize)]
struct Format {
    format: String,
}

/// `trilimb merge`: sweep shards, or basins shards (`crate::basins_file`).
pub fn merge(files: &[PathBuf], out: &Path) -> Result<()> {
    if files.is_empty() {
        return Err(InputError("merge: give at least one shard file".into()).into());
    }
    crate::paths::check_file(out, "--out")?;
    let mut texts = Vec::with_capacity(files.len());
    for f in files {
        let text = trilimb_commands::read_text(f, "shard file", MAX_SHARD_BYTES)?;
        let format = serde_json::from_str::<Format>(&text)
            .map_err(|e| InputError(format!("{}: not a shard file: {e}", f.display())))?
            .format;
        texts.push((f.as_path(), format, text));
    }
    let first = texts[0].1.clone();
    if let Some((f, format, _)) = texts.iter().find(|(_, format, _)| *format != first) {
        return Err(InputError(format!(
            "{} is a `{first}` file, {} a `{format}` one: they do not merge",
            files[0].display(),
            f.display()
        ))
        .into());
    }
    match first.as_str() {
        FORMAT => merge_sweeps(&texts, out),
        crate::basins_file::FORMAT => crate::basins_file::merge(&texts, out),
        other => Err(InputError(format!(
            "{}: format `{other}`, expected `{FORMAT}` or `{}`",
            files[0].display(),
            crate::basins_file::FORMAT
        ))
        .into()),
    }
}

fn merge_sweeps(texts: &[(&Path, String, String)], out: &Path) -> Result<()> {
    let shards: Vec<(&Path, SweepFile)> = read_one_run(texts)?;
    let first = &shards[0].1;
    let mut records: Vec<SweepRecord> =
        shards.iter().flat_map(|(_, s)| s.records.clone()).collect();
    records.sort_by_key(|r| r.index);
    let total = first.jobs_total;
    let in_order = records.iter().enumerate().all(|(i, r)| r.index == i);
    if records.len() != total || !in_order {
        return Err(InputError(format!(
            "merge: the shards hold {} records, not jobs 0 … {} once each",
            records.len(),
            total.saturating_sub(1)
        ))
        .into());
    }
    let merged = SweepFile {
        shard: None,
        summary: Some(summarise(&records)),
        records,
        ..first.clone()
    }
    .sealed();
    write_json(out, &merged)?;
    eprintln!(
        "{total} jobs from {} files merged into {}",
        texts.len(),
        out.display()
    );
    Ok(())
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
            assert!(parse_param(bad).unwrap_err().0.contains(bad), "{bad}");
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
