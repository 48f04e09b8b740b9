//! Every endpoint of the explorer, in process (tower's `oneshot`), and a
//! fuzz of hostile requests: each is answered 400 (or 503), never a panic,
//! a hang or a 500.

use axum::body::Body;
use axum::http::{Request, StatusCode};
use serde_json::{Value, json};
use std::sync::Arc;
use std::time::Duration;
use tower::ServiceExt;
use trilimb_serve::{Access, App, Limits, router};

fn app() -> Arc<App> {
    App::builtin(Limits::default()).unwrap()
}

/// Sends `req` to a loopback server on port 8000, as a browser or client
/// on this machine would (with its `Host`).
async fn send(app: &Arc<App>, mut req: Request<Body>) -> (StatusCode, Vec<u8>, String) {
    req.headers_mut()
        .entry("host")
        .or_insert_with(|| "127.0.0.1:8000".parse().unwrap());
    let r = router(app.clone(), Access::loopback(8000))
        .oneshot(req)
        .await
        .unwrap();
    let status = r.status();
    let kind = r
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    let body = axum::body::to_bytes(r.into_body(), usize::MAX)
        .await
        .unwrap()
        .to_vec();
    (status, body, kind)
}

async fn get(app: &Arc<App>, path: &str) -> (StatusCode, Vec<u8>, String) {
    send(app, Request::get(path).body(Body::empty()).unwrap()).await
}

async fn post_raw(app: &Arc<App>, path: &str, body: impl Into<Body>) -> (StatusCode, Value) {
    let req = Request::post(path)
        .header("content-type", "application/json")
        .body(body.into())
        .unwrap();
    let (status, body, kind) = send(app, req).await;
    assert_eq!(kind, "application/json", "{path}");
    (status, serde_json::from_slice(&body).unwrap())
}

async fn post(app: &Arc<App>, path: &str, body: Value) -> (StatusCode, Value) {
    post_raw(app, path, body.to_string()).await
}

#[tokio::test]
async fn the_page_and_its_scripts_are_served_with_their_types() {
    let app = app();
    let (s, body, kind) = get(&app, "/").await;
    assert_eq!(s, StatusCode::OK);
    assert!(kind.starts_with("text/html"));
    let page = String::from_utf8(body).unwrap();
    // Every script and style the page names is served, and none is from
    // elsewhere.
    let mut named = 0;
    for part in page.split("/assets/").skip(1) {
        let file = part.split('"').next().unwrap();
        let (s, _, kind) = get(&app, &format!("/assets/{file}")).await;
        assert_eq!(s, StatusCode::OK, "{file}");
        assert!(kind.starts_with("text/"), "{file}: {kind}");
        named += 1;
    }
    assert_eq!(
        named, 2,
        "the page names its style sheet and its entry module"
    );
    assert!(!page.contains("http://") && !page.contains("https://"));
    for file in ["api.js", "plot.js", "joint.js", "limb.js", "statics.js"] {
        let (s, body, kind) = get(&app, &format!("/assets/{file}")).await;
        assert_eq!(s, StatusCode::OK, "{file}");
        assert!(kind.starts_with("text/javascript"), "{file}");
        // Nothing from elsewhere: the one address is SVG's namespace name.
        let text = String::from_utf8(body)
            .unwrap()
            .replace("\"http://www.w3.org/2000/svg\"", "");
        assert!(
            !text.contains("http://") && !text.contains("https://"),
            "{file}"
        );
    }
    assert_eq!(
        get(&app, "/assets/../Cargo.toml").await.0,
        StatusCode::NOT_FOUND
    );
    assert_eq!(
        get(&app, "/assets/missing.js").await.0,
        StatusCode::NOT_FOUND
    );
    assert_eq!(get(&app, "/etc/passwd").await.0, StatusCode::NOT_FOUND);
}

