//! Rules of the code's structure that a reviewer would otherwise have to
//! remember: consumers choose engines by what they can do, never by name
//! (docs/backends.md, "Engines as plug-ins"), and a function holds one idea
//! (README.md, "What is here").

use std::path::{Path, PathBuf};

/// The crates that consume engines, whose code must not name one.
const CONSUMERS: &[&str] = &[
    "analysis/src",
    "commands/src",
    "reports/src",
    "src",
    "serve/src",
    "python/src",
];

/// Files that may name engines, with the reason.
const MAY_NAME: &[(&str, Option<&str>, &str)] = &[
    ("reports/src/mujoco.rs", None, "MuJoCo's own report section"),
    (
        "reports/src/opensim.rs",
        None,
        "OpenSim's own report section",
    ),
    (
        "commands/src/bench.rs",
        Some("newton-euler"),
        "EXP2_GOALS: LSODA's measured times on that engine's equations (issue 15), data about it, not a choice of engines",
    ),
];

/// Every crate's code, whose functions [`long_functions`] measures.
const CRATES: &[&str] = &[
    "muscles/src",
    "backends/src",
    "analysis/src",
    "commands/src",
    "reports/src",
    "src",
    "serve/src",
    "python/src",
];

/// The most lines a function may have (its signature to its closing brace)
/// without saying why.
const MAX_FUNCTION_LINES: usize = 120;

/// The comment, among those just above a longer function, that says why it
/// stays whole.
const LONG_BECAUSE: &str = "// Long because:";

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The string literals of a line of code (escapes kept as written).
fn literals(line: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let b = line.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'"' {
            let start = i + 1;
            let mut j = start;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            out.push(&line[start..j.min(b.len())]);
            i = j + 1;
        } else if b[i] == b'\'' && i + 2 < b.len() && b[i + 2] == b'\'' {
            // A char literal such as '"'.
            i += 3;
        } else {
            i += 1;
        }
    }
    out
}

/// `(file, line, literal)` for every literal in the consumers' code (not
/// comments, not test modules) that is an engine's name or a variant of
/// one (`newton-euler@method=bdf`).
fn named_engines(root: &Path) -> Vec<(String, usize, String)> {
    let names: Vec<&str> = trilimb_backends::engines::REGISTRY
        .iter()
        .map(|r| r.name)
        .collect();
    let mut files = Vec::new();
    for dir in CONSUMERS {
        rust_files(&root.join(dir), &mut files);
    }
    let mut found = Vec::new();
    for file in files {
        let rel = file
            .strip_prefix(root)
            .expect("under the root")
            .to_string_lossy()
            .replace('\\', "/");
        let text = std::fs::read_to_string(&file).expect("readable source");
        for (k, line) in text.lines().enumerate() {
            let code = line.trim_start();
            if code.starts_with("#[cfg(test)]") {
                break;
            }
            if code.starts_with("//") {
                continue;
            }
            for lit in literals(line) {
                let Some(name) = names
                    .iter()
                    .find(|n| lit == **n || lit.starts_with(&format!("{n}@")))
                else {
                    continue;
                };
                let allowed = MAY_NAME
                    .iter()
                    .any(|(f, n, _)| *f == rel && n.is_none_or(|n| n == *name));
                if !allowed {
                    found.push((rel.clone(), k + 1, lit.to_string()));
                }
            }
        }
    }
    found
}

/// `(file, line, name, lines)` for every function in `dirs` under `root`
/// (not in test modules) longer than [`MAX_FUNCTION_LINES`] with no
/// [`LONG_BECAUSE`] comment among the comments and attributes just above
/// it. A function ends at the first `}` indented as its `fn` is, as
/// rustfmt writes it.
fn long_functions(root: &Path, dirs: &[&str]) -> Vec<(String, usize, String, usize)> {
    let mut files = Vec::new();
    for dir in dirs {
        rust_files(&root.join(dir), &mut files);
    }
    files.sort();
    let mut found = Vec::new();
    for file in files {
        let rel = file
            .strip_prefix(root)
            .expect("under the root")
            .to_string_lossy()
            .replace('\\', "/");
        let text = std::fs::read_to_string(&file).expect("readable source");
        let lines: Vec<&str> = text.lines().collect();
        let end = lines
            .iter()
            .position(|l| l.trim_start().starts_with("#[cfg(test)]"))
            .unwrap_or(lines.len());
        for k in 0..end {
            let Some((indent, name)) = function_start(lines[k]) else {
                continue;
            };
            // A declaration without a body (a trait's) ends with `;`
            // before any `{`.
            let Some(open) = (k..end).find(|&j| lines[j].contains('{') || lines[j].ends_with(';'))
            else {
                continue;
            };
            if !lines[open].contains('{') || lines[open].trim_end().ends_with('}') {
                continue;
            }
            let close = format!("{}}}", " ".repeat(indent));
            let Some(last) = (open + 1..end).find(|&j| lines[j].trim_end() == close) else {
                continue;
            };
            let length = last - k + 1;
            let reasoned = lines[..k]
                .iter()
                .rev()
                .take_while(|l| {
                    let l = l.trim_start();
                    l.starts_with("//") || l.starts_with("#[")
                })
                .any(|l| l.contains(LONG_BECAUSE));
            if length > MAX_FUNCTION_LINES && !reasoned {
                found.push((rel.clone(), k + 1, name, length));
            }
        }
    }
    found
}

