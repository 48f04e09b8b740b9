//! The endpoints (docs/serve.md): the page and its scripts, the scenario
//! list, and one POST per computation, each a JSON body of the matching
//! options struct of `trilimb_commands::explore` or `statics`.

use crate::guard::{self, Access};
use crate::{App, assets};
use axum::Router;
use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{MethodRouter, get, post};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use trilimb_backends::scenario::Scenario;
use trilimb_commands::explore::{self, joint, limb};
use trilimb_commands::{CommandError, statics};

/// The app's routes, behind `access`'s checks, every answer with the
/// headers of [`assets::SECURITY_HEADERS`].
pub fn router(app: Arc<App>, access: Access) -> Router {
    Router::new()
        .route("/", get(|| async { assets::page("index.html") }))
        .route("/assets/{file}", get(asset))
        .route("/api/scenarios", get(scenarios))
        .route("/api/scenarios/{name}/joint", endpoint(joint::view))
        .route(
            "/api/scenarios/{name}/joint/trajectory",
            endpoint(joint::trajectory),
        )
        .route(
            "/api/scenarios/{name}/limb/equilibria",
            endpoint(limb::equilibria),
        )
        .route(
            "/api/scenarios/{name}/limb/release",
            endpoint(limb::release),
        )
        .route(
            "/api/scenarios/{name}/statics",
            endpoint(statics::record_for),
        )
        .fallback(|| async { error(StatusCode::NOT_FOUND, "no such page or endpoint") })
        .method_not_allowed_fallback(|| async {
            error(
                StatusCode::METHOD_NOT_ALLOWED,
                "this path does not take that method (pages are GET, computations POST)",
            )
        })
        .with_state(app)
        .layer(axum::middleware::from_fn_with_state(
            Arc::new(access),
            guard::check,
        ))
        .layer(axum::middleware::map_response(assets::secure))
}

/// A computation as a POST endpoint: its options in the body, its record
/// out (see [`compute`]).
fn endpoint<O, R>(f: fn(&Scenario, &O) -> trilimb_commands::Result<R>) -> MethodRouter<Arc<App>>
where
    O: DeserializeOwned + Send + 'static,
    R: Serialize + Send + 'static,
{
    post(move |app, name, body| compute(app, name, body, f))
}

async fn asset(Path(file): Path<String>) -> Response {
    assets::page(&file)
}

async fn scenarios(State(app): State<Arc<App>>) -> Response {
    let list: Vec<explore::ScenarioInfo> = app.scenarios.iter().map(|s| explore::info(s)).collect();
    json(StatusCode::OK, &list)
}

/// `{"error": message}` with `status`.
pub(crate) fn error(status: StatusCode, message: &str) -> Response {
    json(status, &serde_json::json!({ "error": message }))
}

