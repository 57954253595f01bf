//! Tuning assist (issue #7) on constructed cases with known answers: the
//! sweeps find the known optimum, recommendations are reproducible
//! (seeded, independent of thread count), cancel works, progress reaches
//! 100 %, and the robustness check perturbs the true plant.

use std::convert::Infallible;
use std::sync::atomic::{AtomicUsize, Ordering};

use sim_core::control::{Compensator, ControllerConfig, DriveModel};
use sim_core::params::*;
use sim_core::tuning::*;

fn msta(c: &ControllerConfig) -> MstaParams {
    MstaParams::from_config(c).expect("sweeps only run M-STA")
}

fn pm(rms: f64, max: f64, ss: f64, chatter: f64, lc: bool) -> PointMetrics {
    PointMetrics {
        rms_error_m: rms,
        max_error_m: max,
        steady_state_error_m: ss,
        chattering_index_per_s: chatter,
        limit_cycle_detected: lc,
        saturation_share: 0.0,
    }
}

/// A constructed axis: error falls like 1/γ̄, the valve command chatters
/// above γ̄ = 8; integral windows from the steady-state band (40 µm) on
/// remove the steady-state error, windows ≥ 0.3 mm limit-cycle; the best δ
/// is 8 (errors grow with |ln δ − ln 8|), δ < 3 limit-cycles.
fn constructed(c: &ControllerConfig) -> Result<PointMetrics, Infallible> {
    let p = msta(c);
    let g = p.gamma_bar;
    let chatter = if g > 8.0 + 1e-9 { 20.0 } else { 1.0 + 0.01 * g };
    let base = 1e-3 / g;
    let ss = if p.integral_window_m >= 40e-6 {
        4e-6
    } else {
        40e-6
    };
    let lc = p.integral_window_m >= 0.3e-3 || p.delta < 3.0;
    let shape = 1.0 + 0.1 * (p.delta.ln() - 8f64.ln()).abs();
    Ok(pm(base * shape, 4.0 * base * shape, ss, chatter, lc))
}

fn sweep_of(step: Step, base: MstaParams, values: &[f64]) -> SweepResult {
    sweep(step, &base, values, &constructed, &Progress::new()).unwrap()
}

fn start() -> MstaParams {
    MstaParams::step2_start(1.0, 1e-3, Compensator::Agc)
}

#[test]
fn step2_backs_off_from_the_known_chatter_onset() {
    let grid = gamma_bar_grid(&GridSpec::GAMMA_BAR).unwrap();
    let s = sweep_of(Step::GammaBar, start(), &grid);
    let r = recommend(&s, &Targets::default(), &Criteria::default());
    assert!(r.usable);
    assert!((r.stability_limit.unwrap() - 8.0).abs() < 1e-9, "{r:?}");
    assert!(
        (r.value - 4.0).abs() < 1e-9,
        "8 × safety 0.5 = 4, got {}",
        r.value
    );
    assert!(r.reason.contains("chatter"), "{}", r.reason);
    let first_bad = grid.iter().position(|g| *g > 8.0 + 1e-9).unwrap();
    assert!(!r.verdicts[first_bad].acceptable);
    assert!(r.verdicts[..first_bad].iter().all(|v| v.acceptable));
}

#[test]
fn step2_with_a_target_takes_the_smallest_sufficient_gamma() {
    let grid = gamma_bar_grid(&GridSpec::GAMMA_BAR).unwrap();
    let s = sweep_of(Step::GammaBar, start(), &grid);
    // max error = 4 mm / γ̄ · shape(δ=100) → ≤ 2.5 mm first at γ̄ ≥ 1.6·shape.
    let t = Targets {
        max_error_m: Some(2.5e-3),
        ..Targets::default()
    };
    let r = recommend(&s, &t, &Criteria::default());
    let shape = 1.0 + 0.1 * (100f64.ln() - 8f64.ln());
    let expect = grid
        .iter()
        .copied()
        .find(|g| 4e-3 * shape / g <= 2.5e-3)
        .unwrap();
    assert_eq!(r.value, expect);
    assert_eq!(r.meets_targets, Some(true));
    // An unreachable target inside the safe range falls back to the backed-off γ̄.
    let t = Targets {
        max_error_m: Some(1e-9),
        ..Targets::default()
    };
    let r = recommend(&s, &t, &Criteria::default());
    assert!((r.value - 4.0).abs() < 1e-9);
    assert_eq!(r.meets_targets, Some(false));
}

