//! trilimb's explorer: a local web app on the commands crate
//! (`trilimb serve`, docs/serve.md). The page and its scripts are embedded
//! in the binary; every request is a JSON body checked by the same code as
//! the CLI, computed on a bounded pool, and answered with the record the
//! command functions return.
//!
//! Limits, so that no request can hurt the machine or the server:
//! - a request body is at most [`Limits::body_bytes`] (64 KiB);
//! - at most [`Limits::concurrent`] computations run at once, at most
//!   [`Limits::queued`] wait, each for at most [`Limits::wait`]; beyond that
//!   the answer is 503;
//! - a computation answered after [`Limits::compute`] is a 503 (it runs to
//!   its end, holding its slot, so the bound on concurrent work holds);
//! - every option is bounded by the commands crate (durations, counts), so
//!   the work behind one request is bounded too.
//!
//! Bad input is a 400 whose body is `{"error": "…"}` with the CLI's
//! one-line message. The server reads no file beyond the scenarios it was
//! given at start and writes none.

#![warn(missing_docs)]

mod assets;
mod routes;

pub use routes::router;

use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::Semaphore;
use trilimb_backends::scenario::Scenario;

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// `--host` is not an IP address (or `localhost`).
    #[error("--host = `{0}` is not an IP address (e.g. 127.0.0.1, ::1, 0.0.0.0)")]
    Host(String),
    /// Two scenarios share a name.
    #[error("two scenarios are named `{0}`; each needs its own name")]
    DuplicateName(String),
    /// No scenario to serve.
    #[error("no scenario to serve")]
    NoScenario,
    /// A scenario did not load.
    #[error(transparent)]
    Scenario(#[from] trilimb_backends::BackendError),
    /// The address could not be bound, or serving failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// Bounds on what requests may cost.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Largest request body (bytes).
    pub body_bytes: usize,
    /// Computations running at once.
    pub concurrent: usize,
    /// Computations waiting for a slot at most; more are answered 503.
    pub queued: usize,
    /// Longest wait for a slot; then 503.
    pub wait: Duration,
    /// Longest computation before the answer is 503.
    pub compute: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            body_bytes: 64 * 1024,
            concurrent: std::thread::available_parallelism().map_or(2, |n| n.get()),
            queued: 64,
            wait: Duration::from_secs(10),
            compute: Duration::from_secs(30),
        }
    }
}

/// The server's state: the scenarios it serves and its limits.
pub struct App {
    scenarios: Vec<Arc<Scenario>>,
    limits: Limits,
    slots: Arc<Semaphore>,
    waiting: std::sync::atomic::AtomicUsize,
}

impl App {
    /// An app serving `scenarios` (names must differ) within `limits`.
    pub fn new(scenarios: Vec<Scenario>, limits: Limits) -> Result<Arc<Self>, ServeError> {
        if scenarios.is_empty() {
            return Err(ServeError::NoScenario);
        }
        for (k, s) in scenarios.iter().enumerate() {
            if scenarios[..k].iter().any(|t| t.name() == s.name()) {
                return Err(ServeError::DuplicateName(s.name().to_string()));
            }
        }
        Ok(Arc::new(Self {
            scenarios: scenarios.into_iter().map(Arc::new).collect(),
            slots: Arc::new(Semaphore::new(limits.concurrent.max(1))),
            limits,
            waiting: std::sync::atomic::AtomicUsize::new(0),
        }))
    }

    /// Every built-in scenario.
    pub fn builtin(limits: Limits) -> Result<Arc<Self>, ServeError> {
        let all = trilimb_backends::scenario::builtin_names()
            .into_iter()
            .map(Scenario::builtin)
            .collect::<Result<_, _>>()?;
        Self::new(all, limits)
    }

    /// Computing slots free now (of [`Limits::concurrent`]).
    pub fn free_slots(&self) -> usize {
        self.slots.available_permits()
    }

    fn scenario(&self, name: &str) -> Option<Arc<Scenario>> {
        self.scenarios.iter().find(|s| s.name() == name).cloned()
    }
}

/// Where to listen.
#[derive(Debug, Clone)]
pub struct Config {
    /// The address (`127.0.0.1` unless told otherwise).
    pub host: String,
    /// The port; 0 picks a free one.
    pub port: u16,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            host: "127.0.0.1".into(),
            port: 8000,
        }
    }
}

impl Config {
    /// The socket address, or [`ServeError::Host`].
    pub fn address(&self) -> Result<SocketAddr, ServeError> {
        let ip: IpAddr = match self.host.as_str() {
            "localhost" => IpAddr::from([127, 0, 0, 1]),
            h => h
                .trim_start_matches('[')
                .trim_end_matches(']')
                .parse()
                .map_err(|_| ServeError::Host(self.host.clone()))?,
        };
        Ok(SocketAddr::new(ip, self.port))
    }
}

/// Serves `app` at `config` until Ctrl-C or SIGTERM; `ready` is called with the URL
/// once the socket is bound.
pub fn run(app: Arc<App>, config: &Config, ready: impl FnOnce(&str)) -> Result<(), ServeError> {
    let addr = config.address()?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(async move {
        // Ctrl-C (and, on Unix, SIGTERM) end the server gracefully. The
        // handlers are in place before the URL is printed: a signal sent as
        // soon as the server is up stops it cleanly.
        #[cfg(unix)]
        let shutdown = {
            use tokio::signal::unix::{SignalKind, signal};
            let mut int = signal(SignalKind::interrupt())?;
            let mut term = signal(SignalKind::terminate())?;
            async move {
                tokio::select! {
                    _ = int.recv() => {}
                    _ = term.recv() => {}
                }
            }
        };
        #[cfg(not(unix))]
        let shutdown = async {
            let _ = tokio::signal::ctrl_c().await;
        };
        let listener = tokio::net::TcpListener::bind(addr).await?;
        let bound = listener.local_addr()?;
        let host = match bound.ip() {
            IpAddr::V6(ip) => format!("[{ip}]"),
            IpAddr::V4(ip) => ip.to_string(),
        };
        ready(&format!("http://{host}:{}/", bound.port()));
        axum::serve(listener, router(app))
            .with_graceful_shutdown(shutdown)
            .await?;
        Ok(())
    })
}
