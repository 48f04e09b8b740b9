//! Thousands of mutated scenario files: the loader never panics, every error
//! names the file, and the binary exits 0 or 2 with a one-line error.

use trilimb_backends::scenario::{BUILTIN, Scenario, SplitMix64};

/// Replacement values that hostile files carry.
const VALUES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e308",
    "-1e308",
    "1e-320",
    "\"pi\"",
    "\"pie\"",
    "\"1/0\"",
    "\"\"",
    "[]",
    "[1, 2]",
    "true",
    "{}",
    "\"0.5*pi\"",
    "99999999999999999999",
];

fn pick<'a, T>(rng: &mut SplitMix64, items: &'a [T]) -> &'a T {
    &items[(rng.next_f64() * items.len() as f64) as usize % items.len()]
}

/// One deterministic mutation of `text`.
fn mutate(text: &str, rng: &mut SplitMix64) -> Vec<u8> {
    mutate_naming(text, rng).0
}

/// One deterministic mutation of `text`, with the key an error about it
/// must name, when the mutation is to one key's value (or adds one).
fn mutate_naming(text: &str, rng: &mut SplitMix64) -> (Vec<u8>, Option<String>) {
    let lines: Vec<&str> = text.lines().collect();
    let k = (rng.next_f64() * lines.len() as f64) as usize % lines.len();
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    match (rng.next_f64() * 7.0) as usize {
        // A value replaced.
        0 | 1 => {
            if let Some((key, _)) = lines[k].split_once('=') {
                out[k] = format!("{key}= {}", pick(rng, VALUES));
                // A line inside a multi-line array has no key of its own.
                let key = key.trim();
                let bare = key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
                return (out.join("\n").into_bytes(), bare.then(|| key.to_string()));
            }
        }
        // A line dropped or duplicated.
        2 => {
            out.remove(k);
        }
        3 => out.insert(k, lines[k].to_string()),
        // An unknown key.
        4 => {
            out.insert(k, "frobnicate = 1".into());
            return (out.join("\n").into_bytes(), Some("frobnicate".into()));
        }
        // Truncated at a random byte.
        5 => {
            let cut = (rng.next_f64() * text.len() as f64) as usize;
            return (text.as_bytes()[..cut].to_vec(), None);
        }
        // Random bytes (often not UTF-8).
        _ => {
            let mut bytes = text.as_bytes().to_vec();
            for _ in 0..3 {
                let at = (rng.next_f64() * bytes.len() as f64) as usize % bytes.len();
                bytes[at] = (rng.next_f64() * 256.0) as u8;
            }
            return (bytes, None);
        }
    }
    (out.join("\n").into_bytes(), None)
}

#[test]
fn thousands_of_mutated_scenarios_never_panic_and_errors_name_the_file() {
    let mut rng = SplitMix64::new(7);
    let mut rejected = 0;
    let (mut named, mut unnamed) = (0, Vec::new());
    for i in 0..3000 {
        let (name, text) = pick(&mut rng, BUILTIN);
        let (bytes, key) = mutate_naming(text, &mut rng);
        let origin = format!("mutant-{i}-{name}.toml");
        let result = std::panic::catch_unwind(|| match String::from_utf8(bytes.clone()) {
            Ok(t) => Scenario::from_toml(&t, &origin)
                .map(|_| ())
                .map_err(|e| e.to_string()),
            Err(_) => Err(format!("{origin}: not UTF-8")),
        });
        match result {
            Err(_) => panic!(
                "the loader panicked on mutant {i} of {name}:\n{}",
                String::from_utf8_lossy(&bytes)
            ),
            Ok(Err(message)) => {
                rejected += 1;
                assert!(message.starts_with(&origin), "mutant {i}: {message}");
                assert!(
                    !message.contains('\n'),
                    "mutant {i}: not one line: {message}"
                );
                if let Some(key) = &key {
                    named += 1;
                    if !message.contains(key.as_str()) {
                        unnamed.push(format!("mutant {i} ({key}): {message}"));
                    }
                }
            }
            Ok(Ok(())) => {}
        }
    }
    assert!(
        rejected > 1000,
        "only {rejected} of 3000 mutants were rejected"
    );
    // An error about one key's value names that key.
    assert!(named > 500, "only {named} single-key errors");
    assert!(
        unnamed.is_empty(),
        "{} errors do not name their key:\n{}",
        unnamed.len(),
        unnamed.join("\n")
    );
}

#[test]
fn the_binary_exits_0_or_2_on_mutated_scenarios() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = SplitMix64::new(11);
    for i in 0..150 {
        let text = BUILTIN.iter().find(|(n, _)| *n == "exp1").unwrap().1;
        let path = dir.path().join(format!("m{i}.toml"));
        std::fs::write(&path, mutate(text, &mut rng)).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
            .args([
                "simulate",
                path.to_str().unwrap(),
                "--backend",
                "all",
                "--duration",
                "0.05",
                "--json",
            ])
            .output()
            .unwrap();
        let code = out.status.code();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            code == Some(0) || code == Some(2),
            "mutant {i}: exit {code:?}: {stderr}"
        );
        if code == Some(2) {
            assert!(out.stdout.is_empty(), "mutant {i} wrote output");
            assert_eq!(stderr.trim_end().lines().count(), 1, "mutant {i}: {stderr}");
        } else {
            serde_json::from_slice::<serde_json::Value>(&out.stdout).expect("valid JSON");
        }
    }
}
