//! The browser wizard (issue #6): askama pages, embedded front-end assets
//! (our JS/CSS plus the pinned uPlot build) and the parameter sheet
//! ([`sheet`]), which the server's `/sheet` endpoint and the CLI's `tune`
//! render without going through HTTP.

pub mod assets;
pub mod excite;
mod pages;
pub mod sheet;
pub mod steps;

use axum::Router;
use axum::routing::get;

/// Routes of the wizard: `/`, `/wizard/{id}`, `/wizard/{id}/{step}` and
/// `/assets/{name}`. The server merges this with its API router.
pub fn router<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/", get(pages::index))
        .route("/wizard/{id}", get(pages::wizard_default))
        .route("/wizard/{id}/{step}", get(pages::wizard))
        .route("/assets/{name}", get(assets::serve))
        .route("/favicon.ico", get(assets::favicon))
}
