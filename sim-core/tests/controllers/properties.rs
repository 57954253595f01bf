//! Closed-form properties of the controller family, each checked by
//! simulating the controller on an ideal integrating drive ẋ = g·x_v (+ F)
//! and measuring: M-P finite convergence time (7.9), twisting crossing ratio
//! (6.15), relay oscillation amplitude from a slew limit (4.29) and from an
//! input delay (4.30), the δ limits of M-TA/M-STA (7.25), (7.42), the (7.41)
//! criterion under the (7.45) rule, and the switching integrator window.

use super::support::{IdealIntegrator, neutral_drive, run_fixed_reference, run_with};
use sim_core::control::{
    Compensator, ControllerConfig, ReferenceSample, msta_converges, msta_crossing_ratio_bound,
    msta_gains,
};

const E_UNIT: f64 = 0.001;
const NONE: Compensator = Compensator::None;

fn at_rest() -> ReferenceSample {
    ReferenceSample::default()
}

fn relay(alpha: f64) -> ControllerConfig {
    ControllerConfig::Smc1E {
        alpha,
        reaching_gain: 0.0,
        reaching_exponent: 0.0,
        boundary_layer_m: 0.0,
        compensator: NONE,
    }
}

fn msta(gamma_bar: f64, delta: f64, window: f64) -> ControllerConfig {
    ControllerConfig::Msta {
        gamma_bar,
        delta,
        integral_window_m: window,
        error_unit_m: E_UNIT,
        compensator: NONE,
        adaptation: None,
    }
}

fn mta(alpha1: f64, alpha2: f64, delta: f64) -> ControllerConfig {
    ControllerConfig::Mta {
        alpha1,
        alpha2,
        delta,
        error_unit_m: E_UNIT,
        compensator: NONE,
    }
}

fn pi_agc(kp: f64, ki: f64, window: f64) -> ControllerConfig {
    ControllerConfig::PiAgc {
        kp,
        ki,
        integral_window_m: window,
        compensator: NONE,
        adaptation: None,
    }
}

/// Largest |e| over the last `tail` samples.
fn tail_max(e: &[f64], tail: usize) -> f64 {
    e[e.len() - tail..]
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()))
}

/// A smooth out-and-back reference (sine), analytic x, v, a.
fn sine_reference(t: f64) -> ReferenceSample {
    let w = 2.0 * std::f64::consts::PI * 0.5;
    ReferenceSample {
        x_m: 0.1 * (w * t).sin(),
        v_m_s: 0.1 * w * (w * t).cos(),
        a_m_s2: -0.1 * w * w * (w * t).sin(),
    }
}

fn traces_differ_by(a: &ControllerConfig, b: &ControllerConfig, gain: f64, dt: f64) -> (f64, f64) {
    let steps = (4.0 / dt) as usize;
    let run = |cfg: &ControllerConfig| {
        let mut plant = IdealIntegrator::new(0.002, gain, 0.0, f64::INFINITY, dt);
        let mut c = cfg.build(&neutral_drive()).unwrap();
        run_with(&mut *c, &mut plant, sine_reference, dt, steps)
    };
    let (ea, eb) = (run(a), run(b));
    let diff = ea
        .iter()
        .zip(&eb)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    let scale = eb.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    (diff, scale)
}

#[test]
fn mp_reaches_zero_at_the_finite_time_of_7_9() {
    // ė = −α·⟨e⟩^γ ⇒ t_s = |e0/e_unit|^(1−γ) / (α(1−γ)) (7.9, normalised).
    let (alpha, gamma, e0, dt) = (4.0, 0.5, 0.010, 1e-5);
    let cfg = ControllerConfig::Mp {
        alpha,
        gamma,
        error_unit_m: E_UNIT,
        compensator: NONE,
    };
    let mut plant = IdealIntegrator::new(e0, 1.0, 0.0, f64::INFINITY, dt);
    let e = run_fixed_reference(&cfg, &mut plant, at_rest(), dt, 250_000);
    let t_s = (e0 / E_UNIT).powf(1.0 - gamma) / (alpha * (1.0 - gamma));
    let threshold = 1e-4 * E_UNIT;
    let k = e
        .iter()
        .position(|v| v.abs() < threshold)
        .expect("converges");
    let measured = (k + 1) as f64 * dt;
    assert!(
        (measured - t_s).abs() < 0.01 * t_s,
        "t_s measured {measured}, (7.9) {t_s}"
    );
    // Stays there (precision of the discrete relay-like law near 0).
    assert!(tail_max(&e, 1000) < threshold);
    // A linear P of the same gain is still far from zero at t_s.
    let p_like = ControllerConfig::Mp {
        alpha,
        gamma: 1.0,
        error_unit_m: E_UNIT,
        compensator: NONE,
    };
    let mut plant = IdealIntegrator::new(e0, 1.0, 0.0, f64::INFINITY, dt);
    let e_p = run_fixed_reference(&p_like, &mut plant, at_rest(), dt, k + 1);
    assert!(e_p[k].abs() > 100.0 * threshold, "P at t_s: {}", e_p[k]);
}

