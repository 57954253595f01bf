//! Controller contract tests: validation messages name the field, every
//! kind builds, the benchmark PI's direction-dependent K_f and switching
//! integrator, anti-windup, and retune keeping integrator state.

use super::support::{IdealIntegrator, neutral_drive, run_fixed_reference};
use sim_core::control::{Compensator, ControllerConfig, Measurement, ReferenceSample};

fn msta(gamma_bar: f64, delta: f64, window: f64) -> ControllerConfig {
    ControllerConfig::Msta {
        gamma_bar,
        delta,
        integral_window_m: window,
        error_unit_m: 0.001,
        compensator: Compensator::None,
        adaptation: None,
    }
}

fn pi(kp: f64, ki: f64, window: f64) -> ControllerConfig {
    ControllerConfig::Pi {
        kp,
        ki,
        kf_pos: 0.45,
        kf_neg: 0.29,
        integral_window_m: window,
    }
}

#[test]
fn validation_names_the_field_and_the_range() {
    let err = msta(-1.0, 8.0, 0.0).validate("controller").unwrap_err();
    assert_eq!(err.field, "controller.gamma_bar");
    assert!(err.to_string().contains("(got -1)"), "{err}");
    let err = msta(4.0, 1.0, 0.0).validate("x").unwrap_err();
    assert_eq!(err.field, "x.delta");
    let err = pi(4.0, 4.0, f64::NAN)
        .build(&neutral_drive())
        .err()
        .unwrap();
    assert_eq!(err.field, "controller.integral_window_m");
    let bad = ControllerConfig::Mp {
        alpha: 4.0,
        gamma: 1.5,
        error_unit_m: 0.001,
        compensator: Compensator::Agc,
    };
    assert_eq!(
        bad.validate("controller").unwrap_err().field,
        "controller.gamma"
    );
}

#[test]
fn scenario_json_shape_parses_into_msta() {
    let c: ControllerConfig = serde_json::from_str(
        r#"{ "kind": "msta", "gamma_bar": 4, "delta": 8, "integral_window_m": 0.0, "compensator": "agc" }"#,
    )
    .unwrap();
    assert_eq!(c.kind(), "msta");
    assert!(c.build(&neutral_drive()).is_ok());
}

#[test]
fn benchmark_pi_divides_by_the_direction_gain() {
    let mut c = pi(4.0, 4.0, 0.0).build(&neutral_drive()).unwrap();
    let m = Measurement::default();
    let up = ReferenceSample {
        v_m_s: 0.09,
        ..Default::default()
    };
    assert!((c.update(&m, &up, 1e-3) - 0.09 / 0.45).abs() < 1e-12);
    let down = ReferenceSample {
        v_m_s: -0.058,
        ..Default::default()
    };
    assert!((c.update(&m, &down, 1e-3) + 0.058 / 0.29).abs() < 1e-12);
}

#[test]
fn switching_integrator_integrates_only_inside_its_window() {
    // Constant error of 2 mm, window 1 mm: a pure P output that never drifts.
    let window = 0.001;
    let mut c = pi(0.0, 10.0, window).build(&neutral_drive()).unwrap();
    let r = ReferenceSample::default();
    let outside = Measurement {
        x_m: 0.002,
        ..Default::default()
    };
    for _ in 0..1000 {
        assert_eq!(c.update(&outside, &r, 1e-3), 0.0);
    }
    // Inside: 0.5 mm error integrates at K_i·e/K_f per second.
    let inside = Measurement {
        x_m: 0.0005,
        ..Default::default()
    };
    let mut u = 0.0;
    for _ in 0..1000 {
        u = c.update(&inside, &r, 1e-3);
    }
    let expected = -10.0 * 0.0005 * 1.0 / 0.29;
    assert!((u - expected).abs() < 1e-9, "{u} vs {expected}");
    // Outside again: the integral is held (not reset).
    let held = c.update(&outside, &r, 1e-3);
    assert!((held - expected).abs() < 1e-9, "held {held}");
}

#[test]
fn integrator_does_not_wind_up_while_saturated() {
    // A large error saturates the command for 5 s; afterwards the integral
    // must be small enough that the output leaves saturation at once.
    let cfg = ControllerConfig::PiAgc {
        kp: 50.0,
        ki: 20.0,
        integral_window_m: 10.0,
        compensator: Compensator::None,
        adaptation: None,
    };
    let mut c = cfg.build(&neutral_drive()).unwrap();
    let r = ReferenceSample::default();
    let far = Measurement {
        x_m: -0.5,
        ..Default::default()
    };
    for _ in 0..5000 {
        assert_eq!(c.update(&far, &r, 1e-3), 1.0);
    }
    let near = Measurement {
        x_m: 0.001,
        ..Default::default()
    };
    let u = c.update(&near, &r, 1e-3);
    assert!(u < 1.0, "wound up: {u}");
}

#[test]
fn retune_keeps_integrator_state_and_rejects_other_kinds() {
    let mut c = msta(4.0, 8.0, 0.01).build(&neutral_drive()).unwrap();
    let r = ReferenceSample::default();
    let m = Measurement {
        x_m: 0.0005,
        ..Default::default()
    };
    for _ in 0..500 {
        c.update(&m, &r, 1e-3);
    }
    let before = c.update(&m, &r, 1e-3);
    assert!(c.retune(&msta(4.0, 8.0, 0.01)).unwrap());
    let after = c.update(&m, &r, 1e-3);
    // One more integration step of 1 ms: a tiny change, not a reset.
    assert!(
        (after - before).abs() < 1e-3 * before.abs(),
        "{before} -> {after}"
    );
    assert!(!c.retune(&pi(1.0, 1.0, 0.0)).unwrap());
    assert_eq!(
        c.retune(&msta(0.0, 8.0, 0.01)).unwrap_err().field,
        "controller.gamma_bar"
    );
}

