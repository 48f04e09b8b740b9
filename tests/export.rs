//! `trilimb export` (docs/backends.md, "Exporting the limb"): every built-in
//! scenario's limb written in every format an engine of this build writes,
//! and the URDF loaded by Pinocchio, whose mass matrix and gravity torques
//! at random postures must be the reference's — an independent check of
//! `reduced`'s dynamics by a library no one here wrote. Bad output paths
//! and formats no engine writes are exit 2 with nothing written.

mod common;

use std::path::{Path, PathBuf};
use trilimb_backends::scenario::{Scenario, builtin_names};
use trilimb_backends::{ExportFormat, PathKind, all_backends};

/// A fresh scratch directory for one test.
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("trilimb-export-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The engine of this build that writes `format`, if any: the first of
/// the registry that declares it, as `export` picks it.
fn writer(format: ExportFormat) -> Option<Box<dyn trilimb_backends::Backend>> {
    all_backends()
        .into_iter()
        .find(|b| b.capabilities().exports.contains(&format))
}

/// The values of attribute `attr` on every `<tag …>` element of `xml`.
fn attributes(xml: &str, tag: &str, attr: &str) -> Vec<String> {
    xml.match_indices(&format!("<{tag} "))
        .filter_map(|(i, _)| {
            let element = &xml[i..i + xml[i..].find('>')?];
            let key = format!(" {attr}=\"");
            let start = element.find(&key)? + key.len();
            let end = start + element[start..].find('"')?;
            Some(element[start..end].to_string())
        })
        .collect()
}

#[test]
fn every_built_in_scenario_exports_in_every_format_an_engine_writes() {
    let dir = scratch("all");
    for name in builtin_names() {
        let sc = Scenario::builtin(name).unwrap();
        for format in ExportFormat::ALL {
            let out = dir.join(format!("{name}.{}", format.extension()));
            let out_s = out.to_str().unwrap();
            let (code, stdout, stderr) = common::trilimb(&[
                "export",
                name,
                "--format",
                format.as_str(),
                "--out",
                out_s,
                "--json",
            ]);
            let Some(engine) = writer(format) else {
                // Refused as bad input, naming how to get a writer.
                assert_eq!(code, 2, "{name} {format}: {stderr}");
                assert!(
                    stderr.contains("no engine of this build writes it"),
                    "{stderr}"
                );
                assert!(!out.exists(), "{name} {format}: nothing is written");
                continue;
            };
            if engine.capabilities().check_model(sc.model()).is_err() {
                // A limb the writer cannot build (muscles it cannot hold).
                assert_eq!(code, 2, "{name} {format}: {stderr}");
                assert!(stderr.contains("not supported"), "{stderr}");
                assert!(!out.exists(), "{name} {format}: nothing is written");
                continue;
            }
            assert_eq!(code, 0, "{name} {format}: {stderr}");
            let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
            assert_eq!(v["scenario"], name);
            assert_eq!(v["format"], format.as_str());
            assert_eq!(v["engine"], engine.name());
            assert_eq!(v["condition"], sc.conditions()[0].name.as_str());
            let text = std::fs::read_to_string(&out).unwrap();
            assert_eq!(v["bytes"], text.len(), "{name} {format}");
            // The mark by which a later export may replace it.
            let head = &text.as_bytes()[..text.len().min(4096)];
            assert!(
                String::from_utf8_lossy(head).contains("trilimb export"),
                "{name} {format}: no `trilimb export` in its first 4 KiB"
            );
            if format == ExportFormat::Urdf {
                // One link and one revolute joint per link, with its mass.
                let model = sc.model();
                let masses: Vec<f64> = attributes(&text, "mass", "value")
                    .iter()
                    .map(|m| m.parse().unwrap())
                    .collect();
                let links: Vec<f64> = model.links().iter().map(|l| l.mass).collect();
                assert_eq!(masses, links, "{name}");
                let types = attributes(&text, "joint", "type");
                assert_eq!(types, vec!["revolute"; model.n()], "{name}");
                assert!(text.contains("URDF has no muscles"), "{name}");
            }
            if format == ExportFormat::Osim {
                // One body per link; each joint's pair, each two-point
                // muscle and each muscle on constant arms as the force the
                // engine builds it as.
                let model = sc.model();
                assert_eq!(attributes(&text, "Body", "name").len(), model.n(), "{name}");
                let pairs = model.joint_pairs().iter().flatten().count();
                let forces = attributes(&text, "ExpressionBasedCoordinateForce", "name").len();
                assert_eq!(forces, pairs, "{name}");
                let kinds: Vec<_> = model
                    .spanning()
                    .iter()
                    .map(|&k| model.muscles()[k].path.kind())
                    .collect();
                let count = |kind| kinds.iter().filter(|&&k| k == kind).count();
                let two_point = attributes(&text, "ExpressionBasedPointToPointForce", "name").len();
                assert_eq!(two_point, count(PathKind::Points), "{name}");
                let on_arms = attributes(&text, "ExpressionBasedPathForce", "name").len();
                assert_eq!(on_arms, count(PathKind::Arms), "{name}");
                let paths = attributes(&text, "FunctionBasedPath", "name").len();
                assert_eq!(paths, count(PathKind::Arms), "{name}");
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_refuses_a_path_it_may_not_write_and_replaces_only_an_earlier_export() {
    let dir = scratch("paths");
    let d = dir.to_str().unwrap();
    // A directory, and a file in a directory that does not exist.
    for out in [d.to_string(), format!("{d}/missing/exp1.urdf")] {
        let (code, _, stderr) =
            common::trilimb(&["export", "exp1", "--format", "urdf", "--out", &out]);
        assert_eq!(code, 2, "{out}: {stderr}");
        assert!(stderr.contains("--out"), "{stderr}");
    }
    // An unknown scenario: exit 2, nothing written.
    let out = dir.join("none.urdf");
    let (code, _, _) = common::trilimb(&[
        "export",
        "no-such-scenario",
        "--format",
        "urdf",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(!out.exists());
    // An existing file that an export did not write is refused, untouched.
    let out = dir.join("exp1.urdf");
    let export_to = |out: &Path| {
        common::trilimb(&[
            "export",
            "exp1",
            "--format",
            "urdf",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    std::fs::write(&out, "my own robot").unwrap();
    let (code, _, stderr) = export_to(&out);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("refusing to replace it"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "my own robot");
    // An earlier export is replaced whole, with no temporary file left.
    std::fs::remove_file(&out).unwrap();
    let (code, _, stderr) = export_to(&out);
    assert_eq!(code, 0, "{stderr}");
    let first = std::fs::read_to_string(&out).unwrap();
    std::fs::write(&out, first.replace("<robot", "<!-- edited -->\n<robot")).unwrap();
    let (code, _, stderr) = export_to(&out);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), first);
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
    assert_eq!(left.len(), 1, "{left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The Python of scripts/setup-pinocchio.sh's venv, if it is set up.
fn pinocchio_python() -> Result<PathBuf, String> {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join(".pinocchio/venv/bin/python");
    let ok = python.exists()
        && std::process::Command::new(&python)
            .args(["-c", "import pinocchio"])
            .output()
            .is_ok_and(|o| o.status.success());
    if ok {
        Ok(python)
    } else {
        Err(format!(
            "no Pinocchio at {}: bash scripts/setup-pinocchio.sh",
            python.display()
        ))
    }
}

/// Loads `urdf` in Pinocchio with gravity `g` and returns, at each joint
/// coordinate vector of `qs`, its mass matrix (CRBA, symmetrised) and its
/// generalised gravity `g(q)` (`M q̈ + C q̇ + g = τ`).
const PINOCCHIO: &str = r#"
import json, sys
import numpy as np
import pinocchio as pin
req = json.load(sys.stdin)
model = pin.buildModelFromUrdf(req["urdf"])
model.gravity.linear = np.array([req["gravity"][0], req["gravity"][1], 0.0])
data = model.createData()
out = []
for q in req["q"]:
    q = np.array(q)
    m = pin.crba(model, data, q)
    m = np.triu(m) + np.triu(m, 1).T
    g = pin.computeGeneralizedGravity(model, data, q)
    out.append({"mass": m.tolist(), "gravity": g.tolist()})
json.dump(out, sys.stdout)
"#;

#[test]
fn pinocchio_reads_the_references_mass_matrix_and_gravity_from_the_urdf() {
    let test = "pinocchio_reads_the_references_mass_matrix_and_gravity_from_the_urdf";
    let python = match pinocchio_python() {
        Ok(p) => p,
        Err(why) => return common::skipped(test, "pinocchio", &why),
    };
    let dir = scratch("pinocchio");
    // A generator of postures inside each joint's range (SplitMix64).
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut uniform = || {
        seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    for name in builtin_names() {
        let sc = Scenario::builtin(name).unwrap();
        let model = sc.model();
        let urdf = dir.join(format!("{name}.urdf"));
        let (code, _, stderr) = common::trilimb(&[
            "export",
            name,
            "--format",
            "urdf",
            "--out",
            urdf.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{stderr}");
        let thetas: Vec<Vec<f64>> = (0..20)
            .map(|_| {
                model
                    .joint_ranges()
                    .iter()
                    .map(|&(lo, hi)| lo + (hi - lo) * (0.02 + 0.96 * uniform()))
                    .collect()
            })
            .collect();
        // q_i = θ_i − π (docs/backends.md, "Exporting the limb").
        let qs: Vec<Vec<f64>> = thetas
            .iter()
            .map(|t| t.iter().map(|x| x - std::f64::consts::PI).collect())
            .collect();
        let request = serde_json::json!({
            "urdf": urdf,
            "gravity": model.gravity(),
            "q": qs,
        });
        let answers: Vec<serde_json::Value> = common::python_json(&python, PINOCCHIO, &request);
        let (worst_m, worst_g) = common::worst_against_reference(model, &thetas, &answers);
        eprintln!(
            "{name}: Pinocchio against the reference: mass matrix {worst_m:.1e}, gravity {worst_g:.1e} (relative)"
        );
        assert!(
            worst_m <= 1e-12,
            "{name}: mass matrix off by {worst_m:e} (relative)"
        );
        assert!(
            worst_g <= 1e-12,
            "{name}: gravity torques off by {worst_g:e} (relative)"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