/// The indent and name of a line that starts a function.
fn function_start(line: &str) -> Option<(usize, String)> {
    let code = line.trim_start();
    let indent = line.len() - code.len();
    let mut rest = code;
    for prefix in [
        "pub(crate) ",
        "pub(super) ",
        "pub ",
        "const ",
        "async ",
        "unsafe ",
    ] {
        rest = rest.strip_prefix(prefix).unwrap_or(rest);
    }
    let rest = rest.strip_prefix("fn ")?;
    let name: String = rest
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    (!name.is_empty()).then_some((indent, name))
}

#[test]
fn no_function_is_long_without_a_reason() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let found = long_functions(root, CRATES);
    assert!(
        found.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines: split each into functions of one idea, or \
         say above it why it stays whole (`{LONG_BECAUSE} …`, README.md, \"What is here\"):\n{}",
        found
            .iter()
            .map(|(f, l, name, n)| format!("  {f}:{l}: {name} ({n} lines)"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn the_length_check_finds_a_long_function() {
    // The check itself can fail: a long function is found, the same with
    // its reason is not, and neither is a trait's declaration, a short
    // function or one in a test module.
    let dir = std::env::temp_dir().join(format!("trilimb-length-{}", std::process::id()));
    let src = dir.join("src");
    std::fs::create_dir_all(&src).unwrap();
    let body = "    let x = 1;\n".repeat(MAX_FUNCTION_LINES);
    std::fs::write(
        src.join("lib.rs"),
        format!(
            "trait T {{\n    fn declared(&self)\n        -> u8;\n}}\n\
             pub fn long() {{\n{body}}}\n\
             /// Documented.\n{LONG_BECAUSE} a table.\n#[inline]\nfn reasoned() {{\n{body}}}\n\
             fn short() {{ }}\n\
             #[cfg(test)]\nmod tests {{\n    fn in_test() {{\n{body}    }}\n}}\n"
        ),
    )
    .unwrap();
    let found = long_functions(&dir, &["src"]);
    std::fs::remove_dir_all(&dir).unwrap();
    let names: Vec<(&str, usize)> = found.iter().map(|f| (f.2.as_str(), f.1)).collect();
    assert_eq!(names, [("long", 5)], "{found:?}");
}

#[test]
fn no_consumer_names_an_engine() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let found = named_engines(root);
    assert!(
        found.is_empty(),
        "consumers name engines (choose them by capability: trilimb_backends::engines_with, \
         or use REFERENCE for the reference):\n{}",
        found
            .iter()
            .map(|(f, l, s)| format!("  {f}:{l}: \"{s}\""))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn the_engine_name_check_finds_a_named_engine() {
    // The check itself can fail: a literal naming an engine, and one
    // naming a variant, are found; a comment and a longer word are not.
    let dir = std::env::temp_dir().join(format!("trilimb-structure-{}", std::process::id()));
    let src = dir.join("src");
    std::fs::create_dir_all(&src).unwrap();
    std::fs::write(
        src.join("lib.rs"),
        "// \"rapier-impulse\" in a comment\nlet a = [\"newton-euler\", \"x\"];\nlet b = \"rapier-multibody@dt=0.01\";\nlet c = \"reduced coordinates\";\n#[cfg(test)]\nmod tests { const X: &str = \"mujoco\"; }\n",
    )
    .unwrap();
    let found = named_engines(&dir);
    std::fs::remove_dir_all(&dir).unwrap();
    let lines: Vec<usize> = found.iter().map(|f| f.1).collect();
    assert_eq!(lines, [2, 3], "{found:?}");
}