#[tokio::test]
async fn the_scenario_list_names_every_built_in_scenario() {
    let app = app();
    let (s, body, _) = get(&app, "/api/scenarios").await;
    assert_eq!(s, StatusCode::OK);
    let list: Value = serde_json::from_slice(&body).unwrap();
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, trilimb_backends::scenario::builtin_names());
    let exp2 = list
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "exp2")
        .unwrap();
    assert_eq!(exp2["joints"], 3);
    assert_eq!(exp2["conditions"].as_array().unwrap().len(), 3);
    // No answer names a local path: a scenario's origin is its file name.
    for s in list.as_array().unwrap() {
        let origin = s["origin"].as_str().unwrap();
        assert!(
            origin.ends_with(".toml") && !origin.contains('/') && !origin.contains('\\'),
            "{origin}"
        );
    }
    let file = std::env::temp_dir().join("trilimb-serve-origin-test.toml");
    std::fs::write(
        &file,
        trilimb_backends::scenario::Scenario::builtin("fig4")
            .unwrap()
            .text()
            .replace("name = \"fig4\"", "name = \"mine\""),
    )
    .unwrap();
    let mine = trilimb_backends::scenario::Scenario::load(file.to_str().unwrap()).unwrap();
    std::fs::remove_file(&file).unwrap();
    let app = App::new(vec![mine], Limits::default()).unwrap();
    let (_, body, _) = get(&app, "/api/scenarios").await;
    let list: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(list[0]["origin"], "trilimb-serve-origin-test.toml");
    assert!(
        !String::from_utf8(body)
            .unwrap()
            .contains(&*std::env::temp_dir().to_string_lossy())
    );
}

/// Every answer, page or JSON or error, carries the full policy: nothing
/// from elsewhere, no framing, no `<base>` or form target, no Referer.
#[tokio::test]
async fn every_answer_carries_the_security_headers() {
    let app = app();
    for req in [
        Request::get("/").body(Body::empty()).unwrap(),
        Request::get("/assets/app.js").body(Body::empty()).unwrap(),
        Request::get("/api/scenarios").body(Body::empty()).unwrap(),
        Request::get("/nowhere").body(Body::empty()).unwrap(),
        Request::post("/api/scenarios/fig4/joint")
            .header("host", "evil.example")
            .body(Body::empty())
            .unwrap(),
    ] {
        let path = req.uri().to_string();
        let mut req = req;
        req.headers_mut()
            .entry("host")
            .or_insert_with(|| "127.0.0.1:8000".parse().unwrap());
        let r = router(app.clone(), Access::loopback(8000))
            .oneshot(req)
            .await
            .unwrap();
        let h = r.headers();
        let csp = h["content-security-policy"].to_str().unwrap();
        for part in [
            "default-src 'self'",
            "frame-ancestors 'none'",
            "base-uri 'none'",
            "form-action 'none'",
        ] {
            assert!(csp.contains(part), "{path}: {csp}");
        }
        assert_eq!(h["x-frame-options"], "DENY", "{path}");
        assert_eq!(h["x-content-type-options"], "nosniff", "{path}");
        assert_eq!(h["referrer-policy"], "no-referrer", "{path}");
    }
}

/// A server bound to every address cannot know its names: it answers any
/// `Host`, and the token guards every API request instead.
#[tokio::test]
async fn on_every_address_any_host_is_answered_with_the_token() {
    let app = app();
    let token = trilimb_serve::new_token().unwrap();
    let access = Access::bound(([0, 0, 0, 0], 8000).into(), Some(token.clone()));
    for (auth, want) in [
        (None, StatusCode::UNAUTHORIZED),
        (Some(format!("Bearer {token}")), StatusCode::OK),
    ] {
        let mut req = Request::get("/api/scenarios")
            .header("host", "my-machine.lan:8000")
            .body(Body::empty())
            .unwrap();
        if let Some(a) = auth {
            req.headers_mut()
                .insert("authorization", a.parse().unwrap());
        }
        let r = router(app.clone(), access.clone())
            .oneshot(req)
            .await
            .unwrap();
        assert_eq!(r.status(), want);
    }
}

