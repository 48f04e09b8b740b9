//! `trilimb report --quick`: every section, every figure (SVG parses as XML,
//! PNG decodes), `results.json` complete and reproducible, and the previous
//! report replaced only by a complete one.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn report(out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["report", "--quick", "--out", out.to_str().unwrap()])
        .args(extra)
        .output()
        .expect("the binary runs")
}

/// Makes `out` look like a report an earlier `trilimb report` wrote: its
/// marker lists every file in it.
fn earlier_report(out: &Path, files: &[(&str, &str)]) {
    std::fs::create_dir_all(out).unwrap();
    for (name, text) in files {
        std::fs::write(out.join(name), text).unwrap();
    }
    let names: Vec<&str> = files.iter().map(|f| f.0).collect();
    let marker = serde_json::json!({"format": "trilimb-report-1", "stamp": {}, "files": names});
    std::fs::write(out.join(".trilimb-report"), marker.to_string()).unwrap();
}

/// Every path below `dir` with its bytes (directories as empty).
fn snapshot(dir: &Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for e in walk(dir) {
        let bytes = if e.is_file() {
            std::fs::read(&e).unwrap()
        } else {
            Vec::new()
        };
        out.push((e, bytes));
    }
    out.sort();
    out
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut all = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            all.extend(walk(&p));
        }
        all.push(p);
    }
    all
}

const SECTIONS: [&str; 21] = [
    "summary",
    "fig2",
    "fig3",
    "fig4",
    "fig5",
    "fig6",
    "fig7",
    "agreement",
    "drift",
    "damping",
    "equilibria",
    "arms",
    "basins",
    "conformance",
    "cost",
    "mujoco",
    "opensim",
    "precision",
    "statics",
    "stability",
    "tendon",
];

const FIGURES: [&str; 16] = [
    "fig2",
    "fig3",
    "fig4",
    "fig5",
    "fig6",
    "fig7",
    "agreement",
    "drift",
    "basins",
    "statics_map",
    "stability_costs",
    "stability_map",
    "stability_ellipses",
    "tendon",
    "work_precision_exp1",
    "work_precision_exp2",
];

