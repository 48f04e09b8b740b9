//! The pool of OpenSim worker processes: `python -u -c worker.py`, each
//! speaking one JSON line per request and one per answer. A thread takes an
//! idle worker, or starts one while fewer than one per core are alive, or
//! else waits (at most the request time-out) for one to come back; so a
//! command starts its workers once, and a long-lived process (the server)
//! never holds more than one per core. A worker idle for
//! [`IDLE_VAR`] seconds (default 60) is stopped. A worker that dies, hangs
//! past the timeout or prints something that is not an answer is stopped
//! and named in the error; the next request starts a fresh one.

use crate::BackendError;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// The worker's Python source, which lives beside this file.
const SCRIPT: &str = include_str!("worker.py");

/// The environment variable that overrides the per-request timeout (s).
pub(super) const TIMEOUT_VAR: &str = "TRILIMB_OPENSIM_TIMEOUT";

/// Seconds a request may take unless [`TIMEOUT_VAR`] says otherwise: far
/// beyond a 30-s run at accuracy 1e-10 (about a second), short of a hang.
const DEFAULT_TIMEOUT_S: f64 = 600.0;

/// The environment variable that overrides how long an idle worker is
/// kept (s).
pub const IDLE_VAR: &str = "TRILIMB_OPENSIM_IDLE";

/// The workers: the idle ones (with when they became idle) and how many
/// are alive, idle or busy.
struct Pool {
    idle: Vec<(Worker, Instant)>,
    alive: usize,
}

static POOL: Mutex<Pool> = Mutex::new(Pool {
    idle: Vec::new(),
    alive: 0,
});

/// Signalled when a worker comes back or a place in the pool frees.
static FREED: Condvar = Condvar::new();

fn pool() -> MutexGuard<'static, Pool> {
    POOL.lock().unwrap_or_else(|p| p.into_inner())
}

/// Workers alive at most: one per core.
fn max_workers() -> usize {
    std::thread::available_parallelism().map_or(2, |n| n.get())
}

/// How long an idle worker is kept: [`IDLE_VAR`], else 60 s.
fn idle_limit() -> Duration {
    std::env::var(IDLE_VAR)
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 0.0 && *s <= 1e6)
        .map_or(Duration::from_secs(60), Duration::from_secs_f64)
}

/// The workers alive now, and how many of them are idle.
pub fn workers() -> (usize, usize) {
    let mut p = pool();
    let stale = reap(&mut p);
    let counts = (p.alive, p.idle.len());
    drop(p);
    drop(stale);
    counts
}

/// Takes the workers idle past the limit out of the pool (the caller drops
/// them, which stops them, outside the lock).
fn reap(p: &mut Pool) -> Vec<Worker> {
    let limit = idle_limit();
    let (stale, kept): (Vec<_>, Vec<_>) = std::mem::take(&mut p.idle)
        .into_iter()
        .partition(|(_, since)| since.elapsed() >= limit);
    p.idle = kept;
    p.alive -= stale.len();
    if !stale.is_empty() {
        FREED.notify_all();
    }
    stale.into_iter().map(|(w, _)| w).collect()
}

/// Starts, once, a thread that stops idle workers past the limit even
/// when no request comes.
fn start_reaper() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        std::thread::spawn(|| {
            loop {
                std::thread::sleep(
                    idle_limit().clamp(Duration::from_millis(100), Duration::from_secs(10)),
                );
                let stale = reap(&mut pool());
                drop(stale);
            }
        });
    });
}

/// An idle worker, a new one if fewer than [`max_workers`] are alive, or
/// the first that comes back within `timeout_s`.
fn take(python: &PathBuf, timeout_s: f64) -> Result<Worker, BackendError> {
    start_reaper();
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
    let mut p = pool();
    loop {
        let stale = reap(&mut p);
        if !stale.is_empty() {
            drop(p);
            drop(stale);
            p = pool();
            continue;
        }
        if let Some((w, _)) = p.idle.pop() {
            return Ok(w);
        }
        if p.alive < max_workers() {
            p.alive += 1;
            drop(p);
            return Worker::start(python, timeout_s).inspect_err(|_| lost());
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(failure(format!(
                "all {} of its workers stayed busy for {timeout_s} s ({TIMEOUT_VAR} sets the limit, in seconds)",
                max_workers()
            )));
        }
        p = FREED
            .wait_timeout(p, left)
            .unwrap_or_else(|e| e.into_inner())
            .0;
    }
}