#[test]
fn twisting_crossing_ratio_matches_6_15() {
    // TA without reaching law or boundary layer is (6.18): in the (∫e, e)
    // plane successive crossings of ∫e = 0 shrink by sqrt((α1−α2)/(α1+α2)).
    let (a1, a2, dt) = (0.6, 0.2, 1e-6);
    let cfg = ControllerConfig::Ta {
        alpha1: a1,
        alpha2: a2,
        reaching_gain: 0.0,
        reaching_exponent: 0.0,
        boundary_layer_m: 0.0,
        compensator: NONE,
    };
    let e0 = 0.01;
    let mut plant = IdealIntegrator::new(e0, 1.0, 0.0, f64::INFINITY, dt);
    let e = run_fixed_reference(&cfg, &mut plant, at_rest(), dt, 200_000);
    let mut integral = 0.0;
    let mut crossings = vec![e0];
    for w in e.windows(2) {
        let before = integral;
        integral += w[0] * dt;
        if before != 0.0 && before.signum() != integral.signum() {
            crossings.push(w[1]);
        }
    }
    let expected = ((a1 - a2) / (a1 + a2)).sqrt();
    assert!(crossings.len() >= 4, "crossings {crossings:?}");
    for pair in crossings.windows(2).take(3) {
        let ratio = (pair[1] / pair[0]).abs();
        assert!(
            (ratio - expected).abs() < 0.02 * expected,
            "ratio {ratio} vs {expected}"
        );
        assert!(
            pair[1].signum() != pair[0].signum(),
            "twists around the origin"
        );
    }
}

#[test]
fn relay_amplitude_under_slew_limit_matches_4_29() {
    // a_sr = ½·g·α²/|ẋ_v|max (4.29), g = 1 as in the seed's example.
    for (alpha, slew) in [(1.0, 100.0), (0.5, 100.0), (1.0, 400.0)] {
        let dt = 1e-6;
        let mut plant = IdealIntegrator::new(0.01, 1.0, 0.0, slew, dt);
        let e = run_fixed_reference(&relay(alpha), &mut plant, at_rest(), dt, 200_000);
        let a_sr = 0.5 * alpha * alpha / slew;
        let measured = tail_max(&e, 100_000);
        assert!(
            (measured - a_sr).abs() < 0.03 * a_sr,
            "α {alpha}, slew {slew}: {measured} vs (4.29) {a_sr}"
        );
    }
}

#[test]
fn relay_amplitude_under_input_delay_matches_4_30() {
    // a_ds = α·g·τ_d (4.30).
    for (alpha, delay) in [(1.0, 0.01), (0.5, 0.021)] {
        let dt = 1e-5;
        let mut plant = IdealIntegrator::new(0.1, 1.0, delay, f64::INFINITY, dt);
        let e = run_fixed_reference(&relay(alpha), &mut plant, at_rest(), dt, 100_000);
        let a_ds = alpha * delay;
        let measured = tail_max(&e, 30_000);
        assert!(
            (measured - a_ds).abs() < 0.02 * a_ds,
            "α {alpha}, τ_d {delay}: {measured} vs (4.30) {a_ds}"
        );
    }
}

#[test]
fn msta_with_large_delta_is_pi_with_feed_forward() {
    // (7.42) δ → ∞: λ·e + α·∫e, i.e. PI-AGC with K_p = λ, K_i = α.
    let gamma_bar = 4.0;
    let (lambda, alpha) = msta_gains(gamma_bar);
    let (diff, scale) = traces_differ_by(
        &msta(gamma_bar, 1e5, 1.0),
        &pi_agc(lambda, alpha, 1.0),
        0.8,
        1e-4,
    );
    assert!(
        scale > 1e-3,
        "the mismatched gain must produce an error ({scale})"
    );
    assert!(diff < 1e-3 * scale, "max |Δe| {diff} of {scale}");
}

#[test]
fn mta_with_large_delta_is_pi_with_feed_forward() {
    // (7.25) δ → ∞: α_1·∫e + α_2·e.
    let (diff, scale) = traces_differ_by(&mta(4.0, 6.0, 1e5), &pi_agc(6.0, 4.0, 10.0), 0.8, 1e-4);
    assert!(scale > 1e-3);
    assert!(diff < 1e-3 * scale, "max |Δe| {diff} of {scale}");
}

