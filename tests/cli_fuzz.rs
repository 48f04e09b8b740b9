//! Command-line fuzzing: thousands of generated argument vectors for every
//! subcommand and option, each run through the binary under a wall-time
//! cap. Every one must end within the cap with exit 0, 2 or 3 — never a
//! signal, a panic or exit 1 —, print nothing on stdout when it fails, and
//! leave every file that was in its directory before byte-identical; the
//! only new paths it may leave are the output it was asked to write.
//!
//! A vector is a quick, valid command with one to three of its arguments
//! replaced by hostile values of the argument's kind (numbers, counts,
//! names, lists, paths), or an option added that it does not take. The
//! generator is seeded, so a failure names a vector that can be rerun.

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use trilimb_backends::scenario::SplitMix64;

/// Vectors per run; CI runs them all.
const VECTORS: usize = 2000;
/// Wall-time cap of one vector: a vector still running then is a hang.
const CAP: Duration = Duration::from_secs(30);

/// Hostile values by the kind of argument they replace.
const NUMBERS: &[&str] = &[
    "0", "-0", "-1", "NaN", "nan", "inf", "-inf", "1e308", "-1e308", "1e-308", "1e15", "1e999", "",
    "abc", "0x10", "1,2", "٣", "1e-12", "  ",
];
const COUNTS: &[&str] = &[
    "0",
    "-1",
    "1e15",
    "1000000000000000",
    "18446744073709551616",
    "4294967296",
    "100000001",
    "2001",
    "",
    "x",
    "NaN",
    "2",
];
const NAMES: &[&str] = &[
    "",
    "nope",
    "ÄÖÜ",
    "🦀",
    "a\u{202e}b",
    "all",
    "../../etc/passwd",
    "-",
    "--",
    "reduced",
    "medium",
    "balanced",
];
const DEGREES: &[&str] = &[
    "",
    ",",
    "1,2",
    "nan,1,2",
    "1e308,0,0",
    "inf,inf,inf",
    "180,180",
    "180;180;180",
    "180,180,180,180",
    "-720,0,720",
    "0,0,0",
    "90,270,90",
    "180",
];
const VARIANTS: &[&str] = &[
    "",
    ",",
    "@",
    "reduced@",
    "reduced@rtol",
    "reduced@rtol=",
    "reduced@rtol=nan",
    "reduced@rtol=10",
    "reduced@rtol=1e-300",
    "rapier-impulse@substeps=1e9",
    "rapier-impulse@substeps=2.5",
    "rapier-impulse@substeps=0",
    "rapier-multibody@dt=1e-12",
    "rapier-multibody@dt=1e300",
    "newton-euler@ks=-1",
    "newton-euler@kd=inf",
    "reduced@bogus=1",
    "nope",
    "reduced@atol=0",
    "reduced,reduced",
    "newton-euler@ks=0,kd=0",
    "reduced@method=bdf",
    "newton-euler@method=rodas5p",
    "reduced@method=rk4",
    "reduced@method=",
    "reduced@method=1e-6",
    "rapier-impulse@method=bdf",
];
const METHODS: &[&str] = &[
    "dopri5", "tsit45", "bdf", "esdirk34", "tr-bdf2", "rodas5p", "", "rk4", "BDF", "tr_bdf2", "🦀",
];
const PARAMS: &[&str] = &[
    "",
    "=",
    "x=1",
    "muscles.kpe=nan:1:3",
    "muscles.kpe=1:2:0",
    "muscles.kpe=1:2:1e9",
    "muscles.kpe=0.1:0.2:1000000",
    "model.mass=1e308",
    "model.mass=-1",
    "nope.field=1:2:2",
    "muscles.kpe=0.1:0.2:2",
    "muscles.kpe=2:3",
    "muscles.Fmax[7]=1",
];
const SHARDS: &[&str] = &[
    "0/0",
    "1/0",
    "2/1",
    "-1/3",
    "1/18446744073709551616",
    "a/b",
    "1/3",
    "",
    "1/",
    "/",
];
const AIMS: &[&str] = &[
    "",
    "effort",
    "effort:nan",
    "effort:-1",
    "cocontraction=2",
    "cocontraction=nan",
    "stiffness=-1",
    "damping=1e308",
    "bogus",
    "least-cocontraction:inf",
    "stiffness=",
];
/// Scenario names and files (relative to the vector's directory).
const SCENARIOS: &[&str] = &[
    "",
    "nope",
    "fig3",
    "exp1",
    "🦀",
    "-",
    "empty.toml",
    "binary.toml",
    "pipe",
    "foreign",
    "missing.toml",
    "shard.json",
];

