//! A load test on loopback: 32 concurrent clients, each sending a fixed
//! number of explorer requests over real TCP (a slider move, the limb's
//! equilibria, a 10-s release, a statics drag), bounded in count and in
//! time. It reports p50 and p99 latency per kind (run with `--nocapture`
//! to see them) and fails on any error; it asserts no latency, which this
//! machine's speed would make flaky (docs/serve.md has the figures).

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};
use trilimb_serve::{Access, App, Limits};

const CLIENTS: usize = 32;
const REQUESTS_PER_CLIENT: usize = 12;
/// No request is sent after this; the test ends soon after.
const DEADLINE: Duration = Duration::from_secs(120);

/// One HTTP/1.1 request on a fresh connection; the status code.
fn request(addr: SocketAddr, path: &str, body: &str) -> std::io::Result<u16> {
    let mut s = TcpStream::connect(addr)?;
    s.set_read_timeout(Some(Duration::from_secs(60)))?;
    write!(
        s,
        "POST {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )?;
    let mut out = Vec::new();
    s.read_to_end(&mut out)?;
    let head = String::from_utf8_lossy(&out[..out.len().min(16)]).to_string();
    head.split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .ok_or_else(|| std::io::Error::other(format!("not an HTTP answer: {head:?}")))
}

/// One request's kind (index into the test's kinds), latency (ms) and
/// status code or error.
type Outcome = (usize, f64, Result<u16, String>);

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let k = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[k]
}

#[test]
fn thirty_two_clients_get_every_answer() {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let app = App::builtin(Limits::default()).unwrap();
    let listener = rt
        .block_on(tokio::net::TcpListener::bind("127.0.0.1:0"))
        .unwrap();
    let addr = listener.local_addr().unwrap();
    rt.spawn(trilimb_serve::serve(
        listener,
        app,
        Access::bound(addr, None),
        std::future::pending(),
    ));

    let kinds: [(&str, &str, String); 4] = [
        ("slider move", "/api/scenarios/fig4/joint", String::new()),
        (
            "limb equilibria",
            "/api/scenarios/exp2/limb/equilibria",
            r#"{"activations": [[0.9, 0.7], [0.7, 0.9], [0.9, 0.7]]}"#.into(),
        ),
        (
            "10-s release",
            "/api/scenarios/exp2/limb/release",
            r#"{"activations": [[0.9, 0.7], [0.7, 0.9], [0.9, 0.7]], "theta_deg": [110, 220, 225], "duration": 10}"#.into(),
        ),
        (
            "statics drag",
            "/api/scenarios/exp1/statics",
            r#"{"target_deg": [137, 219, 134]}"#.into(),
        ),
    ];
    let start = Instant::now();
    let results: Vec<Vec<Outcome>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..CLIENTS)
            .map(|c| {
                let kinds = &kinds;
                s.spawn(move || {
                    let mut out = Vec::new();
                    for r in 0..REQUESTS_PER_CLIENT {
                        if start.elapsed() > DEADLINE {
                            break;
                        }
                        // Mostly slider moves, as a user's drag sends them.
                        let k = match (c + r) % 6 {
                            0 => 1,
                            1 => 2,
                            2 => 3,
                            _ => 0,
                        };
                        let (_, path, body) = &kinds[k];
                        let body = if k == 0 {
                            let a = 0.1 + 0.8 * ((c * REQUESTS_PER_CLIENT + r) % 81) as f64 / 80.0;
                            format!(r#"{{"aA": {a}, "aB": {a}}}"#)
                        } else {
                            body.clone()
                        };
                        let t = Instant::now();
                        let status = request(addr, path, &body).map_err(|e| e.to_string());
                        out.push((k, t.elapsed().as_secs_f64() * 1e3, status));
                    }
                    out
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let wall = start.elapsed().as_secs_f64();
    let all: Vec<_> = results.into_iter().flatten().collect();
    let errors: Vec<String> = all
        .iter()
        .filter_map(|(k, _, s)| match s {
            Ok(200) => None,
            Ok(code) => Some(format!("{}: HTTP {code}", kinds[*k].0)),
            Err(e) => Some(format!("{}: {e}", kinds[*k].0)),
        })
        .collect();
    eprintln!(
        "load test: {CLIENTS} clients, {} requests in {wall:.2} s ({:.0} requests/s), {} errors",
        all.len(),
        all.len() as f64 / wall,
        errors.len()
    );
    let mut lines = Vec::new();
    for (k, (name, _, _)) in kinds.iter().enumerate() {
        let mut ms: Vec<f64> = all.iter().filter(|r| r.0 == k).map(|r| r.1).collect();
        ms.sort_by(f64::total_cmp);
        if !ms.is_empty() {
            lines.push(format!(
                "  {name:16} {:4} requests  p50 {:8.1} ms  p99 {:8.1} ms",
                ms.len(),
                percentile(&ms, 0.5),
                percentile(&ms, 0.99)
            ));
        }
    }
    let mut ms: Vec<f64> = all.iter().map(|r| r.1).collect();
    ms.sort_by(f64::total_cmp);
    lines.push(format!(
        "  {:16} {:4} requests  p50 {:8.1} ms  p99 {:8.1} ms",
        "all",
        ms.len(),
        percentile(&ms, 0.5),
        percentile(&ms, 0.99)
    ));
    eprintln!("{}", lines.join("\n"));
    assert_eq!(
        all.len(),
        CLIENTS * REQUESTS_PER_CLIENT,
        "the deadline cut the test short"
    );
    assert!(errors.is_empty(), "{errors:?}");
}
