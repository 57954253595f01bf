//! The exported Structured Text function block computes what sim-core's
//! `msta` controller with the AGC computes: the emitted text is parsed and
//! executed by `web::sheet::st::interp` sample by sample on a recorded
//! closed-loop trajectory, next to `ControllerConfig::build(...).update(...)`
//! on the same measurements (docs/sheet.md explains the approach).
//!
//! The trajectory is recorded from a small closed loop (sim-core's controller
//! driving a delayed first-order spool and an integrating cylinder with
//! varying pressures), chosen so that every branch of the function block is
//! exercised: both directions, the secant gain inside and beyond a deadband,
//! the lower bound of Ĝ, saturation with anti-windup, the integral window
//! switching on and off, and e = 0.

use sim_core::control::{
    Compensator, ControllerConfig, DriveModel as CoreDrive, Measurement, ReferenceSample,
};
use sim_core::params::FlowCurve;
use web::sheet::st::interp::{FunctionBlock, Value};
use web::sheet::{self, Sheet};

const DT: f64 = 1e-3;

fn sheet_for(table: &[(f64, f64)], tuning: sheet::MstaTuning) -> Sheet {
    let model = sheet::DriveModel {
        k_va_hat: 100.0 / 60_000.0 / 5.0e5f64.sqrt(),
        sigma: 0.5,
        area_a_m2: 0.0127,
        area_b_m2: 0.0096,
        supply_pressure_pa: 1.6e7,
        tank_pressure_pa: 3.0e5,
        flow_table: table.to_vec(),
        g_min_fraction: sheet::DEFAULT_G_MIN_FRACTION,
        p_s_floor_pa: sheet::DEFAULT_P_S_FLOOR_PA,
    };
    let input = sheet::SheetInput {
        axis_name: "equivalence test".into(),
        valve: sheet::Component {
            name: "test valve".into(),
            ..Default::default()
        },
        cylinder: sheet::Component {
            name: "test cylinder".into(),
            ..Default::default()
        },
        model,
        tuning,
        metrics: sheet::Metrics::default(),
        program: sheet::Program {
            description: "synthetic".into(),
            reference: serde_json::Value::Null,
            duration_s: 0.0,
        },
        benchmark: None,
        robustness: None,
        choices: vec![],
        plot: sheet::PlotTrace::default(),
        log: vec![],
        provenance: sheet::Provenance {
            software: sheet::software_version(),
            date_utc: "test".into(),
            session_id: None,
            session_name: None,
            model_notes: vec![],
        },
    };
    Sheet::new(input).expect("valid sheet")
}

fn core_drive(s: &Sheet) -> CoreDrive {
    CoreDrive {
        k_va_hat: s.model.k_va_hat,
        sigma: s.model.sigma,
        area_a_m2: s.model.area_a_m2,
        mu: s.model.area_b_m2 / s.model.area_a_m2,
        flow_curve: FlowCurve {
            points: s.model.flow_table.clone(),
        },
        tank_pressure_pa: s.model.tank_pressure_pa,
    }
}

/// Smooth out-and-back reference with dwells; a fast stroke saturates the valve.
fn reference(t: f64) -> ReferenceSample {
    let seg = |t0: f64, dur: f64, from: f64, to: f64| -> Option<ReferenceSample> {
        if !(t0..t0 + dur).contains(&t) {
            return None;
        }
        let w = std::f64::consts::PI / dur;
        let s = (t - t0) * w;
        Some(ReferenceSample {
            x_m: from + (to - from) * (1.0 - s.cos()) / 2.0,
            v_m_s: (to - from) * w * s.sin() / 2.0,
            a_m_s2: (to - from) * w * w * s.cos() / 2.0,
        })
    };
    let hold = |x: f64| ReferenceSample {
        x_m: x,
        v_m_s: 0.0,
        a_m_s2: 0.0,
    };
    seg(0.5, 1.5, 0.10, 0.40)
        .or_else(|| seg(3.0, 0.3, 0.40, 0.20)) // faster than the valve can follow
        .or_else(|| seg(4.5, 2.0, 0.20, 0.10))
        .unwrap_or_else(|| {
            hold(if t < 0.5 {
                0.10
            } else if t < 3.0 {
                0.40
            } else if t < 4.5 {
                0.20
            } else {
                0.10
            })
        })
}

/// Sample counts of the branches the trajectory went through.
#[derive(Default, Debug)]
struct Coverage {
    sat_pos: usize,
    sat_neg: usize,
    in_window: usize,
    out_window: usize,
    in_deadband: usize,
    zero_spool: usize,
    at_lower_bound: usize,
    zero_error: usize,
}

