//! `hydrotune tune SCENARIO.json` (SPEC §7.1, issue #7): headless four-step
//! commissioning of the scenario's axis on its program — γ̄, δ_isw and δ
//! swept and recommended (sim-core `tuning`), the final M-STA verified next
//! to the PI benchmark and checked against perturbed plants — then the
//! parameter sheet printed exactly as `GET …/sheet?format=json` renders it.
//! The recommendations and their reasons are in the sheet's commissioning
//! log, the robustness check in its `robustness` block; `--report FILE`
//! writes the full evidence.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use clap::Args;
use sim_core::control::ControllerConfig;
use sim_core::metrics::Metrics;
use sim_core::tuning::{
    CommissionOptions, CommissioningReport, Progress, RobustnessOptions, SweepError, SweepPlants,
    VerdictThresholds, benchmark_for, commission_scenario,
};
use sim_core::{RunOptions, Scenario, SimError};
use web::sheet::{self, Context, ExportOptions, Format, LogEntry, Precision, Sheet};

use super::CliError;

#[derive(Debug, Args)]
pub struct TuneArgs {
    /// Scenario JSON file (SPEC §7); its controller, if a `pi`, is the benchmark.
    pub scenario: PathBuf,
    /// Target: largest acceptable following error, mm.
    #[arg(long, value_name = "MM")]
    pub max_error_mm: Option<f64>,
    /// Target: largest acceptable steady-state error, mm.
    #[arg(long, value_name = "MM")]
    pub max_steady_state_error_mm: Option<f64>,
    /// Use this γ̄ instead of the step-2 recommendation.
    #[arg(long)]
    pub gamma_bar: Option<f64>,
    /// Use this δ_isw (mm) instead of the step-3 recommendation.
    #[arg(long, value_name = "MM")]
    pub integral_window_mm: Option<f64>,
    /// Use this δ instead of the step-4 recommendation.
    #[arg(long)]
    pub delta: Option<f64>,
    /// Monte Carlo samples of the robustness check (0: corners only).
    #[arg(long, default_value_t = 24)]
    pub samples: usize,
    /// Seed of the Monte Carlo draws and sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Skip the robustness check.
    #[arg(long)]
    pub no_robustness: bool,
    /// Judge every sweep point by its worst of the nominal plant and the two
    /// combined corners ("fast and soft", "slow and stiff"), not the nominal
    /// plant alone.
    #[arg(long, conflicts_with = "nominal_sweeps")]
    pub robust_sweeps: bool,
    /// Judge every sweep on the nominal plant only (the default checks each
    /// step's pick on the two combined corners and judges the step on them
    /// when the pick's max error there is more than 5× its nominal one).
    #[arg(long)]
    pub nominal_sweeps: bool,
    /// Step 2: recommend this fraction of the γ̄ at which chatter or a limit
    /// cycle sets in (default 0.5; with --robust-sweeps the corners are the
    /// margin and 1 is reasonable).
    #[arg(long, value_name = "F")]
    pub safety_factor: Option<f64>,
    /// Robustness verdict: a case saturating longer than this share of the
    /// time is not acceptable (default 0.05).
    #[arg(long, value_name = "SHARE")]
    pub max_saturation_share: Option<f64>,
    /// Robustness verdict: a case whose max error exceeds this multiple of
    /// the nominal plant's is not acceptable (default 0: not judged).
    #[arg(long, value_name = "F")]
    pub max_error_factor: Option<f64>,
    /// Sheet format on stdout: json (default), csv, html, st, plcopen.
    #[arg(long, default_value = "json")]
    pub format: String,
    /// Floating-point type of the controller code (st, plcopen): lreal or
    /// real (32-bit PLCs).
    #[arg(long, default_value = "lreal")]
    pub precision: String,
    /// Also write the full commissioning report (sweeps, verdicts, robustness) as JSON.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Axis name on the sheet.
    #[arg(long)]
    pub axis_name: Option<String>,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
}

fn one_line(s: impl std::fmt::Display) -> String {
    s.to_string().replace(['\n', '\r'], " ")
}

