//! What sharded outputs share: the shard a file holds (`--shard K/N`), the
//! checksums that let `merge` refuse a file that was edited or belongs to
//! another run, and the message naming the shards a merge is missing.
//!
//! A file's `definition_hash` is FNV-1a 64 of its definition (what was run:
//! the scenario's content hash, the grid or the sample count, the seed, the
//! backend and its settings), and its `checksum` that of the definition
//! hash, the shard and the results. Both are checks against accidents (a
//! hand-edited record, a shard of another sweep, a truncated copy), not
//! signatures: whoever edits a file can recompute them.

use crate::stamp::content_hash;
use crate::{CommandError, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The shard a file holds, `index` of `count` (1-based). Shard `K/N` takes
/// the items (jobs, samples) whose number is `K − 1` modulo `N`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shard {
    /// `K`, from 1.
    pub index: usize,
    /// `N`, at least 1.
    pub count: usize,
}

impl Shard {
    /// Whether item `i` (0-based) is this shard's.
    pub fn holds(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }

    /// How many of `total` items are this shard's.
    pub fn size(&self, total: usize) -> usize {
        total / self.count + usize::from(total % self.count >= self.index)
    }
}

/// Parses `K/N` with `1 ≤ K ≤ N`.
pub fn parse_shard(spec: &str) -> Result<Shard> {
    let err = || {
        CommandError::input(format!(
            "--shard `{spec}`: expected K/N with 1 ≤ K ≤ N, e.g. 3/16"
        ))
    };
    let (k, n) = spec.split_once('/').ok_or_else(err)?;
    let index: usize = k.trim().parse().map_err(|_| err())?;
    let count: usize = n.trim().parse().map_err(|_| err())?;
    if index == 0 || index > count {
        return Err(err());
    }
    Ok(Shard { index, count })
}

/// FNV-1a 64 of the JSON of `value` (serde_json's compact form, which
/// parses back to the same text: the check is stable through a file).
pub fn hash_of(value: &impl Serialize) -> String {
    content_hash(&serde_json::to_string(value).unwrap_or_default())
}

/// The checksum of a file's contents: its definition hash, its shard and
/// its results.
pub fn checksum(definition_hash: &str, shard: Option<Shard>, results: &impl Serialize) -> String {
    hash_of(&(definition_hash, shard, results))
}

/// A file holding one shard of a run (or all of it), as `merge` reads it.
pub trait ShardFile: DeserializeOwned {
    /// The file's kind, for "not a … file" ("sweep").
    const KIND: &'static str;
    /// Its runs, for "shards of different …" ("sweeps").
    const RUNS: &'static str;
    /// What its definition covers, for the same message.
    const DEFINED_BY: &'static str;
    /// The stored `definition_hash` and `checksum`.
    fn stored_hashes(&self) -> (&str, &str);
    /// The same two hashes computed from the contents.
    fn computed_hashes(&self) -> (String, String);
    /// The shard it holds (`None`: all of the run).
    fn shard(&self) -> Option<Shard>;
}

/// Parses each of `texts` (path, text) as a `T`, refuses one whose
/// stored hashes do not match its contents, and checks that together they
/// are the shards of one run, every shard once (naming the missing ones).
pub fn read_one_run<'p, T: ShardFile>(texts: &[(&'p Path, String)]) -> Result<Vec<(&'p Path, T)>> {
    let mut files = Vec::with_capacity(texts.len());
    for (f, text) in texts {
        let file: T = serde_json::from_str(text).map_err(|e| {
            CommandError::input(format!("{}: not a {} file: {e}", f.display(), T::KIND))
        })?;
        verify(f, file.stored_hashes(), file.computed_hashes())?;
        files.push((*f, file));
    }
    let (first_path, first) = &files[0];
    let same_run = |t: &T| {
        t.stored_hashes().0 == first.stored_hashes().0
            && t.shard().map(|s| s.count) == first.shard().map(|s| s.count)
    };
    if let Some((f, _)) = files[1..].iter().find(|(_, t)| !same_run(t)) {
        return Err(CommandError::input(format!(
            "{} and {} are shards of different {} (their {} differ)",
            first_path.display(),
            f.display(),
            T::RUNS,
            T::DEFINED_BY
        )));
    }
    let paths: Vec<&Path> = files.iter().map(|(f, _)| *f).collect();
    let shards: Vec<Option<Shard>> = files.iter().map(|(_, t)| t.shard()).collect();
    check_complete(&paths, &shards)?;
    Ok(files)
}

/// Refuses a file whose stored hashes do not match its contents.
fn verify(path: &Path, stored: (&str, &str), computed: (String, String)) -> Result<()> {
    let (definition, sum) = stored;
    if definition != computed.0 {
        return Err(CommandError::input(format!(
            "{}: its definition does not match its definition_hash (edited by hand?); rerun the shard",
            path.display()
        )));
    }
    if sum != computed.1 {
        return Err(CommandError::input(format!(
            "{}: its results do not match its checksum (edited by hand or truncated?); rerun the shard",
            path.display()
        )));
    }
    Ok(())
}

