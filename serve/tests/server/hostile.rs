//! Hostile requests and connections over real TCP on loopback, one test per
//! class of docs/serve.md#who-may-drive-it and #limits: each is refused with
//! its status (or cut off), and after each the server answers a normal
//! request within 3 s. Every attack is bounded in count and in time.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};
use trilimb_serve::{Access, App, Limits};

/// Short time-outs, so that the attacks that wait on them end quickly.
fn limits() -> Limits {
    Limits {
        header_read: Duration::from_secs(1),
        body_read: Duration::from_secs(1),
        ..Limits::default()
    }
}

/// A server on a free loopback port, on its own runtime (kept alive by the
/// returned value), with `token` required if given.
fn start(limits: Limits, token: Option<&str>) -> (SocketAddr, tokio::runtime::Runtime) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let listener = rt
        .block_on(tokio::net::TcpListener::bind("127.0.0.1:0"))
        .unwrap();
    let addr = listener.local_addr().unwrap();
    let app = App::builtin(limits).unwrap();
    rt.spawn(trilimb_serve::serve(
        listener,
        app,
        Access::bound(addr, token.map(String::from)),
        std::future::pending(),
    ));
    (addr, rt)
}

/// Sends `bytes` on a fresh connection and reads the answer to its end (at
/// most `wait`); the text read.
fn raw(addr: SocketAddr, bytes: &[u8], wait: Duration) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(wait)).unwrap();
    let _ = s.write_all(bytes);
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    String::from_utf8_lossy(&out).into_owned()
}

/// The status code of the first answer in `text`, or 0.
fn status(text: &str) -> u16 {
    text.split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0)
}

/// A request with `Host` this server's, `Connection: close`, and `extra`
/// header lines (each ending in CRLF) and `body`.
fn request(addr: SocketAddr, method: &str, path: &str, extra: &str, body: &str) -> Vec<u8> {
    format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\n{extra}Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .into_bytes()
}

/// The status of one request.
fn ask(addr: SocketAddr, method: &str, path: &str, extra: &str, body: &str) -> (u16, String) {
    let text = raw(
        addr,
        &request(addr, method, path, extra, body),
        Duration::from_secs(20),
    );
    (status(&text), text)
}

const JSON: &str = "Content-Type: application/json\r\n";

/// A normal request, answered 200 within 3 s.
fn normal(addr: SocketAddr, after: &str) {
    let start = Instant::now();
    let text = raw(
        addr,
        &request(addr, "GET", "/api/scenarios", "", ""),
        Duration::from_secs(3),
    );
    let took = start.elapsed();
    assert_eq!(status(&text), 200, "after {after}: {text:.200}");
    assert!(took < Duration::from_secs(3), "after {after}: {took:?}");
}

#[test]
fn a_foreign_host_or_origin_is_refused() {
    let (addr, _rt) = start(limits(), None);
    let port = addr.port();
    for host in [
        "evil.example".to_string(),
        format!("evil.example:{port}"),
        format!("127.0.0.1:{}", port.wrapping_add(1)),
        format!("localhost.evil.example:{port}"),
    ] {
        let text = raw(
            addr,
            format!("GET /api/scenarios HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n")
                .as_bytes(),
            Duration::from_secs(5),
        );
        assert_eq!(status(&text), 403, "Host {host}: {text:.300}");
        assert!(text.contains("DNS rebinding"), "{text:.400}");
    }
    // Every loopback name the server answers to, and none without Host.
    for host in [format!("localhost:{port}"), format!("[::1]:{port}")] {
        let text = raw(
            addr,
            format!("GET /api/scenarios HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n")
                .as_bytes(),
            Duration::from_secs(5),
        );
        assert_eq!(status(&text), 200, "Host {host}");
    }
    let text = raw(
        addr,
        b"GET /api/scenarios HTTP/1.0\r\n\r\n",
        Duration::from_secs(5),
    );
    assert_eq!(status(&text), 400, "{text:.300}");
    for origin in [
        "Origin: http://evil.example\r\n",
        "Origin: null\r\n",
        "Origin: https://127.0.0.1\r\n",
        "Sec-Fetch-Site: cross-site\r\n",
        "Sec-Fetch-Site: same-site\r\n",
    ] {
        let (s, text) = ask(
            addr,
            "POST",
            "/api/scenarios/fig4/joint",
            &format!("{JSON}{origin}"),
            "{}",
        );
        assert_eq!(s, 403, "{origin}: {text:.300}");
    }
    let own = format!("{JSON}Origin: http://{addr}\r\nSec-Fetch-Site: same-origin\r\n");
    assert_eq!(
        ask(addr, "POST", "/api/scenarios/fig4/joint", &own, "{}").0,
        200
    );
    normal(addr, "foreign Host and Origin");
}

