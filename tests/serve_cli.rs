//! `trilimb serve` as a user starts it: it prints its URL, answers on
//! loopback, stops on Ctrl-C (SIGINT) with exit 0, and refuses bad input
//! with exit 2 and one line on stderr before it listens.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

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
