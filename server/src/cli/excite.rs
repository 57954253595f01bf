//! `hydrotune excite SCENARIO.json [--format json|csv|st]` (issue #12): the
//! open-loop identification experiment for the scenario's axis (sized from
//! its data sheet, see `sim_core::identify::excite`), played on the twin
//! first; printed as JSON (program, band, twin travel), as a CSV step
//! table (command per control period) or as an IEC 61131-3 function block.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use serde_json::json;
use sim_core::Scenario;
use sim_core::identify::excite::{Program, standard_program, twin_run};

use super::CliError;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExciteFormat {
    Json,
    Csv,
    St,
}

#[derive(Debug, Args)]
pub struct ExciteArgs {
    /// Scenario JSON file (SPEC §7) of the axis.
    pub scenario: PathBuf,
    #[arg(long, value_enum, default_value = "json")]
    pub format: ExciteFormat,
}

pub fn run(args: ExciteArgs) -> Result<(), CliError> {
    let text = std::fs::read_to_string(&args.scenario)
        .map_err(|e| CliError::Invalid(format!("{}: cannot read: {e}", args.scenario.display())))?;
    let sc = Scenario::from_json(&text, valve_catalog::Catalog::builtin())
        .map_err(|e| CliError::Invalid(e.to_string().replace('\n', " ")))?;
    let program = standard_program(&sc.plant);
    let out = match args.format {
        ExciteFormat::Json => json_report(&program, &sc)?,
        ExciteFormat::Csv => step_table_csv(&program, sc.sim.control_period_s),
        ExciteFormat::St => web::excite::excitation_st(&program),
    };
    print!("{out}");
    Ok(())
}

fn json_report(program: &Program, sc: &Scenario) -> Result<String, CliError> {
    let trace = twin_run(program, sc, &sc.plant).map_err(|e| CliError::Failed(e.to_string()))?;
    let (lo, hi) = trace
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
            (a.min(s.x_m), b.max(s.x_m))
        });
    let v = json!({
        "program": program,
        "duration_s": program.duration_s(),
        "twin_travel_m": [lo, hi],
    });
    serde_json::to_string_pretty(&v)
        .map(|s| s + "\n")
        .map_err(|e| CliError::Failed(e.to_string()))
}

/// `t_ms;u_percent` per control period (the PLC trend's own units).
pub fn step_table_csv(program: &Program, period_s: f64) -> String {
    let mut out = String::from("t_ms;u_percent\n");
    for (t, u) in program.step_table(period_s) {
        let _ = writeln!(out, "{:.3};{:.4}", t * 1e3, u * 100.0);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn program() -> Program {
        let sc = Scenario::from_value(
            sim_core::presets::scenario_document("axis3_tc3").unwrap(),
            &sim_core::NoCatalog,
        )
        .unwrap();
        standard_program(&sc.plant)
    }

    #[test]
    fn csv_step_table_has_one_row_per_control_period() {
        let p = program();
        let csv = step_table_csv(&p, 0.001);
        let rows = csv.lines().count() - 1;
        assert_eq!(rows, (p.duration_s() / 0.001).round() as usize);
        assert!(csv.lines().nth(1).unwrap().starts_with("0.000;"));
    }
}
