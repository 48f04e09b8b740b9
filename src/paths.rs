//! Where commands read and write, guarded in one place: a command reads
//! only regular files (a FIFO or a device would block or never end), writes
//! only the paths it was given, never deletes or overwrites a file it did
//! not write, and leaves no partial output under a final name.
//!
//! - An output **file** (`sweep`, `basins`, `merge` and `export --out`) may
//!   be a new path in an existing directory, or an existing regular file of
//!   the kind the command writes ([`FileKind`]: one whose first 4 KiB carry
//!   that kind's mark), which is replaced whole. It is written to a
//!   temporary file beside it and renamed ([`write_file_atomic`]), with the
//!   replaced file's permissions or, for a new one, the umask's. Any other
//!   existing file, a directory, a symbolic link, a special file or a
//!   missing directory is refused before any work starts ([`check_file`]).
//! - An output **directory** (`report --out`) may be a path that does not
//!   exist, an empty directory, or a directory an earlier `trilimb report`
//!   wrote, recognised by its marker file `.trilimb-report` listing every
//!   file it wrote; one holding anything else is refused, with nothing
//!   touched ([`OutputDir`]). The new output is built in a staging directory
//!   `.trilimb-report-*` beside it and moved in once complete. A staging
//!   directory left by a killed run (it holds `.trilimb-staging` with the
//!   process id of a process that no longer runs) is removed by the next
//!   run; nothing else is.

use crate::InputError;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The marker file of a finished output directory: what wrote it, and
/// every file it wrote (relative paths, `/`-separated).
pub const MARKER: &str = ".trilimb-report";
/// The marker file of a staging directory: the id of the process building it.
const STAGING_MARKER: &str = ".trilimb-staging";
/// Where the previous output waits, inside the new one, while it is replaced.
const PREVIOUS: &str = ".previous";
/// Staging directories' name prefix.
const STAGING_PREFIX: &str = ".trilimb-report-";
/// The marker's format.
const FORMAT: &str = "trilimb-report-1";

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Marker {
    format: String,
    stamp: serde_json::Value,
    files: Vec<String>,
}

/// The directory an output path lives in (`.` for a bare name).
fn parent_of(out: &Path) -> &Path {
    out.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Refuses a path with no final name (`.`, `..`, `/`, ``).
fn named(out: &Path, flag: &str) -> Result<(), InputError> {
    if out.as_os_str().is_empty() || out.file_name().is_none() || out.ends_with("..") {
        return Err(InputError(format!(
            "{flag} `{}`: give a file or directory name, not `{}`",
            out.display(),
            out.display()
        )));
    }
    Ok(())
}

/// The kind of file a command writes, by which an earlier one is known:
/// `mark` appears in its first [`MARK_WINDOW`] bytes.
#[derive(Debug, Clone, Copy)]
pub struct FileKind {
    /// What the kind is called in an error.
    pub what: &'static str,
    /// The text every file of the kind carries near its start.
    pub mark: &'static str,
}

/// `sweep`'s, `basins --out`'s and `merge`'s JSON files: their `format` is
/// `trilimb-sweep-…` or `trilimb-basins-…`.
pub const SHARD_FILE: FileKind = FileKind {
    what: "a sweep or basins file",
    mark: "\"format\": \"trilimb-",
};

/// `export`'s files: each opens with a comment naming `trilimb export`.
pub const EXPORTED_FILE: FileKind = FileKind {
    what: "a file `trilimb export` wrote",
    mark: "trilimb export",
};

/// How far into an existing file its kind's mark is looked for.
pub const MARK_WINDOW: usize = 4096;

/// Whether the regular file at `path` carries `kind`'s mark. It is opened
/// without blocking and without following a link, in case it was swapped
/// for a FIFO or a link since it was inspected.
fn is_of_kind(path: &Path, kind: FileKind) -> std::io::Result<bool> {
    let mut open = std::fs::OpenOptions::new();
    open.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        open.custom_flags(libc::O_NONBLOCK | libc::O_NOFOLLOW);
    }
    let mut head = Vec::with_capacity(MARK_WINDOW);
    std::io::Read::read_to_end(
        &mut std::io::Read::take(open.open(path)?, MARK_WINDOW as u64),
        &mut head,
    )?;
    Ok(head
        .windows(kind.mark.len())
        .any(|w| w == kind.mark.as_bytes()))
}

