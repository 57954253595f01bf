//! The exported PLC code judged by a real IEC 61131-3 compiler (issue #13):
//! every function block of the sheet is compiled with matiec's `iec2c`, the
//! generated C is built with `gcc -std=gnu11 -ffp-contract=off` together
//! with a driver (tests/plc/mod.rs) and fed, sample by sample, the sensor
//! inputs of recorded closed-loop runs of sim-core (the trace's position
//! quantised as the sensor does; a zero-initialised instance). Its valve
//! command is compared with the one sim-core's controller gave on those
//! inputs: bit-identical for `LREAL`, and for `REAL` against sim-core's
//! binary32 model of the block (`sim_core::control::single`).
//!
//! Deliberately broken variants (a reserved name, a changed constant) show
//! that the compiler and the comparison can fail. Run with
//! `-- --nocapture` to see the samples compared and the worst differences.

mod plc;

use plc::{BlockSpec, Driver, Matiec, msta_spec, pi_spec, scale_spec, worst_difference};
use serde_json::{Value, json};
use sim_core::control::single::{MstaConstants, MstaF32, PiF32};
use sim_core::control::{
    Compensator, ControllerConfig, DriveModel as CoreDrive, GainCompensator, Measurement,
    ReferenceSample,
};
use sim_core::params::FlowCurve;
use sim_core::{RunOptions, RunResult, Sample, Scenario};
use web::sheet::{self, ExportOptions, Precision, Sheet};

const LREAL: ExportOptions = ExportOptions {
    precision: Precision::Lreal,
};
const REAL: ExportOptions = ExportOptions {
    precision: Precision::Real,
};

// ---------- recorded runs ----------

/// A preset scenario with another controller; sensors without noise (so
/// the trace's true pressures and spool position are what the controller
/// measured) but with the preset's position quantisation.
fn scenario(preset: &str, controller: Option<Value>) -> Scenario {
    let mut doc = sim_core::presets::scenario_document(preset).expect("preset");
    if let Some(c) = controller {
        doc["controller"] = c;
    }
    let q = doc["axis"]["sensors"]["position_resolution_m"].clone();
    doc["axis"]["sensors"] = json!({
        "position_resolution_m": q, "position_noise_m": 0.0, "pressure_noise_pa": 0.0,
        "spool_noise": 0.0, "seed": 1
    });
    Scenario::from_value(doc, &sim_core::NoCatalog).expect("valid scenario")
}

fn msta(gamma_bar: f64, delta: f64, window_m: f64) -> Value {
    json!({"kind": "msta", "gamma_bar": gamma_bar, "delta": delta,
           "integral_window_m": window_m, "error_unit_m": 0.001, "compensator": "agc"})
}

fn record(s: &Scenario) -> RunResult {
    let r = sim_core::run(s, &RunOptions::default()).expect("runs");
    assert!(!r.trace_truncated && r.trace.len() == s.sim.steps());
    r
}

/// The sheet of an M-STA scenario (with a PI benchmark, if given).
fn sheet_of(s: &Scenario, run: &RunResult, benchmark: Option<&ControllerConfig>) -> Sheet {
    let ctx = sheet::Context {
        benchmark: benchmark.map(|c| sheet::Benchmark {
            controller: c.clone(),
            metrics: sheet::SheetMetrics::default(),
        }),
        date_utc: Some("2026-01-01T00:00:00Z".into()),
        ..Default::default()
    };
    let input = sheet::sheet_input(s, &run.metrics, &run.trace, ctx).expect("sheet input");
    Sheet::new(input).expect("valid sheet")
}

/// The position sensor's quantisation (sim-core plant/sensors.rs).
fn quantise(x: f64, q: f64) -> f64 {
    if q > 0.0 { (x / q).round() * q } else { x }
}

fn measurement(x: &Sample, q: f64) -> Measurement {
    Measurement {
        t_s: x.t_s,
        x_m: quantise(x.x_m, q),
        p_a_pa: x.p_a_pa,
        p_b_pa: x.p_b_pa,
        p_s_pa: x.p_s_pa,
        x_v: x.x_v,
    }
}

fn reference(x: &Sample) -> ReferenceSample {
    ReferenceSample {
        x_m: x.x_ref_m,
        v_m_s: x.v_ref_m_s,
        a_m_s2: 0.0,
    }
}

/// Driver rows for `FB_HYDROTUNE_MSTA` (see [`msta_spec`]).
fn msta_row(m: &Measurement, r: &ReferenceSample, reset: bool) -> Vec<f64> {
    vec![
        r.x_m,
        r.v_m_s,
        m.x_m,
        m.p_a_pa,
        m.p_b_pa,
        m.p_s_pa,
        m.x_v,
        f64::from(u8::from(reset)),
    ]
}

/// Driver rows for `FB_HYDROTUNE_PI` (see [`pi_spec`]).
fn pi_row(m: &Measurement, r: &ReferenceSample, reset: bool) -> Vec<f64> {
    vec![r.x_m, r.v_m_s, m.x_m, f64::from(u8::from(reset))]
}

fn trace_rows(
    run: &RunResult,
    q: f64,
    row: fn(&Measurement, &ReferenceSample, bool) -> Vec<f64>,
) -> Vec<Vec<f64>> {
    run.trace
        .iter()
        .map(|x| row(&measurement(x, q), &reference(x), false))
        .collect()
}

fn column(rows: &[Vec<f64>], i: usize) -> Vec<f64> {
    rows.iter().map(|r| r[i]).collect()
}

fn build(m: &Matiec, text: &str, spec: &BlockSpec, o: ExportOptions) -> Driver {
    m.driver(text, spec, o.precision == Precision::Real)
        .unwrap_or_else(|e| panic!("{}: {e}", spec.name))
}

/// The recorded M-STA runs the LREAL block is judged on.
fn msta_cases() -> Vec<(&'static str, Scenario)> {
    vec![
        ("axis 2 TC1, preset M-STA", scenario("axis2_tc1_msta", None)),
        (
            "axis 2 TC2",
            scenario("axis2_tc2", Some(msta(4.0, 8.0, 2e-4))),
        ),
        (
            "axis 3 TC3",
            scenario("axis3_tc3", Some(msta(9.0, 8.0, 2e-4))),
        ),
        (
            "axis 2 TC1, delta 2, window 1 mm",
            scenario("axis2_tc1", Some(msta(4.0, 2.0, 1e-3))),
        ),
        (
            "axis 3 TC3, delta 30, no window",
            scenario("axis3_tc3", Some(msta(6.0, 30.0, 0.0))),
        ),
    ]
}