#[test]
fn quick_report_has_every_section_and_figure_and_replaces_the_previous_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    earlier_report(&out, &[("stale.txt", "from an older report")]);
    let o = report(&out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The new report's marker lists what it wrote.
    let marker: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(".trilimb-report")).unwrap())
            .unwrap();
    let files = marker["files"].as_array().unwrap();
    assert!(files.iter().any(|f| f == "index.html") && files.len() > 20);
    assert!(marker["stamp"]["commit"].is_string());

    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let listed: Vec<&str> = results["meta"]["sections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    assert_eq!(listed, SECTIONS);
    // The reproducibility stamp: the build and every scenario's content hash.
    let stamp = &results["meta"]["stamp"];
    assert!(stamp["commit"].is_string(), "no stamp in results.json");
    assert_eq!(
        stamp["scenarios"].as_array().unwrap().len(),
        trilimb_backends::scenario::BUILTIN.len()
    );
    for s in SECTIONS {
        assert!(
            results[s].is_object() && !results[s].as_object().unwrap().is_empty(),
            "results.json has no section {s}"
        );
    }
    // The verdict first: every engine but the reference, graded on each
    // scenario it ran, or said to be missing; the paper's values that
    // differ, each linked to its section (Fig 5's cusp at π − 1 is one,
    // docs/model.md §8).
    let summary = &results["summary"];
    let engines = summary["engines"].as_array().unwrap();
    assert_eq!(engines.len(), trilimb_backends::engines::REGISTRY.len() - 1);
    for e in engines {
        if e["available"] == true {
            let grades = e["grades"].as_array().unwrap();
            assert!(!grades.is_empty(), "{e}");
            for g in grades {
                assert!(
                    ["pass", "warn", "fail"].contains(&g["grade"].as_str().unwrap()),
                    "{g}"
                );
            }
        }
    }
    let differences = summary["paper_differences"].as_array().unwrap();
    assert!(
        differences
            .iter()
            .any(|d| d["section"] == "fig5" && d["paper"] == 0.171),
        "{differences:?}"
    );
    assert!(summary["paper_agreeing"].as_u64().unwrap() > 10);
    // What stability costs: a higher damping ratio holds no more targets
    // and, on the paper's limb, costs more activation.
    for m in results["stability"]["maps"].as_array().unwrap() {
        let aims = m["aims"].as_array().unwrap();
        let held: Vec<u64> = aims[..4]
            .iter()
            .map(|a| a["held"].as_u64().unwrap())
            .collect();
        assert!(
            held.windows(2).all(|w| w[1] <= w[0]),
            "{}: {held:?}",
            m["scenario"]
        );
        if m["scenario"] == "exp1" {
            let cost: Vec<f64> = aims[..4]
                .iter()
                .map(|a| a["mean_extra"].as_f64().unwrap())
                .collect();
            assert!(
                cost.windows(2).all(|w| w[1] > w[0]) && cost[0] > 0.0,
                "{cost:?}"
            );
        }
    }
    // The basin section: six attractors, shares that sum to one, and an
    // early stop that agreed with the full runs.
    let b = &results["basins"];
    assert_eq!(b["attractors"].as_array().unwrap().len(), 6);
    let total: f64 = b["monte_carlo"]["shares"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["share"].as_f64().unwrap())
        .sum();
    assert!((total - 1.0).abs() < 1e-9, "{total}");
    assert_eq!(
        b["early_stop_check"]["agree"],
        b["early_stop_check"]["samples"]
    );
    // The work-precision section: every backend × method × tolerance (three
    // in a quick report) on Exp 1 and Exp 2, and the defaults within the
    // accuracy guard.
    let p = &results["precision"];
    let studies = p["studies"].as_array().unwrap();
    assert_eq!(studies.len(), 2);
    for study in studies {
        let points = study["points"].as_array().unwrap();
        assert_eq!(points.len(), 2 * trilimb_backends::Method::ALL.len() * 3);
        assert!(
            points
                .iter()
                .all(|q| q["rhs_per_run"].as_f64().unwrap() > 0.0)
        );
    }
    let guard = p["default_method_guard"].as_array().unwrap();
    assert!(!guard.is_empty(), "no default-method guard");
    for g in guard {
        assert_eq!(g["within"], true, "{g}");
    }
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    for s in SECTIONS {
        assert!(
            html.contains(&format!("<section id=\"{s}\">")),
            "index.html lacks {s}"
        );
    }
    // OpenSim's section has its figure where OpenSim is set up, and says
    // how to set it up where not.
    let opensim = trilimb_backends::engines::engine("opensim")
        .unwrap()
        .is_ok();
    assert_eq!(results["opensim"]["available"], opensim);
    let figures: Vec<&str> = FIGURES
        .iter()
        .copied()
        .chain(opensim.then_some("opensim_statics"))
        .collect();
    for f in figures {
        let svg = std::fs::read_to_string(out.join(format!("{f}.svg"))).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{f}.svg: {e}"));
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        assert!(
            doc.descendants().filter(|n| n.is_element()).count() > 50,
            "{f}.svg is nearly empty"
        );
        let png = std::fs::File::open(out.join(format!("{f}.png"))).unwrap();
        let mut reader = png::Decoder::new(std::io::BufReader::new(png))
            .read_info()
            .unwrap_or_else(|e| panic!("{f}.png: {e}"));
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert!(
            info.width >= 800 && info.height >= 400,
            "{f}.png is {}×{}",
            info.width,
            info.height
        );
        // Not blank: many pixels differ from the white background.
        let ink = buf.chunks(3).filter(|p| p.iter().any(|&c| c < 200)).count();
        assert!(ink > 5_000, "{f}.png has only {ink} dark pixels");
        assert!(
            html.contains(&format!("src=\"{f}.svg\"")),
            "index.html does not show {f}"
        );
    }
    // Every table has its CSV beside the page, named in results.json and
    // linked under the table; one of more than 20 rows is folded.
    let tables = results["meta"]["tables"].as_array().unwrap();
    assert!(tables.len() >= 20, "{} tables", tables.len());
    for t in tables {
        let file = t["file"].as_str().unwrap();
        let text =
            std::fs::read_to_string(out.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        let lines: Vec<&str> = text.split_terminator("\r\n").collect();
        let rows = t["rows"].as_u64().unwrap() as usize;
        assert_eq!(lines.len(), rows + 1, "{file}: a header and {rows} rows");
        assert!(
            lines[0].contains(',') && !lines[0].contains('<'),
            "{file}: {}",
            lines[0]
        );
        assert!(
            html.contains(&format!("href=\"{file}\"")),
            "index.html does not link {file}"
        );
        let folded = html.contains(&format!(
            "<details><summary>The table: {rows} rows (also as <a href=\"{file}\">"
        ));
        assert_eq!(folded, rows > 20, "{file}: {rows} rows, folded: {folded}");
    }
    // Wall times live beside the results, not in them.
    let timings: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timings.json")).unwrap()).unwrap();
    assert!(timings["total"].as_f64().unwrap() > 0.0);
    assert!(
        !std::fs::read_to_string(out.join("results.json"))
            .unwrap()
            .contains("wall")
    );

    assert!(
        !out.join("stale.txt").exists(),
        "the old report was not replaced"
    );
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers, vec![std::ffi::OsString::from("out")]);
}