/// Checks that `out` may be written as one file of `kind`: a new name in
/// an existing directory, or an existing regular file of that kind. Call it
/// before the work.
pub fn check_file(out: &Path, flag: &str, kind: FileKind) -> Result<(), InputError> {
    named(out, flag)?;
    if out.as_os_str().as_encoded_bytes().ends_with(b"/") {
        return Err(InputError(format!(
            "{flag} {}: ends with `/`; give the path of a file to write",
            out.display()
        )));
    }
    match std::fs::symlink_metadata(out) {
        Ok(m) if m.is_file() => {
            let ours = is_of_kind(out, kind).map_err(|e| {
                InputError(format!(
                    "{flag} {}: exists and cannot be read ({e}); refusing to replace it",
                    out.display()
                ))
            })?;
            if !ours {
                return Err(InputError(format!(
                    "{flag} {}: exists and is not {} (its first {MARK_WINDOW} bytes do not say `{}`); refusing to replace it (give a new name, or remove the file first)",
                    out.display(),
                    kind.what,
                    kind.mark
                )));
            }
        }
        Ok(m) => {
            let what = if m.is_dir() {
                "a directory"
            } else if m.file_type().is_symlink() {
                "a symbolic link"
            } else {
                "not a regular file"
            };
            return Err(InputError(format!(
                "{flag} {}: is {what}; give the path of a file to write",
                out.display()
            )));
        }
        Err(_) => {
            let parent = parent_of(out);
            if !parent.is_dir() {
                return Err(InputError(format!(
                    "{flag} {}: the directory {} does not exist",
                    out.display(),
                    parent.display()
                )));
            }
        }
    }
    Ok(())
}

/// Writes `bytes` to `out` (checked again as [`check_file`] does) through a
/// temporary file in the same directory and a rename: a killed job leaves no
/// partial file under the final name. The file gets the permissions of the
/// one it replaces, or a new file's (`0666` less the umask), not the
/// temporary file's owner-only ones.
pub fn write_file_atomic(out: &Path, flag: &str, kind: FileKind, bytes: &[u8]) -> Result<()> {
    check_file(out, flag, kind)?;
    let dir = parent_of(out);
    let replaced = std::fs::metadata(out).ok().map(|m| m.permissions());
    let mut builder = tempfile::Builder::new();
    builder.prefix(".trilimb-");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // Created with this mode, less the umask, as `File::create` does.
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder
        .tempfile_in(dir)
        .with_context(|| format!("cannot create a temporary file in {}", dir.display()))?;
    if let Some(p) = replaced {
        tmp.as_file().set_permissions(p)?;
    }
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(out)
        .with_context(|| format!("cannot write {}", out.display()))?;
    Ok(())
}

/// Every file below `dir`, as sorted relative `/`-separated paths; the
/// directories; and the entries that are neither (links, special files).
fn walk(dir: &Path) -> std::io::Result<(BTreeSet<String>, BTreeSet<String>, Vec<String>)> {
    let (mut files, mut dirs, mut other) = (BTreeSet::new(), BTreeSet::new(), Vec::new());
    let mut stack = vec![(dir.to_path_buf(), String::new())];
    while let Some((path, rel)) = stack.pop() {
        for entry in std::fs::read_dir(&path)? {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let rel = if rel.is_empty() {
                name
            } else {
                format!("{rel}/{name}")
            };
            let kind = entry.file_type()?;
            if kind.is_dir() {
                dirs.insert(rel.clone());
                stack.push((entry.path(), rel));
            } else if kind.is_file() {
                files.insert(rel);
            } else {
                other.push(rel);
            }
        }
    }
    Ok((files, dirs, other))
}