#[test]
fn msta_lreal_is_bit_identical_to_sim_core_on_recorded_runs() {
    let Some(m) = Matiec::find() else { return };
    println!("compiler: {}", m.version());
    let (mut samples, mut worst_all) = (0, 0.0f64);
    for (label, s) in msta_cases() {
        let run = record(&s);
        let sheet = sheet_of(&s, &run, None);
        let q = s.plant.sensors.position_resolution_m;
        let driver = build(&m, &sheet::to_structured_text(&sheet), &msta_spec(), LREAL);
        let out = driver.run(&trace_rows(&run, q, msta_row));
        let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
        let (worst, at) = worst_difference(&column(&out, 0), &recorded);
        let saturated = out.iter().filter(|r| r[4] == 1.0).count();
        println!(
            "M-STA LREAL {label}: {} samples, worst |du| = {worst:e} (sample {at}), {saturated} saturated",
            run.trace.len()
        );
        assert!(
            worst == 0.0,
            "{label}: worst |du| = {worst:e} at sample {at}"
        );
        samples += run.trace.len();
        worst_all = worst_all.max(worst);
    }
    println!("M-STA LREAL total: {samples} samples, worst |du| = {worst_all:e}");
}

#[test]
fn msta_reset_clears_the_integrator_like_a_fresh_controller() {
    let Some(m) = Matiec::find() else { return };
    let s = scenario("axis2_tc1_msta", None);
    let run = record(&s);
    let sheet = sheet_of(&s, &run, None);
    let q = s.plant.sensors.position_resolution_m;
    // Reset in a dwell after the first stroke, where the integral is non-zero.
    let k = run
        .trace
        .iter()
        .position(|x| x.t_s >= 5.0)
        .expect("trace reaches 5 s");
    let mut rows = trace_rows(&run, q, msta_row);
    rows[k][7] = 1.0;
    let out = build(&m, &sheet::to_structured_text(&sheet), &msta_spec(), LREAL).run(&rows);
    // Expected: the recorded commands up to k, then a new sim-core
    // controller (zero state) on the same measurements.
    let drive = CoreDrive::from_plant(&s.plant);
    let mut fresh = s.controller.build(&drive).expect("builds");
    let dt = s.sim.control_period_s;
    let mut expected: Vec<f64> = run.trace[..k].iter().map(|x| x.u).collect();
    for x in &run.trace[k..] {
        expected.push(fresh.update(&measurement(x, q), &reference(x), dt));
    }
    let (worst, at) = worst_difference(&column(&out, 0), &expected);
    let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
    let (effect, _) = worst_difference(&expected, &recorded);
    println!(
        "M-STA RESET at sample {k}: {} samples, worst |du| = {worst:e}; the reset changed u by up to {effect:e}",
        rows.len()
    );
    assert!(worst == 0.0, "worst |du| = {worst:e} at {at}");
    assert!(
        effect > 1e-6,
        "the reset had no visible effect ({effect:e})"
    );
}

#[test]
fn a_reserved_name_is_rejected_by_the_compiler() {
    let Some(m) = Matiec::find() else { return };
    let s = scenario("axis2_tc1_msta", None);
    let run = record(&s);
    let text = sheet::to_structured_text(&sheet_of(&s, &run, None));
    m.compile(&text).expect("the exported text compiles");
    // The old export's mistake: a local named EN (the implicit enable input).
    let broken = text.replace("E_NORM", "EN");
    let err = m
        .compile(&broken)
        .expect_err("EN as a variable must be rejected");
    println!(
        "iec2c on a local named EN: {}",
        err.lines().nth(1).unwrap_or("")
    );
    assert!(err.to_ascii_lowercase().contains("error"), "{err}");
}

#[test]
fn a_changed_constant_fails_the_comparison() {
    let Some(m) = Matiec::find() else { return };
    let s = scenario("axis2_tc1_msta", None);
    let run = record(&s);
    let sheet = sheet_of(&s, &run, None);
    let text = sheet::to_structured_text(&sheet);
    let lambda = format!(
        "LAMBDA : LREAL := {};",
        sheet::st::lit(sheet.derived.lambda)
    );
    assert!(text.contains(&lambda));
    let changed = format!(
        "LAMBDA : LREAL := {};",
        sheet::st::lit(sheet.derived.lambda * 1.0001)
    );
    let broken = text.replace(&lambda, &changed);
    let q = s.plant.sensors.position_resolution_m;
    let out = build(&m, &broken, &msta_spec(), LREAL).run(&trace_rows(&run, q, msta_row));
    let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
    let (worst, _) = worst_difference(&column(&out, 0), &recorded);
    println!("lambda changed by 1e-4 (relative): worst |du| = {worst:e}");
    assert!(worst > 1e-9, "the comparison did not notice: {worst:e}");
}

// ---------- synthetic loops: every branch of the M-STA block ----------

const DT: f64 = 1e-3;