#[test]
fn step3_picks_the_smallest_window_that_removes_the_steady_state_error() {
    let band = 40e-6;
    let windows = window_grid(band, 1e-6);
    let s = sweep_of(
        Step::IntegralWindow,
        start().with(Step::GammaBar, 4.0),
        &windows,
    );
    let r = recommend(&s, &Targets::default(), &Criteria::default());
    assert!((r.value - band).abs() < 1e-12, "{r:?}");
    let big = windows.iter().position(|w| *w >= 0.3e-3).unwrap();
    assert!(!r.verdicts[big].acceptable);
    assert!(
        r.verdicts[big]
            .rejected_because
            .as_ref()
            .unwrap()
            .contains("limit cycle")
    );
}

#[test]
fn step3_leaves_the_integral_off_when_every_window_limit_cycles() {
    let eval = |c: &ControllerConfig| -> Result<PointMetrics, Infallible> {
        let p = msta(c);
        Ok(pm(1e-4, 1e-3, 30e-6, 1.0, p.integral_window_m > 0.0))
    };
    let s = sweep(
        Step::IntegralWindow,
        &start(),
        &window_grid(30e-6, 1e-6),
        &eval,
        &Progress::new(),
    )
    .unwrap();
    let r = recommend(&s, &Targets::default(), &Criteria::default());
    assert_eq!(r.value, 0.0);
    assert!(r.reason.contains("leave the integral off"), "{}", r.reason);
}

#[test]
fn step4_finds_the_known_optimum_delta() {
    let grid = delta_grid(&GridSpec::DELTA).unwrap();
    let s = sweep_of(Step::Delta, start().with(Step::GammaBar, 4.0), &grid);
    let r = recommend(&s, &Targets::default(), &Criteria::default());
    let nearest = grid
        .iter()
        .copied()
        .min_by(|a, b| {
            (a.ln() - 8f64.ln())
                .abs()
                .total_cmp(&(b.ln() - 8f64.ln()).abs())
        })
        .unwrap();
    assert_eq!(r.value, nearest, "{}", r.reason);
    assert!(r.stability_limit.unwrap() >= 3.0);
}

#[test]
fn step4_backs_off_when_the_optimum_sits_at_the_limit_cycle_edge() {
    // Optimum at δ = 2, but δ < 3 limit-cycles: the best acceptable δ is
    // the last one before the edge, so the rule steps back one grid point.
    let eval = |c: &ControllerConfig| -> Result<PointMetrics, Infallible> {
        let p = msta(c);
        let shape = 1.0 + 0.1 * (p.delta.ln() - 2f64.ln()).abs();
        Ok(pm(1e-4 * shape, 1e-3 * shape, 1e-6, 1.0, p.delta < 3.0))
    };
    let grid = [100.0, 50.0, 20.0, 10.0, 5.0, 3.0, 2.0];
    let s = sweep(Step::Delta, &start(), &grid, &eval, &Progress::new()).unwrap();
    let r = recommend(&s, &Targets::default(), &Criteria::default());
    assert_eq!(r.stability_limit, Some(3.0));
    assert_eq!(r.value, 5.0, "{}", r.reason);
}