#[test]
fn msta_settles_a_step_on_an_ideal_integrator() {
    let dt = 1e-3;
    let mut plant = IdealIntegrator::new(0.01, 1.0, 0.0, f64::INFINITY, dt);
    let r = ReferenceSample::default();
    let e = run_fixed_reference(&msta(4.0, 8.0, 0.001), &mut plant, r, dt, 5000);
    let last = e.last().unwrap().abs();
    assert!(last < 1e-6, "final error {last}");
}

#[test]
fn nonfinite_measurement_gives_zero_and_keeps_state() {
    let mut c = msta(4.0, 8.0, 1.0).build(&neutral_drive()).unwrap();
    let r = ReferenceSample::default();
    let bad = Measurement {
        x_m: f64::NAN,
        ..Default::default()
    };
    assert_eq!(c.update(&bad, &r, 1e-3), 0.0);
    let ok = Measurement {
        x_m: 0.001,
        ..Default::default()
    };
    assert!(c.update(&ok, &r, 1e-3).is_finite());
}

/// The registry's example of every closed-loop kind (compensator none). A
/// kind registered with an example of another kind fails the registry's own
/// test (`control/registry.rs`); open loop has no feedback to regulate with
/// and has its own test below.
fn every_kind() -> Vec<ControllerConfig> {
    let all = ControllerConfig::examples();
    assert_eq!(all.len(), ControllerConfig::KINDS.len());
    all.into_iter()
        .filter(|c| c.kind() != "open_loop")
        .collect()
}

#[test]
fn every_kind_builds_and_regulates_an_ideal_drive() {
    // A 5 mm step on ẋ = 0.8·u_v: every law must bring |e| below 1 mm
    // (boundary-layer laws keep a P-like residual) and stay finite.
    for cfg in every_kind() {
        let dt = 1e-3;
        let mut plant = IdealIntegrator::new(0.005, 0.8, 0.0, f64::INFINITY, dt);
        let e = run_fixed_reference(&cfg, &mut plant, ReferenceSample::default(), dt, 10_000);
        assert!(e.iter().all(|v| v.is_finite()), "{}", cfg.kind());
        let tail = e[9000..].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(tail < 0.001, "{}: final |e| {tail}", cfg.kind());
        let mut again = cfg.build(&neutral_drive()).unwrap();
        assert!(again.retune(&cfg).unwrap(), "{} retunes itself", cfg.kind());
    }
}

#[test]
fn open_loop_plays_its_piecewise_constant_command() {
    let cfg = ControllerConfig::OpenLoop {
        command: vec![(0.5, 0.2), (1.0, -0.4)],
    };
    let mut c = cfg.build(&neutral_drive()).unwrap();
    let r = ReferenceSample::default();
    let at = |t_s: f64| Measurement {
        t_s,
        ..Default::default()
    };
    assert_eq!(c.update(&at(0.1), &r, 1e-3), 0.0);
    assert_eq!(c.update(&at(0.5), &r, 1e-3), 0.2);
    assert_eq!(c.update(&at(2.0), &r, 1e-3), -0.4);
    let bad = ControllerConfig::OpenLoop {
        command: vec![(1.0, 0.2), (0.5, 0.1)],
    };
    assert_eq!(
        bad.validate("controller").unwrap_err().field,
        "controller.command[1]"
    );
}

mod robustness {
    use super::*;
    use proptest::prelude::*;
    use sim_core::control::DriveModel;

    fn with_agc(cfg: ControllerConfig) -> ControllerConfig {
        let mut v = serde_json::to_value(&cfg).unwrap();
        if v.get("compensator").is_some() {
            v["compensator"] = serde_json::json!("agc");
        }
        serde_json::from_value(v).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Any kind, through the AGC of the TC1 drive, on arbitrary (even
        /// unphysical) measurements: the command is finite and within ±1.
        #[test]
        fn commands_stay_finite_and_bounded(
            cfg in prop::sample::select(every_kind()),
            e in prop::collection::vec(-1.0f64..1.0, 50),
            p_a in -1.0e6f64..4.0e7,
            p_b in -1.0e6f64..4.0e7,
            p_s in -1.0e6f64..4.0e7,
            x_v in -1.5f64..1.5,
            v_ref in -1.0f64..1.0,
        ) {
            let drive = DriveModel::from_plant(&sim_core::presets::axis2());
            let cfg = with_agc(cfg);
            let mut c = cfg.build(&drive).unwrap();
            for (k, e) in e.iter().enumerate() {
                let m = Measurement { t_s: k as f64 * 1e-3, x_m: *e, p_a_pa: p_a, p_b_pa: p_b, p_s_pa: p_s, x_v };
                let r = ReferenceSample { v_m_s: v_ref, ..Default::default() };
                let u = c.update(&m, &r, 1e-3);
                prop_assert!(u.is_finite() && u.abs() <= 1.0, "{}: u = {u}", cfg.kind());
            }
        }
    }
}