fn synthetic_sheet(table: &[(f64, f64)], tuning: sheet::MstaTuning) -> Sheet {
    let model = sheet::SheetDrive {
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
        sensors: sheet::SensorScaling::default(),
        metrics: sheet::SheetMetrics::default(),
        single_precision: None,
        program: sheet::Program {
            description: "synthetic".into(),
            // Not exported: the blocks carry only the description.
            reference: sim_core::scenario::raw::RawReference {
                kind: "preset".into(),
                name: Some("tc1".into()),
                start_m: None,
                segments: None,
                repeat: None,
            },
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

fn synthetic_drive(s: &Sheet) -> CoreDrive {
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
fn synthetic_reference(t: f64) -> ReferenceSample {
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

/// One synthetic closed loop with sim-core's controller in charge (a
/// delayed first-order spool, an integrating cylinder, wandering pressures
/// and a stretch with P_A above P_S): the measurements, references, the
/// commands, and which samples stalled.
struct Synthetic {
    inputs: Vec<(Measurement, ReferenceSample)>,
    u: Vec<f64>,
    stall: Vec<bool>,
}

fn synthetic_loop(s: &Sheet, steps: usize) -> Synthetic {
    let t = &s.tuning;
    let config = ControllerConfig::Msta {
        gamma_bar: t.gamma_bar,
        delta: t.delta,
        integral_window_m: t.integral_window_m,
        error_unit_m: t.error_unit_m,
        compensator: Compensator::Agc,
        adaptation: None,
    };
    let mut ctrl = config.build(&synthetic_drive(s)).expect("builds");
    let curve = FlowCurve {
        points: s.model.flow_table.clone(),
    };
    let (mut x, mut xv) = (0.1f64, 0.0);
    let mut delay = std::collections::VecDeque::from(vec![0.0; 8]);
    let mut out = Synthetic {
        inputs: vec![],
        u: vec![],
        stall: vec![],
    };
    for k in 0..steps {
        let t = k as f64 * DT;
        let r = synthetic_reference(t);
        let p_s = 1.6e7 + 4e5 * (7.0 * t).sin();
        let stall = (5.0..5.3).contains(&t);
        let p_a = if stall {
            p_s + 1e5
        } else {
            8e6 + 3e6 * (1.3 * t).sin()
        };
        let m = Measurement {
            t_s: t,
            // Quantised position (1 µm, written so the dwells' reference
            // values are hit exactly): exact zero errors occur there.
            x_m: (x * 1e6).round() / 1e6,
            p_a_pa: p_a,
            p_b_pa: 5e6 + 2e6 * (0.9 * t).cos(),
            p_s_pa: p_s,
            x_v: xv,
        };
        let u = ctrl.update(&m, &r, DT);
        out.inputs.push((m, r));
        out.u.push(u);
        out.stall.push(stall);
        delay.push_back(u);
        let u_del = delay.pop_front().unwrap_or(0.0);
        xv += (u_del - xv) * DT / 0.03;
        x += 0.25 * sim_core::control::flow::eval(&curve, xv) * DT;
    }
    out
}

/// Runs the synthetic loop through the compiled block and counts the
/// branches the C code went through.
fn synthetic_case(m: &Matiec, table: &[(f64, f64)], tuning: sheet::MstaTuning) -> [usize; 8] {
    let s = synthetic_sheet(table, tuning);
    let run = synthetic_loop(&s, 7000);
    let rows: Vec<Vec<f64>> = run
        .inputs
        .iter()
        .map(|(m, r)| msta_row(m, r, false))
        .collect();
    let out = build(m, &sheet::to_structured_text(&s), &msta_spec(), LREAL).run(&rows);
    let (worst, at) = worst_difference(&column(&out, 0), &run.u);
    let agc = GainCompensator::new(&synthetic_drive(&s), Compensator::Agc);
    let mut c = [0usize; 8];
    for (k, ((meas, _), o)) in run.inputs.iter().zip(&out).enumerate() {
        let (u, e, g_hat) = (o[0], o[1], o[3]);
        c[0] += usize::from(u >= 1.0);
        c[1] += usize::from(u <= -1.0);
        c[2] += usize::from(e.abs() <= tuning.integral_window_m);
        c[3] += usize::from(e.abs() > tuning.integral_window_m);
        c[4] +=
            usize::from(meas.x_v.abs() > 0.0 && meas.x_v.abs() < table[1].0 && table[1].1 == 0.0);
        c[5] += usize::from(meas.x_v.abs() < 1e-9);
        c[6] += usize::from(
            g_hat == agc.lower_bound(meas) && (run.stall[k] || meas.x_v.abs() < table[1].0),
        );
        c[7] += usize::from(e == 0.0);
    }
    println!(
        "M-STA LREAL synthetic {} points: {} samples, worst |du| = {worst:e}; sat+ sat- in out deadband zero-spool lower-bound zero-error = {c:?}",
        table.len(),
        rows.len()
    );
    assert!(worst == 0.0, "worst |du| = {worst:e} at {at}");
    c
}

#[test]
fn msta_lreal_covers_every_branch_on_synthetic_loops() {
    let Some(m) = Matiec::find() else { return };
    let deadband = [(0.0, 0.0), (0.05, 0.0), (0.4, 0.3), (1.0, 1.0)];
    let c = synthetic_case(
        &m,
        &deadband,
        sheet::MstaTuning {
            gamma_bar: 30.0,
            delta: 8.0,
            integral_window_m: 5e-4,
            error_unit_m: 1e-3,
            control_period_s: DT,
            adaptation: None,
        },
    );
    assert!(c.iter().all(|n| *n > 0), "a branch was never taken: {c:?}");
    let c = synthetic_case(
        &m,
        &[(0.0, 0.0), (1.0, 1.0)],
        sheet::MstaTuning {
            gamma_bar: 4.0,
            delta: 100.0,
            integral_window_m: 2e-4,
            error_unit_m: 1e-3,
            control_period_s: DT,
            adaptation: None,
        },
    );
    assert!(c[2] > 0 && c[3] > 0, "{c:?}");
}

// ---------- the PI benchmark ----------

fn pi_cases() -> Vec<(&'static str, &'static str, Scenario)> {
    vec![
        ("axis 2 TC1", "axis2_tc1", scenario("axis2_tc1", None)),
        ("axis 2 TC2", "axis2_tc2", scenario("axis2_tc2", None)),
        ("axis 3 TC3", "axis3_tc3", scenario("axis3_tc3", None)),
    ]
}

/// The sheet exporting `pi` (a PI scenario's controller) as the benchmark.
fn pi_sheet(preset: &str, pi: &Scenario, run: &RunResult) -> Sheet {
    let tuned = scenario(preset, Some(msta(4.0, 8.0, 2e-4)));
    sheet_of(&tuned, run, Some(&pi.controller))
}

#[test]
fn pi_lreal_is_bit_identical_to_sim_core_on_recorded_runs() {
    let Some(m) = Matiec::find() else { return };
    let (mut samples, mut worst_all) = (0, 0.0f64);
    for (label, preset, s) in pi_cases() {
        let run = record(&s);
        let sheet = pi_sheet(preset, &s, &run);
        let text = sheet::to_structured_text(&sheet);
        assert!(text.contains("FUNCTION_BLOCK FB_HYDROTUNE_PI"));
        let q = s.plant.sensors.position_resolution_m;
        let out = build(&m, &text, &pi_spec(), LREAL).run(&trace_rows(&run, q, pi_row));
        let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
        let (worst, at) = worst_difference(&column(&out, 0), &recorded);
        println!(
            "PI LREAL {label}: {} samples, worst |du| = {worst:e}",
            run.trace.len()
        );
        assert!(worst == 0.0, "{label}: worst |du| = {worst:e} at {at}");
        samples += run.trace.len();
        worst_all = worst_all.max(worst);
    }
    println!("PI LREAL total: {samples} samples, worst |du| = {worst_all:e}");
}

#[test]
fn pi_reset_and_a_changed_gain_are_seen() {
    let Some(m) = Matiec::find() else { return };
    let s = scenario("axis2_tc1", None);
    let run = record(&s);
    let sheet = pi_sheet("axis2_tc1", &s, &run);
    let text = sheet::to_structured_text(&sheet);
    let q = s.plant.sensors.position_resolution_m;
    let mut rows = trace_rows(&run, q, pi_row);
    let k = run.trace.iter().position(|x| x.t_s >= 5.0).expect("5 s");
    rows[k][3] = 1.0;
    let out = build(&m, &text, &pi_spec(), LREAL).run(&rows);
    let mut fresh = s
        .controller
        .build(&CoreDrive::from_plant(&s.plant))
        .expect("builds");
    let mut expected: Vec<f64> = run.trace[..k].iter().map(|x| x.u).collect();
    for x in &run.trace[k..] {
        expected.push(fresh.update(&measurement(x, q), &reference(x), s.sim.control_period_s));
    }
    let (worst, at) = worst_difference(&column(&out, 0), &expected);
    assert!(worst == 0.0, "RESET: worst |du| = {worst:e} at {at}");
    let ControllerConfig::Pi { kp, .. } = s.controller else {
        panic!("PI preset")
    };
    let broken = text.replace(
        &format!("KP : LREAL := {};", sheet::st::lit(kp)),
        &format!("KP : LREAL := {};", sheet::st::lit(kp * 1.001)),
    );
    assert_ne!(broken, text);
    let out = build(&m, &broken, &pi_spec(), LREAL).run(&trace_rows(&run, q, pi_row));
    let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
    let (worst, _) = worst_difference(&column(&out, 0), &recorded);
    println!("PI with K_p changed by 1e-3 (relative): worst |du| = {worst:e}");
    assert!(worst > 1e-9, "the comparison did not notice: {worst:e}");
}

// ---------- REAL (32-bit PLCs) ----------

#[test]
fn real_blocks_match_sim_cores_binary32_model() {
    let Some(m) = Matiec::find() else { return };
    let mut cases = 0;
    for (label, s) in msta_cases().into_iter().take(3) {
        let run = record(&s);
        let sheet = sheet_of(&s, &run, None);
        let text = sheet::to_structured_text_with(&sheet, REAL);
        let q = s.plant.sensors.position_resolution_m;
        let out = build(&m, &text, &msta_spec(), REAL).run(&trace_rows(&run, q, msta_row));
        let t = &sheet.tuning;
        let mut model = MstaF32::new(
            MstaConstants {
                gamma_bar: t.gamma_bar,
                delta: t.delta,
                integral_window_m: t.integral_window_m,
                error_unit_m: t.error_unit_m,
                period_s: t.control_period_s,
            },
            &CoreDrive::from_plant(&s.plant),
        );
        let f32_u: Vec<f64> = run
            .trace
            .iter()
            .map(|x| model.call(&measurement(x, q), &reference(x)) as f64)
            .collect();
        let (worst, at) = worst_difference(&column(&out, 0), &f32_u);
        let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
        let (vs_f64, _) = worst_difference(&column(&out, 0), &recorded);
        println!(
            "M-STA REAL {label}: {} samples, worst |du| vs the binary32 model = {worst:e}, vs sim-core's f64 = {vs_f64:e}",
            run.trace.len()
        );
        assert!(worst == 0.0, "{label}: worst |du| = {worst:e} at {at}");
        assert!(vs_f64 > 0.0, "REAL should round somewhere");
        cases += 1;
    }
    for (label, preset, s) in pi_cases() {
        let run = record(&s);
        let sheet = pi_sheet(preset, &s, &run);
        let text = sheet::to_structured_text_with(&sheet, REAL);
        let q = s.plant.sensors.position_resolution_m;
        let out = build(&m, &text, &pi_spec(), REAL).run(&trace_rows(&run, q, pi_row));
        let mut model = sim_core::control::single::build(
            &s.controller,
            &CoreDrive::from_plant(&s.plant),
            s.sim.control_period_s,
        )
        .expect("valid")
        .expect("pi has a binary32 model");
        let f32_u: Vec<f64> = run
            .trace
            .iter()
            .map(|x| model.update(&measurement(x, q), &reference(x), s.sim.control_period_s))
            .collect();
        let (worst, at) = worst_difference(&column(&out, 0), &f32_u);
        let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
        let (vs_f64, _) = worst_difference(&column(&out, 0), &recorded);
        println!(
            "PI REAL {label}: {} samples, worst |du| vs the binary32 model = {worst:e}, vs sim-core's f64 = {vs_f64:e}",
            run.trace.len()
        );
        assert!(worst == 0.0, "{label}: worst |du| = {worst:e} at {at}");
        cases += 1;
    }
    assert_eq!(cases, 6);
    let _ = PiF32::call; // the PI model is reached through single::build above
}

// ---------- sensor scaling ----------

#[test]
fn scale_block_turns_raw_signals_into_the_sensor_values() {
    let Some(m) = Matiec::find() else { return };
    let s = scenario("axis2_tc1_msta", None);
    let run = record(&s);
    let sheet = sheet_of(&s, &run, None);
    let c = sheet.sensors;
    assert_eq!(
        c.position_m_per_count,
        s.plant.sensors.position_resolution_m
    );
    let q = c.position_m_per_count;
    let ma = |p: f64| 4.0 + 16.0 * p / c.pressure_range_pa;
    let mut rows: Vec<Vec<f64>> = run
        .trace
        .iter()
        .map(|x| {
            vec![
                (x.x_m / q).round(),
                ma(x.p_a_pa),
                ma(x.p_b_pa),
                ma(x.p_s_pa),
                x.x_v * c.spool_volt_full_scale,
            ]
        })
        .collect();
    // A broken wire (0 mA) and a short (22 mA) on two extra cycles.
    rows.push(vec![0.0, 0.0, 12.0, 12.0, 0.0]);
    rows.push(vec![0.0, 12.0, 12.0, 22.0, 0.0]);
    let out = build(&m, &sheet::to_structured_text(&sheet), &scale_spec(), LREAL).run(&rows);
    let n = run.trace.len();
    let x_sensor: Vec<f64> = run.trace.iter().map(|x| quantise(x.x_m, q)).collect();
    let (wx, _) = worst_difference(&column(&out[..n], 0), &x_sensor);
    let p_ref = |i: usize| -> Vec<f64> {
        rows[..n]
            .iter()
            .map(|r| (r[i] - 4.0) / 16.0 * c.pressure_range_pa)
            .collect()
    };
    let p_true: Vec<f64> = run.trace.iter().map(|x| x.p_a_pa).collect();
    let (wp, _) = worst_difference(&column(&out[..n], 1), &p_ref(1));
    let (wp_true, _) = worst_difference(&column(&out[..n], 1), &p_true);
    let (ws, _) = worst_difference(&column(&out[..n], 3), &p_ref(3));
    let xv: Vec<f64> = rows[..n]
        .iter()
        .map(|r| r[4] / c.spool_volt_full_scale)
        .collect();
    let (wv, _) = worst_difference(&column(&out[..n], 4), &xv);
    println!(
        "SCALE LREAL: {n} samples; worst |dx| vs the sensor model = {wx:e} m, |dP_A| vs formula = {wp:e} Pa (vs the true pressure {wp_true:e} Pa), |dXV| = {wv:e}"
    );
    assert!(wx == 0.0 && wp == 0.0 && ws == 0.0 && wv == 0.0);
    assert!(wp_true < 1e-6 * c.pressure_range_pa);
    assert!(
        out[..n].iter().all(|r| r[5] == 0.0),
        "no fault on valid currents"
    );
    assert_eq!((out[n][5], out[n + 1][5]), (1.0, 1.0), "faults seen");
    // REAL compiles and scales too (binary32 rounding of the same formulas).
    let real = build(
        &m,
        &sheet::to_structured_text_with(&sheet, REAL),
        &scale_spec(),
        REAL,
    )
    .run(&rows[..n]);
    let (wr, _) = worst_difference(&column(&real, 0), &x_sensor);
    // The binary32 reference: the block's formulas on f32 values.
    let f32_of = |r: &Vec<f64>| -> [f64; 2] {
        let x = 0.0f32 + (r[0] as i64 as f32) * (q as f32);
        let p = ((r[1] as f32) - 4.0f32) / 16.0f32 * (c.pressure_range_pa as f32);
        [x as f64, p as f64]
    };
    let reference: Vec<[f64; 2]> = rows[..n].iter().map(f32_of).collect();
    let (wr32, _) = worst_difference(
        &column(&real, 0),
        &reference.iter().map(|v| v[0]).collect::<Vec<_>>(),
    );
    let (wp32, _) = worst_difference(
        &column(&real, 1),
        &reference.iter().map(|v| v[1]).collect::<Vec<_>>(),
    );
    println!(
        "SCALE REAL: {n} samples; worst |dx| vs the binary32 reference = {wr32:e} m, |dP_A| = {wp32:e} Pa; vs the f64 sensor model {wr:e} m"
    );
    assert!(wr32 == 0.0 && wp32 == 0.0);
    assert!(wr < 1e-6, "{wr:e}");
}

// ---------- the standard's names ----------

#[test]
fn identifiers_are_not_reserved_and_text_is_ascii() {
    let s = scenario("axis2_tc1_msta", None);
    let run = record(&s);
    let pi = scenario("axis2_tc1", None).controller;
    let sheet = sheet_of(&s, &run, Some(&pi));
    for o in [LREAL, REAL] {
        let blocks = sheet::st::blocks(&sheet, o);
        assert_eq!(blocks.len(), 3);
        for b in &blocks {
            let problems = name_problems(b);
            assert!(problems.is_empty(), "{}: {problems:?}", b.name);
        }
        let text = sheet::to_structured_text_with(&sheet, o);
        assert!(text.is_ascii());
    }
    // The REAL export states what binary32 does to this axis in the twin.
    let sp = sheet.single_precision.as_ref().expect("binary32 run");
    let real = sheet::to_structured_text_with(&sheet, REAL);
    let claim = format!("RMS error\n   {:.5} mm", sp.rms_error_m * 1e3);
    assert!(
        real.contains(&claim) && !real.contains("LREAL"),
        "{}",
        &real[..600]
    );
    assert!((sp.rms_error_m / sheet.metrics.rms_error_m - 1.0).abs() < 0.01);
    // The check itself catches the old export's local `EN`.
    let mut b = sheet::st::msta::block(&sheet, Precision::Lreal);
    if let Some((_, temps)) = b
        .sections
        .iter_mut()
        .find(|(s, _)| *s == sheet::st::Section::Temp)
    {
        temps[0].name = "EN";
    }
    assert_eq!(
        name_problems(&b),
        ["EN is reserved", "E_NORM is not declared"]
    );
}

/// `text` with every whole identifier `from` replaced by `to`.
fn rename(text: &str, from: &str, to: &str) -> String {
    let is_id = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut out = String::new();
    let mut rest = text;
    while let Some(k) = rest.find(from) {
        let before = rest[..k].chars().next_back().is_some_and(is_id)
            || (k == 0 && out.chars().next_back().is_some_and(is_id));
        let after = rest[k + from.len()..].chars().next().is_some_and(is_id);
        out.push_str(&rest[..k]);
        out.push_str(if before || after { from } else { to });
        rest = &rest[k + from.len()..];
    }
    out.push_str(rest);
    out
}

/// The ST text's blocks and what is wrong with their names.
fn st_problems(st: &str) -> (Vec<plc::keywords::Pou>, Vec<String>) {
    let pous = plc::keywords::pous(st).unwrap_or_else(|e| panic!("{e}\n{st}"));
    let problems = plc::keywords::problems(&pous);
    (pous, problems)
}

/// Every identifier the generator emits is none of IEC 61131-3's reserved
/// words (3rd edition, 2013: the keywords of Annex C, the IL operators and
/// the standard functions and function blocks; plc/keywords.rs lists them
/// with their source): block names, variable names, instance names and
/// their block types, formal parameters and members used in the bodies,
/// in the Structured Text and in the PLCopen XML (every `name` attribute
/// of a pou, variable or derived type, and the bodies), for every preset ×
/// the plain and the adaptive M-STA (with its PI benchmark and the
/// scaling block) × LREAL/REAL, and the identification experiment's block.
/// This supplements matiec, which compiles the same text in the tests
/// above and stays the judge: a lenient compiler takes e.g. `ON` or `REF`
/// as a name, another PLC's does not.
#[test]
fn no_emitted_identifier_is_an_iec_61131_3_keyword() {
    use plc::keywords::reserved;
    let mut distinct = std::collections::BTreeSet::new();
    let mut exports = 0;
    let mut plain_st = String::new();
    let mut adaptive_st = String::new();
    for preset in sim_core::presets::names() {
        let benchmark = if preset.starts_with("axis3") {
            "axis3_tc3"
        } else {
            "axis2_tc1"
        };
        let pi = scenario(benchmark, None).controller;
        for adapt in [false, true] {
            let c = if adapt {
                adaptive(4.0, 8.0, 2e-4)
            } else {
                msta(4.0, 8.0, 2e-4)
            };
            let s = scenario(preset, Some(c));
            let sheet = sheet_of(&s, &record(&s), Some(&pi));
            for o in [LREAL, REAL] {
                let what = format!("{preset}, adaptive {adapt}, {o:?}");
                let st = sheet::to_structured_text_with(&sheet, o);
                let (pous, problems) = st_problems(&st);
                assert!(problems.is_empty(), "{what}: {problems:?}");
                let expected = ["FB_HYDROTUNE_MSTA", "FB_HYDROTUNE_SCALE", "FB_HYDROTUNE_PI"];
                let found: Vec<&str> = pous.iter().map(|p| p.name.as_str()).collect();
                let lp4 = found.first() == Some(&"FB_HYDROTUNE_LP4");
                assert_eq!(lp4, adapt, "{what}: {found:?}");
                assert_eq!(&found[usize::from(lp4)..], expected, "{what}");
                // PLCopen: every name attribute, then the blocks it holds.
                let xml = sheet::to_plcopen_xml(&sheet, o);
                let doc = roxmltree::Document::parse(&xml).expect("PLCopen parses");
                let attrs: Vec<&str> = doc
                    .descendants()
                    .filter(|n| ["pou", "variable", "derived"].contains(&n.tag_name().name()))
                    .filter_map(|n| n.attribute("name"))
                    .collect();
                let bad: Vec<&&str> = attrs.iter().filter(|n| reserved(n)).collect();
                assert!(bad.is_empty(), "{what}: PLCopen names {bad:?}");
                let from_xml = plc::st_from_plcopen(&xml).expect("PLCopen to ST");
                let (xml_pous, problems) = st_problems(&from_xml);
                assert!(problems.is_empty(), "{what}, PLCopen: {problems:?}");
                let names = |ps: &[plc::keywords::Pou]| -> Vec<String> {
                    ps.iter()
                        .flat_map(|p| p.names().map(String::from))
                        .collect()
                };
                assert_eq!(
                    names(&xml_pous),
                    names(&pous),
                    "{what}: ST and PLCopen differ"
                );
                let upper: Vec<String> = attrs.iter().map(|a| a.to_ascii_uppercase()).collect();
                assert!(
                    names(&pous).iter().all(|n| upper.contains(n)),
                    "{what}: a name of the ST is no name attribute of the XML"
                );
                distinct.extend(names(&pous));
                exports += 2;
                if o == LREAL && *preset == "axis2_tc1" {
                    if adapt {
                        adaptive_st = st;
                    } else {
                        plain_st = st;
                    }
                }
            }
        }
    }
    let sc = scenario("axis3_tc3", None);
    let excite =
        web::excite::excitation_st(&sim_core::identify::excite::standard_program(&sc.plant));
    let (pous, problems) = st_problems(&excite);
    assert!(
        problems.is_empty() && pous.len() == 1,
        "HtExcite: {problems:?}"
    );
    distinct.extend(pous[0].names().map(String::from));
    println!(
        "{} distinct identifiers in {} ST/PLCopen exports and HtExcite: none reserved",
        distinct.len(),
        exports
    );

    // The check fails where it must: each of these words as a variable
    // (declared and used), as an instance of the filter block, and as a
    // block's name; and a keyword in a body that is not declared.
    for word in [
        "ON", "RETAIN", "CLASS", "METHOD", "REF", "THIS", "OVERLAP", "DATE", "TIME", "AT", "R_EDGE",
    ] {
        for (text, from, block) in [
            (&plain_st, "XV_ABS", "FB_HYDROTUNE_MSTA"),
            (&adaptive_st, "LP_POS", "FB_HYDROTUNE_MSTA"),
            (&plain_st, "FB_HYDROTUNE_PI", word),
        ] {
            let bad = rename(text, from, word);
            assert_ne!(&bad, text, "{from} not found");
            let (_, problems) = st_problems(&bad);
            let expected = format!("{block}: {word} is reserved");
            assert!(
                problems.contains(&expected),
                "{from} -> {word}: {problems:?}"
            );
        }
    }
    let bad = plain_st.replacen("ABS(", "ON(", 1);
    let (_, problems) = st_problems(&bad);
    assert_eq!(problems, ["FB_HYDROTUNE_MSTA: ON is not declared"]);
    let bad = rename(&adaptive_st, "DY", "OVERLAP");
    let (_, problems) = st_problems(&bad);
    assert!(
        problems.contains(&"FB_HYDROTUNE_LP4: OVERLAP is reserved".to_string()),
        "{problems:?}"
    );
}

/// Declared names that are reserved, and body identifiers that are neither
/// declared nor one of the few keywords and functions the bodies may use.
fn name_problems(b: &sheet::st::Block) -> Vec<String> {
    const BODY_WORDS: &[&str] = &[
        "IF",
        "THEN",
        "ELSIF",
        "ELSE",
        "END_IF",
        "WHILE",
        "DO",
        "END_WHILE",
        "AND",
        "OR",
        "NOT",
        "TRUE",
        "FALSE",
        "ABS",
        "SQRT",
        "EXPT",
        "MIN",
        "MAX",
        "DINT_TO_LREAL",
        "DINT_TO_REAL",
    ];
    let declared: Vec<&str> = b.vars().map(|(_, v)| v.name).collect();
    let mut problems: Vec<String> = std::iter::once(b.name)
        .chain(declared.iter().copied())
        .filter(|n| plc::keywords::reserved(n))
        .map(|n| format!("{n} is reserved"))
        .collect();
    for id in plc::keywords::identifiers(&b.body) {
        let known = declared.contains(&id.as_str()) || BODY_WORDS.contains(&id.as_str());
        let msg = format!("{id} is not declared");
        if !known && !problems.contains(&msg) {
            problems.push(msg);
        }
    }
    problems
}

// ---------- PLCopen TC6 XML ----------

/// The TC6 XML 2.01 schema (shared tools, outside the repository).
fn plcopen_schema() -> Option<std::path::PathBuf> {
    let dir = std::env::var_os("HYDROTUNE_SHARED_TOOLS")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/tools")
        });
    let xsd = dir.join("plcopen-tc6_xml_v201.xsd");
    let has_xmllint = std::process::Command::new("xmllint")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if xsd.is_file() && has_xmllint {
        Some(xsd)
    } else {
        plc::missing("xmllint and plcopen-tc6_xml_v201.xsd (HYDROTUNE_SHARED_TOOLS)")
    }
}

/// xmllint's verdict on a document: Ok, or its messages.
fn xmllint(xsd: &std::path::Path, xml: &str) -> Result<(), String> {
    let file = plc::fresh_dir("xml").join("project.xml");
    std::fs::write(&file, xml).expect("write xml");
    let out = std::process::Command::new("xmllint")
        .args(["--noout", "--schema"])
        .arg(xsd)
        .arg(&file)
        .output()
        .expect("runs xmllint");
    if out.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).into_owned())
    }
}