/// The most missing shards a message names one by one.
const NAMED_MISSING: usize = 20;

/// Checks that `shards` (the shard of each file, in order) are all `count`
/// shards of one run, each once; names the missing ones. A shard read from
/// a file is checked like `--shard` (`1 ≤ K ≤ N`): the file's hashes may
/// have been recomputed after an edit, so nothing here trusts its numbers,
/// and nothing is allocated or counted by `N`.
fn check_complete(files: &[&Path], shards: &[Option<Shard>]) -> Result<()> {
    let count = shards[0].map_or(1, |s| s.count);
    let mut seen: std::collections::BTreeMap<usize, &Path> = std::collections::BTreeMap::new();
    for (f, s) in files.iter().zip(shards) {
        let k = s.map_or(1, |s| s.index);
        if k == 0 || k > count {
            return Err(CommandError::input(format!(
                "{}: shard {k}/{count} is not a shard: expected K/N with 1 ≤ K ≤ N",
                f.display()
            )));
        }
        if let Some(first) = seen.insert(k, f) {
            return Err(CommandError::input(format!(
                "merge: shard {k}/{count} given twice ({} and {})",
                first.display(),
                f.display()
            )));
        }
    }
    let total_missing = count - seen.len();
    if total_missing > 0 {
        // Every file is a distinct shard in 1..=count, so the first
        // NAMED_MISSING gaps lie within the first files + NAMED_MISSING.
        let missing: Vec<String> = (1..=count)
            .filter(|k| !seen.contains_key(k))
            .take(NAMED_MISSING)
            .map(|k| k.to_string())
            .collect();
        let more = total_missing - missing.len();
        let named = if more > 0 {
            format!("{} and {more} more", missing.join(", "))
        } else {
            missing.join(", ")
        };
        return Err(CommandError::input(format!(
            "merge: shard{} {named} of {count} missing; rerun {} and merge again",
            if total_missing == 1 { "" } else { "s" },
            if total_missing == 1 { "it" } else { "them" }
        )));
    }
    Ok(())
}

#[cfg(test)]
mod complete_tests {
    use super::*;

    fn check(shards: &[(usize, usize)]) -> Result<()> {
        let paths: Vec<std::path::PathBuf> = (0..shards.len())
            .map(|k| format!("shard-{k}.json").into())
            .collect();
        let files: Vec<&Path> = paths.iter().map(|p| p.as_path()).collect();
        let shards: Vec<Option<Shard>> = shards
            .iter()
            .map(|&(index, count)| Some(Shard { index, count }))
            .collect();
        check_complete(&files, &shards)
    }

    // A shard file whose index was edited and its checksums recomputed
    // made merge panic (exit 101) by indexing `seen[k − 1]`.
    #[test]
    fn an_impossible_shard_from_a_file_is_refused_not_a_panic() {
        for bad in [[(0, 4)], [(5, 4)], [(1, 0)]] {
            let e = check(&bad).unwrap_err().to_string();
            assert!(e.contains("is not a shard"), "{e}");
        }
        let e = check(&[(1, 4), (7, 4)]).unwrap_err().to_string();
        assert!(e.contains("7/4 is not a shard"), "{e}");
    }

    #[test]
    fn a_huge_count_neither_allocates_nor_lists_every_missing_shard() {
        let e = check(&[(3, usize::MAX)]).unwrap_err().to_string();
        assert!(e.contains("shards 1, 2, 4,"), "{e}");
        assert!(e.contains(&format!("and {} more", usize::MAX - 21)), "{e}");
        assert!(e.len() < 300, "{e}");
        assert!(check(&[(2, 2), (1, 2)]).is_ok());
        let e = check(&[(1, 4), (4, 4)]).unwrap_err().to_string();
        assert!(e.contains("shards 2, 3 of 4 missing"), "{e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_bad_ones_are_refused() {
        assert_eq!(
            parse_shard("3/16").unwrap(),
            Shard {
                index: 3,
                count: 16
            }
        );
        for bad in ["0/3", "4/3", "1", "a/b"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_shards_partition_the_items() {
        for count in 1..6 {
            for total in 0..20 {
                let sizes: usize = (1..=count)
                    .map(|index| {
                        let s = Shard { index, count };
                        let n = (0..total).filter(|&i| s.holds(i)).count();
                        assert_eq!(n, s.size(total), "{index}/{count} of {total}");
                        n
                    })
                    .sum();
                assert_eq!(sizes, total);
            }
        }
    }

    #[test]
    fn missing_and_repeated_shards_are_named() {
        let p = |s: &'static str| Path::new(s);
        let sh = |index| Some(Shard { index, count: 4 });
        let e = check_complete(&[p("a"), p("b")], &[sh(1), sh(4)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("shards 2, 3 of 4 missing"), "{e}");
        let e = check_complete(&[p("a"), p("b")], &[sh(1), sh(1)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("shard 1/4 given twice"), "{e}");
        assert!(check_complete(&[p("a")], &[None]).is_ok());
    }
}
