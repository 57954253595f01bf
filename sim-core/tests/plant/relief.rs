//! Relief and anti-cavitation valves (issue #14): cylinder-port reliefs cap
//! the chamber pressures of the two cases the issue found far above the
//! supply (a relay controller on the 24.6 t boom axis, an overrunning load),
//! at cracking + override when the relief's rated flow covers what the
//! piston pushes out; the energy they dissipate is ∫ Q·Δp; a supply relief
//! caps a pump supply; the scenario validates them.

use serde_json::{Value, json};
use sim_core::sim::{RunOptions, run};
use sim_core::{NoCatalog, Scenario, Simulation, presets};

fn scenario(d: Value) -> Scenario {
    Scenario::from_value(d, &NoCatalog).unwrap_or_else(|e| panic!("{e}"))
}

const CRACK_PA: f64 = 1.6e7;
const OVERRIDE_PA: f64 = 1.0e6;

fn relief(cracking: f64, override_pa: f64, rated_m3_s: f64, characteristic: &str) -> Value {
    json!({"cracking_pressure_pa": cracking, "override_pa": override_pa,
           "rated_flow_m3_s": rated_m3_s, "characteristic": characteristic})
}

/// Port reliefs A → T and B → T at 160 bar + 10 bar override, rated for
/// 200 l/min (more than either chamber can push out on these axes).
fn port_reliefs(characteristic: &str) -> Value {
    let r = relief(CRACK_PA, OVERRIDE_PA, 200.0 / 60_000.0, characteristic);
    json!({"port_a": r, "port_b": r})
}

/// The relay case: axis 2 (boom, M_eq up to 24.6 t) on TC1 with a
/// pure relay u = ±sgn(e), no compensator.
fn relay_axis2() -> Value {
    let mut d = presets::scenario_document("axis2_tc1").expect("preset");
    d["controller"] = json!({"kind": "smc1_e", "alpha": 1.0, "reaching_gain": 0.0,
                             "reaching_exponent": 0.0, "boundary_layer_m": 0.0,
                             "compensator": "none"});
    d
}

/// The overrunning load: axis 3 with 60 kN pulling the piston out,
/// the valve fully open P → A, then reversed (the cavitation test's case).
fn overrunning_axis3() -> Value {
    let mut d = presets::scenario_document("axis3_tc3").expect("preset");
    d["axis"]["load"] = json!({"kind": "mass", "mass_kg": 800.0, "gravity_force_n": -60_000.0});
    d["axis"]["fluid"] = json!({"beta_fluid_pa": 5.3e8, "air_fraction": 0.0});
    d["controller"] =
        json!({"kind": "open_loop", "command": [[0.0, 1.0], [0.15, -0.3], [0.3, 0.0]]});
    d["reference"] = json!({"kind": "segments", "start_m": 0.5,
                            "segments": [{"type": "dwell", "duration_s": 0.6}]});
    d["sim"] = json!({"duration_s": 0.6, "control_period_s": 1e-4, "initial_position_m": 0.5});
    d
}

/// Highest chamber pressure over every control instant, and the relief energy, of a run.
fn peak_and_energy(d: Value) -> (f64, f64) {
    let s = scenario(d);
    let r = run(&s, &RunOptions::default()).expect("run");
    (r.metrics.max_chamber_pressure_pa, r.metrics.relief_energy_j)
}

fn with_reliefs(mut d: Value, reliefs: Value) -> Value {
    d["axis"]["relief_valves"] = reliefs;
    d
}

#[test]
fn port_reliefs_cap_the_relay_case_on_the_boom_axis() {
    let (without, e0) = peak_and_energy(relay_axis2());
    eprintln!("relay, no relief: {:.1} bar", without * 1e-5);
    assert!(
        without > 2.5e7,
        "the case no longer over-pressurises: {without}"
    );
    assert_eq!(e0, 0.0);
    for c in ["linear", "quadratic"] {
        let (with, energy) = peak_and_energy(with_reliefs(relay_axis2(), port_reliefs(c)));
        eprintln!("relay, {c} reliefs: {:.1} bar, {energy:.0} J", with * 1e-5);
        assert!(with <= CRACK_PA + OVERRIDE_PA, "{c}: {with} Pa");
        assert!(energy > 0.0, "{c}: no energy dissipated");
    }
}