#[test]
fn plcopen_xml_validates_against_the_tc6_schema_and_a_mutation_does_not() {
    let Some(xsd) = plcopen_schema() else { return };
    let s = scenario("axis2_tc1_msta", None);
    let run = record(&s);
    let pi = scenario("axis2_tc1", None).controller;
    let sheet = sheet_of(&s, &run, Some(&pi));
    for o in [LREAL, REAL] {
        let xml = sheet::to_plcopen_xml(&sheet, o);
        assert!(xml.is_ascii());
        xmllint(&xsd, &xml).unwrap_or_else(|e| panic!("{o:?}: {e}"));
        assert_eq!(xml.matches("pouType=\"functionBlock\"").count(), 3);
    }
    let xml = sheet::to_plcopen_xml(&sheet, LREAL);
    // Mutations a schema must catch: an unknown type, a missing required
    // attribute, and elements in the wrong order.
    for (what, from, to) in [
        ("unknown type", "<LREAL/>", "<FLOAT64/>"),
        ("pouType missing", " pouType=\"functionBlock\"", ""),
        ("body before interface", "<interface>", "<body/><interface>"),
    ] {
        let bad = xml.replacen(from, to, 1);
        assert_ne!(bad, xml, "{what}");
        let err = xmllint(&xsd, &bad).expect_err(what);
        println!("xmllint on {what}: {}", err.lines().next().unwrap_or(""));
    }
}

