//! Numerics of the plant (issue #2): step halving changes the test cases'
//! RMS error by < 1 %, bit-identical determinism, no NaN/Inf for extreme but
//! valid inputs, the stiffness guard refuses instead of blowing up.

use serde_json::{Value, json};
use sim_core::{NoCatalog, RunOptions, Scenario, SimError, Simulation, presets, run};

fn scenario(d: Value) -> Scenario {
    Scenario::from_value(d, &NoCatalog).unwrap_or_else(|e| panic!("{e}"))
}

/// A preset with `sim.integrator` (None: the default) and every
/// integration step divided by `multiplier`.
fn preset_with(name: &str, integrator: Option<&str>, multiplier: u32) -> Scenario {
    let mut d = presets::scenario_document(name).expect("preset");
    d["sim"]["substep_multiplier"] = json!(multiplier);
    if let Some(i) = integrator {
        d["sim"]["integrator"] = json!(i);
    }
    scenario(d)
}

/// SPEC §3.8 on every preset with both integrators: halving every step
/// changes the RMS error by less than 1 %. Measured (relative), RK4: TC1
/// 2.0e−7, TC2 2.8e−9, TC3 3.6e−10, TC1 M-STA 6.0e−7, TC3 M-P 3.6e−8; the
/// exponential step (the default): TC3 5.1e−7, TC3 M-P 3.8e−6 (axis 2
/// runs RK4 either way).
#[test]
fn halving_the_step_changes_the_rms_error_by_less_than_one_percent() {
    let opts = RunOptions {
        trace_every: 1,
        max_samples: 0,
    };
    let rms = |s: Scenario| run(&s, &opts).expect("run").metrics.rms_error_m;
    for integrator in [None, Some("rk4")] {
        for &name in presets::names() {
            let coarse = rms(preset_with(name, integrator, 1));
            let fine = rms(preset_with(name, integrator, 2));
            let rel = (coarse - fine).abs() / fine;
            eprintln!("{name} {integrator:?}: rms {coarse:e} → {fine:e}: {rel:e}");
            assert!(rel < 0.01, "{name} {integrator:?}: {rel}");
        }
    }
}

/// The default integrator against the converged run (classical RK4 at 16×
/// the guard's substeps) on every preset, with the accuracy stated
/// physically (issue #14, docs/model.md, Integration): RMS and maximum
/// error equal to the 4 digits the UI shows, x_P within 1e−7 m
/// (a tenth of the 1 µm sensor quantum) and P_A, P_B within 0.01 bar at
/// every sample. Axis 2 runs classical RK4 at one substep either way.
#[test]
fn the_default_integrator_is_within_the_stated_accuracy_of_the_converged_run() {
    let opts = RunOptions {
        trace_every: 1,
        max_samples: usize::MAX,
    };
    for &name in presets::names() {
        let reference = run(&preset_with(name, Some("rk4"), 16), &opts).expect("16× run");
        let r = run(&preset_with(name, None, 1), &opts).expect("default run");
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        let (m, mr) = (&r.metrics, &reference.metrics);
        let (d_rms, d_max) = (
            rel(m.rms_error_m, mr.rms_error_m),
            rel(m.max_error_m, mr.max_error_m),
        );
        assert_eq!(r.trace.len(), reference.trace.len());
        let (mut dx, mut dp) = (0.0f64, 0.0f64);
        for (a, b) in r.trace.iter().zip(&reference.trace) {
            dx = dx.max((a.x_m - b.x_m).abs());
            dp = dp.max((a.p_a_pa - b.p_a_pa).abs().max((a.p_b_pa - b.p_b_pa).abs()));
        }
        eprintln!("{name}: Δrms {d_rms:e}, Δmax {d_max:e}, |Δx| {dx:e} m, |ΔP| {dp:e} Pa");
        // The 4 significant digits shown, and half a unit of the 4th digit
        // at its finest (9.999…) as a bound on the change.
        let shown = |v: f64| format!("{v:.3e}");
        for (a, b) in [
            (m.rms_error_m, mr.rms_error_m),
            (m.max_error_m, mr.max_error_m),
        ] {
            assert_eq!(shown(a), shown(b), "{name}");
        }
        assert!(d_rms < 5e-5 && d_max < 5e-5, "{name}: {d_rms:e} {d_max:e}");
        assert!(dx < 1e-7, "{name}: max |Δx_P| {dx:e} m");
        assert!(dp < 1e3, "{name}: max |ΔP| {dp:e} Pa");
    }
}

fn noisy(seed: u64) -> Value {
    let mut d = presets::scenario_document("axis2_tc1_msta").expect("preset");
    d["axis"]["sensors"] = json!({"position_resolution_m": 1e-6, "position_noise_m": 2e-6,
                                  "pressure_noise_pa": 5e4, "spool_noise": 0.002, "seed": seed});
    d["sim"]["duration_s"] = json!(3.0);
    d
}

