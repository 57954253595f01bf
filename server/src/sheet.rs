//! The parameter sheet of a session's current M-STA (SPEC §7.1, issue #16:
//! out of `http/sheet.rs`): which controllers it exports, the run of the
//! program with exactly the exported parameters whose metrics and plots it
//! prints, and the mark on a sheet whose parameters were not verified.
//! What it cites from the log is [`crate::sheet_log`]; the rendering
//! itself is `web::sheet` (docs/sheet.md).

use serde_json::Value;
use sim_core::control::{Compensator, ControllerConfig};
use sim_core::{RunOptions, Scenario};
use thiserror::Error;
use web::sheet::{self, Context, ExportOptions, Format, Sheet};

/// Trace samples kept of the sheet's run (the sheet decimates further).
const MAX_TRACE: usize = 20_000;

/// Why a session has no sheet yet.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SheetError {
    #[error(
        "the parameter sheet exports the M-STA with the gain compensator (compensator \"agc\"); tune it in steps 2–4 first"
    )]
    NotMstaAgc,
}

/// The sheet exports the M-STA with the gain compensator only.
pub fn require_msta(s: &Scenario) -> Result<(), SheetError> {
    match s.controller {
        ControllerConfig::Msta {
            compensator: Compensator::Agc,
            ..
        } => Ok(()),
        _ => Err(SheetError::NotMstaAgc),
    }
}

/// Why a sheet could not be rendered.
#[derive(Debug, Error)]
pub enum RenderError {
    /// The run of the program with the exported parameters failed.
    #[error(transparent)]
    Run(#[from] crate::engine::EngineError),
    /// The sheet refused its input or the export asked for.
    #[error(transparent)]
    Sheet(#[from] sheet::SheetError),
}

/// Run the program with the current parameters and render the sheet.
pub fn render(
    scenario: &Scenario,
    ctx: Context,
    calibration: Option<sheet::Calibration>,
    format: Format,
    export: ExportOptions,
) -> Result<String, RenderError> {
    let every = scenario.sim.steps().div_ceil(MAX_TRACE).max(1);
    let options = RunOptions {
        trace_every: every,
        max_samples: MAX_TRACE + 1,
    };
    let run = crate::engine::run_cancellable(scenario, &options)?;
    let input = sheet::sheet_input(scenario, &run.metrics, &run.trace, ctx)?;
    let sheet = Sheet::new(input)?.with_calibration(calibration);
    if let Some(e) = sheet.export_error(format, export) {
        return Err(e.into());
    }
    Ok(sheet.render_with(format, export))
}

/// Why an unverified sheet is marked (issue #11: an export once delivered
/// parameters changed after the verify step without saying so).
const UNVERIFIED: &str = "NOT VERIFIED: these parameters (or the axis) changed after the last verification against the PI benchmark; run the verify step (POST .../verify) before using them";

/// Mark every format of a sheet whose exported parameters were not verified.
pub fn mark_unverified(format: Format, text: String) -> String {
    match format {
        Format::Json => match serde_json::from_str::<Value>(&text) {
            Ok(mut v) => {
                v["verification"] = serde_json::json!({ "verified": false, "message": UNVERIFIED });
                serde_json::to_string_pretty(&v).unwrap_or(text)
            }
            Err(_) => text,
        },
        Format::Csv => {
            let sep = if text.ends_with('\n') { "" } else { "\n" };
            format!("{text}{sep}verification.verified,false,\n")
        }
        Format::Html => text.replacen(
            "<body>",
            &format!("<body><p style=\"border:2px solid #b3261e;color:#b3261e;padding:.6em\"><b>{UNVERIFIED}</b></p>"),
            1,
        ),
        Format::St => format!("(* {UNVERIFIED} *)\n{text}"),
        // XML comments may not contain "--"; the message has none.
        Format::Plcopen => text.replacen("?>", &format!("?>\n<!-- {UNVERIFIED} -->"), 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn preset(name: &str) -> Scenario {
        let doc = sim_core::presets::scenario_document(name).expect("preset");
        Scenario::from_value(doc, &sim_core::NoCatalog).expect("valid")
    }

    #[test]
    fn only_the_msta_with_the_gain_compensator_has_a_sheet() {
        assert_eq!(
            require_msta(&preset("axis2_tc1")),
            Err(SheetError::NotMstaAgc)
        );
        assert_eq!(require_msta(&preset("axis2_tc1_msta")), Ok(()));
    }

    #[test]
    fn an_unverified_sheet_says_so_in_every_format() {
        let json = mark_unverified(Format::Json, r#"{"schema": "hydrotune.sheet/1"}"#.into());
        let v: Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["verification"]["verified"], false);
        assert_eq!(v["schema"], "hydrotune.sheet/1");
        let csv = mark_unverified(Format::Csv, "a,b,\n".into());
        assert_eq!(csv, "a,b,\nverification.verified,false,\n");
        let html = mark_unverified(Format::Html, "<html><body><h1>x</h1>".into());
        assert!(
            html.contains("<body><p style=") && html.contains("NOT VERIFIED"),
            "{html}"
        );
        let st = mark_unverified(Format::St, "FUNCTION_BLOCK".into());
        assert!(st.starts_with("(* NOT VERIFIED") && st.ends_with("*)\nFUNCTION_BLOCK"));
        let xml = mark_unverified(Format::Plcopen, "<?xml version=\"1.0\"?><project/>".into());
        assert!(xml.contains("?>\n<!-- NOT VERIFIED") && !UNVERIFIED.contains("--"));
    }
}