#[test]
fn plcopen_blocks_compile_and_match_sim_core() {
    let Some(m) = Matiec::find() else { return };
    let s = scenario("axis2_tc1", None);
    let run = record(&s);
    let sheet = pi_sheet("axis2_tc1", &s, &run);
    let st = plc::st_from_plcopen(&sheet::to_plcopen_xml(&sheet, LREAL)).expect("parses");
    assert_eq!(st.matches("END_FUNCTION_BLOCK").count(), 3);
    let q = s.plant.sensors.position_resolution_m;
    // The PI from the XML on its own run.
    let out = build(&m, &st, &pi_spec(), LREAL).run(&trace_rows(&run, q, pi_row));
    let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
    let (worst_pi, _) = worst_difference(&column(&out, 0), &recorded);
    // The M-STA from the XML on an M-STA run.
    let ms = scenario("axis2_tc1_msta", None);
    let mrun = record(&ms);
    let mst = plc::st_from_plcopen(&sheet::to_plcopen_xml(&sheet_of(&ms, &mrun, None), LREAL))
        .expect("parses");
    let out = build(&m, &mst, &msta_spec(), LREAL).run(&trace_rows(&mrun, q, msta_row));
    let recorded: Vec<f64> = mrun.trace.iter().map(|x| x.u).collect();
    let (worst_msta, _) = worst_difference(&column(&out, 0), &recorded);
    println!(
        "PLCopen LREAL: PI {} samples worst |du| = {worst_pi:e}; M-STA {} samples worst |du| = {worst_msta:e}",
        run.trace.len(),
        mrun.trace.len()
    );
    assert!(worst_pi == 0.0 && worst_msta == 0.0);
    // REAL from the XML compiles too.
    let real = plc::st_from_plcopen(&sheet::to_plcopen_xml(&sheet, REAL)).expect("parses");
    m.compile(&real).expect("REAL PLCopen bodies compile");
}