#[test]
fn failed_runs_are_rejected_not_recommended() {
    let eval = |c: &ControllerConfig| -> Result<PointMetrics, String> {
        let p = msta(c);
        if p.gamma_bar > 2.0 {
            Err("diverged".into())
        } else {
            Ok(pm(1e-3 / p.gamma_bar, 4e-3, 0.0, 1.0, false))
        }
    };
    let grid = gamma_bar_grid(&GridSpec::GAMMA_BAR).unwrap();
    let s = sweep(Step::GammaBar, &start(), &grid, &eval, &Progress::new()).unwrap();
    let r = recommend(&s, &Targets::default(), &Criteria::default());
    assert!((r.stability_limit.unwrap() - 2.0).abs() < 1e-9);
    assert!((r.value - 1.0).abs() < 1e-9);
    assert!(matches!(
        s.points.last().unwrap().outcome,
        Outcome::Failed { .. }
    ));
    // All runs failing gives an unusable recommendation, not a panic.
    let bad = |_: &ControllerConfig| -> Result<PointMetrics, String> { Err("no".into()) };
    let s = sweep(Step::GammaBar, &start(), &grid, &bad, &Progress::new()).unwrap();
    assert!(!recommend(&s, &Targets::default(), &Criteria::default()).usable);
}

#[test]
fn invalid_sweep_values_name_the_value() {
    let e = sweep(
        Step::Delta,
        &start(),
        &[10.0, 0.5],
        &constructed,
        &Progress::new(),
    )
    .unwrap_err();
    match e {
        SweepError::Invalid(e) => assert_eq!(e.field, "values[1]"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn cancel_stops_a_sweep_and_no_new_runs_start() {
    let progress = Progress::new();
    let runs = AtomicUsize::new(0);
    let eval = |c: &ControllerConfig| -> Result<PointMetrics, Infallible> {
        if runs.fetch_add(1, Ordering::SeqCst) == 2 {
            progress.cancel();
        }
        constructed(c)
    };
    let grid: Vec<f64> = (1..=100).map(f64::from).collect();
    let r = sweep(Step::GammaBar, &start(), &grid, &eval, &progress);
    assert_eq!(r.unwrap_err(), SweepError::Cancelled(Cancelled));
    let n = runs.load(Ordering::SeqCst);
    // At most one run per worker thread can be in flight after the cancel.
    assert!(
        n < 3 + rayon::current_num_threads() + 1,
        "{n} runs after cancel"
    );
    assert!(progress.snapshot().cancelled);
    assert!(progress.snapshot().fraction < 1.0);
}

/// A hand-built axis-like plant (numbers only need to be valid here).
/// The constructed evaluations below need only a plausible plant: the
/// shared axis-2-like mass load of 1 t (so the mass scaling is 1).
fn plant() -> PlantParams {
    crate::support::axis2_like(1000.0, 5000.0)
}

/// A plant-aware constructed evaluation: the "true" loop gain is
/// K_vA/K̂_vA; γ̄·gain above 8 chatters, and sensor noise adds a seeded
/// pseudo-random error so reproducibility is actually tested.
fn plant_eval(
    nominal_k_va: f64,
) -> impl Fn(&PlantParams, &ControllerConfig) -> Result<PointMetrics, Infallible> + Sync {
    move |p: &PlantParams, c: &ControllerConfig| {
        let gain = p.valve.k_va / nominal_k_va;
        let mut m = match c {
            ControllerConfig::Msta { .. } => {
                let mut q = msta(c);
                q.gamma_bar *= gain;
                constructed(&q.to_config()).unwrap()
            }
            _ => pm(2e-3 / gain, 8e-3 / gain, 5e-5, 0.5, false),
        };
        let mass = match p.load {
            LoadParams::Mass { mass_kg, .. } => mass_kg / 1000.0,
            LoadParams::Boom(b) => b.mass_kg,
        };
        m.max_error_m *= mass.sqrt();
        if p.sensors.position_noise_m > 0.0 {
            let h = (p.sensors.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64
                / (1u64 << 53) as f64;
            m.rms_error_m *= 1.0 + 0.1 * h;
        }
        Ok(m)
    }
}

fn pi() -> ControllerConfig {
    ControllerConfig::Pi {
        kp: 4.0,
        ki: 4.0,
        kf_pos: 0.45,
        kf_neg: 0.29,
        integral_window_m: 1e-3,
    }
}

fn run_commission(opts: &CommissionOptions, progress: &Progress) -> CommissioningReport {
    let p = plant();
    let drive = DriveModel::from_plant(&p);
    let eval = plant_eval(p.valve.k_va);
    commission(&p, &drive, Some(&pi()), opts, &eval, progress).unwrap()
}

#[test]
fn commissioning_runs_the_four_steps_and_reaches_100_percent() {
    let progress = Progress::new();
    let r = run_commission(&CommissionOptions::default(), &progress);
    let snap = progress.snapshot();
    assert_eq!(snap.done, snap.total, "{snap:?}");
    assert_eq!(snap.fraction, 1.0);
    assert_eq!(
        r.steps.iter().map(|s| s.number).collect::<Vec<_>>(),
        vec![2, 3, 4]
    );
    assert!((r.final_params.gamma_bar - 4.0).abs() < 1e-9);
    // Step 3's grid is scaled from the step-2 steady-state error (40 µm).
    assert!((r.final_params.integral_window_m - 40e-6).abs() < 1e-12);
    assert!(r.final_params.delta > 5.0 && r.final_params.delta < 12.0);
    assert!(r.msta.outcome.is_stable());
    let rob = r.robustness.as_ref().unwrap();
    assert_eq!(rob.controllers.len(), 2);
    // γ̄ = 4 with a +15 % true valve gain stays below the chatter onset (8).
    assert!(
        rob.controllers[0].unstable_cases.is_empty(),
        "{:?}",
        rob.controllers[0].unstable_cases
    );
    let mc = rob.controllers[0].rms_error_m.unwrap();
    assert_eq!(mc.count, RobustnessOptions::default().samples);
    assert!(mc.p50 <= mc.p90 && mc.p90 <= mc.max);
    let worst = rob.controllers[0].worst_max_error.as_ref().unwrap();
    assert!(
        worst.case.contains("mass")
            || worst.case.contains("combined")
            || worst.case.starts_with("monte"),
        "{worst:?}"
    );
}

#[test]
fn commissioning_is_reproducible_and_independent_of_thread_count() {
    let opts = CommissionOptions::default();
    let a = run_commission(&opts, &Progress::new());
    let b = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run_commission(&opts, &Progress::new()));
    let ja = serde_json::to_string(&a).unwrap();
    assert_eq!(ja, serde_json::to_string(&b).unwrap());
    let mut other = opts;
    other.robustness = Some(RobustnessOptions {
        seed: 99,
        ..RobustnessOptions::default()
    });
    let c = run_commission(&other, &Progress::new());
    assert_ne!(
        ja,
        serde_json::to_string(&c).unwrap(),
        "the seed must matter"
    );
}

#[test]
fn overrides_are_carried_forward_and_the_evidence_kept() {
    let mut opts = CommissionOptions::default();
    opts.overrides.gamma_bar = Some(2.0);
    opts.robustness = None;
    let r = run_commission(&opts, &Progress::new());
    assert!(r.steps[0].overridden);
    assert!((r.steps[0].recommendation.value - 4.0).abs() < 1e-9);
    assert_eq!(r.final_params.gamma_bar, 2.0);
    assert_eq!(r.steps[1].sweep.base.gamma_bar, 2.0);
    assert!(r.robustness.is_none());
}

#[test]
fn robustness_flags_the_case_that_pushes_the_gain_over_the_edge() {
    let p = plant();
    let eval = plant_eval(p.valve.k_va);
    // γ̄ = 7.5: a true valve gain +15 % (7.5·1.15 > 8) must chatter.
    let mut c = start().with(Step::GammaBar, 7.5);
    c.delta = 8.0;
    let list = vec![
        ("msta".to_string(), c.to_config()),
        ("pi".to_string(), pi()),
    ];
    let opts = RobustnessOptions::default();
    let progress = Progress::new();
    let r = robustness_check(&p, &list, &opts, &eval, &progress).unwrap();
    assert_eq!(progress.snapshot().fraction, 1.0);
    let m = &r.controllers[0];
    let hi = m
        .corners
        .iter()
        .find(|c| c.case.name.contains("valve gain") && c.case.valve_gain > 1.0)
        .unwrap();
    let ok = |o: &Outcome| o.metrics().unwrap().chattering_index_per_s < 5.0;
    assert!(!ok(&hi.outcome));
    let nominal = &m.corners[0];
    assert_eq!(nominal.case.name, "nominal");
    assert!(ok(&nominal.outcome));
    assert_eq!(r.controllers[1].label, "pi");
}

#[test]
fn perturbations_change_the_true_plant_only_as_asked() {
    let p = plant();
    let r = PerturbationRanges::default();
    let cases = corner_cases(&r, 7);
    assert_eq!(
        cases[0].apply(&p, &r),
        p,
        "the nominal case is the plant itself"
    );
    let hi_gain = cases
        .iter()
        .find(|c| c.valve_gain > 1.0 && c.mass == 1.0)
        .unwrap();
    let q = hi_gain.apply(&p, &r);
    assert!((q.valve.k_va / p.valve.k_va - 1.15).abs() < 1e-12);
    assert_eq!(q.cylinder, p.cylinder);
    // The data sheet (what the compensator uses) is built from the nominal plant.
    assert_eq!(DriveModel::from_plant(&p).k_va_hat, p.valve.k_va);
    let mc: Vec<_> = (0..50).map(|i| monte_carlo_case(&r, 3, i)).collect();
    assert_eq!(
        mc,
        (0..50)
            .map(|i| monte_carlo_case(&r, 3, i))
            .collect::<Vec<_>>()
    );
    for c in &mc {
        assert!((c.mass - 1.0).abs() <= r.mass + 1e-12);
        assert!(
            c.air_fraction >= 1.0 / r.air_factor - 1e-12 && c.air_fraction <= r.air_factor + 1e-12
        );
        assert!(c.noise_seed.is_some());
    }
    assert_ne!(mc[0], mc[1]);
    let noisy = mc[0].apply(&p, &r);
    assert_eq!(noisy.sensors.position_noise_m, r.position_noise_m);
}

#[test]
fn options_are_validated_with_the_field_path() {
    let mut o = CommissionOptions::default();
    o.criteria.safety_factor = 2.0;
    assert_eq!(o.validate().unwrap_err().field, "criteria.safety_factor");
    let mut o = CommissionOptions::default();
    o.targets.max_error_m = Some(-1.0);
    assert_eq!(o.validate().unwrap_err().field, "targets.max_error_m");
    let mut o = CommissionOptions::default();
    o.overrides.delta = Some(0.5);
    assert_eq!(o.validate().unwrap_err().field, "overrides.delta");
    let o = CommissionOptions {
        robustness: Some(RobustnessOptions {
            samples: 1_000_000,
            ..Default::default()
        }),
        ..Default::default()
    };
    assert_eq!(o.validate().unwrap_err().field, "robustness.samples");
    let o = CommissionOptions {
        robustness: Some(RobustnessOptions {
            learning_passes: 6,
            ..Default::default()
        }),
        ..Default::default()
    };
    assert_eq!(
        o.validate().unwrap_err().field,
        "robustness.learning_passes"
    );
}

#[test]
fn distribution_percentiles_are_nearest_rank() {
    let d = Distribution::of(&[5.0, 1.0, 4.0, 2.0, 3.0, 6.0, 7.0, 8.0, 9.0, 10.0]).unwrap();
    assert_eq!((d.p50, d.p90, d.max, d.count), (5.0, 9.0, 10.0, 10));
    assert!((d.mean - 5.5).abs() < 1e-12);
    assert!(Distribution::of(&[]).is_none());
}

#[test]
fn step2_rejects_gains_where_the_error_grows_again() {
    // Max error falls until γ̄ = 4, then grows (a poorly damped loop) with
    // no chatter: the limit is the last γ̄ within 1.2 × the best max error.
    let eval = |c: &ControllerConfig| -> Result<PointMetrics, Infallible> {
        let g = msta(c).gamma_bar;
        let max = 1e-3 * (g.ln() - 4f64.ln()).abs().exp();
        Ok(pm(max / 4.0, max, 0.0, 1.0, false))
    };
    let grid = [1.0, 2.0, 4.0, 4.5, 8.0, 16.0];
    let s = sweep(Step::GammaBar, &start(), &grid, &eval, &Progress::new()).unwrap();
    let r = recommend(&s, &Targets::default(), &Criteria::default());
    assert_eq!(r.stability_limit, Some(4.5), "{:?}", r.verdicts);
    assert!(
        r.verdicts[4]
            .rejected_because
            .as_ref()
            .unwrap()
            .contains("grows again")
    );
    assert_eq!(r.value, 2.0);
}

#[test]
fn worst_of_takes_every_figures_worst_run() {
    let a = pm(1e-3, 2e-3, 1e-5, 0.5, false);
    let b = pm(2e-3, 1e-3, 3e-5, 0.2, true);
    let w = PointMetrics::worst_of(&[a, b]).unwrap();
    assert_eq!(w, pm(2e-3, 2e-3, 3e-5, 0.5, true));
    assert_eq!(PointMetrics::worst_of(&[a]), Some(a));
    assert_eq!(PointMetrics::worst_of(&[]), None);
}

#[test]
fn corner_sweeps_back_off_from_the_corner_that_chatters_first() {
    // The constructed loop chatters above γ̄·K_vA/K̂_vA = 8; the "fast and
    // soft" corner has K_vA +15 %, so judged on the corners the limit must
    // fall below 8/1.15 and every point can only look worse than nominal.
    let nominal_opts = CommissionOptions {
        robustness: None,
        ..CommissionOptions::default()
    };
    let corner_opts = CommissionOptions {
        sweep_plants: SweepPlants::Corners,
        ..nominal_opts
    };
    let nominal = run_commission(&nominal_opts, &Progress::new());
    let corners = run_commission(&corner_opts, &Progress::new());
    let limit = |r: &CommissioningReport| r.steps[0].recommendation.stability_limit.unwrap();
    assert!(
        limit(&nominal) > 8.0 / 1.15,
        "nominal limit {}",
        limit(&nominal)
    );
    assert!(
        limit(&corners) < 8.0 / 1.15,
        "corner limit {}",
        limit(&corners)
    );
    assert!(corners.steps[0].chosen < nominal.steps[0].chosen);
    for (c, n) in corners.steps[0]
        .sweep
        .points
        .iter()
        .zip(&nominal.steps[0].sweep.points)
    {
        let (cm, nm) = (c.outcome.metrics().unwrap(), n.outcome.metrics().unwrap());
        assert!(
            cm.max_error_m >= nm.max_error_m
                && cm.chattering_index_per_s >= nm.chattering_index_per_s
        );
    }
}

#[test]
fn corner_plants_are_the_nominal_and_the_two_combined_corners() {
    let p = plant();
    assert_eq!(SweepPlants::Nominal.plants(&p), vec![p.clone()]);
    let v = SweepPlants::Corners.plants(&p);
    assert_eq!(v.len(), 3);
    assert_eq!(v[0], p);
    let r = PerturbationRanges::default();
    let gain = |q: &PlantParams| q.valve.k_va / p.valve.k_va;
    assert!(
        (gain(&v[1]) - (1.0 + r.valve_gain)).abs() < 1e-12,
        "fast and soft"
    );
    assert!(
        (gain(&v[2]) - (1.0 - r.valve_gain)).abs() < 1e-12,
        "slow and stiff"
    );
}

/// Issue #11: with an undersized valve the γ̄ assist recommended a point at
/// 36 % saturation as acceptable; a saturated recommendation is now marked
/// unusable and says the valve or the program must change.
#[test]
fn a_saturated_program_gets_no_usable_recommendation() {
    let saturated = |c: &ControllerConfig| -> Result<PointMetrics, Infallible> {
        let mut m = constructed(c)?;
        m.saturation_share = 0.36;
        Ok(m)
    };
    let grid = gamma_bar_grid(&GridSpec::GAMMA_BAR).unwrap();
    let s = sweep(
        Step::GammaBar,
        &start(),
        &grid,
        &saturated,
        &Progress::new(),
    )
    .unwrap();
    let r = recommend(&s, &Targets::default(), &Criteria::default());
    assert!(!r.usable, "{r:?}");
    assert!(
        r.reason.contains("36 %") && r.reason.contains("bigger valve or a slower program"),
        "{}",
        r.reason
    );
}

/// A plant-aware evaluation whose heavy plants (mass above +20 %) chatter
/// and lose the error from γ̄·K_vA/K̂_vA = 3 on, while the nominal plant
/// holds to 8 as in [`plant_eval`]: the nominal pick γ̄ = 4 is fine on the
/// nominal twin but 30× worse on the "fast and soft" corner.
fn soft_corner_eval(
    nominal_k_va: f64,
) -> impl Fn(&PlantParams, &ControllerConfig) -> Result<PointMetrics, Infallible> + Sync {
    let inner = plant_eval(nominal_k_va);
    move |p: &PlantParams, c: &ControllerConfig| {
        let mut m = inner(p, c)?;
        let heavy = matches!(p.load, LoadParams::Mass { mass_kg, .. } if mass_kg > 1200.0);
        if let (true, ControllerConfig::Msta { gamma_bar, .. }) = (heavy, c)
            && gamma_bar * p.valve.k_va / nominal_k_va > 3.0
        {
            m.max_error_m *= 30.0;
            m.chattering_index_per_s = 20.0;
        }
        Ok(m)
    }
}

/// Issue #15: by default a step whose nominal pick degrades more than the
/// stated 5× on a corner plant is judged on the corner plants, and the
/// reason says so; a pick that holds up keeps the nominal judgement.
#[test]
fn the_default_judges_on_the_corners_when_the_nominal_pick_degrades() {
    let p = plant();
    let drive = DriveModel::from_plant(&p);
    let eval = soft_corner_eval(p.valve.k_va);
    let opts = CommissionOptions {
        robustness: None,
        ..CommissionOptions::default()
    };
    let progress = Progress::new();
    let r = commission(&p, &drive, None, &opts, &eval, &progress).unwrap();
    let s2 = &r.steps[0];
    // γ̄ = 4 would be the nominal pick; on the soft corner only γ̄·1.15 ≤ 3.
    assert!(
        s2.chosen * 1.15 <= 3.0 && s2.chosen > 1.0,
        "γ̄ {}",
        s2.chosen
    );
    let reason = &s2.recommendation.reason;
    assert!(reason.contains("judged on the corner plants"), "{reason}");
    assert!(reason.contains("more than the stated 5.0×"), "{reason}");
    assert!(reason.contains("combined: fast and soft"), "{reason}");
    assert_eq!(s2.judged_on, SweepPlants::Corners);
    let check = s2.corner_check.as_ref().expect("the pick was checked");
    assert!(check.switched && (check.nominal_pick - 4.0).abs() < 1e-9);
    assert!(check.degradation.unwrap() > 20.0, "{check:?}");
    let nominal = s2.nominal_pass.as_ref().expect("nominal evidence kept");
    assert!((nominal.recommendation.value - 4.0).abs() < 1e-9);
    let snap = progress.snapshot();
    assert_eq!(snap.done, snap.total, "{snap:?}");
    // Steps 3 and 4 at the lower γ̄ hold up on the corners: nominal judgement.
    for st in &r.steps[1..] {
        assert_eq!(st.judged_on, SweepPlants::Nominal, "step {}", st.number);
        let c = st.corner_check.as_ref().unwrap();
        assert!(!c.switched && c.degradation.unwrap() <= 5.0, "{c:?}");
        assert!(
            st.recommendation
                .reason
                .contains("checked on the corner plants"),
            "{}",
            st.recommendation.reason
        );
    }
    // Nominal-only sweeps keep the nominal pick and check nothing.
    let nominal_only = CommissionOptions {
        sweep_plants: SweepPlants::Nominal,
        ..opts
    };
    let n = commission(&p, &drive, None, &nominal_only, &eval, &Progress::new()).unwrap();
    assert!((n.steps[0].chosen - 4.0).abs() < 1e-9);
    assert!(n.steps.iter().all(|s| s.corner_check.is_none()));
    // A stricter stated factor is a criterion like any other.
    let bad = CommissionOptions {
        criteria: Criteria {
            corner_degradation_factor: 0.5,
            ..Criteria::default()
        },
        ..opts
    };
    let e = bad.validate().unwrap_err();
    assert!(e.to_string().contains("criteria.corner_degradation_factor"));
}
