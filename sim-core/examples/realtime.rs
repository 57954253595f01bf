//! Real-time factor and accuracy of every preset, for before/after
//! comparisons of the integrator (issue #14):
//!
//!     cargo run -p sim-core --example realtime --release -- [REPS] [--ref-dir DIR]
//!
//! For each preset: the best wall time of REPS runs (default 5) of the
//! default numerics, the real-time factor (simulated s per wall s, one
//! core), and the deviation from a run with 16× the substeps: relative
//! change of the RMS error, and the largest |Δx_P| over the trace. With
//! `--ref-dir DIR` the 16× position traces are read from DIR (written there
//! first if missing), so two builds can be compared against the same
//! reference run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use sim_core::{NoCatalog, RunOptions, Scenario, presets, run};

fn scenario(name: &str, multiplier: usize) -> Scenario {
    let mut doc = presets::scenario_document(name).expect("preset");
    doc["sim"]["substep_multiplier"] = serde_json::json!(multiplier);
    Scenario::from_value(doc, &NoCatalog).expect("valid preset")
}

fn trace_opts() -> RunOptions {
    RunOptions {
        trace_every: 1,
        max_samples: usize::MAX,
    }
}

/// The 16× reference: (RMS error, x_P per sample), cached as text in `dir`.
fn reference(name: &str, dir: Option<&Path>) -> (f64, Vec<f64>) {
    let file = dir.map(|d| d.join(format!("{name}.ref")));
    if let Some(text) = file.as_ref().and_then(|f| std::fs::read_to_string(f).ok()) {
        let mut v = text.lines().map(|l| l.parse::<f64>().expect("number"));
        let rms = v.next().expect("rms");
        return (rms, v.collect());
    }
    let r = run(&scenario(name, 16), &trace_opts()).expect("16× run");
    let xs: Vec<f64> = r.trace.iter().map(|s| s.x_m).collect();
    if let Some(f) = file {
        let mut text = format!("{:e}\n", r.metrics.rms_error_m);
        for x in &xs {
            text.push_str(&format!("{x:e}\n"));
        }
        std::fs::write(f, text).expect("write reference");
    }
    (r.metrics.rms_error_m, xs)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let reps: usize = args
        .first()
        .and_then(|a| a.parse().ok())
        .unwrap_or(5)
        .max(1);
    let ref_dir: Option<PathBuf> = args
        .iter()
        .position(|a| a == "--ref-dir")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from);
    if let Some(d) = &ref_dir {
        std::fs::create_dir_all(d).expect("ref dir");
    }
    println!("preset            sim_s  wall_ms    RTF    rms_mm   d_rms_rel  max|dx|_m");
    for name in presets::names() {
        let s = scenario(name, 1);
        let no_trace = RunOptions {
            trace_every: 1,
            max_samples: 0,
        };
        let best = (0..reps)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(run(&s, &no_trace).expect("run"));
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        let r = run(&s, &trace_opts()).expect("run");
        let (rms16, xs16) = reference(name, ref_dir.as_deref());
        let dx = r
            .trace
            .iter()
            .zip(&xs16)
            .map(|(a, b)| (a.x_m - b).abs())
            .fold(0.0, f64::max);
        let sim_s = s.sim.duration_s;
        println!(
            "{name:<16} {sim_s:>6.1} {:>8.2} {:>6.0} {:>9.5} {:>10.2e} {:>10.2e}",
            best * 1e3,
            sim_s / best,
            r.metrics.rms_error_m * 1e3,
            (r.metrics.rms_error_m - rms16).abs() / rms16,
            dx
        );
    }
}
