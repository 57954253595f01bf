//! Server-rendered pages of the wizard (askama). The pages carry the static
//! structure and the guidance text of each step; `assets/wizard.js` fills
//! them from the REST API and the session's WebSocket stream.

use askama::Template;
use askama_web::WebTemplate;
use axum::extract::Path;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Redirect, Response};

use crate::steps::WizardStep;

/// One entry of the step navigation.
pub struct NavItem {
    pub slug: &'static str,
    pub label: &'static str,
    pub current: bool,
}

#[derive(Template, WebTemplate)]
#[template(path = "index.html")]
pub struct IndexPage {
    pub version: &'static str,
}

#[derive(Template, WebTemplate)]
#[template(path = "wizard.html")]
pub struct WizardPage {
    pub version: &'static str,
    pub session_id: String,
    pub step: WizardStep,
    /// Every step's slug in order, space-separated: the script's list.
    pub steps: String,
    /// The step's rule in words for the review banner, `""` for none.
    pub rule: &'static str,
    pub title: &'static str,
    pub nav: Vec<NavItem>,
    pub prev: Option<&'static str>,
    pub next: Option<&'static str>,
}

/// `GET /`: list of sessions and the "new session" form.
pub async fn index() -> IndexPage {
    IndexPage {
        version: env!("CARGO_PKG_VERSION"),
    }
}

/// `GET /wizard/{id}`: the page script jumps to the session's stored step.
pub async fn wizard_default(Path(id): Path<String>) -> Response {
    match valid_id(&id) {
        true => Redirect::to(&format!("/wizard/{id}/resume")).into_response(),
        false => bad_id(),
    }
}

/// `GET /wizard/{id}/{step}`.
pub async fn wizard(Path((id, step)): Path<(String, String)>) -> Response {
    if !valid_id(&id) {
        return bad_id();
    }
    if step == "resume" {
        return ResumePage { session_id: id }.into_response();
    }
    match page(id, &step) {
        Some(p) => p.into_response(),
        None => (StatusCode::NOT_FOUND, "no such wizard step").into_response(),
    }
}

#[derive(Template, WebTemplate)]
#[template(path = "resume.html")]
pub struct ResumePage {
    pub session_id: String,
}

fn page(session_id: String, step: &str) -> Option<WizardPage> {
    let here = WizardStep::parse(step)?;
    let nav = WizardStep::ALL
        .iter()
        .map(|s| NavItem {
            slug: s.slug(),
            label: s.label(),
            current: *s == here,
        })
        .collect();
    Some(WizardPage {
        version: env!("CARGO_PKG_VERSION"),
        session_id,
        step: here,
        steps: WizardStep::slugs().join(" "),
        rule: here.arrival_rule().unwrap_or_default(),
        title: here.label(),
        nav,
        prev: here.prev().map(WizardStep::slug),
        next: here.next().map(WizardStep::slug),
    })
}

/// Session ids are opaque; accept only URL-safe characters so they can be
/// echoed into pages and scripts without further escaping concerns.
fn valid_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= 64
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

fn bad_id() -> Response {
    (StatusCode::BAD_REQUEST, "invalid session id").into_response()
}
