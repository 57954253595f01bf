//! The seed's findings (SPEC §9, figure 9.1, chapters 3–7) as integration
//! tests on the TC1–TC3 presets with the seed's parameters
//! (control::seed_tables). Where the twin disagrees with the seed the test
//! asserts what the twin shows and docs/figure-9-1.md explains why.

use sim_core::control::ControllerConfig;
use sim_core::control::seed_tables::{SeedTuning, TestCase, evaluate, seed_tunings};
use sim_core::metrics::Metrics;

/// Settling band for "converges faster after moves", m.
const BAND_M: f64 = 2.0e-4;

fn tuning(tc: TestCase, label: &str) -> SeedTuning {
    // M-P α: the PI-AGC's K_p on axis 2 (see figure_9_1), 16.48 on axis 3.
    let alpha = match tc {
        TestCase::Tc3 => 16.48,
        _ => 4.0,
    };
    seed_tunings(tc, alpha)
        .into_iter()
        .find(|t| t.label == label)
        .unwrap_or_else(|| panic!("no tuning {label}"))
}

fn metrics(tc: TestCase, label: &str) -> Metrics {
    let t = tuning(tc, label);
    let m = evaluate(tc, &t.config, BAND_M).expect("preset runs");
    eprintln!(
        "{} {label}: rms {:.4} mm, max {:.4} mm, settle {:?} s, LC {} ({:.3} mm)",
        tc.name(),
        m.rms_error_m * 1e3,
        m.max_error_m * 1e3,
        m.max_settling_time_s,
        m.limit_cycle_detected,
        m.limit_cycle_p2p_m * 1e3
    );
    m
}

/// Mean settling time over the moves (a move that never settles counts as
/// the whole following dwell).
fn mean_settling(m: &Metrics) -> f64 {
    let times: Vec<f64> = m
        .moves
        .iter()
        .map(|mv| mv.settling_time_s.unwrap_or(1.0))
        .collect();
    times.iter().sum::<f64>() / times.len() as f64
}

#[test]
fn agc_improves_the_benchmark_pi_markedly_on_tc3() {
    let mut gains = Vec::new();
    for tc in TestCase::ALL {
        let pi = metrics(tc, "PI (benchmark)");
        let agc = metrics(tc, "PI-AGC");
        assert!(agc.rms_error_m < pi.rms_error_m, "{}: RMS", tc.name());
        assert!(agc.max_error_m < pi.max_error_m, "{}: max", tc.name());
        gains.push(pi.rms_error_m / agc.rms_error_m);
    }
    // "markedly on TC3": the largest RMS improvement of the three.
    assert!(
        gains[2] > gains[0] && gains[2] > gains[1],
        "RMS ratios {gains:?}"
    );
}

/// The seed: M-STA/M-TA give clearly smaller maximum errors than PI-AGC on
/// TC1/TC2. The twin: clearly on TC1; on TC2, starting at rest at the (2.72)
/// operating point (SPEC §7), the maxima are equal within 5 % and only the
/// RMS error is smaller (docs/figure-9-1.md: the earlier TC2 margin came
/// from the start transient of the old P_B = P_S/2 default).
#[test]
fn msta_has_clearly_smaller_max_error_than_pi_agc_on_tc1_and_equal_on_tc2() {
    let pi_agc = metrics(TestCase::Tc1, "PI-AGC");
    for label in ["M-STA", "M-TA"] {
        let m = metrics(TestCase::Tc1, label);
        let ratio = m.max_error_m / pi_agc.max_error_m;
        assert!(ratio < 0.9, "tc1 {label}: max error ratio {ratio:.3}");
    }
    let pi_agc = metrics(TestCase::Tc2, "PI-AGC");
    for label in ["M-STA", "M-TA"] {
        let m = metrics(TestCase::Tc2, label);
        let ratio = m.max_error_m / pi_agc.max_error_m;
        assert!(
            (0.95..1.05).contains(&ratio),
            "tc2 {label}: max error ratio {ratio:.3}"
        );
        assert!(
            m.rms_error_m < pi_agc.rms_error_m,
            "tc2 {label}: RMS {} vs {}",
            m.rms_error_m,
            pi_agc.rms_error_m
        );
    }
}

