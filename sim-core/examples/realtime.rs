//! Real-time factor and accuracy of every preset, for before/after
//! comparisons of the integrator (issue #14):
//!
//!     cargo run -p sim-core --example realtime --release -- [REPS] [--ref-dir DIR]
//!         [--integrator rk4|exponential] [--multiplier M] [--only NAME]
//!         [--no-quantizer] [--linear-curve] [--tanh-gain C_F2] [--dump DIR]
//!
//! For each preset: the best wall time of REPS runs (default 5) with the
//! given integrator and substep multiplier (default: the scenario's), the
//! real-time factor (simulated s per wall s, one core), and the deviation
//! from the converged reference, classical RK4 with 16× the substeps:
//! relative change of the RMS and maximum tracking error, RMS and largest
//! |Δx_P| over the trace (m) and largest |ΔP_A|, |ΔP_B| (bar). With
//! `--ref-dir DIR` the reference traces are read from DIR (written there
//! first if missing), so two builds can be compared against the same
//! reference run (NAME.ref: RMS error, then x_P per sample, the format of
//! earlier builds; NAME.pref: maximum error, then P_A P_B per sample).
//!
//! The diagnostic variants change the scenario of both runs (use a separate
//! reference directory for each): `--no-quantizer` sets the position
//! sensor's resolution to 0, `--linear-curve` the flow curve to f(u) = u,
//! `--tanh-gain` the friction's c_f2. `--dump DIR` writes per sample
//! t x v Δx ΔP_A u x_v to DIR/NAME.dx.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::{Value, json};
use sim_core::{NoCatalog, RunOptions, Scenario, presets, run};

/// Command-line options.
#[derive(Default)]
struct Opts {
    reps: usize,
    ref_dir: Option<PathBuf>,
    integrator: Option<String>,
    multiplier: Option<usize>,
    only: Option<String>,
    no_quantizer: bool,
    linear_curve: bool,
    tanh_gain: Option<f64>,
    dump: Option<PathBuf>,
}

fn opts() -> Opts {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut o = Opts {
        reps: 5,
        ..Opts::default()
    };
    let mut i = 0;
    let value = |i: usize| args.get(i + 1).cloned().expect("option needs a value");
    while i < args.len() {
        match args[i].as_str() {
            "--ref-dir" => o.ref_dir = Some(value(i).into()),
            "--integrator" => o.integrator = Some(value(i)),
            "--multiplier" => o.multiplier = Some(value(i).parse().expect("multiplier")),
            "--only" => o.only = Some(value(i)),
            "--tanh-gain" => o.tanh_gain = Some(value(i).parse().expect("tanh gain")),
            "--dump" => o.dump = Some(value(i).into()),
            "--no-quantizer" => {
                o.no_quantizer = true;
                i -= 1;
            }
            "--linear-curve" => {
                o.linear_curve = true;
                i -= 1;
            }
            a => {
                o.reps = a.parse::<usize>().expect("REPS or an option").max(1);
                i -= 1;
            }
        }
        i += 2;
    }
    o
}

/// The preset with the diagnostic variants of `o` and the given numerics
/// (None: the scenario's own).
fn scenario(o: &Opts, name: &str, integrator: Option<&str>, multiplier: Option<usize>) -> Scenario {
    let mut doc: Value = presets::scenario_document(name).expect("preset");
    if let Some(m) = multiplier {
        doc["sim"]["substep_multiplier"] = json!(m);
    }
    if let Some(i) = integrator {
        doc["sim"]["integrator"] = json!(i);
    }
    if o.no_quantizer {
        doc["axis"]["sensors"]["position_resolution_m"] = json!(0.0);
    }
    if o.linear_curve {
        doc["axis"]["valve"]["flow_curve"] = json!([[0.0, 0.0], [1.0, 1.0]]);
    }
    if let Some(g) = o.tanh_gain {
        doc["axis"]["friction"]["tanh_gain_s_m"] = json!(g);
    }
    Scenario::from_value(doc, &NoCatalog).expect("valid preset")
}

fn trace_opts() -> RunOptions {
    RunOptions {
        trace_every: 1,
        max_samples: usize::MAX,
    }
}

/// The converged reference of one preset.
struct Reference {
    rms: f64,
    max: f64,
    x: Vec<f64>,
    /// (P_A, P_B) per sample, Pa.
    p: Vec<(f64, f64)>,
}