/// Paths to read, relative to the vector's directory unless absolute.
const INPUTS: &[&str] = &[
    "",
    ".",
    "..",
    "/",
    "missing/x.json",
    "foreign",
    "foreign/thesis.tex",
    "foreign/thesis.tex/child",
    "pipe",
    "empty.toml",
    "binary.toml",
    "README.md",
    "shard.json",
    "/proc/nonexistent/x",
];

/// Paths to write one file to. The existing regular files among them are
/// foreign (none is an output of the command's kind, which it may rightly
/// replace), so they must be refused and left as they were.
const OUTPUTS: &[&str] = &[
    "README.md",
    "empty.toml",
    "binary.toml",
    "foreign/thesis.tex",
    "",
    ".",
    "..",
    "/",
    "missing/x.json",
    "foreign",
    "foreign/",
    "foreign/thesis.tex/child",
    "pipe",
    "pipe/x",
    "/proc/nonexistent/x",
    "new.json",
    "new.json/",
];

/// Report directories, all of which must be refused before any work: a
/// directory of foreign files, existing files, special files.
const REPORT_DIRS: &[&str] = &[
    "",
    ".",
    "..",
    "/",
    "foreign",
    "foreign/",
    "foreign/thesis.tex",
    "foreign/thesis.tex/child",
    "README.md",
    "empty.toml",
    "pipe",
    "/proc/nonexistent/x",
];

/// The kind of an argument's value.
#[derive(Clone, Copy)]
enum Kind {
    Number,
    Count,
    Name,
    Degrees,
    Variants,
    Param,
    Shard,
    Aim,
    Method,
    Scenario,
    /// A path to read.
    Input,
    /// A path to write (a new one may be created there).
    Output,
    /// A report directory that must be refused.
    ReportDir,
}

impl Kind {
    fn pool(self) -> &'static [&'static str] {
        match self {
            Kind::Number => NUMBERS,
            Kind::Count => COUNTS,
            Kind::Name => NAMES,
            Kind::Degrees => DEGREES,
            Kind::Variants => VARIANTS,
            Kind::Param => PARAMS,
            Kind::Shard => SHARDS,
            Kind::Aim => AIMS,
            Kind::Method => METHODS,
            Kind::Scenario => SCENARIOS,
            Kind::Input => INPUTS,
            Kind::Output => OUTPUTS,
            Kind::ReportDir => REPORT_DIRS,
        }
    }
}

/// A subcommand: a quick valid argument vector (`{out}` marks a fresh
/// output path, `{shard}` a valid shard file), and the arguments a vector
/// may replace — the positional scenario or an option with its value kind.
struct Subcommand {
    base: &'static [&'static str],
    slots: &'static [(&'static str, Kind)],
}

