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
                (
                    header::CONTENT_SECURITY_POLICY,
                    "default-src 'self'; img-src 'self' data:; style-src 'self'",
                ),
                (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            *text,
        )
            .into_response(),
        None => crate::routes::error(StatusCode::NOT_FOUND, "no such file"),
    }
}