/// Run the loop with sim-core's controller in charge and the function block
/// fed the same measurements; returns the worst |Δu| and the coverage.
fn run(table: &[(f64, f64)], tuning: sheet::MstaTuning, steps: usize) -> (f64, Coverage) {
    let s = sheet_for(table, tuning);
    let st = sheet::to_structured_text(&s);
    let mut fb = FunctionBlock::parse(&st).expect("emitted ST parses");
    let config = ControllerConfig::Msta {
        gamma_bar: tuning.gamma_bar,
        delta: tuning.delta,
        integral_window_m: tuning.integral_window_m,
        error_unit_m: tuning.error_unit_m,
        compensator: Compensator::Agc,
    };
    let mut ctrl = config.build(&core_drive(&s)).expect("builds");
    let (mut x, mut xv, mut cov, mut worst) = (0.1f64, 0.0, Coverage::default(), 0.0f64);
    let mut delay = std::collections::VecDeque::from(vec![0.0; 8]);
    for k in 0..steps {
        let t = k as f64 * DT;
        let r = reference(t);
        // Pressures wander (load change, supply ripple); one stretch with P_A
        // close to P_S drives the extending radicand to 0 (lower bound of Ĝ).
        let p_s = 1.6e7 + 4e5 * (7.0 * t).sin();
        let stall = (5.0..5.3).contains(&t);
        let p_a = if stall {
            p_s + 1e5
        } else {
            8e6 + 3e6 * (1.3 * t).sin()
        };
        let p_b = 5e6 + 2e6 * (0.9 * t).cos();
        // Quantised position (1 µm): exact zero errors occur at the dwells.
        let x_meas = (x * 1e6).round() / 1e6;
        let m = Measurement {
            t_s: t,
            x_m: x_meas,
            p_a_pa: p_a,
            p_b_pa: p_b,
            p_s_pa: p_s,
            x_v: xv,
        };
        let u_core = ctrl.update(&m, &r, DT);
        let u_st = step_fb(&mut fb, &m, &r);
        worst = worst.max((u_core - u_st).abs());
        assert!(
            (u_core - u_st).abs() <= 1e-12,
            "t = {t:.3}: sim-core u = {u_core:e}, ST u = {u_st:e}"
        );
        record(&mut cov, &fb, &m, tuning, table, stall);
        // Plant: 8-sample delay, 30 ms spool lag, velocity ∝ flow fraction.
        delay.push_back(u_core);
        let u_del = delay.pop_front().unwrap_or(0.0);
        xv += (u_del - xv) * DT / 0.03;
        let f = sim_core::control::flow::eval(
            &FlowCurve {
                points: table.to_vec(),
            },
            xv,
        );
        x += 0.25 * f * DT;
    }
    (worst, cov)
}

fn step_fb(fb: &mut FunctionBlock, m: &Measurement, r: &ReferenceSample) -> f64 {
    for (name, v) in [
        ("X_REF", r.x_m),
        ("V_REF", r.v_m_s),
        ("X_ACT", m.x_m),
        ("P_A", m.p_a_pa),
        ("P_B", m.p_b_pa),
        ("P_S", m.p_s_pa),
        ("XV_ACT", m.x_v),
    ] {
        fb.set_num(name, v).expect("input exists");
    }
    fb.set("RESET", Value::Bool(false)).expect("input exists");
    fb.call().expect("runs");
    fb.get_num("U_V").expect("output")
}

fn record(
    c: &mut Coverage,
    fb: &FunctionBlock,
    m: &Measurement,
    t: sheet::MstaTuning,
    table: &[(f64, f64)],
    stall: bool,
) {
    let u = fb.get_num("U_V").unwrap();
    let e = fb.get_num("E").unwrap();
    c.sat_pos += usize::from(u >= 1.0);
    c.sat_neg += usize::from(u <= -1.0);
    c.in_window += usize::from(e.abs() <= t.integral_window_m);
    c.out_window += usize::from(e.abs() > t.integral_window_m);
    c.in_deadband +=
        usize::from(m.x_v.abs() > 0.0 && m.x_v.abs() < table[1].0 && table[1].1 == 0.0);
    c.zero_spool += usize::from(m.x_v.abs() < 1e-9);
    c.zero_error += usize::from(e == 0.0);
    let g_min = fb.get_num("G_MIN").unwrap();
    c.at_lower_bound +=
        usize::from(fb.get_num("G_HAT").unwrap() == g_min && (stall || m.x_v.abs() < table[1].0));
}

#[test]
fn function_block_matches_sim_core_on_a_deadband_valve() {
    let table = [(0.0, 0.0), (0.05, 0.0), (0.4, 0.3), (1.0, 1.0)];
    let tuning = sheet::MstaTuning {
        gamma_bar: 30.0,
        delta: 8.0,
        integral_window_m: 5e-4,
        error_unit_m: 1e-3,
        control_period_s: DT,
    };
    let (worst, cov) = run(&table, tuning, 7000);
    println!("worst |Δu| = {worst:e}, coverage {cov:?}");
    assert!(cov.sat_pos > 0 && cov.sat_neg > 0, "{cov:?}");
    assert!(cov.in_window > 0 && cov.out_window > 0, "{cov:?}");
    assert!(cov.in_deadband > 0 && cov.zero_spool > 0, "{cov:?}");
    assert!(cov.at_lower_bound > 0 && cov.zero_error > 0, "{cov:?}");
}