#[test]
fn the_same_inputs_give_the_same_results_bytes_on_one_or_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one");
    let two = dir.path().join("two");
    let o = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["report", "--quick", "--out", one.to_str().unwrap()])
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["report", "--quick", "--out", two.to_str().unwrap()])
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = std::fs::read(one.join("results.json")).unwrap();
    let b = std::fs::read(two.join("results.json")).unwrap();
    assert!(a == b, "results.json differs between 1 and 2 threads");
}

#[test]
fn a_directory_of_foreign_files_or_an_existing_file_is_refused_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("results");
    std::fs::create_dir(&results).unwrap();
    std::fs::write(results.join("thesis.tex"), "\\section{Mine}").unwrap();
    let readme = dir.path().join("README.md");
    std::fs::write(&readme, "# mine").unwrap();
    // An earlier report the user added a file to is foreign too.
    let added = dir.path().join("old");
    earlier_report(&added, &[("index.html", "old report")]);
    std::fs::write(added.join("notes.txt"), "my notes").unwrap();
    let before = snapshot(dir.path());
    for (out, named) in [
        (&results, "not a trilimb report directory"),
        (&readme, "existing file"),
        (&added, "notes.txt"),
    ] {
        let o = report(out, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{}: {err}", out.display());
        assert!(
            err.contains(&out.display().to_string()) && err.contains(named),
            "{err}"
        );
        assert!(o.stdout.is_empty());
    }
    assert_eq!(
        snapshot(dir.path()),
        before,
        "a refused report touched a file"
    );
}

#[test]
fn a_killed_report_leaves_the_previous_one_intact_and_the_next_run_cleans_up() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    earlier_report(&out, &[("index.html", "the previous report")]);
    let mut child = Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["report", "--quick", "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Killed while it writes: as soon as its staging directory exists (the
    // report takes seconds after that; one that ended first fails the test,
    // rather than passing without interrupting anything).
    let staging = |d: &Path| {
        std::fs::read_dir(d)
            .unwrap()
            .filter(|e| {
                let e = e.as_ref().unwrap();
                e.file_name()
                    .to_string_lossy()
                    .starts_with(".trilimb-report-")
            })
            .count()
    };
    let started = std::time::Instant::now();
    while staging(dir.path()) == 0 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the report ended before it staged anything"
        );
        assert!(
            started.elapsed().as_secs() < 60,
            "no staging directory after 60 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the report ended within 0.2 s of staging: nothing left to interrupt"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("index.html")).unwrap(),
        "the previous report"
    );
    let entries: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert_eq!(entries.len(), 2, "the killed report wrote into the output");
    // Its staging directory is still there; the next run removes it and
    // replaces the previous report.
    assert_eq!(staging(dir.path()), 1);
    let o = report(&out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(staging(dir.path()), 0);
    assert_ne!(
        std::fs::read_to_string(out.join("index.html")).unwrap(),
        "the previous report"
    );
}

#[test]
fn a_report_that_cannot_be_written_leaves_the_previous_one_intact() {
    let dir = tempfile::tempdir().unwrap();
    // The output's parent is a file: nothing can be staged beside it.
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "not a directory").unwrap();
    let o = report(&blocker.join("out"), &[]);
    assert!(!o.status.success());
    assert_eq!(
        std::fs::read_to_string(&blocker).unwrap(),
        "not a directory"
    );
}
