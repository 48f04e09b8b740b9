//! The project explains itself through its own files: every repository path
//! the README and `docs/` quote (`backends/src/engines/reduced/mod.rs`,
//! `scripts/setup-mujoco.sh`) exists, so a file that moves takes its
//! citations with it.

use std::path::Path;

/// The quoted paths of `text`: backticked, with a folder, ending in a
/// source or document suffix or in `/`.
fn quoted_paths(text: &str) -> Vec<&str> {
    const SUFFIXES: [&str; 7] = [".rs", ".toml", ".md", ".py", ".sh", ".mjs", "/"];
    text.split('`')
        .skip(1)
        .step_by(2)
        .filter(|s| {
            s.contains('/')
                && !s.contains(' ')
                && !s.starts_with('/')
                && !s.starts_with("http")
                && !s.starts_with("..")
                && s.chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_alphanumeric() || c == '.')
                && SUFFIXES.iter().any(|x| s.ends_with(x))
        })
        .collect()
}

#[test]
fn every_path_the_docs_quote_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = vec![root.join("README.md")];
    for entry in std::fs::read_dir(root.join("docs")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "md") {
            files.push(p);
        }
    }
    // What is generated, not kept (`reports/out/`, `.browser/`): the
    // .gitignore's folders, absent from a fresh clone.
    let ignored: Vec<String> = std::fs::read_to_string(root.join(".gitignore"))
        .unwrap()
        .lines()
        .map(|l| {
            l.trim()
                .trim_start_matches('/')
                .trim_end_matches('/')
                .to_string()
        })
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    let generated = |path: &str| {
        ignored
            .iter()
            .any(|i| path == i || path.starts_with(&format!("{i}/")))
    };
    let (mut checked, mut missing) = (0, Vec::new());
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for path in quoted_paths(&text) {
            if generated(path) {
                continue;
            }
            checked += 1;
            // A path is the repository's, or relative to the document.
            let here = file.parent().unwrap().join(path);
            if !root.join(path).exists() && !here.exists() {
                missing.push(format!("{}: `{path}`", file.display()));
            }
        }
    }
    assert!(checked > 50, "only {checked} quoted paths found");
    assert!(
        missing.is_empty(),
        "quoted but missing:\n{}",
        missing.join("\n")
    );
}

#[test]
fn the_path_filter_keeps_paths_and_drops_commands() {
    let text = "see `docs/model.md`, `muscles/src/`, `cargo run --release`, \
                `/tmp/x.rs`, `a = b/c.rs` and `https://x.org/y.md`";
    assert_eq!(quoted_paths(text), ["docs/model.md", "muscles/src/"]);
}