/// A sound worker back to the pool.
fn give_back(w: Worker) {
    pool().idle.push((w, Instant::now()));
    FREED.notify_one();
}

/// A worker that failed (and was dropped): its place frees.
fn lost() {
    pool().alive -= 1;
    FREED.notify_one();
}

fn failure(problem: String) -> BackendError {
    BackendError::Worker {
        engine: super::REGISTRATION.name,
        problem,
    }
}

/// One worker process.
struct Worker {
    child: Child,
    /// Request lines, to the thread that writes them (and says whether the
    /// write went through).
    requests: Sender<String>,
    written: Receiver<bool>,
    lines: Receiver<std::io::Result<String>>,
    /// The last of what it printed on stderr, for the message if it dies.
    stderr: Arc<Mutex<String>>,
}

impl Worker {
    /// Starts a worker and waits, at most `timeout_s` (and 120 s), for its
    /// greeting.
    fn start(python: &PathBuf, timeout_s: f64) -> Result<Self, BackendError> {
        let mut child = Command::new(python)
            .arg("-u")
            .arg("-c")
            .arg(SCRIPT)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| failure(format!("{} could not start: {e}", python.display())))?;
        let stdin = child.stdin.take().expect("piped");
        let (requests, written) = writer(stdin);
        let stdout = child.stdout.take().expect("piped");
        let mut err = child.stderr.take().expect("piped");
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let end = line.is_err();
                if tx.send(line).is_err() || end {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let tail = stderr.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(k) = err.read(&mut buf) {
                if k == 0 {
                    break;
                }
                let mut t = tail.lock().unwrap_or_else(|p| p.into_inner());
                t.push_str(&String::from_utf8_lossy(&buf[..k]));
                if t.len() > 8192 {
                    let cut = t.len() - 4096;
                    let cut = (cut..t.len()).find(|&i| t.is_char_boundary(i)).unwrap_or(0);
                    t.drain(..cut);
                }
            }
        });
        let mut w = Self {
            child,
            requests,
            written,
            lines,
            stderr,
        };
        let hello = w.ask(
            &serde_json::json!({"kind": "hello"}).to_string(),
            timeout_s.min(120.0),
        )?;
        match hello.get("opensim").and_then(|v| v.as_str()) {
            Some(v) if v.starts_with(super::OPENSIM_VERSION) => Ok(w),
            _ => Err(failure(format!(
                "{} is not OpenSim {}'s worker: it answered {hello}",
                python.display(),
                super::OPENSIM_VERSION
            ))),
        }
    }

    /// Sends one request line and reads its answer, within `timeout_s`.
    fn ask(&mut self, request: &str, timeout_s: f64) -> Result<serde_json::Value, BackendError> {
        let sent =
            self.requests.send(request.to_string()).is_ok() && self.written.recv().unwrap_or(false);
        if !sent {
            return Err(self.died());
        }
        match self.lines.recv_timeout(Duration::from_secs_f64(timeout_s)) {
            Ok(Ok(line)) => serde_json::from_str(&line).map_err(|_| {
                let shown: String = line.chars().take(120).collect();
                failure(format!(
                    "its worker printed `{shown}`, which is not an answer (a JSON line)"
                ))
            }),
            Ok(Err(_)) | Err(RecvTimeoutError::Disconnected) => Err(self.died()),
            Err(RecvTimeoutError::Timeout) => Err(failure(format!(
                "its worker did not answer within {timeout_s} s and was stopped ({TIMEOUT_VAR} sets the limit, in seconds)"
            ))),
        }
    }

    /// The error for a worker that ended: its exit status and the last
    /// line of its stderr.
    fn died(&mut self) -> BackendError {
        // Give its stderr reader a moment to take the last words.
        let status = (0..50).find_map(|_| match self.child.try_wait() {
            Ok(Some(s)) => Some(s.to_string()),
            _ => {
                std::thread::sleep(Duration::from_millis(20));
                None
            }
        });
        std::thread::sleep(Duration::from_millis(50));
        let tail = self.stderr.lock().unwrap_or_else(|p| p.into_inner());
        let last = tail
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("nothing on stderr")
            .trim()
            .to_string();
        failure(format!(
            "its worker ended ({}): {last}",
            status.unwrap_or_else(|| "still running, its output closed".into())
        ))
    }
}