#[test]
fn port_reliefs_cap_the_overrunning_load() {
    let (without, _) = peak_and_energy(overrunning_axis3());
    eprintln!("overrunning, no relief: {:.1} bar", without * 1e-5);
    assert!(
        without > 2.5e7,
        "the case no longer over-pressurises: {without}"
    );
    let (with, energy) = peak_and_energy(with_reliefs(overrunning_axis3(), port_reliefs("linear")));
    eprintln!(
        "overrunning, reliefs: {:.1} bar, {energy:.0} J",
        with * 1e-5
    );
    assert!(with <= CRACK_PA + OVERRIDE_PA, "{with} Pa");
    assert!(energy > 0.0);
}

/// The plant's relief energy (integrated with the state) against ∫ Q(Δp)·Δp
/// dt from the chamber pressures at every 0.1 ms sample (trapezoid).
#[test]
fn relief_energy_is_the_integral_of_flow_times_pressure_drop() {
    let d = with_reliefs(overrunning_axis3(), port_reliefs("linear"));
    let s = scenario(d);
    let valve = s.plant.relief.port_a.expect("port relief");
    let dt = s.sim.control_period_s;
    let mut sim = Simulation::new(&s).expect("sim");
    let power = |sim: &Simulation| {
        let (p, t) = (sim.plant(), sim.plant().tank_pressure_pa());
        [p.p_a_pa(), p.p_b_pa()]
            .iter()
            .map(|&x| valve.flow_m3_s(x - t) * (x - t))
            .sum::<f64>()
    };
    let (mut quadrature, mut last) = (0.0, power(&sim));
    for _ in 0..s.sim.steps() {
        sim.step().expect("step");
        let now = power(&sim);
        quadrature += 0.5 * (last + now) * dt;
        last = now;
    }
    let plant = sim.plant().relief_energy_j();
    eprintln!("relief energy: plant {plant:.2} J, quadrature {quadrature:.2} J");
    assert!(quadrature > 1000.0, "relief hardly opened: {quadrature} J");
    assert!(
        (plant - quadrature).abs() < 0.02 * quadrature,
        "{plant} vs {quadrature}"
    );
}

/// A pump regulating to 200 bar behind a 160 bar supply relief: P_S stays
/// at cracking + override (the pump's surplus goes over the relief, less
/// than the relief's rated flow), and the surplus is dissipated.
#[test]
fn supply_relief_caps_a_pump_supply() {
    let pump_axis = |reliefs: Option<Value>| {
        let mut d = presets::scenario_document("axis3_tc3").expect("preset");
        d["axis"]["supply"] = json!({"kind": "pump", "set_pressure_pa": 2.0e7});
        if let Some(r) = reliefs {
            d["axis"]["relief_valves"] = r;
        }
        d
    };
    let peak_supply = |d: Value| {
        let s = scenario(d);
        let r = run(&s, &RunOptions::default()).expect("run");
        let p_s = r.trace.iter().map(|x| x.p_s_pa).fold(0.0, f64::max);
        (p_s, r.metrics.relief_energy_j)
    };
    let (without, e0) = peak_supply(pump_axis(None));
    // Pump D_P·ω_m = 4.8e-3 m³/s at full swivel: rated 300 l/min covers it.
    let r = relief(CRACK_PA, OVERRIDE_PA, 300.0 / 60_000.0, "linear");
    let (with, energy) = peak_supply(pump_axis(Some(json!({"supply": r}))));
    eprintln!(
        "pump P_S peak {:.1} bar without, {:.1} bar with relief ({energy:.0} J)",
        without * 1e-5,
        with * 1e-5
    );
    assert!(without > 1.9e7, "{without}");
    assert_eq!(e0, 0.0);
    assert!(with > CRACK_PA && with <= CRACK_PA + OVERRIDE_PA, "{with}");
    assert!(energy > 0.0);
}

