//! Who may drive the server (docs/serve.md#who-may-drive-it): a request is
//! served only if its `Host` is one the server answers to, a browser's
//! `Origin` (or `Sec-Fetch-Site`) is the server's own, a body is
//! `application/json`, and, off loopback, the request carries the token.
//!
//! The threats are a web page the user visits and a remote page that
//! rebinds a DNS name to 127.0.0.1. The first cannot send `application/json`
//! without a CORS preflight (which the server never grants) and its
//! `Origin` is foreign; the second's `Host` is its own name, not one of the
//! allow-list, and off loopback it cannot know the token.

use axum::extract::{Request, State};
use axum::http::{HeaderMap, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::Response;
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;
use subtle::ConstantTimeEq;

/// What a request must show to be served.
#[derive(Debug, Clone)]
pub struct Access {
    /// `Host` values answered (lower case, with the port; without it too
    /// when the port is 80). `None`: any (a server bound to every address,
    /// whose names it cannot know, where the token guards instead).
    hosts: Option<Vec<String>>,
    /// The token every API request must carry, off loopback.
    token: Option<String>,
}

impl Access {
    /// The access rules of a server bound to `addr`: the loopback names and
    /// the address itself with the port; off loopback, `token` is required
    /// (pass `None` only on loopback), and a server bound to every address
    /// (`0.0.0.0`, `::`) answers any `Host`.
    pub fn bound(addr: SocketAddr, token: Option<String>) -> Self {
        let port = addr.port();
        let hosts = (!addr.ip().is_unspecified()).then(|| {
            let mut names = vec![
                "localhost".to_string(),
                "127.0.0.1".to_string(),
                "[::1]".to_string(),
                match addr.ip() {
                    IpAddr::V6(ip) => format!("[{ip}]"),
                    IpAddr::V4(ip) => ip.to_string(),
                },
            ];
            names.dedup();
            let mut hosts: Vec<String> = names.iter().map(|n| format!("{n}:{port}")).collect();
            if port == 80 {
                hosts.extend(names);
            }
            hosts
        });
        Self { hosts, token }
    }

    /// A loopback server on `port`, no token: what the tests use in process.
    pub fn loopback(port: u16) -> Self {
        Self::bound(SocketAddr::from(([127, 0, 0, 1], port)), None)
    }

    /// The token, if one is required.
    pub fn token(&self) -> Option<&str> {
        self.token.as_deref()
    }

    /// Why `headers` (of a request to `path` by `method`) may not be
    /// served, as a status and a message; `None` when they may.
    fn refuse(
        &self,
        method: &Method,
        path: &str,
        query: Option<&str>,
        headers: &HeaderMap,
    ) -> Option<(StatusCode, &'static str)> {
        let host = headers
            .get(header::HOST)
            .and_then(|h| h.to_str().ok())
            .map(str::to_ascii_lowercase);
        let Some(host) = host else {
            return Some((StatusCode::BAD_REQUEST, "the request has no Host header"));
        };
        if let Some(hosts) = &self.hosts
            && !hosts.contains(&host)
        {
            return Some((
                StatusCode::FORBIDDEN,
                "the Host header is not this server's address (a page may be trying to reach it through DNS rebinding)",
            ));
        }
        if !path.starts_with("/api/") {
            return None;
        }
        // A browser says where a request comes from; only the server's own
        // page may drive it.
        if let Some(origin) = headers.get(header::ORIGIN) {
            let own = origin
                .to_str()
                .ok()
                .and_then(|o| {
                    o.to_ascii_lowercase()
                        .strip_prefix("http://")
                        .map(String::from)
                })
                .is_some_and(|o| o == host);
            if !own {
                return Some((
                    StatusCode::FORBIDDEN,
                    "the request comes from another site's page (Origin)",
                ));
            }
        }
        if headers
            .get("sec-fetch-site")
            .is_some_and(|s| s.as_bytes() != b"same-origin" && s.as_bytes() != b"none")
        {
            return Some((
                StatusCode::FORBIDDEN,
                "the request comes from another site's page (Sec-Fetch-Site)",
            ));
        }
        if let Some(token) = &self.token
            && !carries(token, query, headers)
        {
            return Some((
                StatusCode::UNAUTHORIZED,
                "this server needs its token: open the URL it printed, or send `Authorization: Bearer TOKEN`",
            ));
        }
        if method == Method::POST {
            let json = headers
                .get(header::CONTENT_TYPE)
                .and_then(|c| c.to_str().ok())
                .and_then(|c| c.split(';').next())
                .is_some_and(|c| c.trim().eq_ignore_ascii_case("application/json"));
            if !json {
                return Some((
                    StatusCode::UNSUPPORTED_MEDIA_TYPE,
                    "a request body must be sent as Content-Type: application/json",
                ));
            }
        }
        None
    }
}

/// Whether the request carries `token`, as `Authorization: Bearer TOKEN` or
/// `?token=TOKEN`, compared in constant time.
fn carries(token: &str, query: Option<&str>, headers: &HeaderMap) -> bool {
    let bearer = headers
        .get(header::AUTHORIZATION)
        .and_then(|a| a.to_str().ok())
        .and_then(|a| a.strip_prefix("Bearer "));
    let from_query = query
        .into_iter()
        .flat_map(|q| q.split('&'))
        .find_map(|kv| kv.strip_prefix("token="));
    [bearer, from_query]
        .into_iter()
        .flatten()
        .any(|given| bool::from(given.as_bytes().ct_eq(token.as_bytes())))
}

/// A fresh token: 128 random bits from the operating system, in hex.
pub fn new_token() -> std::io::Result<String> {
    let mut bytes = [0u8; 16];
    getrandom::getrandom(&mut bytes).map_err(|e| std::io::Error::other(e.to_string()))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// The middleware: refuses what [`Access::refuse`] refuses, before any
/// body is read.
pub(crate) async fn check(State(access): State<Arc<Access>>, req: Request, next: Next) -> Response {
    let refused = access.refuse(
        req.method(),
        req.uri().path(),
        req.uri().query(),
        req.headers(),
    );
    match refused {
        Some((status, message)) => crate::routes::error(status, message),
        None => next.run(req).await,
    }
}
