//! `trilimb basins … --out FILE [--shard K/N]` and the merge of its shards:
//! a Monte-Carlo basin estimate as a file, split into shards for a
//! cluster's job array (docs/cluster.md).
//!
//! Shard `K/N` classifies the samples whose number is `K − 1` modulo `N`,
//! each the same posture as in the whole estimate (sample `i` draws from
//! its own place in the seed's stream), and writes its count per outcome.
//! The merge adds the counts and computes the shares and their Wilson
//! intervals from the totals, so its file is byte-identical to the one the
//! unsharded `--out` run writes. A file holds nothing that varies from run
//! to run (no wall times).

use crate::basins::BasinsOptions;
use crate::shard::{Shard, ShardFile, checksum, hash_of, read_one_run};
use crate::{CommandError, Progress, Result};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;
use trilimb_analysis::basins::{ShareRecord, shares_from_counts};
use trilimb_backends::scenario::Scenario;

/// The file format's name and version.
pub const FORMAT: &str = "trilimb-basins-1";

/// A basins file: one shard of the samples, or all of them (`shard: null`,
/// with the shares).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BasinsFile {
    /// [`FORMAT`].
    pub format: String,
    /// What was estimated: `basins --json`'s record without its slice and
    /// estimate (scenario, condition, backend, activations, settings,
    /// labels, attractors, unstable equilibria), with the scenario's
    /// content hash, the sample count and the seed.
    pub definition: Value,
    /// FNV-1a 64 of `definition` (see [`crate::shard`]).
    pub definition_hash: String,
    /// The shard this file holds; `None`: all of the samples.
    pub shard: Option<Shard>,
    /// This file's samples per outcome, in `definition.labels` order.
    pub counts: Vec<usize>,
    /// Only in a complete file: each outcome's share of all the samples.
    pub shares: Option<Vec<ShareRecord>>,
    /// FNV-1a 64 of the definition hash, the shard, the counts and the shares.
    pub checksum: String,
}

impl BasinsFile {
    fn checksum(&self) -> String {
        checksum(
            &self.definition_hash,
            self.shard,
            &(&self.counts, &self.shares),
        )
    }

    fn sealed(mut self) -> Self {
        self.definition_hash = hash_of(&self.definition);
        self.checksum = self.checksum();
        self
    }

    fn samples(&self) -> Option<usize> {
        self.definition["samples"]
            .as_u64()
            .and_then(|n| usize::try_from(n).ok())
    }
}

impl ShardFile for BasinsFile {
    const KIND: &'static str = "basins";
    const RUNS: &'static str = "basin estimates";
    const DEFINED_BY: &'static str =
        "scenario, condition, backend, settings, samples, seed or shard count";

    fn stored_hashes(&self) -> (&str, &str) {
        (&self.definition_hash, &self.checksum)
    }

    fn computed_hashes(&self) -> (String, String) {
        (hash_of(&self.definition), self.checksum())
    }

    fn shard(&self) -> Option<Shard> {
        self.shard
    }
}

fn shares(counts: &[usize], samples: usize) -> Vec<ShareRecord> {
    shares_from_counts(counts, samples)
        .into_iter()
        .map(|s| ShareRecord::from(&s))
        .collect()
}

/// `trilimb basins … --out FILE [--shard K/N]`: the Monte-Carlo estimate
/// of `o`, or its `shard`, as the file the CLI writes. `progress` is called
/// with the samples classified.
pub fn estimate(
    sc: &Scenario,
    o: &BasinsOptions,
    shard: Option<Shard>,
    progress: Progress,
) -> Result<BasinsFile> {
    if o.samples == 0 {
        return Err(CommandError::input(
            "--out writes the Monte-Carlo estimate: give --samples N with N >= 1",
        ));
    }
    // The file holds the estimate only: no slice is computed.
    let options = BasinsOptions {
        grid: 0,
        ..o.clone()
    };
    let setup = crate::basins::setup(sc, &options)?;
    let basins = setup.basins(sc)?;
    let mut definition = serde_json::to_value(setup.header(sc, &basins))
        .map_err(|e| CommandError::input(format!("the basins record: {e}")))?;
    definition["scenario_hash"] = Value::from(crate::stamp::content_hash(sc.text()));
    definition["samples"] = Value::from(o.samples);
    definition["seed"] = Value::from(o.seed);
    let [index, count] = shard.map_or([1, 1], |s| [s.index, s.count]);
    let (counts, _cost) =
        basins.monte_carlo_counts(o.samples, o.seed, [index, count], &|d| progress(d as u64))?;
    Ok(BasinsFile {
        format: FORMAT.into(),
        definition,
        definition_hash: String::new(),
        shard,
        shares: shard.is_none().then(|| shares(&counts, o.samples)),
        counts,
        checksum: String::new(),
    }
    .sealed())
}

/// The shards of one estimate (path and text each, their formats checked)
/// merged into the file the unsharded estimate writes.
pub(crate) fn merge(texts: &[(&Path, String)]) -> Result<BasinsFile> {
    let files: Vec<(&Path, BasinsFile)> = read_one_run(texts)?;
    let first = &files[0].1;
    let labels = first.definition["labels"].as_array().map_or(0, Vec::len);
    let samples = first.samples().unwrap_or(0);
    let mut total = vec![0usize; labels];
    for (f, b) in &files {
        if b.counts.len() != labels {
            return Err(CommandError::input(format!(
                "{}: {} counts for {labels} outcomes",
                f.display(),
                b.counts.len()
            )));
        }
        for (t, c) in total.iter_mut().zip(&b.counts) {
            *t += c;
        }
    }
    if total.iter().sum::<usize>() != samples {
        return Err(CommandError::input(format!(
            "merge: the shards count {} samples, not the {samples} of the estimate",
            total.iter().sum::<usize>()
        )));
    }
    Ok(BasinsFile {
        shard: None,
        shares: Some(shares(&total, samples)),
        counts: total,
        ..first.clone()
    }
    .sealed())
}
