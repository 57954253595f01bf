//! The adaptive AGC (issue #15) in closed loop on the axis-2 / TC1 preset:
//! it learns a true K_vA that differs from the data sheet's K̂_vA, holds at
//! standstill, switches off to exactly the non-adaptive controller, and its
//! settings are validated and survive a retune as documented.

use sim_core::control::seed_tables::{TestCase, seed_scenario};
use sim_core::control::{
    AdaptationConfig, Controller, ControllerConfig, DriveModel, Measurement, ReferenceSample,
};
use sim_core::sim::{run_with_controller, run_with_drive};
use sim_core::{RunOptions, Scenario, Simulation};

/// The tuning assist's TC1 recommendation (docs/tuning.md), adaptive or not.
fn msta(adaptation: Option<AdaptationConfig>) -> ControllerConfig {
    ControllerConfig::Msta {
        gamma_bar: 6.35,
        delta: 4.6,
        integral_window_m: 2.45e-4,
        error_unit_m: 1e-3,
        compensator: Default::default(),
        adaptation,
    }
}

/// TC1 with `cycles` passes and a true K_vA = `factor` × the data sheet's.
fn scenario(c: &ControllerConfig, factor: f64, cycles: u32) -> (Scenario, DriveModel) {
    let mut s = seed_scenario(TestCase::Tc1, c).expect("preset");
    let drive = DriveModel::from_plant(&s.plant);
    s.plant.valve.k_va *= factor;
    s.reference.repeat = cycles;
    s.sim.duration_s = s.reference.pass_s() * f64::from(cycles);
    (s, drive)
}

/// ρ̂ after every sample.
fn ratios(c: &ControllerConfig, factor: f64, cycles: u32) -> Vec<(f64, [f64; 2])> {
    let (s, drive) = scenario(c, factor, cycles);
    let mut sim = Simulation::with_drive(&s, drive).expect("sim");
    (0..s.sim.steps())
        .map(|_| {
            let t = sim.step().expect("step").t_s;
            (t, sim.gain_correction().expect("adaptive"))
        })
        .collect()
}

#[test]
fn learns_a_valve_gain_above_and_below_the_data_sheet() {
    let on = msta(Some(AdaptationConfig::default()));
    for factor in [0.85, 1.15] {
        let r = ratios(&on, factor, 3);
        let [up, down] = r.last().expect("samples").1;
        for (dir, v) in [("extension", up), ("retraction", down)] {
            assert!(
                (v - factor).abs() < 0.03 * factor,
                "K_vA ×{factor}: {dir} ρ̂ = {v:.4}"
            );
        }
    }
}