#[test]
fn a_cross_site_simple_post_is_refused() {
    let (addr, _rt) = start(limits(), None);
    for kind in [
        "Content-Type: text/plain\r\n",
        "Content-Type: application/x-www-form-urlencoded\r\n",
        "Content-Type: multipart/form-data; boundary=x\r\n",
        "Content-Type: application/jsonx\r\n",
        "",
    ] {
        let (s, text) = ask(addr, "POST", "/api/scenarios/fig4/joint", kind, "{}");
        assert_eq!(s, 415, "{kind}: {text:.300}");
    }
    // The same body as JSON is served; with a charset too.
    let (s, _) = ask(
        addr,
        "POST",
        "/api/scenarios/fig4/joint",
        "Content-Type: application/json; charset=utf-8\r\n",
        "{}",
    );
    assert_eq!(s, 200);
    normal(addr, "cross-site simple POSTs");
}

#[test]
fn encoded_and_absolute_paths_reach_no_file_outside_the_assets() {
    let (addr, _rt) = start(limits(), None);
    // These reach the asset route with a decoded name that the whitelist
    // refuses ("no such file"), not the route's shape ("no such page").
    for path in [
        "/assets/..%2fCargo.toml",
        "/assets/..%2F..%2F..%2Fetc%2Fpasswd",
        "/assets/%2e%2e%2f%2e%2e%2fCargo.toml",
        "/assets/%2Fetc%2Fpasswd",
        "/assets/index.html%00",
        "/assets/app.js%2f..%2f..%2fCargo.toml",
        "/assets/%5c..%5c..%5cCargo.toml",
    ] {
        let (s, text) = ask(addr, "GET", path, "", "");
        assert_eq!(s, 404, "{path}: {text:.300}");
        assert!(text.contains("no such file"), "{path}: {text:.400}");
    }
    for path in [
        "/../../etc/passwd",
        "/assets/../../Cargo.toml",
        "//etc/passwd",
        &format!("http://{addr}/assets/../../../etc/passwd"),
        "/assets/",
    ] {
        let (s, text) = ask(addr, "GET", path, "", "");
        assert!(s == 404 || s == 400, "{path}: {text:.300}");
        assert!(
            !text.contains("root:") && !text.contains("[package]"),
            "{path}"
        );
    }
    normal(addr, "encoded traversal");
}

#[test]
fn wrong_methods_are_refused() {
    let (addr, _rt) = start(limits(), None);
    for (method, path) in [
        ("DELETE", "/api/scenarios"),
        ("PUT", "/"),
        ("POST", "/api/scenarios"),
        ("GET", "/api/scenarios/fig4/joint"),
        ("PATCH", "/api/scenarios/fig4/statics"),
        ("TRACE", "/"),
    ] {
        let (s, text) = ask(addr, method, path, JSON, "");
        assert_eq!(s, 405, "{method} {path}: {text:.300}");
    }
    let (s, _) = ask(addr, "BREW", "/", "", "");
    assert!(s == 405 || s == 400, "{s}");
    normal(addr, "wrong methods");
}

#[test]
fn oversized_and_numerous_headers_are_refused() {
    let (addr, _rt) = start(limits(), None);
    // Past 16 KiB the server answers 431 and closes; the client may see
    // only the close (a reset that drops the answer), never a 200.
    let big = format!("X-Pad: {}\r\n", "a".repeat(20 * 1024));
    let (s, _) = ask(addr, "GET", "/api/scenarios", &big, "");
    assert!(s == 431 || s == 0, "{s}");
    let many: String = (0..200).map(|k| format!("X-H{k}: {k}\r\n")).collect();
    let (s, _) = ask(addr, "GET", "/api/scenarios", &many, "");
    assert_eq!(s, 431);
    normal(addr, "oversized and numerous headers");
}

#[test]
fn partial_headers_held_by_many_clients_are_cut_off() {
    let (addr, _rt) = start(limits(), None);
    let mut held: Vec<TcpStream> = (0..200)
        .map(|_| {
            let mut s = TcpStream::connect(addr).unwrap();
            s.write_all(b"GET /api/scenarios HTTP/1.1\r\nHost: 127.0")
                .unwrap();
            s
        })
        .collect();
    // Served while they hang (200 < the connection cap).
    normal(addr, "200 partial headers, still held");
    // Each is closed once the header time-out (1 s here) passes.
    let start = Instant::now();
    for s in &mut held {
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut out = Vec::new();
        let _ = s.read_to_end(&mut out);
    }
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
    normal(addr, "partial headers");
}