fn json(status: StatusCode, value: &impl Serialize) -> Response {
    match serde_json::to_vec(value) {
        Ok(body) => (
            status,
            [
                (header::CONTENT_TYPE, "application/json"),
                (header::CACHE_CONTROL, "no-store"),
            ],
            body,
        )
            .into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

/// Reads the body (at most the limit), parses it as `O`, waits for a slot,
/// and runs `f` on the scenario in a blocking thread within the time limit.
async fn compute<O, R>(
    State(app): State<Arc<App>>,
    Path(name): Path<String>,
    body: Body,
    f: fn(&Scenario, &O) -> trilimb_commands::Result<R>,
) -> Response
where
    O: DeserializeOwned + Send + 'static,
    R: Serialize + Send + 'static,
{
    let bytes = match read_body(body, &app.limits).await {
        Ok(b) => b,
        Err(answer) => return answer,
    };
    let options: O = match serde_json::from_slice(&bytes) {
        Ok(o) => o,
        Err(e) => {
            return error(
                StatusCode::BAD_REQUEST,
                &format!("the request body is not valid options: {e}"),
            );
        }
    };
    let Some(sc) = app.scenario(&name) else {
        let known: Vec<&str> = app.scenarios.iter().map(|s| s.name()).collect();
        return error(
            StatusCode::BAD_REQUEST,
            &format!(
                "unknown scenario `{}` (known: {})",
                name.chars().take(64).collect::<String>(),
                known.join(", ")
            ),
        );
    };
    // A free slot, else a place in a bounded queue: beyond it, or after
    // the wait, the server is busy.
    let permit = match app.slots.clone().try_acquire_owned() {
        Ok(p) => p,
        Err(_) => {
            if app.waiting.fetch_add(1, Ordering::SeqCst) >= app.limits.queued {
                app.waiting.fetch_sub(1, Ordering::SeqCst);
                return busy("the server is busy: too many requests waiting; try again");
            }
            let p = tokio::time::timeout(app.limits.wait, app.slots.clone().acquire_owned()).await;
            app.waiting.fetch_sub(1, Ordering::SeqCst);
            match p {
                Ok(Ok(p)) => p,
                _ => {
                    return busy(
                        "the server is busy: no computing slot came free in time; try again",
                    );
                }
            }
        }
    };
    let task = tokio::task::spawn_blocking(move || {
        // The slot is held until the computation ends, even after a
        // time-out answered the request.
        let _permit = permit;
        f(&sc, &options)
    });
    match tokio::time::timeout(app.limits.compute, task).await {
        Err(_) => busy(&format!(
            "the computation took longer than {} s; try a shorter run",
            app.limits.compute.as_secs_f64()
        )),
        Ok(Err(_)) => error(
            StatusCode::INTERNAL_SERVER_ERROR,
            "the computation failed unexpectedly (a bug: please report it)",
        ),
        Ok(Ok(Ok(record))) => json(StatusCode::OK, &record),
        Ok(Ok(Err(e))) => command_error(&e),
    }
}

/// The body, at most [`crate::Limits::body_bytes`] of it (413 beyond), read
/// within [`crate::Limits::body_read`] (408 after).
async fn read_body(body: Body, limits: &crate::Limits) -> Result<axum::body::Bytes, Response> {
    use http_body_util::{BodyExt, Limited};
    let limit = limits.body_bytes;
    let read = tokio::time::timeout(limits.body_read, Limited::new(body, limit).collect()).await;
    match read {
        Err(_) => Err(error(
            StatusCode::REQUEST_TIMEOUT,
            &format!(
                "the request body did not arrive within {} s",
                limits.body_read.as_secs_f64()
            ),
        )),
        Ok(Ok(collected)) => Ok(collected.to_bytes()),
        Ok(Err(e)) if e.is::<http_body_util::LengthLimitError>() => Err(error(
            StatusCode::PAYLOAD_TOO_LARGE,
            &format!("the request body is over {limit} bytes"),
        )),
        Ok(Err(_)) => Err(error(
            StatusCode::BAD_REQUEST,
            "the request body could not be read",
        )),
    }
}

fn busy(message: &str) -> Response {
    let mut r = error(StatusCode::SERVICE_UNAVAILABLE, message);
    r.headers_mut()
        .insert(header::RETRY_AFTER, header::HeaderValue::from_static("1"));
    r
}

/// The status of a command's error (docs/serve.md#errors): the request's
/// mistake is a 400; a failure while running (an engine's worker that died
/// or hung) is a 503, since another try may succeed; an analysis that
/// failed on a valid request is a 500.
pub fn status_of(e: &CommandError) -> StatusCode {
    use trilimb_commands::Failure;
    match e.failure() {
        Failure::Input => StatusCode::BAD_REQUEST,
        Failure::Run => StatusCode::SERVICE_UNAVAILABLE,
        Failure::Numerical => StatusCode::INTERNAL_SERVER_ERROR,
    }
}

fn command_error(e: &CommandError) -> Response {
    error(status_of(e), &e.to_string())
}