#[test]
fn function_block_matches_sim_core_on_a_linear_valve_near_pi() {
    let table = [(0.0, 0.0), (1.0, 1.0)];
    let tuning = sheet::MstaTuning {
        gamma_bar: 4.0,
        delta: 100.0,
        integral_window_m: 2e-4,
        error_unit_m: 1e-3,
        control_period_s: DT,
    };
    let (worst, cov) = run(&table, tuning, 7000);
    println!("worst |Δu| = {worst:e}, coverage {cov:?}");
    assert!(cov.in_window > 0 && cov.out_window > 0, "{cov:?}");
}

#[test]
fn a_wrong_parameter_in_the_text_is_detected() {
    // The comparison must be able to fail: perturb one constant of the text.
    let table = [(0.0, 0.0), (1.0, 1.0)];
    let tuning = sheet::MstaTuning {
        gamma_bar: 4.0,
        delta: 8.0,
        integral_window_m: 2e-4,
        error_unit_m: 1e-3,
        control_period_s: DT,
    };
    let s = sheet_for(&table, tuning);
    let st = sheet::to_structured_text(&s).replace("MU * P_T", "MU * P_T * 1.01");
    let mut fb = FunctionBlock::parse(&st).unwrap();
    let mut ctrl = ControllerConfig::Msta {
        gamma_bar: 4.0,
        delta: 8.0,
        integral_window_m: 2e-4,
        error_unit_m: 1e-3,
        compensator: Compensator::Agc,
    }
    .build(&core_drive(&s))
    .unwrap();
    let m = Measurement {
        t_s: 0.0,
        x_m: 0.1,
        p_a_pa: 8e6,
        p_b_pa: 4e6,
        p_s_pa: 1.6e7,
        x_v: 0.01,
    };
    let r = ReferenceSample {
        x_m: 0.1005,
        v_m_s: 0.0,
        a_m_s2: 0.0,
    };
    let (a, b) = (ctrl.update(&m, &r, DT), step_fb(&mut fb, &m, &r));
    assert!(
        (a - b).abs() > 1e-9,
        "perturbed text should differ: {a} vs {b}"
    );
}

/// The recorded trace of a real sim-core run of the seed's axis 2 on TC1
/// with the final M-STA (preset `axis2_tc1_msta`), sensors ideal so the
/// trace columns are exactly what the controller measured: replaying the
/// trace through the function block built by `sheet_input` must reproduce
/// the recorded valve command at every one of the 11 000 samples.
#[test]
fn function_block_reproduces_a_recorded_axis2_run() {
    let mut doc = sim_core::presets::scenario_document("axis2_tc1_msta").expect("preset");
    doc["axis"]["sensors"] = serde_json::json!({
        "position_resolution_m": 0.0, "position_noise_m": 0.0, "pressure_noise_pa": 0.0,
        "spool_noise": 0.0, "seed": 1
    });
    let scenario = sim_core::Scenario::from_value(doc, &sim_core::NoCatalog).expect("valid preset");
    let run = sim_core::run(&scenario, &sim_core::RunOptions::default()).expect("runs");
    let metrics = serde_json::to_value(&run.metrics).expect("metrics serialise");
    let input = sheet::sheet_input(&scenario, &metrics, &run.trace, sheet::Context::default())
        .expect("sheet input");
    let s = Sheet::new(input).expect("valid sheet");
    let kept = s.plot.t_s.len();
    assert!(
        kept <= sheet::input::PLOT_POINTS && kept > sheet::input::PLOT_POINTS / 2,
        "{kept} plot points"
    );
    let mut fb = FunctionBlock::parse(&sheet::to_structured_text(&s)).expect("parses");
    let (mut worst, mut saturated, mut windowed) = (0.0f64, 0, 0);
    for x in &run.trace {
        let m = Measurement {
            t_s: x.t_s,
            x_m: x.x_m,
            p_a_pa: x.p_a_pa,
            p_b_pa: x.p_b_pa,
            p_s_pa: x.p_s_pa,
            x_v: x.x_v,
        };
        let r = ReferenceSample {
            x_m: x.x_ref_m,
            v_m_s: x.v_ref_m_s,
            a_m_s2: 0.0,
        };
        let u = step_fb(&mut fb, &m, &r);
        worst = worst.max((u - x.u).abs());
        saturated += usize::from(fb.get("SATURATED").unwrap() == &Value::Bool(true));
        windowed += usize::from(x.e_m.abs() <= 2e-4);
    }
    println!(
        "axis 2 TC1: {} samples, worst |Δu| = {worst:e}, {saturated} saturated, {windowed} in the window; RMS e = {:.4} mm",
        run.trace.len(),
        run.metrics.rms_error_m * 1e3
    );
    assert!(run.trace.len() >= 11_000);
    assert!(worst <= 1e-12, "worst |Δu| = {worst:e}");
    assert!(windowed > 0, "the integral window was never active");
}