#[test]
fn msta_converges_faster_after_moves_than_pi_agc_on_tc1_tc2() {
    for tc in [TestCase::Tc1, TestCase::Tc2] {
        let pi_agc = mean_settling(&metrics(tc, "PI-AGC"));
        let msta = mean_settling(&metrics(tc, "M-STA"));
        eprintln!(
            "{}: mean settling to {BAND_M} m: PI-AGC {pi_agc:.3} s, M-STA {msta:.3} s",
            tc.name()
        );
        assert!(
            msta < pi_agc,
            "{}: M-STA {msta:.3} s vs PI-AGC {pi_agc:.3} s",
            tc.name()
        );
    }
}

#[test]
fn sta_limit_cycles_and_the_boundary_layer_removes_it_on_axis_2() {
    for tc in [TestCase::Tc1, TestCase::Tc2] {
        let sta = metrics(tc, "STA");
        let sta_b = metrics(tc, "STA-B");
        assert!(
            sta.limit_cycle_detected,
            "{}: STA should limit-cycle",
            tc.name()
        );
        assert!(
            !sta_b.limit_cycle_detected,
            "{}: STA-B should not",
            tc.name()
        );
        assert!(sta_b.rms_error_m < sta.rms_error_m, "{}", tc.name());
    }
}

#[test]
fn tc3_mp_beats_the_integral_controllers() {
    // The seed: on friction-dominated TC3 the integral controllers are
    // prone to limit cycles and M-P is the better choice. The twin: M-P has
    // the smaller errors, but the integral controllers do not limit-cycle
    // (docs/figure-9-1.md, "TC3 and friction").
    let mp = metrics(TestCase::Tc3, "M-P");
    assert!(!mp.limit_cycle_detected);
    for label in ["PI-AGC", "M-TA", "M-STA", "M-STA (9.1), δ_isw 0.2 mm"] {
        let m = metrics(TestCase::Tc3, label);
        assert!(mp.rms_error_m < m.rms_error_m, "{label}: RMS");
        assert!(mp.max_error_m < m.max_error_m, "{label}: max");
        assert!(
            !m.limit_cycle_detected,
            "{label}: the twin shows no friction limit cycle"
        );
    }
}

#[test]
fn every_seed_controller_runs_every_test_case() {
    for tc in TestCase::ALL {
        for t in seed_tunings(tc, 4.0) {
            let m = evaluate(tc, &t.config, BAND_M)
                .unwrap_or_else(|e| panic!("{} {}: {e}", tc.name(), t.label));
            assert!(
                m.rms_error_m.is_finite() && m.max_error_m < 0.02,
                "{} {}",
                tc.name(),
                t.label
            );
            if let ControllerConfig::Pi { .. } = t.config {
                assert_eq!(t.tuning_parameters, 5);
            }
        }
    }
}

/// Peak-to-peak error and zero crossings over the last 4 s of an 8 s dwell
/// after one TC3 stroke (0.2 → 0.9 m in 6.5 s). The presets' 1 s dwells are
/// too short to see a 2–3 Hz stick-slip cycle develop (the metrics'
/// detector looks at the second half of each dwell only).
fn tc3_long_dwell(config: &ControllerConfig) -> (f64, usize) {
    use sim_core::scenario::{NoCatalog, Scenario};
    use sim_core::sim::{RunOptions, run};
    let mut doc = sim_core::control::seed_tables::seed_document(TestCase::Tc3, config).unwrap();
    doc["reference"] = serde_json::json!({
        "kind": "segments", "start_m": 0.2, "repeat": 1,
        "segments": [
            {"type": "dwell", "duration_s": 1.0},
            {"type": "quintic", "to_m": 0.9, "duration_s": 6.5},
            {"type": "dwell", "duration_s": 8.0}
        ]
    });
    doc["sim"]["duration_s"] = serde_json::json!(15.5);
    let scenario = Scenario::from_value(doc, &NoCatalog).unwrap();
    let opts = RunOptions {
        trace_every: 1,
        max_samples: usize::MAX,
    };
    let trace = run(&scenario, &opts).unwrap().trace;
    let tail: Vec<f64> = trace
        .iter()
        .filter(|s| s.t_s > 11.5)
        .map(|s| s.e_m)
        .collect();
    let (lo, hi) = tail
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &e| (lo.min(e), hi.max(e)));
    let crossings = tail
        .windows(2)
        .filter(|w| (w[0] > 0.0) != (w[1] > 0.0))
        .count();
    (hi - lo, crossings)
}