fn bits(d: Value) -> Vec<[u64; 12]> {
    let r = run(&scenario(d), &RunOptions::default()).expect("run");
    r.trace
        .iter()
        .map(|s| s.values().map(f64::to_bits))
        .collect()
}

#[test]
fn same_scenario_and_seed_give_a_bit_identical_trace() {
    let (a, b) = (bits(noisy(7)), bits(noisy(7)));
    assert_eq!(a.len(), 3000);
    assert!(a == b, "runs differ");
    assert!(bits(noisy(8)) != a, "the seed must matter");
}

/// Run to the end or to a clear error; every sample must be finite.
fn finite_or_refused(d: Value) -> Result<usize, SimError> {
    let s = scenario(d);
    let mut sim = Simulation::new(&s)?;
    for k in 0..s.sim.steps() {
        let smp = sim.step()?;
        assert!(
            smp.values().iter().all(|v| v.is_finite()),
            "non-finite sample at {k}: {smp:?}"
        );
    }
    Ok(s.sim.steps())
}

#[test]
fn extreme_valid_inputs_never_produce_nan() {
    let base = presets::scenario_document("axis3_tc3").expect("preset");
    // Full opening into the end stop at the highest supply pressure.
    let mut d = base.clone();
    d["axis"]["supply"] = json!({"kind": "constant", "pressure_pa": 1.0e8});
    d["controller"] = json!({"kind": "open_loop", "command": [[0.0, 1.0], [1.5, -1.0]]});
    d["sim"]["duration_s"] = json!(3.0);
    d["sim"]["initial_position_m"] = json!(0.95);
    assert_eq!(finite_or_refused(d).expect("end stop run"), 3000);
    // Tiny dead volumes (1 cm³), zero air, zero friction, light load.
    let mut d = base.clone();
    d["axis"]["cylinder"]["dead_volume_a_m3"] = json!(1e-6);
    d["axis"]["cylinder"]["dead_volume_b_m3"] = json!(1e-6);
    d["axis"]["fluid"] = json!({"beta_fluid_pa": 1.5e9, "air_fraction": 0.0});
    d["axis"]["friction"] = json!({});
    d["axis"]["load"] = json!({"kind": "mass", "mass_kg": 5.0, "gravity_force_n": 0.0});
    d["sim"]["duration_s"] = json!(4.0);
    assert_eq!(finite_or_refused(d).expect("tiny volumes run"), 4000);
    // The smallest valid dead volume (0.01 cm³) at the stroke end, with a
    // step limit: the guard either integrates it or refuses clearly.
    let mut d = base.clone();
    d["axis"]["cylinder"]["dead_volume_a_m3"] = json!(1e-8);
    d["sim"]["initial_position_m"] = json!(0.0);
    d["reference"] = json!({"kind": "segments", "start_m": 0.0, "segments": [{"type": "quintic", "to_m": 0.3, "duration_s": 1.0}]});
    d["sim"]["duration_s"] = json!(1.0);
    d["sim"]["max_substeps"] = json!(50);
    match finite_or_refused(d) {
        Ok(n) => assert_eq!(n, 1000),
        Err(SimError::TooStiff(m)) => assert!(m.contains("substeps"), "{m}"),
        Err(e) => panic!("unexpected {e}"),
    }
}

#[test]
fn the_guard_takes_more_substeps_when_the_model_is_stiffer() {
    let substeps = |dead: f64| {
        let mut d = presets::scenario_document("axis3_tc3").expect("preset");
        d["axis"]["cylinder"]["dead_volume_a_m3"] = json!(dead);
        d["reference"] = json!({"kind": "segments", "start_m": 0.0, "segments": [{"type": "dwell", "duration_s": 0.2}]});
        d["sim"] = json!({"duration_s": 0.2});
        d["controller"] = json!({"kind": "open_loop", "command": [[0.0, 0.05]]});
        d["axis"]["friction"] = json!({});
        d["axis"]["load"] = json!({"kind": "mass", "mass_kg": 5.0});
        let s = scenario(d);
        let mut sim = Simulation::new(&s).expect("sim");
        (0..150)
            .map(|_| {
                sim.step().expect("step");
                sim.plant().last_substeps()
            })
            .max()
            .unwrap_or(0)
    };
    let (normal, stiff) = (substeps(1.1e-3), substeps(1e-6));
    assert!(normal >= 1, "at least one substep, got {normal}");
    assert!(stiff > 2 * normal, "1 cm³ dead volume: {stiff} vs {normal}");
}