const SUBCOMMANDS: &[Subcommand] = &[
    Subcommand {
        base: &["list"],
        slots: &[],
    },
    Subcommand {
        base: &[
            "simulate",
            "fig3",
            "--backend",
            "reduced",
            "--duration",
            "0.5",
            "--json",
        ],
        slots: &[
            ("", Kind::Scenario),
            ("--backend", Kind::Name),
            ("--condition", Kind::Name),
            ("--duration", Kind::Number),
            ("--method", Kind::Method),
        ],
    },
    Subcommand {
        base: &[
            "compare",
            "fig3",
            "--backends",
            "reduced,newton-euler",
            "--duration",
            "0.5",
            "--json",
        ],
        slots: &[
            ("", Kind::Scenario),
            ("--backends", Kind::Variants),
            ("--duration", Kind::Number),
            ("--tolerances", Kind::Input),
        ],
    },
    Subcommand {
        base: &["equilibria", "fig4", "--json"],
        slots: &[("", Kind::Scenario), ("--condition", Kind::Name)],
    },
    Subcommand {
        base: &["linearize", "fig3", "--json"],
        slots: &[
            ("", Kind::Scenario),
            ("--condition", Kind::Name),
            ("--at", Kind::Degrees),
        ],
    },
    Subcommand {
        base: &[
            "basins",
            "fig4",
            "--condition",
            "balanced",
            "--grid",
            "0",
            "--samples",
            "4",
            "--max-duration",
            "2",
            "--json",
        ],
        slots: &[
            ("", Kind::Scenario),
            ("--condition", Kind::Name),
            ("--backend", Kind::Name),
            ("--grid", Kind::Count),
            ("--samples", Kind::Count),
            ("--axes", Kind::Degrees),
            ("--fixed", Kind::Degrees),
            ("--seed", Kind::Count),
            ("--max-duration", Kind::Number),
            ("--rtol", Kind::Number),
            ("--method", Kind::Method),
            ("--safety", Kind::Number),
        ],
    },
    Subcommand {
        base: &["statics", "--target", "180,180,180", "--json"],
        slots: &[
            ("--target", Kind::Degrees),
            ("--scenario", Kind::Scenario),
            ("--aim", Kind::Aim),
            ("--margin", Kind::Number),
        ],
    },
    Subcommand {
        base: &["statics-map", "--grid", "2", "--json"],
        slots: &[
            ("--scenario", Kind::Scenario),
            ("--fixed", Kind::Degrees),
            ("--grid", Kind::Count),
            ("--margin", Kind::Number),
        ],
    },
    Subcommand {
        base: &[
            "sweep",
            "fig3",
            "--param",
            "muscles.kpe=0.1:0.2:2",
            "--out",
            "{out}",
        ],
        slots: &[
            ("", Kind::Scenario),
            ("--backend", Kind::Name),
            ("--param", Kind::Param),
            ("--shard", Kind::Shard),
            ("--method", Kind::Method),
            ("--out", Kind::Output),
        ],
    },
    Subcommand {
        base: &["merge", "{shard}", "--out", "{out}"],
        slots: &[("", Kind::Input), ("--out", Kind::Output)],
    },
    Subcommand {
        base: &["export", "fig3", "--format", "urdf", "--out", "{out}"],
        slots: &[
            ("", Kind::Scenario),
            ("--format", Kind::Name),
            ("--out", Kind::Output),
        ],
    },
    // Long commands: only their failures are fuzzed (every hostile value
    // of these slots is refused before any work), and the options they do
    // not take.
    Subcommand {
        base: &["report", "--quick", "--out", "foreign"],
        slots: &[("--out", Kind::ReportDir)],
    },
    Subcommand {
        base: &["bench", "--quick", "--nope"],
        slots: &[],
    },
    // A server runs until stopped (tests/cli.rs starts and stops it).
    Subcommand {
        base: &["serve", "fig4", "--port", "0", "--nope"],
        slots: &[
            ("", Kind::Scenario),
            ("--host", Kind::Name),
            ("--port", Kind::Count),
        ],
    },
];

fn pick<'a, T>(rng: &mut SplitMix64, items: &'a [T]) -> &'a T {
    &items[(rng.next_f64() * items.len() as f64) as usize % items.len()]
}

/// A vector's directory, laid out with the same foreign files every time.
fn lay_out(dir: &Path) {
    std::fs::create_dir_all(dir.join("foreign")).unwrap();
    std::fs::write(dir.join("foreign/thesis.tex"), "\\section{Mine}\n").unwrap();
    std::fs::write(dir.join("README.md"), "not a report\n").unwrap();
    std::fs::write(dir.join("empty.toml"), "").unwrap();
    std::fs::write(dir.join("binary.toml"), [0xff, 0xfe, 0x00, 0x9f]).unwrap();
    let shard = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["sweep", "fig3", "--param", "muscles.kpe=0.1:0.2:2", "--out"])
        .arg(dir.join("shard.json"))
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(shard.success());
    #[cfg(unix)]
    {
        let c = std::ffi::CString::new(dir.join("pipe").as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    }
}

