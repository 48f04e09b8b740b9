//! The notebooks in examples/notebooks (docs/python.md, "Notebooks"): four
//! of them, each valid JSON with its outputs stripped (git holds the code,
//! never a run's results), and each linked from the README. CI executes
//! them (scripts/run-notebooks.py, with nbclient).

use std::path::Path;

fn notebooks() -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/notebooks");
    let mut out: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "ipynb"))
        .collect();
    out.sort();
    out
}

#[test]
fn the_notebooks_are_stored_without_outputs() {
    let found = notebooks();
    assert_eq!(found.len(), 4, "{found:?}");
    for p in found {
        let nb: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        let cells = nb["cells"].as_array().unwrap();
        assert!(cells.len() >= 4, "{}", p.display());
        for (k, c) in cells.iter().enumerate() {
            if c["cell_type"] == "code" {
                assert_eq!(
                    c["outputs"],
                    serde_json::json!([]),
                    "{} cell {k}: outputs are stored (strip them: scripts/run-notebooks.py runs a copy)",
                    p.display()
                );
                assert!(c["execution_count"].is_null(), "{} cell {k}", p.display());
            }
        }
    }
}

#[test]
fn the_readme_links_every_notebook() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    for p in notebooks() {
        let name = p.file_name().unwrap().to_str().unwrap();
        assert!(
            readme.contains(&format!("examples/notebooks/{name}")),
            "the README does not link {name}"
        );
    }
}