// ---------- the identification experiment (issue #12) ----------

/// `HtExcite` (`hydrotune excite --format st`) compiled by iec2c and run
/// cycle by cycle at 1 kHz with the axis in mid-stroke: its command must be
/// the program's (REAL arithmetic: within 0.01 % command, one cycle's
/// slack at each piece boundary), `Finished` must rise at the end, and a
/// position outside the band must trip it to 0 %.
#[test]
fn excitation_block_compiles_with_matiec_and_plays_the_program() {
    let Some(m) = Matiec::find() else { return };
    use plc::Io::{Bool, Float};
    let sc = scenario("axis3_tc3", None);
    let program = sim_core::identify::excite::standard_program(&sc.plant);
    let st = web::excite::excitation_st(&program);
    let spec = BlockSpec {
        name: "HTEXCITE",
        inputs: vec![("RUN", Bool), ("CYCLES", Float), ("POSMM", Float)],
        outputs: vec![("CMDPCT", Float), ("FINISHED", Bool), ("TRIPPED", Bool)],
    };
    let driver = m
        .driver(&st, &spec, true)
        .unwrap_or_else(|e| panic!("{e}\n{st}"));
    let dt = 1e-3;
    let mid_mm = 1e3 * 0.5 * (program.band_m.0 + program.band_m.1);
    let n = (program.duration_s() / dt).round() as usize;
    let mut rows: Vec<Vec<f64>> = (0..n + 5).map(|_| vec![1.0, dt, mid_mm]).collect();
    let out = driver.run(&rows);
    let boundaries: Vec<f64> = program
        .pieces
        .iter()
        .scan(0.0, |t, p| {
            *t += p.duration_s();
            Some(*t)
        })
        .collect();
    let near_boundary = |t: f64| boundaries.iter().any(|b| (t - b).abs() < 1.5 * dt);
    let mut worst = (0.0f64, 0usize);
    for (k, o) in out.iter().enumerate().take(n) {
        let t = k as f64 * dt;
        if near_boundary(t) {
            continue;
        }
        let d = (o[0] - 100.0 * program.at(t)).abs();
        if d > worst.0 {
            worst = (d, k);
        }
    }
    eprintln!(
        "HtExcite over {n} cycles: worst |CmdPct − program| {:.2e} % at cycle {}",
        worst.0, worst.1
    );
    assert!(
        worst.0 < 0.01,
        "CmdPct off by {} % at cycle {}",
        worst.0,
        worst.1
    );
    assert_eq!(out[n + 2][1], 1.0, "Finished after the last piece");
    assert_eq!(out[n + 2][0], 0.0);
    // Leaving the band trips the block and holds the command at 0 %.
    rows.truncate(1000);
    rows[500][2] = 1e3 * program.band_m.1 + 1.0;
    let out = driver.run(&rows);
    assert_eq!((out[499][2], out[500][2], out[999][2]), (0.0, 1.0, 1.0));
    assert!(out[501..].iter().all(|o| o[0] == 0.0));
}