#[test]
fn nominal_plant_stays_near_the_data_sheet_and_standstill_holds() {
    let r = ratios(&msta(Some(AdaptationConfig::default())), 1.0, 2);
    let worst = r
        .iter()
        .flat_map(|(_, g)| g.iter())
        .map(|v| (v - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 0.02,
        "ρ̂ strayed {worst:.4} from 1 on the nominal plant"
    );
    // TC1 dwells 1 s before its first move: nothing may be learnt there.
    assert!(
        r.iter()
            .take_while(|(t, _)| *t < 1.0)
            .all(|(_, g)| *g == [1.0, 1.0])
    );
}

#[test]
fn disabled_or_neutral_adaptation_is_bit_for_bit_the_plain_agc() {
    let run = |c: &ControllerConfig| {
        let (s, drive) = scenario(c, 1.15, 1);
        run_with_drive(&s, drive, &RunOptions::default())
            .expect("run")
            .trace
    };
    let plain = run(&msta(None));
    // A zero correction range keeps ρ̂ = 1 exactly: the adaptive path then
    // divides by exactly 1 and must reproduce the plain AGC sample by sample.
    let neutral = msta(Some(AdaptationConfig {
        max_correction: 0.0,
        ..Default::default()
    }));
    assert_eq!(plain, run(&neutral));
    let adaptive = run(&msta(Some(AdaptationConfig::default())));
    assert_ne!(
        plain, adaptive,
        "adaptation changed nothing on a +15 % K_vA plant"
    );
}

#[test]
fn absent_adaptation_stays_absent_and_defaults_fill_an_empty_object() {
    let doc = serde_json::json!({"kind": "msta", "gamma_bar": 4.0, "delta": 8.0});
    let c: ControllerConfig = serde_json::from_value(doc).unwrap();
    assert!(c.adaptation().is_none());
    assert!(
        serde_json::to_value(&c)
            .unwrap()
            .get("adaptation")
            .is_none()
    );
    let doc = serde_json::json!({"kind": "pi_agc", "kp": 4.0, "ki": 1.0, "adaptation": {}});
    let c: ControllerConfig = serde_json::from_value(doc).unwrap();
    assert_eq!(c.adaptation(), Some(&AdaptationConfig::default()));
}

#[test]
fn bad_settings_name_the_field() {
    let bad = msta(Some(AdaptationConfig {
        min_opening: 1.5,
        ..Default::default()
    }));
    let e = bad.validate("controller").unwrap_err();
    assert!(
        e.to_string().contains("controller.adaptation.min_opening"),
        "{e}"
    );
    let doc = serde_json::json!({"kind": "msta", "gamma_bar": 4.0, "delta": 8.0,
        "compensator": "none", "adaptation": {}});
    let c: ControllerConfig = serde_json::from_value(doc).unwrap();
    let e = c.validate("controller").unwrap_err();
    assert!(e.to_string().contains("controller.adaptation"), "{e}");
}

#[test]
fn retune_keeps_the_learnt_gain_unless_the_adaptation_changes() {
    let on = msta(Some(AdaptationConfig::default()));
    let (s, drive) = scenario(&on, 1.15, 1);
    let mut sim = Simulation::with_drive(&s, drive).expect("sim");
    for _ in 0..s.sim.steps() {
        sim.step().expect("step");
    }
    let learnt = sim.gain_correction().expect("adaptive");
    assert!(learnt[0] > 1.05, "{learnt:?}");
    let mut more_gain = on.clone();
    if let ControllerConfig::Msta { gamma_bar, .. } = &mut more_gain {
        *gamma_bar = 8.0;
    }
    sim.set_controller(&more_gain).unwrap();
    assert_eq!(sim.gain_correction(), Some(learnt));
    let slower = msta(Some(AdaptationConfig {
        time_constant_s: 3.0,
        ..Default::default()
    }));
    sim.set_controller(&slower).unwrap();
    assert_eq!(
        sim.gain_correction(),
        Some([1.0, 1.0]),
        "new settings reset"
    );
    sim.set_controller(&msta(None)).unwrap();
    assert_eq!(sim.gain_correction(), None, "switched off");
}

/// Issue #15: a robustness evaluation with a learning pass judges the
/// adaptive AGC on the pass after it learned the true K_vA (here 15 % below
/// the data sheet): its max error falls well below the cold first pass, and
/// the judged pass is the second pass of one closed loop (same figures as
/// the second cycle of a two-pass run).
#[test]
fn a_learning_pass_judges_the_adaptive_agc_warmed_up() {
    use sim_core::tuning::ScenarioEval;
    let on = msta(Some(AdaptationConfig::default()));
    let (s, _) = scenario(&on, 1.0, 1);
    let mut true_plant = s.plant.clone();
    true_plant.valve.k_va *= 0.85;
    let cold = ScenarioEval::new(&s).run(&true_plant, &on).expect("cold");
    let warm = ScenarioEval::new(&s)
        .with_learning_passes(1)
        .run(&true_plant, &on)
        .expect("warm");
    assert!(
        warm.max_error_m < 0.5 * cold.max_error_m,
        "warm {:.3} mm vs cold {:.3} mm",
        warm.max_error_m * 1e3,
        cold.max_error_m * 1e3
    );
    let (two, drive) = scenario(&on, 0.85, 2);
    let r = run_with_drive(&two, drive, &RunOptions::default()).expect("two passes");
    assert_eq!(warm.max_error_m, r.cycles[1].max_error_m);
    // Without adaptation the pass before changes next to nothing.
    let off = msta(None);
    let plain_cold = ScenarioEval::new(&s).run(&true_plant, &off).expect("cold");
    let plain_warm = ScenarioEval::new(&s)
        .with_learning_passes(1)
        .run(&true_plant, &off)
        .expect("warm");
    assert!((plain_warm.max_error_m / plain_cold.max_error_m - 1.0).abs() < 0.1);
}

/// The verify step's plots of one case (issue #15): the traced re-run of a
/// robustness case gives the check's own figures, only the judged pass
/// (after the learning pass), and at most the asked number of rows.
#[test]
fn a_traced_case_is_the_checks_run_with_a_bounded_judged_trace() {
    use sim_core::tuning::{PerturbationRanges, ScenarioEval, case_at, corner_cases};
    let on = msta(Some(AdaptationConfig::default()));
    let (s, _) = scenario(&on, 1.0, 1);
    let r = PerturbationRanges::default();
    // The last corner: "combined: slow and stiff" (with sensor noise).
    let last = corner_cases(&r, 1).len() - 1;
    let case = case_at(&r, 1, 0, last).expect("corner");
    assert_eq!(case.name, "combined: slow and stiff");
    let plant = case.apply(&s.plant, &r);
    let ev = ScenarioEval::new(&s).with_learning_passes(1);
    let plain = ev.run(&plant, &on).expect("run");
    let traced = ev.traced(&plant, &on, 500).expect("traced");
    assert_eq!(traced.metrics, plain, "same seeded plant, same figures");
    assert!(
        traced.trace.len() <= 500 && traced.trace.len() > 400,
        "{}",
        traced.trace.len()
    );
    let pass = s.reference.pass_s();
    assert_eq!(traced.judged_from_s, pass);
    let first = traced.trace.first().expect("rows").t_s;
    let row_s = traced.decimate as f64 * s.sim.control_period_s;
    assert!(
        first >= pass - 1e-9 && first < pass + row_s,
        "starts at the judged pass: {first}"
    );
    let max_e = traced.trace.iter().map(|x| x.e_m.abs()).fold(0.0, f64::max);
    // Decimated rows see at most the run's max error and most of it.
    assert!(max_e <= plain.max_error_m + 1e-12 && max_e > 0.5 * plain.max_error_m);
    assert!(traced.decimate >= (s.sim.steps() / 500).max(1));
}

/// One controller instance driven by several runs, recording ρ̂ after each
/// sample (the trait object is `Send`: behind a mutex).
struct Shared {
    inner: std::sync::Arc<std::sync::Mutex<Box<dyn Controller>>>,
    rho: std::sync::Arc<std::sync::Mutex<Vec<[f64; 2]>>>,
}

impl Controller for Shared {
    fn update(&mut self, m: &Measurement, r: &ReferenceSample, dt_s: f64) -> f64 {
        let mut c = self.inner.lock().expect("controller");
        let u = c.update(m, r, dt_s);
        if let Some(g) = c.gain_correction() {
            self.rho.lock().expect("log").push(g);
        }
        u
    }

    fn retune(&mut self, config: &ControllerConfig) -> Result<bool, sim_core::ScenarioError> {
        self.inner.lock().expect("controller").retune(config)
    }

    fn gain_correction(&self) -> Option<[f64; 2]> {
        self.inner.lock().expect("controller").gain_correction()
    }
}

/// The valve's gain jumps from +15 % to −15 % of the data sheet between two
/// runs of one controller instance (ρ̂ and the integrator carried over, the
/// axis at rest at the program's start as after a stop): ρ̂ leaves the
/// learnt 1.15 at no more than the rate bound per sample, reaches the new
/// 0.85 in both directions, and the last pass's max error is that of a
/// controller that learnt 0.85 from the start (within 10 %).
#[test]
fn a_valve_gain_that_jumps_is_tracked_at_the_bounded_rate() {
    use std::sync::{Arc, Mutex};
    let cfg = AdaptationConfig::default();
    let c = msta(Some(cfg));
    let (high, drive) = scenario(&c, 1.15, 3);
    let inner = Arc::new(Mutex::new(c.build(&drive).expect("builds")));
    let rho = Arc::new(Mutex::new(Vec::new()));
    let shared = || {
        Box::new(Shared {
            inner: inner.clone(),
            rho: rho.clone(),
        })
    };
    let opts = RunOptions {
        trace_every: 1,
        max_samples: 0,
    };
    run_with_controller(&high, shared(), &opts).expect("runs on +15 %");
    let learnt = inner.lock().unwrap().gain_correction().expect("adaptive");
    assert!(
        learnt.iter().all(|v| (v - 1.15).abs() < 0.03 * 1.15),
        "{learnt:?}"
    );
    let (low, _) = scenario(&c, 0.85, 4);
    let jumped = run_with_controller(&low, shared(), &opts).expect("runs on −15 %");
    let tracked = inner.lock().unwrap().gain_correction().expect("adaptive");
    assert!(
        tracked.iter().all(|v| (v - 0.85).abs() < 0.03 * 0.85),
        "after the jump: {tracked:?}"
    );
    // No sample moves ρ̂ faster than max_rate_per_s.
    let dt = low.sim.control_period_s;
    let log = rho.lock().unwrap();
    let fastest = log
        .windows(2)
        .flat_map(|w| (0..2).map(move |d| (w[1][d] - w[0][d]).abs()))
        .fold(0.0, f64::max);
    assert!(
        fastest <= cfg.max_rate_per_s * dt * (1.0 + 1e-9),
        "{fastest:e} per sample against {:e}",
        cfg.max_rate_per_s * dt
    );
    let fresh = run_with_drive(&low, drive, &opts).expect("fresh run");
    let (last, reference) = (
        jumped.cycles.last().expect("cycles").max_error_m,
        fresh.cycles.last().expect("cycles").max_error_m,
    );
    println!(
        "K_vA +15 % → −15 %: ρ̂ {learnt:?} → {tracked:?}; fastest step {fastest:e}/sample; \
         last-pass max error {:.3} mm, a controller adapting from the start {:.3} mm; per pass {:?}",
        last * 1e3,
        reference * 1e3,
        jumped
            .cycles
            .iter()
            .map(|m| (m.max_error_m * 1e4).round() / 10.0)
            .collect::<Vec<_>>()
    );
    assert!(
        (last / reference - 1.0).abs() < 0.1,
        "{last} vs {reference}"
    );
}