fn invalid(e: impl std::fmt::Display) -> CliError {
    CliError::Invalid(one_line(e))
}

fn failed(e: impl std::fmt::Display) -> CliError {
    CliError::Failed(one_line(e))
}

pub fn run(args: TuneArgs) -> Result<(), CliError> {
    let format =
        Format::parse(&args.format).map_err(|e| invalid(format!("--format: {}", e.message)))?;
    let precision = Precision::parse(&args.precision)
        .map_err(|e| invalid(format!("--precision: {}", e.message)))?;
    let text = std::fs::read_to_string(&args.scenario)
        .map_err(|e| invalid(format!("{}: cannot read: {e}", args.scenario.display())))?;
    let scenario = Scenario::from_json(&text, &*super::catalog()?).map_err(invalid)?;
    let opts = options(&args);
    opts.validate()
        .map_err(|e| invalid(format!("option {e}")))?;
    let bench = benchmark_for(&scenario);
    let report = commission_with_progress(
        &scenario,
        bench.as_ref().map(|b| &b.controller),
        &opts,
        args.quiet,
    )?;
    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&report).map_err(failed)?;
        std::fs::write(path, json)
            .map_err(|e| failed(format!("{}: cannot write: {e}", path.display())))?;
    }
    let sheet = build_sheet(
        &scenario,
        &report,
        bench.as_ref().map(|b| b.source.as_str()),
        args.axis_name,
    )?;
    let export = ExportOptions { precision };
    if let Some(e) = sheet.export_error(format, export) {
        return Err(invalid(format!("--precision: {}", e.message)));
    }
    super::print_stdout(&(sheet.render_with(format, export) + "\n"))
}

fn options(a: &TuneArgs) -> CommissionOptions {
    let mut o = CommissionOptions::default();
    o.targets.max_error_m = a.max_error_mm.map(|v| v * 1e-3);
    o.targets.max_steady_state_error_m = a.max_steady_state_error_mm.map(|v| v * 1e-3);
    o.overrides.gamma_bar = a.gamma_bar;
    o.overrides.integral_window_m = a.integral_window_mm.map(|v| v * 1e-3);
    o.overrides.delta = a.delta;
    if a.robust_sweeps {
        o.sweep_plants = SweepPlants::Corners;
    }
    if a.nominal_sweeps {
        o.sweep_plants = SweepPlants::Nominal;
    }
    if let Some(f) = a.safety_factor {
        o.criteria.safety_factor = f;
    }
    let mut thresholds = VerdictThresholds::default();
    if let Some(v) = a.max_saturation_share {
        thresholds.max_saturation_share = v;
    }
    if let Some(v) = a.max_error_factor {
        thresholds.max_error_factor = v;
    }
    o.robustness = (!a.no_robustness).then_some(RobustnessOptions {
        samples: a.samples,
        seed: a.seed,
        thresholds,
        ..RobustnessOptions::default()
    });
    o
}