// ---------- the adaptive M-STA (issue #15) ----------

/// `FB_HYDROTUNE_MSTA` with gain adaptation: the plain block's outputs,
/// then ρ̂ per direction and the adaptation's gate.
fn adaptive_spec() -> BlockSpec {
    let mut s = msta_spec();
    s.outputs.extend([
        ("RHO_EXTEND", plc::Io::Float),
        ("RHO_RETRACT", plc::Io::Float),
        ("AD_STATE", plc::Io::Dint),
    ]);
    s
}

fn adaptive(gamma_bar: f64, delta: f64, window_m: f64) -> Value {
    let mut c = msta(gamma_bar, delta, window_m);
    c["adaptation"] = json!({});
    c
}

/// Two passes of the program on a true K_vA = `factor` × the data sheet's,
/// the compensator keeping the data sheet (so ρ̂ has something to learn).
fn record_off_sheet(s: &Scenario, factor: f64) -> RunResult {
    let drive = CoreDrive::from_plant(&s.plant);
    let mut t = s.clone();
    t.plant.valve.k_va *= factor;
    t.reference.repeat = 2;
    t.sim.duration_s = 2.0 * t.reference.pass_s();
    let r = sim_core::sim::run_with_drive(&t, drive, &RunOptions::default()).expect("runs");
    assert!(!r.trace_truncated && r.trace.len() == t.sim.steps());
    r
}

/// sim-core's adaptive controller replayed on the trace's measurements from
/// sample `from` on (a fresh instance there): u and ρ̂ [extend, retract].
fn replay(s: &Scenario, run: &RunResult, from: usize) -> Vec<(f64, [f64; 2])> {
    let drive = CoreDrive::from_plant(&s.plant);
    let mut c = s.controller.build(&drive).expect("builds");
    let q = s.plant.sensors.position_resolution_m;
    let dt = s.sim.control_period_s;
    run.trace[from..]
        .iter()
        .map(|x| {
            let u = c.update(&measurement(x, q), &reference(x), dt);
            (u, c.gain_correction().expect("adaptive"))
        })
        .collect()
}

