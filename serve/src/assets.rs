//! The page and its scripts, embedded at build time: plain JavaScript
//! modules and SVG, no build step and nothing fetched from elsewhere (the
//! Content-Security-Policy says so to the browser).

use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};

/// `(name, content type, text)` of every file the page uses.
const FILES: &[(&str, &str, &str)] = &[
    (
        "index.html",
        "text/html; charset=utf-8",
        include_str!("../assets/index.html"),
    ),
    (
        "style.css",
        "text/css; charset=utf-8",
        include_str!("../assets/style.css"),
    ),
    (
        "app.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/app.js"),
    ),
    (
        "api.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/api.js"),
    ),
    (
        "plot.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/plot.js"),
    ),
    (
        "joint.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/joint.js"),
    ),
    (
        "limb.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/limb.js"),
    ),
    (
        "statics.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/statics.js"),
    ),
];

/// The embedded file `name`, or 404.
pub(crate) fn page(name: &str) -> Response {
    match FILES.iter().find(|f| f.0 == name) {
        Some((_, kind, text)) => (
            StatusCode::OK,
            [
                (header::CONTENT_TYPE, *kind),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            *text,
        )
            .into_response(),
        None => crate::routes::error(StatusCode::NOT_FOUND, "no such file"),
    }
}

/// The headers on every answer (docs/serve.md#who-may-drive-it): the page
/// loads nothing from elsewhere, may not be framed by another page (no
/// click-jacking), has no `<base>` or form target to redirect, sends no
/// `Referer` (the URL may carry the token), and no answer is sniffed as
/// another type.
pub(crate) const SECURITY_HEADERS: &[(&str, &str)] = &[
    (
        "content-security-policy",
        "default-src 'self'; img-src 'self' data:; style-src 'self'; \
         frame-ancestors 'none'; base-uri 'none'; form-action 'none'; object-src 'none'",
    ),
    ("x-content-type-options", "nosniff"),
    ("x-frame-options", "DENY"),
    ("referrer-policy", "no-referrer"),
    ("cross-origin-resource-policy", "same-origin"),
];

/// Adds [`SECURITY_HEADERS`] to `r`.
pub(crate) async fn secure(mut r: Response) -> Response {
    for (name, value) in SECURITY_HEADERS {
        r.headers_mut().insert(
            header::HeaderName::from_static(name),
            header::HeaderValue::from_static(value),
        );
    }
    r
}