/// The thread that writes a worker's requests to its stdin, with SIGPIPE
/// blocked: the binary restores SIGPIPE's default action (so that `trilimb
/// … | head` ends quietly), and a write to a worker that died would
/// otherwise kill it. Blocked, the signal stays pending on this thread
/// alone and the write fails with EPIPE, which is reported.
fn writer(mut stdin: ChildStdin) -> (Sender<String>, Receiver<bool>) {
    let (tx, requests) = channel::<String>();
    let (done, written) = channel();
    std::thread::spawn(move || {
        block_sigpipe();
        for line in requests {
            let ok = writeln!(stdin, "{line}")
                .and_then(|()| stdin.flush())
                .is_ok();
            if done.send(ok).is_err() || !ok {
                break;
            }
        }
    });
    (tx, written)
}

fn block_sigpipe() {
    // SAFETY: a sigset_t initialised by sigemptyset, then changed only
    // through the libc calls meant for it; pthread_sigmask changes this
    // thread's mask alone.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGPIPE);
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The per-request timeout (s): [`TIMEOUT_VAR`] if set, else the default.
fn timeout_s() -> Result<f64, BackendError> {
    match std::env::var(TIMEOUT_VAR) {
        Err(_) => Ok(DEFAULT_TIMEOUT_S),
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && x > 0.0 && x <= 1e6 => Ok(x),
            _ => Err(BackendError::Invalid {
                what: "TRILIMB_OPENSIM_TIMEOUT",
                rule: "it must be a number of seconds in (0, 1e6]",
            }),
        },
    }
}

/// Sends `request` to an idle worker (or a new one) and returns its
/// answer; an `{"error": …}` answer is the engine's refusal, and the
/// worker, still sound, goes back to the pool.
pub(super) fn ask(request: &serde_json::Value) -> Result<serde_json::Value, BackendError> {
    let python = super::python().map_err(|u| failure(u.reason))?;
    let timeout = timeout_s()?;
    let mut worker = take(&python, timeout)?;
    // A failed worker is dropped (killed) here; a sound one goes back.
    let answer = match worker.ask(&request.to_string(), timeout) {
        Ok(a) => a,
        Err(e) => {
            drop(worker);
            lost();
            return Err(e);
        }
    };
    give_back(worker);
    if let Some(e) = answer.get("error") {
        return Err(BackendError::Engine {
            engine: super::REGISTRATION.name,
            problem: e
                .as_str()
                .unwrap_or("an error without a message")
                .to_string(),
        });
    }
    Ok(answer)
}

#[cfg(test)]
mod tests {
    /// The worker ends a piece of the schedule with the Rust drivers' own
    /// tolerance (`tolerance::END`).
    #[test]
    fn the_worker_ends_a_piece_with_the_drivers_tolerance() {
        let line = super::SCRIPT
            .lines()
            .find_map(|l| l.strip_prefix("END = "))
            .expect("worker.py defines END");
        let value: f64 = line.trim().parse().expect("END is a number");
        assert_eq!(value, crate::tolerance::END);
        assert!(super::SCRIPT.contains("while t < t1 - END * max(t1, 1.0):"));
    }
}