#[test]
fn mta_with_delta_near_one_is_the_twisting_controller() {
    // (7.25) δ → 1: α_1·sgn(∫e) + α_2·sgn(e) = TA (6.19) without reaching
    // law/boundary layer, with gains scaled by e_unit (SPEC §2).
    let (a1, a2) = (300.0, 100.0);
    let ta = ControllerConfig::Ta {
        alpha1: a1 * E_UNIT,
        alpha2: a2 * E_UNIT,
        reaching_gain: 0.0,
        reaching_exponent: 0.0,
        boundary_layer_m: 0.0,
        compensator: NONE,
    };
    let (diff, scale) = traces_differ_by(&mta(a1, a2, 1.0 + 1e-6), &ta, 0.8, 1e-5);
    assert!(scale > 1e-4);
    assert!(diff < 0.05 * scale, "max |Δe| {diff} of {scale}");
}

#[test]
fn msta_with_delta_near_one_is_the_super_twisting_algorithm() {
    // (7.42) δ → 1: λ·⟨e⟩^½ + α·∫⟨e⟩^0 = STA with λ' = λ·sqrt(e_unit),
    // α' = α·e_unit (SPEC §2 normalisation), written out here directly.
    let gamma_bar = 4.0;
    let (lambda, alpha) = msta_gains(gamma_bar);
    let dt = 1e-4;
    let steps = 40_000;
    let mut plant = IdealIntegrator::new(0.002, 0.8, 0.0, f64::INFINITY, dt);
    let mut c = msta(gamma_bar, 1.0 + 1e-6, 1.0)
        .build(&neutral_drive())
        .unwrap();
    let e_msta = run_with(&mut *c, &mut plant, sine_reference, dt, steps);
    let (l, a) = (lambda * E_UNIT.sqrt(), alpha * E_UNIT);
    let mut x = 0.002_f64;
    let mut integral = 0.0_f64;
    let mut max_diff = 0.0_f64;
    let mut scale = 0.0_f64;
    for (k, em) in e_msta.iter().enumerate() {
        let r = sine_reference(k as f64 * dt);
        let e = x - r.x_m;
        integral += e.signum() * dt;
        let u = (r.v_m_s - l * e.abs().sqrt() * e.signum() - a * integral).clamp(-1.0, 1.0);
        x += 0.8 * u * dt;
        let e_next = x - sine_reference((k + 1) as f64 * dt).x_m;
        max_diff = max_diff.max((e_next - em).abs());
        scale = scale.max(e_next.abs());
    }
    assert!(scale > 1e-4);
    assert!(max_diff < 0.05 * scale, "max |Δe| {max_diff} of {scale}");
}

/// Successive ė values at the crossings of e = 0 after the disturbance step,
/// and the final |e| relative to its peak.
fn crossing_slopes(cfg: &ControllerConfig, kick: f64) -> (Vec<f64>, f64) {
    let dt = 2e-5;
    let mut plant = IdealIntegrator::new(0.0, 1.0, 0.0, f64::INFINITY, dt);
    // A step of F gives the initial condition (e, ė) = (0, F) of (7.36).
    plant.disturbance = kick;
    let e = run_fixed_reference(cfg, &mut plant, at_rest(), dt, 400_000);
    // Transient crossings only: once |ė| at a crossing falls below 2 % of
    // the kick, what follows is the discrete-time chattering around e = 0.
    let mut slopes = vec![kick];
    for w in e.windows(2) {
        if w[0] != 0.0 && w[0].signum() != w[1].signum() {
            let slope = (w[1] - w[0]) / dt;
            if slope.abs() < 0.02 * kick {
                break;
            }
            slopes.push(slope);
        }
    }
    let peak = e.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    (slopes, tail_max(&e, 1000) / peak)
}

