//! `hydrotune simulate SCENARIO.json [--trace FILE.csv|FILE.json]` (SPEC §7.1):
//! runs a scenario and prints its metrics as JSON on stdout (with the
//! per-cycle metrics under `cycles`); optionally writes the full trace.

use std::io::Write;
use std::path::Path;

use serde_json::Value;
use sim_core::{RunOptions, RunResult, Sample, Scenario, SimError};

use super::CliError;
use crate::trace_out as server_trace;

/// One line, whatever the inner error printed.
fn one_line(s: impl std::fmt::Display) -> String {
    s.to_string().replace(['\n', '\r'], " ")
}

pub fn run(scenario: &Path, trace: Option<&Path>) -> Result<(), CliError> {
    let format = trace.map(trace_format).transpose()?;
    let text = std::fs::read_to_string(scenario).map_err(|e| {
        CliError::Invalid(one_line(format!(
            "{}: cannot read: {e}",
            scenario.display()
        )))
    })?;
    let scenario = Scenario::from_json(&text, &*super::catalog()?)
        .map_err(|e| CliError::Invalid(one_line(e)))?;
    // Open the trace file before the run: an unwritable path fails at once.
    let trace_file = trace
        .map(|p| std::fs::File::create(p).map_err(trace_error(p)))
        .transpose()?;
    let options = RunOptions {
        trace_every: 1,
        max_samples: if trace.is_some() { usize::MAX } else { 0 },
    };
    let result = sim_core::run(&scenario, &options).map_err(|e| match e {
        SimError::Invalid(e) => CliError::Invalid(one_line(e)),
        other => CliError::Failed(one_line(other)),
    })?;
    if let (Some(path), Some(format), Some(file)) = (trace, format, trace_file) {
        write_trace(file, format, &result.trace).map_err(trace_error(path))?;
    }
    super::print_stdout(&(metrics_json(&result)? + "\n"))
}

fn trace_error(path: &Path) -> impl Fn(std::io::Error) -> CliError + '_ {
    move |e| {
        CliError::Failed(one_line(format!(
            "{}: cannot write trace: {e}",
            path.display()
        )))
    }
}

#[derive(Clone, Copy)]
enum TraceFormat {
    Csv,
    Json,
}

fn trace_format(path: &Path) -> Result<TraceFormat, CliError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("csv") => Ok(TraceFormat::Csv),
        Some("json") => Ok(TraceFormat::Json),
        _ => Err(CliError::Invalid(format!(
            "--trace {}: must end in .csv or .json",
            path.display()
        ))),
    }
}

/// The run's metrics object with the per-cycle metrics added as `cycles`.
fn metrics_json(r: &RunResult) -> Result<String, CliError> {
    let mut v = serde_json::to_value(&r.metrics).map_err(|e| CliError::Failed(one_line(e)))?;
    let cycles = serde_json::to_value(&r.cycles).map_err(|e| CliError::Failed(one_line(e)))?;
    if let Value::Object(map) = &mut v {
        map.insert("cycles".into(), cycles);
    }
    serde_json::to_string_pretty(&v).map_err(|e| CliError::Failed(one_line(e)))
}

fn write_trace(file: std::fs::File, format: TraceFormat, trace: &[Sample]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(file);
    match format {
        TraceFormat::Json => server_trace::write_json(&mut w, trace)?,
        TraceFormat::Csv => server_trace::write_csv(&mut w, trace)?,
    }
    w.flush()
}
