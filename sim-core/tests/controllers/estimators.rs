//! Estimators of SPEC §4.3 on synthetic drives with known gains: SG-RLS
//! tracks a gain step of a first-order drive; the three-parameter RLS (VFF
//! and CCT) recovers K_s of a second-order drive under rich excitation.

use sim_core::estimators::{Rls3, Rls3Config, SgRls, SgRlsConfig};

/// Smooth, persistently exciting spool motion.
fn spool(t: f64) -> f64 {
    0.3 * (2.0 * std::f64::consts::PI * 0.3 * t).sin()
        + 0.15 * (2.0 * std::f64::consts::PI * 1.7 * t).sin()
        + 0.05 * (2.0 * std::f64::consts::PI * 7.0 * t).sin()
}

#[test]
fn sg_rls_tracks_a_gain_step_of_a_first_order_drive() {
    let dt = 1e-3;
    let mut est = SgRls::new(SgRlsConfig::default(), dt).unwrap();
    let mut x = 0.3;
    let gain_at = |t: f64| if t < 20.0 { 0.45 } else { 0.29 };
    let mut at_19 = 0.0;
    let mut at_39 = 0.0;
    for k in 0..40_000 {
        let t = k as f64 * dt;
        let xv = spool(t);
        let g_hat = est.update(x, xv, dt);
        x += gain_at(t) * xv * dt;
        if k == 19_000 {
            at_19 = g_hat;
        }
        if k == 39_000 {
            at_39 = g_hat;
        }
        assert!(est.covariance() > 0.0 && est.covariance() <= SgRlsConfig::default().p_max);
    }
    assert!(
        (at_19 - 0.45).abs() < 0.03 * 0.45,
        "before the step: {at_19}"
    );
    assert!(
        (at_39 - 0.29).abs() < 0.03 * 0.29,
        "after the step: {at_39}"
    );
}

/// v'' + 2ζω v' + ω² v = K ω² x_v, x' = v (exact enough at 10 substeps).
fn second_order_drive(k_s: f64, omega: f64, zeta: f64, dt: f64, n: usize) -> Vec<(f64, f64)> {
    let (mut x, mut v, mut a) = (0.2_f64, 0.0_f64, 0.0_f64);
    let sub = 10;
    let h = dt / sub as f64;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let xv = spool(k as f64 * dt);
        out.push((x, xv));
        for _ in 0..sub {
            let jerk = omega * omega * (k_s * xv - v) - 2.0 * zeta * omega * a;
            a += jerk * h;
            v += a * h;
            x += v * h;
        }
    }
    out
}

#[test]
fn rls3_recovers_the_velocity_gain_under_rich_excitation() {
    let dt = 1e-3;
    let data = second_order_drive(0.45, 44.0, 0.3, dt, 30_000);
    for cfg in [Rls3Config::vff(), Rls3Config::cct()] {
        let mut est = Rls3::new(cfg, dt).unwrap();
        for &(x, xv) in &data {
            est.update(x, xv);
            assert!(est.covariance_trace() <= cfg.trace_max * (1.0 + 1e-9));
        }
        let e = est.estimate().expect("identifiable");
        assert!(
            (e.k_s - 0.45).abs() < 0.1 * 0.45,
            "{:?}: K_s {}",
            cfg.control,
            e.k_s
        );
    }
}

#[test]
fn gain_tracker_runs_alongside_a_simulation_of_tc1() {
    use sim_core::control::seed_tables::{TestCase, seed_scenario, seed_tunings};
    use sim_core::estimators::{GainTracker, true_gain};
    use sim_core::sim::Simulation;

    let pi = seed_tunings(TestCase::Tc1, 4.0).remove(0);
    let scenario = seed_scenario(TestCase::Tc1, &pi.config).unwrap();
    let mut sim = Simulation::new(&scenario).unwrap();
    let mut tracker = GainTracker::new(sim.control_period_s()).unwrap();
    let steps = scenario.sim.steps();
    let mut rows = Vec::with_capacity(steps);
    let mut max_mismatch = 0.0_f64;
    for _ in 0..steps {
        let s = sim.step().unwrap();
        // Independent evaluation of (3.29) from the sample agrees with the plant's.
        let g = true_gain(&scenario.plant, &s);
        max_mismatch = max_mismatch.max((g - s.gain_true_m_s).abs() / s.gain_true_m_s.max(1e-3));
        rows.push((tracker.observe(&s), s.x_v));
    }
    assert!(max_mismatch < 1e-9, "true gain mismatch {max_mismatch}");
    // SG-RLS during the moves (|x_v| > 0.1, after the 1 Hz filters settle).
    let moving: Vec<_> = rows
        .iter()
        .filter(|(r, xv)| xv.abs() > 0.1 && r.t_s > 2.0)
        .collect();
    assert!(moving.len() > 1000);
    let rel: Vec<f64> = moving
        .iter()
        .map(|(r, _)| ((r.sg_rls - r.true_gain) / r.true_gain).abs())
        .collect();
    let mean = rel.iter().sum::<f64>() / rel.len() as f64;
    eprintln!("SG-RLS mean relative error while moving: {mean:.3}");
    assert!(mean < 0.25, "SG-RLS mean relative error {mean}");
    assert!(rows.iter().all(|(r, _)| r.sg_rls.is_finite()));
}