#[test]
fn tc3_friction_stick_slip_needs_a_long_dwell_and_hits_the_sta_and_small_delta() {
    let sta = tc3_long_dwell(&tuning(TestCase::Tc3, "STA").config);
    let msta = |delta: f64| ControllerConfig::Msta {
        gamma_bar: 3.0,
        delta,
        integral_window_m: 1.0,
        error_unit_m: 0.001,
        compensator: sim_core::control::Compensator::Agc,
        adaptation: None,
    };
    let msta8 = tc3_long_dwell(&msta(8.0));
    let msta3 = tc3_long_dwell(&msta(3.0));
    let mp = tc3_long_dwell(&tuning(TestCase::Tc3, "M-P").config);
    eprintln!(
        "TC3 long dwell p2p/crossings: STA {sta:?}, M-STA δ8 {msta8:?}, δ3 {msta3:?}, M-P {mp:?}"
    );
    // STA: a sustained stick-slip cycle of several tenths of a millimetre.
    assert!(sta.0 > 2.0e-4 && sta.1 >= 10, "STA {sta:?}");
    // The seed (7.6.2): with friction, δ must be large enough — δ = 3
    // oscillates more than the seed's δ = 8.
    assert!(msta3.0 > 2.0 * msta8.0, "δ3 {msta3:?} vs δ8 {msta8:?}");
    // M-P (no integral) does not stick-slip like the STA; its residual
    // oscillation comes from the infinite small-signal gain of ⟨e⟩^γ
    // against the valve delay.
    assert!(mp.0 < 0.25 * sta.0, "M-P {mp:?} vs STA {sta:?}");
}

/// docs/figure-9-1.md (issue #14): the plain STA's dwell limit cycle on TC1
/// is not the valve's delay or slew limit at work — it survives an ideal
/// valve (second order at 2000 rad/s, no delay, no slew limit) and is
/// larger without the delay. The cause is the STA's unbounded gain at
/// e = 0 against the drive's lightly damped hydraulic mode.
#[test]
fn sta_limit_cycle_survives_an_ideal_valve_and_grows_without_the_delay() {
    use sim_core::scenario::{NoCatalog, Scenario};
    use sim_core::sim::{RunOptions, run};
    let sta = tuning(TestCase::Tc1, "STA").config;
    let p2p = |dynamics: Option<serde_json::Value>| {
        let mut doc = sim_core::control::seed_tables::seed_document(TestCase::Tc1, &sta).unwrap();
        if let Some(d) = dynamics {
            doc["axis"]["valve"]["dynamics"] = d;
        }
        let s = Scenario::from_value(doc, &NoCatalog).unwrap();
        let opts = RunOptions {
            trace_every: 1,
            max_samples: 0,
        };
        let m = run(&s, &opts).unwrap().metrics;
        assert!(m.limit_cycle_detected, "{m:?}");
        m.limit_cycle_p2p_m
    };
    let nominal = p2p(None);
    let mut no_delay = sim_core::control::seed_tables::seed_document(TestCase::Tc1, &sta).unwrap()
        ["axis"]["valve"]["dynamics"]
        .clone();
    no_delay["delay_s"] = serde_json::json!(0.0);
    let without_delay = p2p(Some(no_delay));
    let ideal = p2p(Some(serde_json::json!({
        "omega1_rad_s": 2000.0, "zeta": 0.7, "slew_per_s": 1000.0, "delay_s": 0.0,
        "order": "second_order"
    })));
    eprintln!(
        "TC1 STA dwell p2p: nominal {nominal:e}, no delay {without_delay:e}, ideal {ideal:e} m"
    );
    assert!(
        without_delay > 1.5 * nominal,
        "{without_delay} vs {nominal}"
    );
    assert!(ideal > 1.5 * nominal, "{ideal} vs {nominal}");
}

/// docs/figure-9-1.md (issue #14): STA-B's boundary layer removes the
/// axis-2 dwell cycle but not TC3's long-dwell friction stick-slip cycle.
#[test]
fn sta_b_does_not_remove_the_tc3_stick_slip_cycle() {
    let sta_b = tc3_long_dwell(&tuning(TestCase::Tc3, "STA-B").config);
    eprintln!("TC3 long dwell STA-B p2p/crossings: {sta_b:?}");
    assert!(sta_b.0 > 2.0e-4 && sta_b.1 >= 10, "STA-B {sta_b:?}");
}