fn adaptive_cases() -> Vec<(&'static str, Scenario, f64)> {
    vec![
        (
            "axis 2 TC1, K_vA -15 %",
            scenario("axis2_tc1", Some(adaptive(6.35, 4.6, 2.45e-4))),
            0.85,
        ),
        (
            "axis 3 TC3, K_vA +15 %",
            scenario("axis3_tc3", Some(adaptive(32.0, 14.1, 1.5e-4))),
            1.15,
        ),
    ]
}

#[test]
fn adaptive_msta_lreal_is_bit_identical_to_sim_core_and_learns_the_gain() {
    let Some(m) = Matiec::find() else { return };
    let (mut samples, mut worst_all) = (0, 0.0f64);
    for (label, s, factor) in adaptive_cases() {
        let run = record_off_sheet(&s, factor);
        let sheet = sheet_of(&s, &run, None);
        let text = sheet::to_structured_text(&sheet);
        assert!(text.contains("FUNCTION_BLOCK FB_HYDROTUNE_LP4"));
        let q = s.plant.sensors.position_resolution_m;
        let out = build(&m, &text, &adaptive_spec(), LREAL).run(&trace_rows(&run, q, msta_row));
        let expected = replay(&s, &run, 0);
        let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
        let (worst_u, at_u) = worst_difference(&column(&out, 0), &recorded);
        let rho = |k: usize| expected.iter().map(|e| e.1[k]).collect::<Vec<_>>();
        let (worst_up, at_up) = worst_difference(&column(&out, 5), &rho(0));
        let (worst_down, at_down) = worst_difference(&column(&out, 6), &rho(1));
        let last = out.last().expect("rows");
        let mut gates = [0usize; 5];
        for r in &out {
            gates[r[7] as usize] += 1;
        }
        println!(
            "adaptive M-STA LREAL {label}: {} samples, worst |du| = {worst_u:e} (sample {at_u}), \
             worst |d rho| = {worst_up:e} / {worst_down:e}; final rho {:.4} / {:.4}; \
             gates adapting hold-off closed low-excitation accelerating = {gates:?}",
            out.len(),
            last[5],
            last[6]
        );
        assert!(worst_u == 0.0, "{label}: |du| {worst_u:e} at {at_u}");
        assert!(worst_up == 0.0, "{label}: rho extend at {at_up}");
        assert!(worst_down == 0.0, "{label}: rho retract at {at_down}");
        for r in [last[5], last[6]] {
            assert!((r - factor).abs() < 0.05 * factor, "{label}: rho {r}");
        }
        assert!(
            gates[0] > 0 && gates[1] > 0 && gates[2] > 0 && gates[3] + gates[4] > 0,
            "{label}: a gate never acted: {gates:?}"
        );
        samples += out.len();
        worst_all = worst_all.max(worst_u);
    }
    println!("adaptive M-STA LREAL total: {samples} samples, worst |du| = {worst_all:e}");
}

#[test]
fn adaptive_msta_reset_returns_to_the_data_sheet_like_a_fresh_controller() {
    let Some(m) = Matiec::find() else { return };
    let (_, s, factor) = adaptive_cases().swap_remove(0);
    let run = record_off_sheet(&s, factor);
    let sheet = sheet_of(&s, &run, None);
    let q = s.plant.sensors.position_resolution_m;
    // Reset in the second pass, after ρ̂ has learned the gain.
    let k = run.trace.len() * 3 / 4;
    let mut rows = trace_rows(&run, q, msta_row);
    rows[k][7] = 1.0;
    let out = build(
        &m,
        &sheet::to_structured_text(&sheet),
        &adaptive_spec(),
        LREAL,
    )
    .run(&rows);
    let mut expected: Vec<f64> = run.trace[..k].iter().map(|x| x.u).collect();
    let fresh = replay(&s, &run, k);
    expected.extend(fresh.iter().map(|e| e.0));
    let (worst, at) = worst_difference(&column(&out, 0), &expected);
    println!(
        "adaptive M-STA RESET at sample {k}: rho {:.4} before, {:.4} after; worst |du| = {worst:e}",
        out[k - 1][5],
        out[k][5]
    );
    assert!(worst == 0.0, "worst |du| = {worst:e} at {at}");
    assert!((out[k - 1][5] - factor).abs() < 0.05 && out[k][5] == 1.0);
}

#[test]
fn a_changed_adaptation_constant_fails_the_comparison() {
    let Some(m) = Matiec::find() else { return };
    let (_, s, factor) = adaptive_cases().swap_remove(0);
    let run = record_off_sheet(&s, factor);
    let text = sheet::to_structured_text(&sheet_of(&s, &run, None));
    let from = "AD_T_A : LREAL := 1.0;";
    assert!(text.contains(from), "the time constant is declared");
    let broken = text.replace(from, "AD_T_A : LREAL := 1.001;");
    let q = s.plant.sensors.position_resolution_m;
    let out = build(&m, &broken, &adaptive_spec(), LREAL).run(&trace_rows(&run, q, msta_row));
    let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
    let (worst, _) = worst_difference(&column(&out, 0), &recorded);
    println!("adaptation time constant changed by 1e-3 (relative): worst |du| = {worst:e}");
    assert!(worst > 1e-9, "the comparison did not notice: {worst:e}");
}

#[test]
fn adaptive_plcopen_validates_and_its_bodies_match_sim_core() {
    let Some(m) = Matiec::find() else { return };
    let Some(xsd) = plcopen_schema() else { return };
    let (_, s, factor) = adaptive_cases().swap_remove(1);
    let run = record_off_sheet(&s, factor);
    let sheet = sheet_of(&s, &run, None);
    let xml = sheet::to_plcopen_xml(&sheet, LREAL);
    xmllint(&xsd, &xml).unwrap_or_else(|e| panic!("{e}"));
    assert!(xml.contains("<derived name=\"FB_HYDROTUNE_LP4\"/>"));
    assert_eq!(xml.matches("pouType=\"functionBlock\"").count(), 3);
    let st = plc::st_from_plcopen(&xml).expect("parses");
    let q = s.plant.sensors.position_resolution_m;
    let out = build(&m, &st, &adaptive_spec(), LREAL).run(&trace_rows(&run, q, msta_row));
    let recorded: Vec<f64> = run.trace.iter().map(|x| x.u).collect();
    let (worst, at) = worst_difference(&column(&out, 0), &recorded);
    println!(
        "adaptive PLCopen LREAL: {} samples, worst |du| = {worst:e}",
        out.len()
    );
    assert!(worst == 0.0, "worst |du| = {worst:e} at {at}");
    // REAL is refused rather than exported untested.
    let e = sheet
        .export_error(sheet::Format::Plcopen, REAL)
        .expect("REAL with adaptation is refused");
    assert_eq!(e.field, "precision");
    assert!(sheet.export_error(sheet::Format::Json, REAL).is_none());
}
