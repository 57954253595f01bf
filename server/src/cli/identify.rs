//! `hydrotune identify SCENARIO.json DATA.csv --map MAP [--holdout DATA2.csv]`
//! (issue #12): grey-box identification of the scenario's twin from a
//! measured trace; prints the estimates (with 1σ and identifiability), the
//! fit before and after on fitting and held-out data, and the calibrated
//! scenario, as JSON. Exit 1 (and the scenario unchanged) if the fit does
//! not converge. `hydrotune compare` prints twin-against-machine metrics.

use std::path::{Path, PathBuf};

use clap::Args;
use serde_json::{Value, json};
use sim_core::identify::params::{ALL, Param};
use sim_core::identify::{IdentifyOptions, document, identify, replay};
use sim_core::{Scenario, SimError};

use super::CliError;
use super::import::{MeasurementArgs, read_measurement};

#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// Scenario JSON file (SPEC §7) of the axis the data come from.
    pub scenario: PathBuf,
    /// Measured trace (CSV or JSON).
    pub data: PathBuf,
    #[command(flatten)]
    pub measurement: MeasurementArgs,
    /// A second trace (same mapping) used only to judge the fit; without
    /// it the last 30 % of DATA are held out.
    #[arg(long, value_name = "FILE")]
    pub holdout: Option<PathBuf>,
    /// Parameters to identify (comma-separated; default all): k_va_scale,
    /// k_vb_scale, null_offset, deadband, coulomb_n, viscous_ns_m,
    /// air_content, delay_s, bandwidth_scale, mass_scale.
    #[arg(long, value_name = "LIST")]
    pub params: Option<String>,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Scenario JSON file (SPEC §7).
    pub scenario: PathBuf,
    /// Measured trace (CSV or JSON).
    pub data: PathBuf,
    #[command(flatten)]
    pub measurement: MeasurementArgs,
}

fn read_scenario(path: &Path) -> Result<(Value, Scenario), CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Invalid(format!("{}: cannot read: {e}", path.display())))?;
    let doc: Value = serde_json::from_str(&text)
        .map_err(|e| CliError::Invalid(format!("{}: not valid JSON: {e}", path.display())))?;
    let sc = Scenario::from_value(doc.clone(), valve_catalog::Catalog::builtin())
        .map_err(|e| CliError::Invalid(e.to_string().replace('\n', " ")))?;
    Ok((doc, sc))
}

fn sim_error(e: SimError) -> CliError {
    match e {
        SimError::Invalid(e) => CliError::Invalid(e.to_string()),
        other => CliError::Failed(other.to_string()),
    }
}

fn parse_params(list: Option<&str>) -> Result<Vec<Param>, CliError> {
    let Some(list) = list else {
        return Ok(ALL.to_vec());
    };
    list.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|name| {
            ALL.into_iter().find(|p| p.name() == name).ok_or_else(|| {
                let names: Vec<&str> = ALL.iter().map(|p| p.name()).collect();
                CliError::Invalid(format!(
                    "--params: unknown parameter '{name}' (allowed: {})",
                    names.join(", ")
                ))
            })
        })
        .collect()
}

pub fn run(args: IdentifyArgs) -> Result<(), CliError> {
    let (doc, sc) = read_scenario(&args.scenario)?;
    let params = parse_params(args.params.as_deref())?;
    let data = read_measurement(&args.data, &args.measurement)?;
    let holdout = match &args.holdout {
        Some(p) => vec![read_measurement(p, &args.measurement)?.trace],
        None => Vec::new(),
    };
    let options = IdentifyOptions::for_params(params);
    let id =
        identify(&sc, std::slice::from_ref(&data.trace), &holdout, &options).map_err(sim_error)?;
    let calibrated = if id.converged {
        document::calibrated_document(&doc, &id)
    } else {
        doc
    };
    let out = json!({
        "identification": id,
        "calibrated_on": {
            "data": args.data.display().to_string(),
            "holdout": args.holdout.as_ref().map(|p| p.display().to_string()),
            "map": args.measurement.map,
            "samples": data.trace.len(),
            "duration_s": data.trace.duration_s(),
        },
        "calibrated_scenario": calibrated,
    });
    println!(
        "{}",
        serde_json::to_string_pretty(&out).map_err(|e| CliError::Failed(e.to_string()))?
    );
    if !id.converged {
        return Err(CliError::Failed(format!(
            "identification did not converge ({}); the scenario is unchanged",
            id.termination
        )));
    }
    Ok(())
}

pub fn compare(args: CompareArgs) -> Result<(), CliError> {
    let (_, sc) = read_scenario(&args.scenario)?;
    let data = read_measurement(&args.data, &args.measurement)?;
    let cmp = replay::compare(&sc, &data.trace).map_err(sim_error)?;
    println!(
        "{}",
        serde_json::to_string_pretty(&cmp).map_err(|e| CliError::Failed(e.to_string()))?
    );
    Ok(())
}