#[tokio::test]
async fn the_joint_view_answers_fig4() {
    let app = app();
    let (s, v) = post(
        &app,
        "/api/scenarios/fig4/joint",
        json!({"aA": 0.5, "aB": 0.5}),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{v}");
    assert_eq!(v["stable_count"], 2);
    assert_eq!(v["equilibria"].as_array().unwrap().len(), 3);
    assert!(!v["nullcline"].as_array().unwrap().is_empty());
    assert_eq!(
        v["bifurcation"]["branch_points"].as_array().unwrap().len(),
        1
    );
    let (s, v) = post(
        &app,
        "/api/scenarios/fig4/joint",
        json!({"aA": 0.15, "aB": 0.15}),
    )
    .await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(v["stable_count"], 1);
    // The optima move: at π both, the joint has one equilibrium at 180°.
    let pi = std::f64::consts::PI;
    let body = json!({"parameters": {"muscles.A.x0": pi, "muscles.B.x0": pi}});
    let (s, v) = post(&app, "/api/scenarios/fig4/joint", body).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(v["equilibria"].as_array().unwrap().len(), 1);
}

#[tokio::test]
async fn a_phase_trajectory_is_returned() {
    let app = app();
    let body = json!({"joint": {"aA": 0.5, "aB": 0.5}, "theta_deg": 150.0, "omega": 0.1});
    let (s, v) = post(&app, "/api/scenarios/fig4/joint/trajectory", body).await;
    assert_eq!(s, StatusCode::OK, "{v}");
    assert_eq!(v["status"], "finished");
    let pts = v["points"].as_array().unwrap();
    assert!(pts.len() > 100);
    assert_eq!(pts[0][0].as_f64().unwrap(), 150.0);
}

#[tokio::test]
async fn limb_equilibria_and_a_release_on_every_backend() {
    let app = app();
    let act = json!([[0.9, 0.7], [0.7, 0.9], [0.9, 0.7]]);
    let (s, v) = post(
        &app,
        "/api/scenarios/exp2/limb/equilibria",
        json!({ "activations": act }),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{v}");
    assert_eq!(v["stable_count"], 6);
    let body = json!({"activations": act, "theta_deg": [110, 220, 225], "backends": ["all"], "duration": 10});
    let (s, v) = post(&app, "/api/scenarios/exp2/limb/release", body).await;
    assert_eq!(s, StatusCode::OK, "{v}");
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), trilimb_backends::all_backends().len());
    let ne = runs
        .iter()
        .find(|r| r["backend"] == "newton-euler")
        .unwrap();
    assert!(ne["gaps"].is_array() && ne["max_gap_m"].as_f64().unwrap() < 1e-6);
    let reduced = runs.iter().find(|r| r["backend"] == "reduced").unwrap();
    assert!(reduced["gaps"].is_null());
    assert_eq!(
        reduced["time"].as_array().unwrap().len(),
        reduced["tips"].as_array().unwrap().len()
    );
}