fn reference(o: &Opts, name: &str) -> Reference {
    let dir = o.ref_dir.as_deref();
    let files = dir.map(|d: &Path| {
        (
            d.join(format!("{name}.ref")),
            d.join(format!("{name}.pref")),
        )
    });
    if let Some((fx, fp)) = &files
        && let (Ok(tx), Ok(tp)) = (std::fs::read_to_string(fx), std::fs::read_to_string(fp))
    {
        let mut v = tx.lines().map(|l| l.parse::<f64>().expect("number"));
        let rms = v.next().expect("rms");
        let mut lp = tp.lines();
        let max = lp.next().expect("max").parse().expect("number");
        let p = lp
            .map(|l| {
                let mut w = l.split(' ').map(|t| t.parse::<f64>().expect("number"));
                (w.next().expect("p_a"), w.next().expect("p_b"))
            })
            .collect();
        return Reference {
            rms,
            max,
            x: v.collect(),
            p,
        };
    }
    let s = scenario(o, name, Some("rk4"), Some(16));
    let r = run(&s, &trace_opts()).expect("16× run");
    let reference = Reference {
        rms: r.metrics.rms_error_m,
        max: r.metrics.max_error_m,
        x: r.trace.iter().map(|s| s.x_m).collect(),
        p: r.trace.iter().map(|s| (s.p_a_pa, s.p_b_pa)).collect(),
    };
    if let Some((fx, fp)) = files {
        let mut text = format!("{:e}\n", reference.rms);
        for x in &reference.x {
            text.push_str(&format!("{x:e}\n"));
        }
        std::fs::write(fx, text).expect("write reference");
        let mut text = format!("{:e}\n", reference.max);
        for (a, b) in &reference.p {
            text.push_str(&format!("{a:e} {b:e}\n"));
        }
        std::fs::write(fp, text).expect("write reference");
    }
    reference
}

fn main() {
    let o = opts();
    for d in [&o.ref_dir, &o.dump].into_iter().flatten() {
        std::fs::create_dir_all(d).expect("directory");
    }
    println!(
        "preset            sim_s  wall_ms    RTF     rms_mm     max_mm  d_rms_rel  d_max_rel  rms|dx|_m  max|dx|_m max|dp|_bar"
    );
    for name in presets::names() {
        if o.only.as_deref().is_some_and(|n| !name.contains(n)) {
            continue;
        }
        let s = scenario(&o, name, o.integrator.as_deref(), o.multiplier);
        let no_trace = RunOptions {
            trace_every: 1,
            max_samples: 0,
        };
        let best = (0..o.reps)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(run(&s, &no_trace).expect("run"));
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        let r = run(&s, &trace_opts()).expect("run");
        let re = reference(&o, name);
        let dxs: Vec<f64> = r.trace.iter().zip(&re.x).map(|(a, b)| a.x_m - b).collect();
        if let Some(d) = &o.dump {
            let text: String = r
                .trace
                .iter()
                .zip(&dxs)
                .zip(&re.p)
                .map(|((a, dx), p)| {
                    format!(
                        "{} {:e} {:e} {:e} {:e} {:e} {:e}\n",
                        a.t_s,
                        a.x_m,
                        a.v_m_s,
                        dx,
                        a.p_a_pa - p.0,
                        a.u,
                        a.x_v
                    )
                })
                .collect();
            std::fs::write(d.join(format!("{name}.dx")), text).expect("dump");
        }
        let dx_max = dxs.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        let dx_rms = (dxs.iter().map(|d| d * d).sum::<f64>() / dxs.len().max(1) as f64).sqrt();
        let dp_max = r
            .trace
            .iter()
            .zip(&re.p)
            .map(|(a, b)| (a.p_a_pa - b.0).abs().max((a.p_b_pa - b.1).abs()))
            .fold(0.0, f64::max);
        let m = &r.metrics;
        let sim_s = s.sim.duration_s;
        println!(
            "{name:<16} {sim_s:>6.1} {:>8.2} {:>6.0} {:>10.6} {:>10.6} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e}",
            best * 1e3,
            sim_s / best,
            m.rms_error_m * 1e3,
            m.max_error_m * 1e3,
            (m.rms_error_m - re.rms).abs() / re.rms,
            (m.max_error_m - re.max).abs() / re.max,
            dx_rms,
            dx_max,
            dp_max * 1e-5
        );
    }
}