/// Every path below `dir` with its contents (`None` for a directory or a
/// special file), without following links.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let t = e.file_type().unwrap();
            let rel = e.path().strip_prefix(dir).unwrap().to_path_buf();
            if t.is_dir() {
                stack.push(e.path());
                out.insert(rel, None);
            } else if t.is_file() {
                out.insert(rel, Some(std::fs::read(e.path()).unwrap()));
            } else {
                out.insert(rel, None);
            }
        }
    }
    out
}

/// A generated vector: its arguments, and the output paths it may create.
struct Vector {
    args: Vec<OsString>,
    outputs: Vec<PathBuf>,
}

fn value_of(kind: Kind, rng: &mut SplitMix64, dir: &Path) -> (OsString, Option<PathBuf>) {
    match kind {
        Kind::Input | Kind::Output | Kind::ReportDir => {
            // Sometimes a path that is not UTF-8.
            if !matches!(kind, Kind::ReportDir) && rng.next_f64() < 0.08 {
                #[cfg(unix)]
                {
                    use std::os::unix::ffi::OsStringExt;
                    let mut bytes = dir.as_os_str().as_encoded_bytes().to_vec();
                    bytes.extend_from_slice(b"/\xff\xfe.json");
                    let p = PathBuf::from(OsString::from_vec(bytes));
                    return (p.clone().into_os_string(), Some(p));
                }
            }
            let v = *pick(rng, kind.pool());
            let p = if v.starts_with('/') || v.is_empty() {
                PathBuf::from(v)
            } else {
                dir.join(v)
            };
            (p.clone().into_os_string(), Some(p))
        }
        _ => (OsString::from(*pick(rng, kind.pool())), None),
    }
}

fn generate(rng: &mut SplitMix64, dir: &Path) -> Vector {
    let sub = pick(rng, SUBCOMMANDS);
    let fresh = dir.join("new-output.json");
    let mut outputs = vec![fresh.clone()];
    let mut args: Vec<OsString> = sub
        .base
        .iter()
        .map(|a| match *a {
            "{out}" => fresh.clone().into_os_string(),
            "{shard}" => dir.join("shard.json").into_os_string(),
            a => OsString::from(a),
        })
        .collect();
    let changes = 1 + (rng.next_f64() * 3.0) as usize;
    for _ in 0..changes {
        if sub.slots.is_empty() || rng.next_f64() < 0.05 {
            // An option the command does not take, or a stray positional.
            args.push(OsString::from(*pick(
                rng,
                &["--frobnicate", "-x", "extra", "--json=1"],
            )));
            continue;
        }
        let (flag, kind) = *pick(rng, sub.slots);
        let (value, path) = value_of(kind, rng, dir);
        if let Some(p) = path
            && matches!(kind, Kind::Output)
        {
            outputs.push(p);
        }
        if flag.is_empty() {
            // The positional: the first argument after the subcommand
            // that is not an option.
            args[1] = value;
        } else if let Some(i) = args.iter().position(|a| a == flag) {
            args[i + 1] = value;
        } else {
            args.push(OsString::from(flag));
            args.push(value);
        }
    }
    Vector { args, outputs }
}