#[test]
fn the_7_45_rule_satisfies_7_41_and_the_crossing_bound_holds() {
    for gamma_bar in [0.5, 2.0, 4.0, 10.0] {
        let (lambda, alpha) = msta_gains(gamma_bar);
        for delta in [1.05, 1.5, 3.0, 8.0, 100.0] {
            assert!(
                msta_converges(lambda, alpha, delta),
                "γ̄ {gamma_bar}, δ {delta}"
            );
            let bound = msta_crossing_ratio_bound(lambda, alpha, delta);
            assert!(bound < 1.0);
            // F sized so the integral needs ≈ 0.5 s even near δ = 1.
            let kick = 0.5 * alpha * E_UNIT;
            let (slopes, residual) = crossing_slopes(&msta(gamma_bar, delta, 1.0), kick);
            // Measured: the (7.45) rule does not overshoot at all (ratio 0),
            // far inside the worst-case bound.
            assert_eq!(
                slopes.len(),
                1,
                "γ̄ {gamma_bar}, δ {delta}: crossings {slopes:?}"
            );
            // Converging, with a constant F rejected by the integral: after
            // 8 s the error is a small fraction of its peak (the slow linear
            // pole at small γ̄ and large δ is ≈ 0.23 1/s).
            assert!(
                residual < 0.2,
                "γ̄ {gamma_bar}, δ {delta}: residual/peak {residual}"
            );
        }
    }
}

#[test]
fn switching_integrator_acts_only_inside_its_window() {
    // Constant disturbance F: P alone leaves e_ss = F/K_p = 2 mm.
    let (kp, ki, f) = (5.0, 5.0, -0.01);
    let dt = 1e-3;
    // Start at the P equilibrium e = F/K_p so the narrow window is never entered.
    let run = |window: f64| {
        let mut plant = IdealIntegrator::new(f / kp, 1.0, 0.0, f64::INFINITY, dt);
        plant.disturbance = f;
        run_fixed_reference(&pi_agc(kp, ki, window), &mut plant, at_rest(), dt, 20_000)
    };
    let e_ss = (f / kp).abs();
    // Window 1 mm < 2 mm: the integrator never engages, the P error stays.
    let narrow = run(0.001);
    assert!(
        (narrow.last().unwrap().abs() - e_ss).abs() < 1e-9,
        "{:?}",
        narrow.last()
    );
    // Window 5 mm: engaged from the start, the error is removed.
    let wide = run(0.005);
    assert!(wide.last().unwrap().abs() < 1e-5 * e_ss);
}

/// The law (7.26), (7.29) written out with free λ, α (normalised by e_unit),
/// on ẋ = ū + F with F stepped at t = 0: ė at the transient crossings of e = 0.
fn homogeneous_sta_crossings(lambda: f64, alpha: f64, delta: f64, kick: f64) -> Vec<f64> {
    let (g1, g2) = (delta / (delta + 1.0), (delta - 1.0) / (delta + 1.0));
    let pw = |e: f64, g: f64| E_UNIT * (e.abs() / E_UNIT).powf(g) * e.signum();
    let dt = 1e-5;
    let (mut x, mut integral) = (0.0_f64, 0.0_f64);
    let mut slopes = vec![kick];
    for _ in 0..1_000_000 {
        integral += pw(x, g2) * dt;
        let x_next = x + (kick - lambda * pw(x, g1) - alpha * integral) * dt;
        if x != 0.0 && x.signum() != x_next.signum() {
            let slope = (x_next - x) / dt;
            if slope.abs() < 0.02 * kick {
                break;
            }
            slopes.push(slope);
        }
        x = x_next;
    }
    slopes
}

#[test]
fn crossing_ratio_stays_below_the_7_40_bound_where_crossings_occur() {
    // The (6.26)-type relation λ = 1.5·sqrt(γ̄), α = 1.1·γ̄ also satisfies
    // (7.41) but, unlike (7.45), overshoots — the seed's "prone to
    // oscillations" (7.6.3). Its measured crossing ratios obey (7.40).
    for delta in [1.5, 3.0, 8.0] {
        let (lambda, alpha) = (1.5 * 4.0_f64.sqrt(), 1.1 * 4.0);
        assert!(msta_converges(lambda, alpha, delta));
        let bound = msta_crossing_ratio_bound(lambda, alpha, delta);
        let slopes = homogeneous_sta_crossings(lambda, alpha, delta, 0.5 * alpha * E_UNIT);
        assert!(
            slopes.len() >= 2,
            "δ {delta}: expected overshoot, got {slopes:?}"
        );
        for pair in slopes.windows(2) {
            let ratio = (pair[1] / pair[0]).abs();
            assert!(
                ratio > 0.0 && ratio <= bound,
                "δ {delta}: ratio {ratio}, (7.40) {bound}"
            );
        }
    }
    // And a pair violating (7.41) (λ too small) gives ratios near or above 1.
    let (lambda, alpha, delta) = (0.5, 4.4, 3.0);
    assert!(!msta_converges(lambda, alpha, delta));
    let slopes = homogeneous_sta_crossings(lambda, alpha, delta, 0.5 * alpha * E_UNIT);
    let first = (slopes[1] / slopes[0]).abs();
    assert!(first > 0.5, "weakly damped: first ratio {first}");
}
