//! `hydrotune simulate SCENARIO.json [--trace FILE.csv|FILE.json]` (SPEC §7.1):
//! runs a scenario and prints its metrics as JSON on stdout (with the
//! per-cycle metrics under `cycles`); optionally writes the full trace.
//! With `--robustness-case N` it runs case N of a robustness check instead
//! (issue #15, as `POST /api/v1/sessions/{id}/robustness/case`): the check's
//! seeded perturbed plant against the data-sheet drive model, the judged
//! pass's figures and its full trace.

use std::fs::File;
use std::io::Write;
use std::path::Path;

use serde_json::Value;
use sim_core::tuning::{RobustnessOptions, ScenarioEval, case_at};
use sim_core::{RunOptions, RunResult, Sample, Scenario, SimError};

use super::CliError;
use crate::trace_out::{self as server_trace, Format as TraceFormat, RunWriteError};

/// One line, whatever the inner error printed.
fn one_line(s: impl std::fmt::Display) -> String {
    s.to_string().replace(['\n', '\r'], " ")
}

/// Which robustness case to run instead of the scenario's own plant.
#[derive(Debug, clap::Args)]
pub struct CaseArgs {
    /// Run case N of the robustness check (its corners first, nominal 0,
    /// then its Monte Carlo cases) on the default perturbation ranges.
    #[arg(long, value_name = "N")]
    pub robustness_case: Option<usize>,
    /// Seed of the check's draws and noise (with --robustness-case).
    #[arg(long, default_value_t = 1, requires = "robustness_case")]
    pub seed: u64,
    /// Monte Carlo samples of the check (with --robustness-case).
    #[arg(long, default_value_t = 24, requires = "robustness_case")]
    pub samples: usize,
    /// Passes run before the judged pass (with --robustness-case).
    #[arg(long, default_value_t = 0, requires = "robustness_case")]
    pub learning_passes: u32,
}

pub fn run(scenario: &Path, trace: Option<&Path>, case: &CaseArgs) -> Result<(), CliError> {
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
    let mut trace_file = trace.map(open_trace).transpose()?;
    if let Some(index) = case.robustness_case {
        if let (Some(path), Some(file)) = (trace, &mut trace_file) {
            empty_trace_file(file).map_err(trace_error(path))?;
        }
        return run_case(&scenario, index, case, trace, trace_file, format);
    }
    let result = match (trace, format, trace_file) {
        (Some(path), Some(format), Some(file)) => run_writing_trace(&scenario, file, format, path)?,
        _ => {
            let options = RunOptions {
                trace_every: 1,
                max_samples: 0,
            };
            sim_core::run(&scenario, &options).map_err(sim_error)?
        }
    };
    super::print_stdout(&(metrics_json(&result)? + "\n"))
}

fn sim_error(e: SimError) -> CliError {
    match e {
        SimError::Invalid(e) => CliError::Invalid(one_line(e)),
        other => CliError::Failed(one_line(other)),
    }
}

/// The run with its trace written while it goes on, on a second thread
/// ([`server_trace::run_writing`], issue #14); the file is emptied there
/// too, so that dropping an old trace's pages overlaps the run as well.
fn run_writing_trace(
    scenario: &Scenario,
    file: File,
    format: TraceFormat,
    path: &Path,
) -> Result<RunResult, CliError> {
    match server_trace::run_writing(scenario, format, file, empty_trace_file) {
        Ok((r, _)) => Ok(r),
        Err(RunWriteError::Run(e)) => Err(sim_error(e)),
        Err(RunWriteError::Write(e)) => Err(trace_error(path)(e)),
    }
}

/// Empty a trace file opened by [`open_trace`]: a regular file is
/// truncated (like `File::create`); a device or pipe (`/dev/full`, a FIFO)
/// has nothing to truncate.
fn empty_trace_file(file: &mut File) -> std::io::Result<()> {
    if file.metadata()?.is_file() {
        file.set_len(0)?;
    }
    Ok(())
}

/// Open (create) the trace file for writing before the run, so that an
/// unwritable path fails at once; [`empty_trace_file`] empties it.
fn open_trace(path: &Path) -> Result<File, CliError> {
    std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(trace_error(path))
}

/// The check's case `index`: its figures (and the judged pass's trace).
fn run_case(
    scenario: &Scenario,
    index: usize,
    a: &CaseArgs,
    trace: Option<&Path>,
    trace_file: Option<File>,
    format: Option<TraceFormat>,
) -> Result<(), CliError> {
    let o = RobustnessOptions {
        samples: a.samples,
        seed: a.seed,
        learning_passes: a.learning_passes,
        ..Default::default()
    };
    let invalid = |e: sim_core::ScenarioError| CliError::Invalid(one_line(e));
    o.validate("robustness").map_err(invalid)?;
    let case = case_at(&o.ranges, o.seed, o.samples, index).ok_or_else(|| {
        CliError::Invalid(format!(
            "--robustness-case {index}: past the last case ({} corners and {} Monte Carlo cases)",
            sim_core::tuning::corner_cases(&o.ranges, o.seed).len(),
            o.samples
        ))
    })?;
    let plant = case.apply(&scenario.plant, &o.ranges);
    let ev = ScenarioEval::new(scenario).with_learning_passes(o.learning_passes);
    let points = if trace.is_some() { usize::MAX } else { 1 };
    let r = ev
        .traced(&plant, &scenario.controller, points)
        .map_err(|e| CliError::Failed(one_line(e)))?;
    if let (Some(path), Some(format), Some(file)) = (trace, format, trace_file) {
        write_trace(file, format, &r.trace).map_err(trace_error(path))?;
    }
    let out = serde_json::json!({
        "index": index,
        "case": case,
        "metrics": r.metrics,
        "learning_passes": o.learning_passes,
        "judged_from_s": r.judged_from_s,
    });
    let text = serde_json::to_string_pretty(&out).map_err(|e| CliError::Failed(one_line(e)))?;
    super::print_stdout(&(text + "\n"))
}

fn trace_error(path: &Path) -> impl Fn(std::io::Error) -> CliError + '_ {
    move |e| {
        CliError::Failed(one_line(format!(
            "{}: cannot write trace: {e}",
            path.display()
        )))
    }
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

fn write_trace(file: File, format: TraceFormat, trace: &[Sample]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(file);
    server_trace::write(&mut w, format, trace)?;
    w.flush()
}