/// Run the commissioning on the rayon pool while this thread prints
/// progress to stderr every 10 %.
fn commission_with_progress(
    scenario: &Scenario,
    bench: Option<&ControllerConfig>,
    opts: &CommissionOptions,
    quiet: bool,
) -> Result<CommissioningReport, CliError> {
    let progress = Progress::new();
    let (tx, rx) = mpsc::channel();
    std::thread::scope(|s| {
        let p = progress.clone();
        s.spawn(move || {
            let _ = tx.send(commission_scenario(scenario, bench, opts, &p));
        });
        let mut shown = 0;
        loop {
            match rx.recv_timeout(Duration::from_millis(250)) {
                Ok(r) => {
                    if !quiet {
                        super::print_stderr(&format!(
                            "tune: 100 % ({} runs)",
                            progress.snapshot().done
                        ));
                    }
                    return r.map_err(|e| match e {
                        SweepError::Invalid(e) => invalid(e),
                        SweepError::Cancelled(c) => failed(c),
                    });
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    let snap = progress.snapshot();
                    let pct = (snap.fraction * 10.0).floor() as usize * 10;
                    if !quiet && pct > shown && pct < 100 {
                        shown = pct;
                        super::print_stderr(&format!(
                            "tune: {pct} % ({}/{} runs)",
                            snap.done, snap.total
                        ));
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(failed("the commissioning thread stopped"));
                }
            }
        }
    })
}

/// The scenario with the tuned (or benchmark) controller installed: the one
/// place a controller is put into a scenario, which then is what is both
/// simulated and exported.
fn with_controller(scenario: &Scenario, c: ControllerConfig) -> Scenario {
    Scenario {
        controller: c,
        ..scenario.clone()
    }
}

/// Metrics and trace of one full run (the sheet wants both).
fn full_run(s: &Scenario) -> Result<(Metrics, Vec<sim_core::Sample>), CliError> {
    let r = sim_core::run(s, &RunOptions::default()).map_err(|e| match e {
        SimError::Invalid(e) => invalid(e),
        other => failed(other),
    })?;
    Ok((r.metrics, r.trace))
}

fn build_sheet(
    scenario: &Scenario,
    report: &CommissioningReport,
    bench_source: Option<&str>,
    axis_name: Option<String>,
) -> Result<Sheet, CliError> {
    let tuned = with_controller(scenario, report.final_params.to_config());
    let (metrics, trace) = full_run(&tuned)?;
    let benchmark = match &report.benchmark {
        Some(b) => Some(benchmark(scenario, &b.controller)?),
        None => None,
    };
    let ctx = Context {
        axis_name,
        benchmark,
        robustness: report
            .robustness
            .as_ref()
            .map(sheet::Robustness::from_report),
        choices: report
            .steps
            .iter()
            .map(|s| {
                sheet::StepChoice::new(
                    s.sweep.step,
                    &s.recommendation,
                    s.chosen,
                    s.sweep.points.len(),
                )
            })
            .collect(),
        log: log(report, bench_source),
        ..Context::default()
    };
    let input = sheet::sheet_input(&tuned, &metrics, &trace, ctx)
        .map_err(|e| failed(format!("sheet: {}: {}", e.field, e.message)))?;
    Sheet::new(input).map_err(|e| failed(format!("sheet: {}: {}", e.field, e.message)))
}

fn benchmark(scenario: &Scenario, c: &ControllerConfig) -> Result<sheet::Benchmark, CliError> {
    let (m, _) = full_run(&with_controller(scenario, c.clone()))?;
    Ok(sheet::Benchmark {
        controller: c.clone(),
        metrics: (&m).into(),
    })
}

/// The commissioning log: one line per step with the reason, the
/// verification and the robustness summary per controller.
fn log(r: &CommissioningReport, bench_source: Option<&str>) -> Vec<LogEntry> {
    let at = sheet::now_utc_iso();
    let entry = |step: &str, text: String| LogEntry {
        at: at.clone(),
        step: step.into(),
        text,
    };
    let d = &r.data_sheet;
    let mut v = vec![entry(
        "1",
        format!(
            "data sheet: K̂_vA = {:.4e} m³/s/√Pa, σ = {:.3}, A_A = {:.4e} m², μ = {:.3}",
            d.k_va_hat, d.sigma, d.area_a_m2, d.mu
        ),
    )];
    for s in &r.steps {
        let rec = &s.recommendation;
        let mut text = format!(
            "{} = {} recommended: {}",
            rec.parameter,
            sig(rec.value),
            rec.reason
        );
        if s.overridden {
            text.push_str(&format!("; overridden by the engineer: {}", sig(s.chosen)));
        }
        v.push(entry(&s.number.to_string(), text));
    }
    if let Some(b) = bench_source {
        v.push(entry("verify", format!("PI benchmark from {b}")));
    }
    if let Some(rob) = &r.robustness {
        for c in &sheet::Robustness::from_report(rob).controllers {
            v.push(entry("robustness", c.line()));
        }
    }
    v
}

fn sig(x: f64) -> String {
    format!("{x:.4}")
        .trim_end_matches('0')
        .trim_end_matches('.')
        .to_string()
}