#[tokio::test]
async fn statics_solves_a_posture_and_says_why_another_is_unreachable() {
    let app = app();
    let (s, v) = post(
        &app,
        "/api/scenarios/exp1/statics",
        json!({"target_deg": [137, 219, 134]}),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{v}");
    assert_eq!(v["status"], "solved");
    assert_eq!(
        v["verified"].as_object().unwrap().len(),
        trilimb_backends::engine_names().len()
    );
    let (s, v) = post(
        &app,
        "/api/scenarios/exp1/statics",
        json!({"target_deg": [60, 180, 180], "aims": ["effort", "stiffness=50"]}),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{v}");
    assert_eq!(v["status"], "infeasible");
    assert!(v["reason"].as_str().unwrap().contains("cannot hold"), "{v}");
}

/// Requests no endpoint may accept: each must be a 400 with a message.
#[tokio::test]
async fn hostile_requests_are_answered_400_with_a_message() {
    let app = app();
    let huge = format!("{{\"aA\": 0.5, \"pad\": \"{}\"}}", "x".repeat(70 * 1024));
    let deep = format!("{}0{}", "[".repeat(100_000), "]".repeat(100_000));
    let cases: Vec<(&str, String)> = vec![
        ("fig4/joint", "NaN".into()),
        ("fig4/joint", r#"{"aA": NaN}"#.into()),
        ("fig4/joint", r#"{"aA": 1e999}"#.into()),
        ("fig4/joint", r#"{"aA": 1e300}"#.into()),
        ("fig4/joint", r#"{"aA": -0.1}"#.into()),
        ("fig4/joint", r#"{"aA": "half"}"#.into()),
        ("fig4/joint", r#"{"aA": 0.5, "volume": 11}"#.into()),
        ("fig4/joint", r#"{"omega_max": 1e300}"#.into()),
        ("fig4/joint", r#"{"omega_max": 0}"#.into()),
        ("fig4/joint", r#"{"parameters": {"model.mass": 2}}"#.into()),
        (
            "fig4/joint",
            r#"{"parameters": {"muscles.A.x0": 1e300}}"#.into(),
        ),
        (
            "fig4/joint",
            r#"{"parameters": {"muscles.A.x0": -5}}"#.into(),
        ),
        ("fig4/joint", r#"{"aA": 0.5"#.into()),
        ("fig4/joint", "".into()),
        ("fig4/joint", huge.clone()),
        ("fig4/joint", deep.clone()),
        ("exp1/joint", "{}".into()),
        ("nosuch/joint", "{}".into()),
        (
            "fig4/joint/trajectory",
            r#"{"joint": {}, "theta_deg": 1e300}"#.into(),
        ),
        (
            "fig4/joint/trajectory",
            r#"{"joint": {}, "theta_deg": 90, "duration": 1e300}"#.into(),
        ),
        (
            "fig4/joint/trajectory",
            r#"{"joint": {}, "theta_deg": 90, "duration": -1}"#.into(),
        ),
        (
            "fig4/joint/trajectory",
            r#"{"joint": {}, "theta_deg": 400}"#.into(),
        ),
        (
            "fig4/joint/trajectory",
            r#"{"joint": {}, "theta_deg": 90, "omega": 1e9}"#.into(),
        ),
        ("fig4/joint/trajectory", r#"{"aA": 0.5}"#.into()),
        (
            "exp2/limb/equilibria",
            r#"{"activations": [[0.5, 0.5]]}"#.into(),
        ),
        (
            "exp2/limb/equilibria",
            r#"{"activations": [[0.5, 2], [0.5, 0.5], [0.5, 0.5]]}"#.into(),
        ),
        ("exp2/limb/equilibria", r#"{"activations": "all"}"#.into()),
        (
            "exp2/limb/release",
            r#"{"theta_deg": [180, 180, 180], "backends": ["bullet"]}"#.into(),
        ),
        (
            "exp2/limb/release",
            r#"{"theta_deg": [180, 180, 180], "duration": 1e300}"#.into(),
        ),
        (
            "exp2/limb/release",
            r#"{"theta_deg": [180, 180, 180], "duration": 121}"#.into(),
        ),
        ("exp2/limb/release", r#"{"theta_deg": [180, 180]}"#.into()),
        (
            "exp2/limb/release",
            r#"{"theta_deg": [10, 180, 180]}"#.into(),
        ),
        (
            "exp2/limb/release",
            format!(
                r#"{{"theta_deg": [180, 180, 180], "backends": [{}]}}"#,
                vec!["\"reduced\""; 50].join(",")
            ),
        ),
        ("exp1/statics", r#"{"target_deg": [180]}"#.into()),
        ("exp1/statics", r#"{"target_deg": [300, 180, 180]}"#.into()),
        (
            "exp1/statics",
            r#"{"target_deg": [180, 180, 180], "aims": ["happiness"]}"#.into(),
        ),
        (
            "exp1/statics",
            r#"{"target_deg": [180, 180, 180], "aims": ["stiffness=-1"]}"#.into(),
        ),
        (
            "exp1/statics",
            r#"{"target_deg": [180, 180, 180], "margin": -1}"#.into(),
        ),
        (
            "exp1/statics",
            format!(
                r#"{{"target_deg": [180, 180, 180], "aims": [{}]}}"#,
                vec!["\"effort\""; 20].join(",")
            ),
        ),
    ];
    for (path, body) in cases {
        let (s, v) = post_raw(&app, &format!("/api/scenarios/{path}"), body.clone()).await;
        let shown: String = body.chars().take(80).collect();
        let want = if body.len() > 64 * 1024 {
            StatusCode::PAYLOAD_TOO_LARGE
        } else {
            StatusCode::BAD_REQUEST
        };
        assert_eq!(s, want, "{path} {shown}: {v}");
        let message = v["error"].as_str().unwrap_or_default();
        assert!(
            !message.is_empty() && !message.contains('\n') && message.len() < 600,
            "{path} {shown}: {message}"
        );
    }
}

/// A small deterministic generator for the random fuzz.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn pick<T: Clone>(&mut self, from: &[T]) -> T {
        from[(self.next() % from.len() as u64) as usize].clone()
    }
}

/// Random bodies from hostile and ordinary pieces: every answer is 200,
/// 400 or 503 with a JSON body, never a 500 or a panic.
#[tokio::test]
async fn random_requests_never_fail_the_server() {
    let app = app();
    let mut rng = SplitMix(2012);
    let numbers = [
        json!(0.0),
        json!(0.5),
        json!(1.0),
        json!(-1.0),
        json!(1e300),
        json!(-1e300),
        json!(5e-324),
        json!(180.0),
        json!(1e9),
        json!("0.5"),
        json!(null),
        json!([0.5]),
        json!({}),
        json!(true),
    ];
    let mut answered = [0usize; 3];
    for _ in 0..300 {
        let kind = rng.next() % 5;
        // A field's ordinary value three times in four, else a hostile one.
        let mut v = |ordinary: f64| {
            if rng.next().is_multiple_of(4) {
                rng.pick(&numbers)
            } else {
                json!(ordinary)
            }
        };
        let (path, body) = match kind {
            0 => (
                "fig4/joint",
                json!({"aA": v(0.3), "aB": v(0.6), "omega_max": v(0.6), "parameters": {"muscles.A.x0": v(2.0)}}),
            ),
            1 => (
                "fig3/joint/trajectory",
                json!({"joint": {"aA": v(0.25), "aB": v(0.25)}, "theta_deg": v(120.0), "omega": v(0.1), "duration": v(20.0)}),
            ),
            2 => (
                "exp1/limb/equilibria",
                json!({"activations": [[v(0.1), v(0.1)], [v(0.2), v(0.1)], [v(0.1), v(0.3)]]}),
            ),
            3 => (
                "exp2/limb/release",
                json!({"activations": [[v(0.9), v(0.7)], [0.5, 0.5], [0.5, 0.5]], "theta_deg": [v(150.0), 180, 180], "duration": v(5.0)}),
            ),
            _ => (
                "exp1/statics",
                json!({"target_deg": [v(150.0), v(200.0), 180], "margin": v(0.1)}),
            ),
        };
        let (s, v) = post(&app, &format!("/api/scenarios/{path}"), body.clone()).await;
        match s {
            StatusCode::OK => answered[0] += 1,
            StatusCode::BAD_REQUEST => {
                assert!(v["error"].is_string(), "{path} {body}: {v}");
                answered[1] += 1;
            }
            StatusCode::SERVICE_UNAVAILABLE => answered[2] += 1,
            _ => panic!("{path} {body}: {s} {v}"),
        }
    }
    // Both kinds of answer were exercised.
    assert!(answered[0] > 30 && answered[1] > 30, "{answered:?}");
}

/// With one slot and no queue, a second request while the first computes
/// is told the server is busy (503, Retry-After); a computation over its
/// time limit is a 503 too.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_busy_server_answers_503() {
    let limits = Limits {
        concurrent: 1,
        queued: 0,
        ..Limits::default()
    };
    let app = App::builtin(limits).unwrap();
    let long = json!({"theta_deg": [110, 220, 225], "backends": ["all"], "duration": 120});
    let first = {
        let app = app.clone();
        let long = long.clone();
        tokio::spawn(async move { post(&app, "/api/scenarios/exp2/limb/release", long).await })
    };
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while app.free_slots() == 1 {
        assert!(
            std::time::Instant::now() < deadline,
            "the first request never started"
        );
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
    let (s, v) = post(&app, "/api/scenarios/fig4/joint", json!({})).await;
    assert_eq!(s, StatusCode::SERVICE_UNAVAILABLE, "{v}");
    assert!(v["error"].as_str().unwrap().contains("busy"));
    assert_eq!(first.await.unwrap().0, StatusCode::OK);

    let limits = Limits {
        compute: Duration::from_millis(1),
        ..Limits::default()
    };
    let app = App::builtin(limits).unwrap();
    let (s, v) = post(&app, "/api/scenarios/exp2/limb/release", long).await;
    assert_eq!(s, StatusCode::SERVICE_UNAVAILABLE, "{v}");
    assert!(v["error"].as_str().unwrap().contains("longer than"), "{v}");
}

#[test]
fn the_app_refuses_duplicate_names_and_a_bad_host() {
    let fig4 = trilimb_backends::scenario::Scenario::builtin("fig4").unwrap();
    assert!(App::new(vec![fig4.clone(), fig4], Limits::default()).is_err());
    assert!(App::new(vec![], Limits::default()).is_err());
    let config = trilimb_serve::Config {
        host: "example.org".into(),
        port: 8000,
    };
    assert!(config.address().is_err());
    let config = trilimb_serve::Config::default();
    assert!(config.address().unwrap().ip().is_loopback());
}

/// Each class of failure has its one status, as the CLI has its one exit
/// code (docs/cli.md#exit-codes): a mistake in the request 400, an engine
/// that failed while running 503, an analysis that failed 500.
#[test]
fn each_class_of_failure_has_its_status() {
    use trilimb_backends::{BackendError, EvalError};
    use trilimb_commands::{CommandError, Failure};
    let worker = || BackendError::Worker {
        engine: "opensim",
        problem: "its worker ended (exit status: 139): Segmentation fault".into(),
    };
    let cases = [
        (CommandError::input("aA[0] = NaN"), Failure::Input, 400),
        (
            CommandError::Backend(BackendError::Invalid {
                what: "x",
                rule: "y",
            }),
            Failure::Input,
            400,
        ),
        (CommandError::Backend(worker()), Failure::Run, 503),
        (
            CommandError::Analysis(trilimb_analysis::AnalysisError::Backend(worker())),
            Failure::Run,
            503,
        ),
        (
            CommandError::Evaluation(EvalError::Singular),
            Failure::Numerical,
            500,
        ),
    ];
    for (e, failure, status) in cases {
        assert_eq!(e.failure(), failure, "{e}");
        assert_eq!(trilimb_serve::status_of(&e).as_u16(), status, "{e}");
        assert_eq!(e.is_input(), failure == Failure::Input, "{e}");
    }
}
