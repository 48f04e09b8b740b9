//! trilimb's explorer: a local web app on the commands crate
//! (`trilimb serve`, docs/serve.md). The page and its scripts are embedded
//! in the binary; every request is a JSON body checked by the same code as
//! the CLI, computed on a bounded pool, and answered with the record the
//! command functions return.
//!
//! Limits, so that no request can hurt the machine or the server
//! (docs/serve.md#limits):
//! - a request's headers arrive within [`Limits::header_read`] (an idle
//!   keep-alive connection is closed after the same time), its body within
//!   [`Limits::body_read`], and the body is at most [`Limits::body_bytes`];
//! - at most [`Limits::connections`] connections are open; beyond that new
//!   ones wait in the listen queue while open ones are served;
//! - at most [`Limits::concurrent`] computations run at once, at most
//!   [`Limits::queued`] wait, each for at most [`Limits::wait`]; beyond that
//!   the answer is 503;
//! - a computation answered after [`Limits::compute`] is a 503 (it runs to
//!   its end, holding its slot, so the bound on concurrent work holds);
//! - every option is bounded by the commands crate (durations, counts), so
//!   the work behind one request is bounded too.
//!
//! Who may drive it ([`Access`], docs/serve.md#who-may-drive-it): only
//! requests whose `Host` is the server's, from its own page or from no
//! page at all, with JSON bodies, and off loopback with the token.
//!
//! Bad input is a 400 whose body is `{"error": "…"}` with the CLI's
//! one-line message; a failure while running (a dead engine worker) is a
//! 503 that says so. The server reads no file beyond the scenarios it was
//! given at start, writes none, and names no local path in an answer.

#![warn(missing_docs)]

mod assets;
mod guard;
mod routes;

pub use guard::{Access, new_token};
pub use routes::{router, status_of};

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
    /// Connections open at once; more wait to be accepted.
    pub connections: usize,
    /// Longest wait for a request's headers, and for the next request on
    /// an idle keep-alive connection; then the connection is closed.
    pub header_read: Duration,
    /// Longest wait for a request's whole body; then 408.
    pub body_read: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            body_bytes: 64 * 1024,
            concurrent: std::thread::available_parallelism().map_or(2, |n| n.get()),
            queued: 64,
            wait: Duration::from_secs(10),
            compute: Duration::from_secs(30),
            connections: 256,
            header_read: Duration::from_secs(10),
            body_read: Duration::from_secs(10),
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

/// Where a started server listens, as [`run`] tells its caller.
#[derive(Debug, Clone)]
pub struct Listening {
    /// The page's URL, with `?token=…` off loopback.
    pub url: String,
    /// The token every API request needs, off loopback.
    pub token: Option<String>,
}

/// Serves `app` at `config` until Ctrl-C or SIGTERM; `ready` is called once
/// the socket is bound. Off loopback a fresh token is required on every API
/// request ([`Access`]). SIGPIPE is ignored from here on: a client that
/// resets mid-answer is an error on its connection, never the end of the
/// process.
pub fn run(
    app: Arc<App>,
    config: &Config,
    ready: impl FnOnce(&Listening),
) -> Result<(), ServeError> {
    let addr = config.address()?;
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to "ignore" installs no
    // handler; it is async-signal-safe and valid for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_IGN);
    }
    let token = if addr.ip().is_loopback() {
        None
    } else {
        Some(new_token()?)
    };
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
        let url = match &token {
            Some(t) => format!("http://{host}:{}/?token={t}", bound.port()),
            None => format!("http://{host}:{}/", bound.port()),
        };
        ready(&Listening {
            url,
            token: token.clone(),
        });
        serve(listener, app, Access::bound(bound, token), shutdown).await?;
        Ok(())
    })
}

/// Serves `app` on `listener` under `access` until `shutdown` resolves,
/// then lets open requests finish (at most 5 s). The accept loop is the
/// server's own (hyper's HTTP/1 with a timer) so that [`Limits`]' header
/// timeout and connection cap hold.
pub async fn serve(
    listener: tokio::net::TcpListener,
    app: Arc<App>,
    access: Access,
    shutdown: impl std::future::Future<Output = ()>,
) -> std::io::Result<()> {
    use hyper_util::rt::{TokioIo, TokioTimer};
    let limits = app.limits;
    let connections = Arc::new(Semaphore::new(limits.connections.max(1)));
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let service = hyper_util::service::TowerToHyperService::new(router(app, access));
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.header_read)
        // Headers beyond 16 KiB, or more than hyper's 100, are a 431.
        .max_buf_size(16 * 1024)
        .keep_alive(true);
    tokio::pin!(shutdown);
    loop {
        let permit = tokio::select! {
            p = connections.clone().acquire_owned() => p.map_err(std::io::Error::other)?,
            () = &mut shutdown => break,
        };
        let stream = tokio::select! {
            s = listener.accept() => s,
            () = &mut shutdown => break,
        };
        let stream = match stream {
            Ok((s, _)) => s,
            // Out of file descriptors, or a connection reset before it was
            // accepted: wait a little and go on, as hyper's examples do.
            Err(_) => {
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        let _ = stream.set_nodelay(true);
        let connection =
            graceful.watch(http.serve_connection(TokioIo::new(stream), service.clone()));
        tokio::spawn(async move {
            // A connection's end, whatever its reason (a reset, a header
            // time-out), is its own business.
            let _ = connection.await;
            drop(permit);
        });
    }
    drop(listener);
    tokio::select! {
        () = graceful.shutdown() => {}
        () = tokio::time::sleep(Duration::from_secs(5)) => {}
    }
    Ok(())
}