/// Runs one vector under the cap: (exit code or signal, stdout, stderr).
fn run(v: &Vector, dir: &Path) -> Result<(Option<i32>, Vec<u8>, String), String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(&v.args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    let start = Instant::now();
    // Read the pipes on their own threads so that a chatty child cannot
    // block on a full pipe while we wait.
    let mut so = child.stdout.take().unwrap();
    let mut se = child.stderr.take().unwrap();
    let out_t = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut so, &mut b).ok();
        b
    });
    let err_t = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut se, &mut b).ok();
        b
    });
    loop {
        if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
            let stdout = out_t.join().unwrap();
            let stderr = String::from_utf8_lossy(&err_t.join().unwrap()).into_owned();
            #[cfg(unix)]
            if let Some(sig) = std::os::unix::process::ExitStatusExt::signal(&status) {
                return Err(format!("killed by signal {sig}: {stderr}"));
            }
            return Ok((status.code(), stdout, stderr));
        }
        if start.elapsed() > CAP {
            child.kill().ok();
            child.wait().ok();
            return Err(format!("still running after {CAP:?}"));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Runs vectors `range` of the seeded sequence in `dir`; returns failures.
fn fuzz(dir: &Path, seed: u64, count: usize) -> (Vec<String>, BTreeMap<i32, usize>) {
    lay_out(dir);
    let before = snapshot(dir);
    let mut rng = SplitMix64::new(seed);
    let mut failures = Vec::new();
    let mut codes = BTreeMap::new();
    for i in 0..count {
        let v = generate(&mut rng, dir);
        let shown = format!("seed {seed} vector {i}: trilimb {:?}", v.args);
        match run(&v, dir) {
            Err(why) => failures.push(format!("{shown}: {why}")),
            Ok((code, stdout, stderr)) => {
                let code = code.unwrap_or(-1);
                *codes.entry(code).or_insert(0) += 1;
                // Exit 3 is `compare --check`'s alone (a backend graded fail).
                let check = v
                    .args
                    .first()
                    .is_some_and(|a| a.to_str() == Some("compare"))
                    && v.args.iter().any(|a| a.to_str() == Some("--check"));
                let allowed: &[i32] = if check { &[0, 2, 3] } else { &[0, 2] };
                if !allowed.contains(&code) {
                    failures.push(format!("{shown}: exit {code}: {stderr}"));
                } else if code != 0 && !stdout.is_empty() {
                    failures.push(format!("{shown}: exit {code} with output on stdout"));
                }
                if stderr.contains("panicked") {
                    failures.push(format!("{shown}: panicked: {stderr}"));
                }
            }
        }
        // Every file that was there is as it was; new paths are only the
        // outputs it was given (each removed again for the next vector).
        let after = snapshot(dir);
        for (p, content) in &before {
            if after.get(p) != Some(content) {
                failures.push(format!("{shown}: changed or removed {}", p.display()));
            }
        }
        for p in after.keys().filter(|p| !before.contains_key(*p)) {
            let full = dir.join(p);
            let allowed = v.outputs.iter().any(|o| full.starts_with(o));
            if !allowed {
                failures.push(format!("{shown}: left {}", p.display()));
            }
            if full.is_dir() {
                std::fs::remove_dir_all(&full).ok();
            } else {
                std::fs::remove_file(&full).ok();
            }
        }
        if failures.len() > 20 {
            break;
        }
    }
    (failures, codes)
}

#[test]
fn generated_argument_vectors_end_cleanly_and_touch_no_foreign_file() {
    let started = Instant::now();
    let workers = 2;
    let dirs: Vec<_> = (0..workers).map(|_| tempfile::tempdir().unwrap()).collect();
    let results: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = dirs
            .iter()
            .enumerate()
            .map(|(w, d)| s.spawn(move || fuzz(d.path(), 1000 + w as u64, VECTORS / workers)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut codes = BTreeMap::new();
    let mut failures = Vec::new();
    for (f, c) in results {
        failures.extend(f);
        for (k, v) in c {
            *codes.entry(k).or_insert(0) += v;
        }
    }
    eprintln!(
        "{VECTORS} vectors in {:.1} s, exit codes {codes:?}",
        started.elapsed().as_secs_f64()
    );
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    // The generator reaches both outcomes (about 1 in 20 succeeds: most
    // vectors hold a hostile value, and every foreign output is refused).
    assert!(
        codes.get(&0).copied().unwrap_or(0) > VECTORS / 25,
        "{codes:?}"
    );
    assert!(
        codes.get(&2).copied().unwrap_or(0) > VECTORS / 2,
        "{codes:?}"
    );
}
