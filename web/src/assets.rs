//! Static front-end assets embedded at compile time: our own JS/CSS from
//! `web/assets/` and the pinned uPlot build that `build.rs` installed with
//! `npm ci` (nothing third-party is stored in git).

use axum::extract::Path;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};

/// One embedded file: URL name, MIME type, bytes.
struct Asset {
    name: &'static str,
    mime: &'static str,
    body: &'static [u8],
}

macro_rules! own {
    ($name:literal, $mime:literal) => {
        Asset {
            name: $name,
            mime: $mime,
            body: include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/", $name)),
        }
    };
}

macro_rules! vendor {
    ($name:literal, $file:literal, $mime:literal) => {
        Asset {
            name: $name,
            mime: $mime,
            body: include_bytes!(concat!(env!("HYDROTUNE_NODE_MODULES"), "/", $file)),
        }
    };
}

static ASSETS: &[Asset] = &[
    own!("wizard.css", "text/css; charset=utf-8"),
    own!("api.js", "text/javascript; charset=utf-8"),
    own!("plots.js", "text/javascript; charset=utf-8"),
    own!("tuning.js", "text/javascript; charset=utf-8"),
    own!("measured.js", "text/javascript; charset=utf-8"),
    own!("wizard.js", "text/javascript; charset=utf-8"),
    own!("favicon.svg", "image/svg+xml"),
    vendor!(
        "uPlot.iife.min.js",
        "uplot/dist/uPlot.iife.min.js",
        "text/javascript; charset=utf-8"
    ),
    vendor!(
        "uPlot.min.css",
        "uplot/dist/uPlot.min.css",
        "text/css; charset=utf-8"
    ),
];

/// Bytes and MIME type of an embedded asset, if it exists.
pub fn get(name: &str) -> Option<(&'static str, &'static [u8])> {
    ASSETS
        .iter()
        .find(|a| a.name == name)
        .map(|a| (a.mime, a.body))
}

/// Names of all embedded assets (for tests and diagnostics).
pub fn names() -> impl Iterator<Item = &'static str> {
    ASSETS.iter().map(|a| a.name)
}

/// `GET /assets/{name}`.
pub async fn serve(Path(name): Path<String>) -> Response {
    match get(&name) {
        Some((mime, body)) => (
            [
                (header::CONTENT_TYPE, mime),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            body,
        )
            .into_response(),
        None => (StatusCode::NOT_FOUND, "no such asset").into_response(),
    }
}

/// `GET /favicon.ico`: the wizard's icon (browsers ask for it unprompted).
pub async fn favicon() -> Response {
    match get("favicon.svg") {
        Some((mime, body)) => ([(header::CONTENT_TYPE, mime)], body).into_response(),
        None => StatusCode::NOT_FOUND.into_response(),
    }
}
