//! The CLI's `simulate --json` schema (docs/json.md), `list`, and `serve`
//! as a user starts it: it prints its URL, answers on loopback, stops on
//! Ctrl-C (SIGINT) with exit 0, and refuses bad input with exit 2 and one
//! line on stderr before it listens.

mod common;

use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn json(args: &[&str]) -> Value {
    common::trilimb_json(args)
}

#[test]
fn simulate_exp1_on_all_backends_prints_the_documented_schema() {
    let v = json(&["simulate", "exp1", "--backend", "all", "--json"]);
    assert_eq!(v["scenario"], "exp1");
    let runs = v["runs"].as_array().unwrap();
    let engines = trilimb_backends::all_backends();
    assert_eq!(
        runs.len(),
        engines.len() * 3,
        "every backend × 3 conditions"
    );
    for r in runs {
        for key in [
            "backend",
            "condition",
            "initial_deg",
            "final_deg",
            "max_gap_m",
            "energy_drift",
            "status",
            "wall_s",
            "rhs_evals",
        ] {
            assert!(r.get(key).is_some(), "missing {key} in {r}");
        }
        assert_eq!(r["status"], "finished");
        assert_eq!(r["initial_deg"].as_array().unwrap().len(), 3);
        let fin: Vec<f64> = r["final_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(fin.iter().all(|x| (0.0..360.0).contains(x)));
        assert!(r["rhs_evals"].as_u64().unwrap() > 100);
        // Exact joints report no gap; joints that open report one, within
        // the engine's slack (Newton–Euler's springs hold it under 1e-6 m,
        // rapier's impulse joints under 1e-3 m).
        let name = r["backend"].as_str().unwrap();
        let b = engines.iter().find(|b| b.name() == name).unwrap();
        match b.capabilities().joints {
            trilimb_backends::Joints::Exact => assert!(r["max_gap_m"].is_null(), "{r}"),
            trilimb_backends::Joints::Gaps => {
                let bound = if b.capabilities().is_adaptive() {
                    1e-6
                } else {
                    1e-3
                };
                assert!(r["max_gap_m"].as_f64().unwrap() < bound, "{r}");
            }
        }
        // Active runs do not conserve energy: no drift figure.
        assert!(r["energy_drift"].is_null());
    }
    // One common posture across conditions and backends (to 0.1°: medium is
    // still settling at 10 s).
    let first: Vec<f64> = runs[0]["final_deg"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for r in runs {
        for (a, b) in r["final_deg"].as_array().unwrap().iter().zip(&first) {
            assert!((a.as_f64().unwrap() - b).abs() < 0.1, "{r}");
        }
    }
}

#[test]
fn simulate_exp2_runs_every_posture_and_counts_distinct_finals() {
    // The adaptive backends here; `compare exp2` covers rapier.
    let mut counts = Vec::new();
    for backend in ["reduced", "newton-euler"] {
        let v = json(&["simulate", "exp2", "--backend", backend, "--json"]);
        let runs = v["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 3 * 200);
        let summary = v["summary"].as_array().unwrap();
        assert_eq!(summary.len(), 3);
        for s in summary {
            assert_eq!(s["runs"], 200);
            assert_eq!(s["finished"], 200, "{s}");
            let total: u64 = s["postures"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p["count"].as_u64().unwrap())
                .sum();
            assert_eq!(total, 200);
        }
        counts.push(
            summary
                .iter()
                .map(|s| s["distinct_final_postures"].as_u64().unwrap())
                .collect::<Vec<_>>(),
        );
    }
    // Both backends find the same distinct postures per condition: 1, 1, 6.
    assert_eq!(counts[0], vec![1, 1, 6]);
    assert_eq!(counts[0], counts[1]);
}

#[test]
fn passive_runs_report_their_energy_drift() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("passive.toml");
    let text = include_str!("../scenarios/fig3.toml");
    std::fs::write(&path, text).unwrap();
    let v = json(&[
        "simulate",
        path.to_str().unwrap(),
        "--condition",
        "a0",
        "--json",
    ]);
    for r in v["runs"].as_array().unwrap() {
        let drift = r["energy_drift"]
            .as_f64()
            .expect("a passive run has a drift figure");
        // Adaptive backends to their tolerance; rapier's first-order step
        // loses ~1e-4 J of the swing's 0.04 J in 100 s (0.27 %).
        let name = r["backend"].as_str().unwrap();
        let adaptive = trilimb_backends::backend_by_name(name)
            .unwrap()
            .capabilities()
            .is_adaptive();
        let bound = if adaptive { 1e-4 } else { 1e-3 };
        assert!(drift < bound, "{r}");
    }
}

#[test]
fn list_names_every_scenario_condition_and_backend() {
    let v = json(&["list", "--json"]);
    let names: Vec<_> = v["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        names,
        [
            "fig3",
            "fig4",
            "fig5",
            "exp1",
            "exp2",
            "drift",
            "fig4-tendon",
            "fig5-tendon",
            "selen-arm",
            "arm9"
        ]
    );
    let conds = |i: usize| {
        v["scenarios"][i]["conditions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_str().unwrap().to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(conds(0), ["a0", "a0.25", "a0.5"]);
    assert_eq!(conds(1), ["balanced", "imbalanced"]);
    assert_eq!(conds(2), ["balanced", "imbalanced"]);
    for i in 3..6 {
        assert_eq!(conds(i), ["medium", "strong", "extreme"]);
    }
    let names = trilimb_backends::engine_names();
    assert_eq!(v["backends"], serde_json::json!(names));
    assert_eq!(names[0], trilimb_backends::REFERENCE);
    // Every registered engine is listed, with its capabilities or with why
    // this build lacks it and the setup command.
    let engines = v["engines"].as_array().unwrap();
    assert_eq!(engines.len(), trilimb_backends::engines::REGISTRY.len());
    for e in engines {
        let name = e["name"].as_str().unwrap();
        if e["available"].as_bool().unwrap() {
            assert!(names.contains(&name), "{e}");
            assert!(["adaptive", "fixed-step"].contains(&e["stepping"].as_str().unwrap()));
            assert!(["exact", "gaps"].contains(&e["joints"].as_str().unwrap()));
            // The listing says what the engine declares.
            let declared = trilimb_backends::backend_by_name(name)
                .unwrap()
                .capabilities();
            assert_eq!(
                e["joint_springs"].as_bool(),
                Some(declared.joint_springs),
                "{e}"
            );
            let exports: Vec<&str> = declared.exports.iter().map(|f| f.as_str()).collect();
            assert_eq!(e["exports"], serde_json::json!(exports), "{e}");
        } else {
            assert!(!names.contains(&name), "{e}");
            assert!(!e["missing"]["setup"].as_str().unwrap().is_empty(), "{e}");
        }
    }
    // Newton–Euler's joints are held by joint-springs (docs/model.md §4a).
    assert!(
        engines.iter().any(|e| e["joint_springs"] == true),
        "{engines:?}"
    );
}

#[test]
fn equilibria_of_exp2_extreme_lists_every_stable_posture() {
    let v = json(&["equilibria", "exp2", "--condition", "extreme", "--json"]);
    assert_eq!(v["scenario"], "exp2");
    assert_eq!(v["condition"], "extreme");
    let eq = v["equilibria"].as_array().unwrap();
    let stable: Vec<_> = eq.iter().filter(|e| e["stable"] == true).collect();
    assert_eq!(stable.len(), 6);
    assert_eq!(v["stable_count"], 6);
    for e in eq {
        assert_eq!(e["angles_deg"].as_array().unwrap().len(), 3);
        let eigs = e["eigenvalues"].as_array().unwrap();
        assert_eq!(eigs.len(), 6);
        let stable = eigs.iter().all(|l| l[0].as_f64().unwrap() < 0.0);
        assert_eq!(e["stable"].as_bool().unwrap(), stable, "{e}");
    }
    // Without --condition: every condition.
    let all = json(&["equilibria", "exp2", "--json"]);
    let counts: Vec<u64> = all["conditions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["stable_count"].as_u64().unwrap())
        .collect();
    assert_eq!(counts, [1, 1, 6]);
}

#[test]
fn continuation_prints_the_documented_special_points() {
    let v = json(&["continuation", "fig4", "--json"]);
    assert_eq!(v["analysis"], "joint");
    let a = v["branch_points"][0]["a"].as_f64().unwrap();
    assert!((a - 0.1723).abs() < 1e-4, "{a}");
    let lps: Vec<f64> = v["limit_points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["aA"].as_f64().unwrap())
        .collect();
    assert_eq!(lps.len(), 2);
    assert!(
        (lps[0] - 0.338).abs() < 1e-3 && (lps[1] - 0.998).abs() < 1e-3,
        "{lps:?}"
    );
    assert!((v["cusp"]["aA"].as_f64().unwrap() - a).abs() < 1e-8);
    let v = json(&["continuation", "fig5", "--json"]);
    assert_eq!(v["analysis"], "cusp_vs_x0");
    assert!(v["cusp_vs_x0"].as_array().unwrap().len() > 20);
    assert!((v["cusp_min"]["a"].as_f64().unwrap() - 0.1537).abs() < 1e-4);
    assert!((v["cusp_min"]["x0"].as_f64().unwrap() - 1.678).abs() < 1e-3);
    let v = json(&["continuation", "exp2", "--json"]);
    assert_eq!(v["analysis"], "cocontraction_path");
    assert_eq!(
        (v["from"].as_str().unwrap(), v["to"].as_str().unwrap()),
        ("medium", "extreme")
    );
    assert!((v["first_fold_s"].as_f64().unwrap() - 0.6609).abs() < 1e-3);
    assert_eq!(v["limit_points"].as_array().unwrap().len(), 7);
}

/// `trilimb … | head`: a closed pipe ends the program quietly, not with a
/// panic (Rust ignores SIGPIPE by default).
#[test]
fn a_closed_stdout_pipe_is_not_a_panic() {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["equilibria", "exp2"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(101), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn list_text_says_link_for_one_and_aligns_every_name() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .arg("list")
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        !text.contains("1 links") && !text.contains(" 1 initial postures"),
        "{text}"
    );
    assert!(text.contains("(1 link, 1 initial posture,"), "{text}");
    // Every scenario's title starts in one column, and so does every
    // conditions line: the names' column fits the longest (`fig4-tendon`).
    let lines: Vec<&str> = text.lines().collect();
    let names = trilimb_backends::scenario::builtin_names();
    let title_columns: Vec<usize> = names
        .iter()
        .map(|n| {
            let line = lines
                .iter()
                .find(|l| l.trim_start().starts_with(&format!("{n} ")))
                .unwrap_or_else(|| panic!("{n} not listed: {text}"));
            line.len() - line[2 + n.len()..].trim_start().len()
        })
        .collect();
    assert!(
        title_columns.windows(2).all(|w| w[0] == w[1]),
        "{title_columns:?}\n{text}"
    );
    let conditions: Vec<usize> = lines
        .iter()
        .filter(|l| l.trim_start().starts_with("conditions:"))
        .map(|l| l.len() - l.trim_start().len())
        .collect();
    assert_eq!(conditions.len(), names.len());
    assert!(
        conditions.iter().all(|&c| c == title_columns[0]),
        "{conditions:?}\n{text}"
    );
}

#[test]
fn a_huge_number_is_shown_short_and_once() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trilimb"))
        .args(["simulate", "fig3", "--duration", "1e300"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.matches("1e300").count(), 1, "{err}");
    assert!(err.len() < 160 && !err.contains("00000000000"), "{err}");
}

fn trilimb() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trilimb"))
}

#[cfg(unix)]
#[test]
fn serve_prints_its_url_answers_and_stops_on_ctrl_c() {
    let mut child = trilimb()
        .args(["serve", "fig4", "exp2", "--port", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line.trim();
    assert!(
        url.starts_with("http://127.0.0.1:") && url.ends_with('/'),
        "{url}"
    );
    let addr = url.trim_start_matches("http://").trim_end_matches('/');
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(
        s,
        "GET /api/scenarios HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut answer = String::new();
    s.read_to_string(&mut answer).unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    // Only the scenarios named are served.
    assert!(answer.contains("\"name\":\"fig4\"") && answer.contains("\"name\":\"exp2\""));
    assert!(!answer.contains("\"name\":\"fig3\""));
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < deadline, "serve did not stop on SIGINT");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status}");
}

/// The binary restores SIGPIPE's default for `| head`; the server must not
/// die of it when clients reset mid-answer (docs/serve.md#limits).
#[cfg(unix)]
#[test]
fn serve_survives_clients_that_reset_mid_answer() {
    use std::os::fd::AsRawFd;
    let mut child = trilimb()
        .args(["serve", "exp2", "--port", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .trim()
        .trim_start_matches("http://")
        .trim_end_matches('/')
        .to_string();
    // A long answer (a 60-s release, about a megabyte of JSON), read a
    // little of, then a reset while the server is still writing.
    let body = r#"{"theta_deg": [110, 220, 225], "duration": 60}"#;
    for k in 0..12 {
        let mut s = TcpStream::connect(&addr).unwrap();
        write!(
            s,
            "POST /api/scenarios/exp2/limb/release HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        )
        .unwrap();
        if k % 2 == 0 {
            let mut first = [0u8; 512];
            s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
            let _ = s.read(&mut first);
        }
        let linger = libc::linger {
            l_onoff: 1,
            l_linger: 0,
        };
        // SAFETY: a valid socket and a `linger` of the right size.
        unsafe {
            libc::setsockopt(
                s.as_raw_fd(),
                libc::SOL_SOCKET,
                libc::SO_LINGER,
                (&linger as *const libc::linger).cast(),
                std::mem::size_of::<libc::linger>() as libc::socklen_t,
            );
        }
        drop(s);
    }
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the server died: {:?}",
        child.try_wait()
    );
    // Whether a reset raises SIGPIPE depends on the kernel's timing (a
    // write after the reset was reported once), so the disposition itself
    // is checked too: the server ignores SIGPIPE (bit 13 − 1 of SigIgn).
    if let Ok(status) = std::fs::read_to_string(format!("/proc/{}/status", child.id())) {
        let ignored = status
            .lines()
            .find_map(|l| l.strip_prefix("SigIgn:"))
            .and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
            .unwrap();
        assert_ne!(
            ignored & (1 << (libc::SIGPIPE - 1)),
            0,
            "SigIgn {ignored:x}"
        );
    }
    let mut s = TcpStream::connect(&addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(
        s,
        "GET /api/scenarios HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut answer = String::new();
    s.read_to_string(&mut answer).unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer:.200}");
    child.kill().unwrap();
    child.wait().unwrap();
}

#[test]
fn serve_refuses_bad_input_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let fig4 = dir.path().join("fig4.toml");
    std::fs::write(
        &fig4,
        trilimb_backends::scenario::Scenario::builtin("fig4")
            .unwrap()
            .text(),
    )
    .unwrap();
    for args in [
        vec!["serve", "--host", "example.org", "--port", "0"],
        vec!["serve", "--host", "", "--port", "0"],
        vec!["serve", "nosuch", "--port", "0"],
        vec!["serve", "/nonexistent/limb.toml", "--port", "0"],
        vec!["serve", "fig4", fig4.to_str().unwrap(), "--port", "0"],
    ] {
        let out = trilimb().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
    // clap's own refusal of a port past 65535.
    let out = trilimb()
        .args(["serve", "--port", "70000"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