/// Why `dir` is not an output directory this program wrote, or `None` if
/// it is one (its marker lists every file in it; a `.previous` inside it
/// must be one too).
fn foreign_entry(dir: &Path) -> Option<String> {
    let (files, dirs, other) = match walk(dir) {
        Ok(w) => w,
        Err(e) => return Some(format!("it cannot be read: {e}")),
    };
    if let Some(o) = other.first() {
        return Some(format!("it holds {o}, which is not a regular file"));
    }
    let marker: Marker = match files
        .contains(MARKER)
        .then(|| trilimb_commands::read_text(&dir.join(MARKER), "marker", 1 << 20).ok())
        .flatten()
        .and_then(|t| serde_json::from_str(&t).ok())
    {
        Some(m) => m,
        None => return Some(format!("it has no readable {MARKER} marker")),
    };
    if marker.format != FORMAT {
        return Some(format!("its marker's format is `{}`", marker.format));
    }
    let listed: BTreeSet<&str> = marker.files.iter().map(String::as_str).collect();
    let previous = format!("{PREVIOUS}/");
    for f in &files {
        if f == MARKER || f == STAGING_MARKER || f.starts_with(&previous) {
            continue;
        }
        if !listed.contains(f.as_str()) {
            return Some(format!("it holds {f}, which no trilimb report wrote"));
        }
    }
    // A directory is ours if it holds a listed file, or is `.previous`.
    for d in &dirs {
        let prefix = format!("{d}/");
        if d != PREVIOUS
            && !d.starts_with(&previous)
            && !listed.iter().any(|f| f.starts_with(&prefix))
        {
            return Some(format!(
                "it holds the directory {d}, which no trilimb report wrote"
            ));
        }
    }
    if dirs.contains(PREVIOUS)
        && let Some(why) = foreign_entry(&dir.join(PREVIOUS))
    {
        return Some(format!("{PREVIOUS}: {why}"));
    }
    None
}

/// What is at an output directory's path now.
enum Existing {
    Nothing,
    EmptyDir,
    OurOutput,
}

/// Classifies `out`, refusing anything this program may not replace.
fn existing(out: &Path, flag: &str) -> Result<Existing, InputError> {
    let refuse = |why: String| {
        InputError(format!(
            "{flag} {}: {why}; refusing to replace it (give a new path, an empty directory, or a directory an earlier `trilimb report` wrote)",
            out.display()
        ))
    };
    let meta = match std::fs::symlink_metadata(out) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Existing::Nothing),
        Err(e) => return Err(refuse(format!("cannot be inspected: {e}"))),
    };
    if meta.file_type().is_symlink() {
        return Err(refuse("is a symbolic link".into()));
    }
    if !meta.is_dir() {
        return Err(refuse("is an existing file, not a directory".into()));
    }
    let mut entries = std::fs::read_dir(out).map_err(|e| refuse(format!("cannot be read: {e}")))?;
    if entries.next().is_none() {
        return Ok(Existing::EmptyDir);
    }
    match foreign_entry(out) {
        None => Ok(Existing::OurOutput),
        Some(why) => Err(refuse(format!("is not a trilimb report directory: {why}"))),
    }
}

/// Whether process `pid` is running.
fn alive(pid: i32) -> bool {
    #[cfg(unix)]
    {
        // SAFETY: kill with signal 0 only checks for the process.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Removes the staging directories in `parent` that a killed run left:
/// named `.trilimb-report-*`, holding a staging marker whose process is
/// gone. Anything else is left alone.
fn remove_abandoned_staging(parent: &Path) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if !is_dir || !name.to_string_lossy().starts_with(STAGING_PREFIX) {
            continue;
        }
        let pid = std::fs::read_to_string(entry.path().join(STAGING_MARKER))
            .ok()
            .and_then(|t| t.trim().parse::<i32>().ok());
        if let Some(pid) = pid
            && pid > 0
            && !alive(pid)
        {
            std::fs::remove_dir_all(entry.path()).ok();
        }
    }
}

/// An output directory being built: the staging directory, moved to the
/// final path by [`OutputDir::commit`], removed if dropped before.
pub struct OutputDir {
    out: PathBuf,
    flag: String,
    staging: Option<PathBuf>,
}

impl OutputDir {
    /// Checks that `out` may be written and makes a staging directory
    /// beside it. Nothing existing is touched if it may not.
    pub fn prepare(out: &Path, flag: &str) -> Result<Self> {
        named(out, flag)?;
        existing(out, flag)?;
        let parent = parent_of(out);
        if let Ok(m) = std::fs::symlink_metadata(parent)
            && !m.is_dir()
        {
            return Err(InputError(format!(
                "{flag} {}: {} is not a directory",
                out.display(),
                parent.display()
            ))
            .into());
        }
        std::fs::create_dir_all(parent).map_err(|e| {
            InputError(format!(
                "{flag} {}: cannot create {}: {e}",
                out.display(),
                parent.display()
            ))
        })?;
        remove_abandoned_staging(parent);
        let staging = tempfile::Builder::new()
            .prefix(STAGING_PREFIX)
            .tempdir_in(parent)
            .map_err(|e| {
                InputError(format!(
                    "{flag} {}: cannot create a staging directory in {}: {e}",
                    out.display(),
                    parent.display()
                ))
            })?
            .keep();
        let me = Self {
            out: out.to_path_buf(),
            flag: flag.to_string(),
            staging: Some(staging),
        };
        std::fs::write(
            me.staging().join(STAGING_MARKER),
            std::process::id().to_string(),
        )
        .context("cannot write the staging marker")?;
        Ok(me)
    }