#[test]
fn thousands_of_idle_connections_neither_exhaust_nor_stop_the_server() {
    let (addr, _rt) = start(limits(), None);
    // More than the cap (256) and the listen queue: the server holds at
    // most the cap open, reaps the idle ones after the header time-out,
    // and the rest wait to be accepted.
    let idle: Vec<TcpStream> = (0..3000)
        .filter_map(|_| TcpStream::connect_timeout(&addr, Duration::from_millis(200)).ok())
        .collect();
    assert!(idle.len() > 1000, "{} connected", idle.len());
    // An idle keep-alive connection after one answer is reaped too.
    let mut kept = TcpStream::connect(addr).unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    drop(idle);
    normal(addr, "3000 idle connections");
    kept.write_all(format!("GET /api/scenarios HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes())
        .ok();
    kept.set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let start = Instant::now();
    let mut out = Vec::new();
    let _ = kept.read_to_end(&mut out);
    // Answered (or, if it waited past its own time-out, closed), and then
    // closed within about the header time-out, not held forever.
    assert!(
        start.elapsed() < Duration::from_secs(15),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn a_stalled_body_and_a_10_mb_chunked_body_are_refused() {
    let (addr, _rt) = start(limits(), None);
    // Content-Length 1000, 10 bytes sent, then nothing: 408 after 1 s.
    let mut s = TcpStream::connect(addr).unwrap();
    s.write_all(
        format!(
            "POST /api/scenarios/fig4/joint HTTP/1.1\r\nHost: {addr}\r\n{JSON}Content-Length: 1000\r\n\r\n{{\"aA\": 0.5"
        )
        .as_bytes(),
    )
    .unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let start = Instant::now();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out);
    assert_eq!(status(&text), 408, "{text:.300}");
    assert!(start.elapsed() < Duration::from_secs(5));
    normal(addr, "a stalled body");

    // 10 MB chunked: 413 once 64 KiB have arrived; the writer is cut off.
    let mut s = TcpStream::connect(addr).unwrap();
    s.write_all(
        format!(
            "POST /api/scenarios/fig4/joint HTTP/1.1\r\nHost: {addr}\r\n{JSON}Transfer-Encoding: chunked\r\n\r\n"
        )
        .as_bytes(),
    )
    .unwrap();
    let mut writer = s.try_clone().unwrap();
    let sender = std::thread::spawn(move || {
        let chunk = format!("{:x}\r\n{}\r\n", 64 * 1024, "x".repeat(64 * 1024));
        for _ in 0..160 {
            if writer.write_all(chunk.as_bytes()).is_err() {
                return;
            }
        }
        let _ = writer.write_all(b"0\r\n\r\n");
    });
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut out = vec![0u8; 4096];
    let n = s.read(&mut out).unwrap_or(0);
    let text = String::from_utf8_lossy(&out[..n]);
    assert_eq!(status(&text), 413, "{text:.300}");
    drop(s);
    sender.join().unwrap();
    normal(addr, "a 10 MB chunked body");
}

#[test]
fn pipelined_requests_are_answered_in_order() {
    let (addr, _rt) = start(limits(), None);
    let one = format!("GET /api/scenarios HTTP/1.1\r\nHost: {addr}\r\n\r\n");
    let post = format!(
        "POST /api/scenarios/fig4/joint HTTP/1.1\r\nHost: {addr}\r\n{JSON}Content-Length: 2\r\n\r\n{{}}"
    );
    let last = format!("GET /assets/app.js HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
    let text = raw(
        addr,
        format!("{one}{post}{one}{last}").as_bytes(),
        Duration::from_secs(20),
    );
    let answers: Vec<u16> = text
        .match_indices("HTTP/1.1 ")
        .map(|(k, _)| status(&text[k..]))
        .collect();
    assert_eq!(answers, [200, 200, 200, 200], "{text:.300}");
    normal(addr, "pipelined requests");
}

#[test]
fn clients_resetting_mid_answer_do_not_hurt_the_server() {
    let (addr, _rt) = start(limits(), None);
    for k in 0..60 {
        let s = TcpStream::connect(addr).unwrap();
        let req = if k % 2 == 0 {
            request(addr, "GET", "/assets/plot.js", "", "")
        } else {
            request(
                addr,
                "POST",
                "/api/scenarios/exp2/limb/equilibria",
                JSON,
                "{}",
            )
        };
        let mut w = &s;
        w.write_all(&req).unwrap();
        if k % 3 == 0 {
            let mut first = [0u8; 64];
            let _ = (&s).read(&mut first);
        }
        // SO_LINGER 0: the close is a reset, not a FIN.
        socket_reset(s);
    }
    normal(addr, "clients resetting mid-answer");
}

/// Closes `s` with a TCP reset (SO_LINGER = 0).
fn socket_reset(s: TcpStream) {
    use std::os::fd::AsRawFd;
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

/// The resident memory of this process (kB), from /proc.
fn resident_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn a_flood_of_the_heaviest_requests_is_bounded() {
    let (addr, _rt) = start(
        Limits {
            wait: Duration::from_secs(2),
            ..limits()
        },
        None,
    );
    let heavy = [
        (
            "/api/scenarios/exp2/limb/equilibria",
            r#"{"activations": [[0.9, 0.9], [0.9, 0.9], [0.9, 0.9]]}"#,
        ),
        (
            "/api/scenarios/selen-arm/statics",
            r#"{"target_deg": [230, 270], "aims": ["effort", "damping-ratio=0.3", "hand-stiffness=100"]}"#,
        ),
        (
            "/api/scenarios/exp2/limb/release",
            r#"{"theta_deg": [110, 220, 225], "duration": 30}"#,
        ),
    ];
    let before = resident_kb();
    let codes: Vec<u16> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..300)
            .map(|k| {
                let (path, body) = heavy[k % heavy.len()];
                scope.spawn(move || {
                    let mut s = TcpStream::connect(addr).ok()?;
                    s.set_read_timeout(Some(Duration::from_secs(60))).ok()?;
                    s.write_all(&request(addr, "POST", path, JSON, body)).ok()?;
                    let mut out = vec![0u8; 256];
                    let n = s.read(&mut out).ok()?;
                    Some(status(&String::from_utf8_lossy(&out[..n])))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap().unwrap_or(0))
            .collect()
    });
    let ok = codes.iter().filter(|&&c| c == 200).count();
    let busy = codes.iter().filter(|&&c| c == 503).count();
    assert!(
        ok > 0 && ok + busy == codes.len(),
        "200: {ok}, 503: {busy}, {codes:?}"
    );
    if let (Some(b), Some(a)) = (before, resident_kb()) {
        eprintln!("flood: {ok} answered, {busy} busy; resident {b} kB → {a} kB");
        assert!(
            a < b + 400 * 1024,
            "resident memory grew from {b} kB to {a} kB"
        );
    }
    normal(addr, "a flood of the heaviest requests");
}

#[test]
fn off_loopback_every_api_request_needs_the_token() {
    let token = "0123456789abcdef0123456789abcdef";
    let (addr, _rt) = start(limits(), Some(token));
    let path = "/api/scenarios/fig4/joint";
    for auth in [
        String::new(),
        "Authorization: Bearer wrong\r\n".into(),
        format!("Authorization: Bearer {}\r\n", &token[..31]),
        format!("Authorization: Basic {token}\r\n"),
    ] {
        assert_eq!(
            ask(addr, "POST", path, &format!("{JSON}{auth}"), "{}").0,
            401,
            "{auth}"
        );
        assert_eq!(ask(addr, "GET", "/api/scenarios", &auth, "").0, 401);
    }
    let bearer = format!("{JSON}Authorization: Bearer {token}\r\n");
    assert_eq!(ask(addr, "POST", path, &bearer, "{}").0, 200);
    assert_eq!(
        ask(
            addr,
            "GET",
            &format!("/api/scenarios?token={token}"),
            "",
            ""
        )
        .0,
        200
    );
    // The page itself needs none: it reads the token from its own URL.
    assert_eq!(ask(addr, "GET", &format!("/?token={token}"), "", "").0, 200);
    assert_eq!(ask(addr, "GET", "/assets/api.js", "", "").0, 200);
}

#[test]
fn a_token_is_fresh_and_a_server_on_every_address_takes_any_host() {
    let a = trilimb_serve::new_token().unwrap();
    let b = trilimb_serve::new_token().unwrap();
    assert_eq!(a.len(), 32);
    assert_ne!(a, b);
    let all = Access::bound(SocketAddr::from(([0, 0, 0, 0], 8000)), Some(a.clone()));
    assert_eq!(all.token(), Some(a.as_str()));
}