/// A constant (ideal) source: a supply step above the relief's cracking
/// pressure is capped there.
#[test]
fn supply_relief_caps_a_supply_step_of_a_constant_source() {
    let mut d = presets::scenario_document("axis3_tc3").expect("preset");
    d["events"] = json!([{"t_s": 1.0, "kind": "supply_step", "pressure_pa": 2.5e7}]);
    let peak = |d: Value| {
        let r = run(&scenario(d), &RunOptions::default()).expect("run");
        r.trace.iter().map(|x| x.p_s_pa).fold(0.0, f64::max)
    };
    assert!((peak(d.clone()) - 2.5e7).abs() < 1.0);
    let d = with_reliefs(
        d,
        json!({"supply": relief(CRACK_PA, OVERRIDE_PA, 1e-3, "linear")}),
    );
    assert!((peak(d) - CRACK_PA).abs() < 1.0);
}

/// Anti-cavitation check valves feed the chamber an overrunning load
/// empties: the void that opens without them (0.22 l) shrinks to under
/// half. Not to zero: an atmospheric tank can push at most the ~1 bar
/// between tank and vapour pressure (less the cracking) through the valve.
#[test]
fn anti_cavitation_valves_refill_the_chamber_from_tank() {
    let largest_void = |d: Value| {
        let s = scenario(d);
        let mut sim = Simulation::new(&s).expect("sim");
        let mut v = 0.0f64;
        for _ in 0..s.sim.steps() {
            sim.step().expect("step");
            let (a, b) = sim.plant().void_volumes_m3();
            v = v.max(a).max(b);
        }
        v
    };
    let without = largest_void(overrunning_axis3());
    let check = relief(3e4, 2e5, 200.0 / 60_000.0, "linear");
    let with = largest_void(with_reliefs(
        overrunning_axis3(),
        json!({"anti_cavitation_a": check, "anti_cavitation_b": check}),
    ));
    eprintln!("largest void: {without:.3e} m³ without, {with:.3e} m³ with check valves");
    assert!(without > 1e-4, "{without}");
    assert!(with < 0.5 * without, "{with}");
}

fn error_of(reliefs: Value) -> String {
    let d = with_reliefs(
        presets::scenario_document("axis3_tc3").expect("preset"),
        reliefs,
    );
    match Scenario::from_value(d, &NoCatalog) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn relief_fields_are_validated_with_their_path_and_range() {
    let ok = relief(CRACK_PA, OVERRIDE_PA, 1e-3, "linear");
    let mut bad = ok.clone();
    bad["override_pa"] = json!(0.0);
    let e = error_of(json!({"port_a": bad}));
    assert!(
        e.contains("axis.relief_valves.port_a.override_pa") && e.contains("(0, 10000000]"),
        "{e}"
    );
    bad = ok.clone();
    bad["cracking_pressure_pa"] = json!(f64::MAX);
    let e = error_of(json!({"port_b": bad}));
    assert!(
        e.contains("axis.relief_valves.port_b.cracking_pressure_pa") && e.contains("1 … 1000 bar"),
        "{e}"
    );
    bad = ok.clone();
    bad["cracking_pressure_pa"] = json!(3e4);
    bad["characteristic"] = json!("cubic");
    let e = error_of(json!({"anti_cavitation_a": bad}));
    assert!(
        e.contains("anti_cavitation_a.characteristic") && e.contains("quadratic"),
        "{e}"
    );
    bad = ok.clone();
    bad["rated_flow_m3_s"] = json!(-1.0);
    let e = error_of(json!({"supply": bad}));
    assert!(e.contains("supply.rated_flow_m3_s"), "{e}");
    // Below the constant supply's 140 bar: the ideal source could not hold P_S.
    let e = error_of(json!({"supply": relief(1.0e7, OVERRIDE_PA, 1e-3, "linear")}));
    assert!(
        e.contains("axis.relief_valves.supply.cracking_pressure_pa"),
        "{e}"
    );
    // The message's bar value is rounded (210e5 Pa · 1e−5 is 210.00000000000003).
    let mut d = with_reliefs(
        presets::scenario_document("axis3_tc3").expect("preset"),
        json!({"supply": relief(1.0e7, OVERRIDE_PA, 1e-3, "linear")}),
    );
    d["axis"]["supply"] =
        json!({"kind": "constant", "pressure_pa": 2.1e7, "tank_pressure_pa": 0.0});
    let e = Scenario::from_value(d, &NoCatalog)
        .expect_err("below P_S")
        .to_string();
    assert!(e.contains("= 21000000 Pa (210 bar)"), "{e}");
    let e = error_of(json!({"port_c": ok}));
    assert!(e.contains("port_c"), "{e}");
}