    /// The directory to build the output in.
    pub fn staging(&self) -> &Path {
        self.staging.as_deref().expect("not yet committed")
    }

    /// Writes the marker (listing every file now in the staging directory,
    /// with `stamp`) and moves the output to its path, replacing an empty
    /// directory or an earlier output. `out` is checked again first: if it
    /// changed meanwhile into something this program may not replace, the
    /// new output is discarded and nothing existing is touched.
    pub fn commit(mut self, stamp: &serde_json::Value) -> Result<()> {
        let staging = self.staging().to_path_buf();
        let (files, _, _) =
            walk(&staging).with_context(|| format!("cannot list {}", staging.display()))?;
        let marker = Marker {
            format: FORMAT.into(),
            stamp: stamp.clone(),
            files: files
                .into_iter()
                .filter(|f| f != STAGING_MARKER && f != MARKER)
                .collect(),
        };
        std::fs::write(
            staging.join(MARKER),
            serde_json::to_string_pretty(&marker)? + "\n",
        )
        .context("cannot write the report's marker")?;
        let out = self.out.clone();
        let moved = |what: &str| format!("cannot move {what} into {}", out.display());
        match existing(&out, &self.flag)? {
            Existing::Nothing | Existing::EmptyDir => {
                std::fs::rename(&staging, &out).with_context(|| moved("the new output"))?;
            }
            Existing::OurOutput => {
                let previous = staging.join(PREVIOUS);
                std::fs::rename(&out, &previous).with_context(|| {
                    format!("cannot move the previous output {} aside", out.display())
                })?;
                if let Err(e) = std::fs::rename(&staging, &out) {
                    // Put the previous output back.
                    std::fs::rename(&previous, &out).ok();
                    return Err(e).with_context(|| moved("the new output"));
                }
                std::fs::remove_dir_all(out.join(PREVIOUS)).ok();
            }
        }
        self.staging = None;
        std::fs::remove_file(out.join(STAGING_MARKER)).ok();
        Ok(())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if let Some(s) = &self.staging {
            std::fs::remove_dir_all(s).ok();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stamp() -> serde_json::Value {
        serde_json::json!({"test": true})
    }

    fn build(out: &Path, files: &[&str]) -> Result<()> {
        let d = OutputDir::prepare(out, "--out")?;
        for f in files {
            let p = d.staging().join(f);
            std::fs::create_dir_all(p.parent().unwrap())?;
            std::fs::write(p, f)?;
        }
        d.commit(&stamp())
    }

    #[test]
    fn an_output_directory_replaces_only_its_own_kind() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("r");
        build(&out, &["a.txt", "fig/b.svg"]).unwrap();
        assert!(out.join("fig/b.svg").is_file() && out.join(MARKER).is_file());
        // Its own output is replaced, and nothing of the old one remains.
        build(&out, &["c.txt"]).unwrap();
        assert!(out.join("c.txt").is_file() && !out.join("a.txt").exists());
        assert!(!out.join(PREVIOUS).exists() && !out.join(STAGING_MARKER).exists());
        // A file the user added makes it foreign.
        std::fs::write(out.join("notes.tex"), "mine").unwrap();
        let e = build(&out, &["d.txt"]).unwrap_err().to_string();
        assert!(e.contains("notes.tex"), "{e}");
        assert_eq!(
            std::fs::read_to_string(out.join("notes.tex")).unwrap(),
            "mine"
        );
        assert!(out.join("c.txt").is_file());
        // Nothing is left beside it.
        let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "{left:?}");
    }

