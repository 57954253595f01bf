//! Request tests of `web::router()` through `oneshot` (no socket): pages,
//! steps, assets and the rejection of bad session ids.

use axum::body::Body;
use axum::http::{Request, StatusCode};
use tower::ServiceExt;

async fn get(uri: &str) -> (StatusCode, String, String) {
    let app: axum::Router = web::router();
    let res = app
        .oneshot(Request::get(uri).body(Body::empty()).expect("request"))
        .await
        .expect("infallible");
    let status = res.status();
    let mime = res
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let bytes = axum::body::to_bytes(res.into_body(), 10 << 20)
        .await
        .expect("body");
    (status, mime, String::from_utf8_lossy(&bytes).into_owned())
}

#[tokio::test]
async fn index_and_every_step_render() {
    let (s, mime, body) = get("/").await;
    assert_eq!(s, StatusCode::OK);
    assert!(mime.starts_with("text/html"));
    assert!(body.contains("id=\"new-session\""));
    for (step, marker) in [
        ("setup", "id=\"valve-search\""),
        ("step1", "id=\"critical-position\""),
        ("step2", "id=\"gamma-bar\""),
        ("step3", "id=\"window-mm\""),
        ("step4", "id=\"delta\""),
        ("verify", "id=\"run-verify\""),
        ("export", "id=\"dl-st\""),
    ] {
        let (s, _, body) = get(&format!("/wizard/s-123/{step}")).await;
        assert_eq!(s, StatusCode::OK, "{step}");
        assert!(body.contains(marker), "{step} lacks {marker}");
        assert!(body.contains("data-session=\"s-123\""), "{step}");
        assert!(body.contains("aria-current=\"step\""), "{step}");
        // The script's step list is the server's enum, in order.
        let steps = web::steps::WizardStep::slugs().join(" ");
        assert!(body.contains(&format!("data-steps=\"{steps}\"")), "{step}");
    }
    assert_eq!(
        web::steps::WizardStep::ALL.len(),
        7,
        "a step without a page test"
    );
}

/// The review lock and the rule's words reach the script through the page
/// (issue #16: wizard.js listed the locked steps and the rules itself).
#[tokio::test]
async fn each_step_page_carries_its_review_lock_and_rule() {
    for s in web::steps::WizardStep::ALL {
        let (_, _, body) = get(&format!("/wizard/s-1/{}", s.slug())).await;
        let head = body.split("<header").next().expect("body tag first");
        assert_eq!(
            head.contains("data-review-lock=\"true\""),
            s.locked_in_review(),
            "{s:?}"
        );
        match s.arrival_rule() {
            Some(rule) => assert!(
                head.contains(&format!("data-step-rule=\"{rule}\"")),
                "{s:?}: {head}"
            ),
            None => assert!(!head.contains("data-step-rule"), "{s:?}"),
        }
    }
}

/// The script's table of page scripts has one entry per step, by slug: a
/// step added to the enum without its script fails here, not only in the
/// browser.
#[test]
fn the_script_has_a_page_script_for_every_step_and_no_other() {
    let js = include_str!("../assets/wizard.js");
    let line = js
        .lines()
        .find_map(|l| l.trim().strip_prefix("const INIT = {"))
        .expect("wizard.js defines INIT on one line");
    let entries = line.trim_end_matches(['}', ';', ' ']);
    let keys: Vec<&str> = entries
        .split(',')
        .map(|e| e.split(':').next().unwrap_or("").trim())
        .collect();
    assert_eq!(keys, web::steps::WizardStep::slugs());
}

#[tokio::test]
async fn unknown_steps_and_bad_ids_are_rejected() {
    assert_eq!(get("/wizard/s-1/step9").await.0, StatusCode::NOT_FOUND);
    assert_eq!(get("/wizard/a%22b/setup").await.0, StatusCode::BAD_REQUEST);
    let (s, _, body) = get("/wizard/s-1").await;
    assert_eq!(s, StatusCode::SEE_OTHER);
    assert!(body.is_empty());
    let (s, _, body) = get("/wizard/s-1/resume").await;
    assert_eq!(s, StatusCode::OK);
    assert!(body.contains("data-page=\"resume\""));
}

#[tokio::test]
async fn assets_are_embedded_with_their_types() {
    let (s, mime, body) = get("/assets/uPlot.iife.min.js").await;
    assert_eq!(s, StatusCode::OK);
    assert!(mime.starts_with("text/javascript"));
    assert!(body.contains("uPlot"), "the npm build of uPlot");
    let (s, mime, _) = get("/assets/wizard.css").await;
    assert_eq!((s, mime.starts_with("text/css")), (StatusCode::OK, true));
    assert_eq!(get("/assets/nope.js").await.0, StatusCode::NOT_FOUND);
    assert!(web::assets::names().count() >= 6);
}

#[tokio::test]
async fn footer_names_the_dissertation_author_in_full() {
    let (_, _, body) = get("/").await;
    assert!(
        body.contains("Lasse Schmidt") && body.contains("Aalborg University"),
        "footer must cite Lasse Schmidt, Aalborg University (2013)"
    );
    assert!(!body.contains("N. Schmidt"));
}