    #[test]
    fn an_empty_directory_is_used_and_a_file_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let empty = tmp.path().join("e");
        std::fs::create_dir(&empty).unwrap();
        build(&empty, &["x"]).unwrap();
        assert!(empty.join("x").is_file());
        let file = tmp.path().join("README.md");
        std::fs::write(&file, "readme").unwrap();
        assert!(build(&file, &["x"]).is_err());
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "readme");
        for bad in [".", "..", "/", ""] {
            assert!(
                OutputDir::prepare(Path::new(bad), "--out").is_err(),
                "{bad}"
            );
        }
    }

    #[test]
    fn only_abandoned_staging_directories_are_removed() {
        let tmp = tempfile::tempdir().unwrap();
        // A killed run's (a process id that cannot run), a running one's
        // (this process) and a user's directory of the same prefix.
        let dead = tmp.path().join(".trilimb-report-dead");
        let live = tmp.path().join(".trilimb-report-live");
        let user = tmp.path().join(".trilimb-report-user");
        for d in [&dead, &live, &user] {
            std::fs::create_dir(d).unwrap();
            std::fs::write(d.join("f"), "x").unwrap();
        }
        std::fs::write(dead.join(STAGING_MARKER), i32::MAX.to_string()).unwrap();
        std::fs::write(live.join(STAGING_MARKER), std::process::id().to_string()).unwrap();
        build(&tmp.path().join("r"), &["a"]).unwrap();
        assert!(!dead.exists());
        assert!(live.join("f").is_file() && user.join("f").is_file());
    }

    #[test]
    fn an_output_file_must_be_a_file_in_an_existing_directory() {
        let tmp = tempfile::tempdir().unwrap();
        let f = tmp.path().join("s.json");
        let (one, two) = (
            b"{\"format\": \"trilimb-1\"}",
            b"{\"format\": \"trilimb-2\"}",
        );
        write_file_atomic(&f, "--out", SHARD_FILE, one).unwrap();
        write_file_atomic(&f, "--out", SHARD_FILE, two).unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), two);
        let check = |p: &Path| check_file(p, "--out", SHARD_FILE);
        assert!(check(tmp.path()).is_err());
        assert!(check(&tmp.path().join("no/s.json")).is_err());
        assert!(check(&f.join("x")).is_err());
        assert!(check(Path::new(".")).is_err());
        assert!(check(&tmp.path().join("new.json/")).is_err());
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 1);
    }

    #[test]
    fn an_existing_file_is_replaced_only_if_it_is_of_the_kind_written() {
        let tmp = tempfile::tempdir().unwrap();
        let mine = tmp.path().join("notes.txt");
        std::fs::write(&mine, "my notes").unwrap();
        let e = write_file_atomic(&mine, "--out", EXPORTED_FILE, b"x").unwrap_err();
        assert!(e.to_string().contains("refusing to replace"), "{e}");
        assert_eq!(std::fs::read_to_string(&mine).unwrap(), "my notes");
        // A mark beyond the window does not count.
        let late = tmp.path().join("late.urdf");
        let text = format!("{}trilimb export", " ".repeat(MARK_WINDOW));
        std::fs::write(&late, &text).unwrap();
        assert!(check_file(&late, "--out", EXPORTED_FILE).is_err());
        // A sweep file is not an export, nor the other way round.
        let shard = tmp.path().join("shard.json");
        std::fs::write(&shard, "{\n  \"format\": \"trilimb-sweep-2\"\n}").unwrap();
        assert!(check_file(&shard, "--out", EXPORTED_FILE).is_err());
        assert!(check_file(&shard, "--out", SHARD_FILE).is_ok());
        let urdf = tmp.path().join("limb.urdf");
        std::fs::write(&urdf, "<!-- written by `trilimb export` -->").unwrap();
        assert!(check_file(&urdf, "--out", SHARD_FILE).is_err());
        write_file_atomic(
            &urdf,
            "--out",
            EXPORTED_FILE,
            b"<!-- trilimb export, again -->",
        )
        .unwrap();
        // Nothing is left beside them.
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 4);
    }

    #[cfg(unix)]
    #[test]
    fn an_output_file_has_a_new_files_permissions_or_the_replaced_ones() {
        use std::os::unix::fs::PermissionsExt;
        let tmp = tempfile::tempdir().unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o7777;
        // What the umask leaves of 0666, as any program's new file has.
        let plain = tmp.path().join("plain");
        std::fs::File::create(&plain).unwrap();
        let new = tmp.path().join("new.urdf");
        write_file_atomic(&new, "--out", EXPORTED_FILE, b"trilimb export").unwrap();
        assert_eq!(mode(&new), mode(&plain));
        std::fs::set_permissions(&new, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_file_atomic(&new, "--out", EXPORTED_FILE, b"trilimb export 2").unwrap();
        assert_eq!(mode(&new), 0o640);
    }
}
