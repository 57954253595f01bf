//! Bad scenario input: one test per validation rule class, each checking the
//! error names the JSON path; and a property test that no document, random
//! or mutated from a valid one, makes parsing or a short run panic, and
//! that every valid scenario exports a document that validates back to it.

use proptest::prelude::*;
use serde_json::{Value, json};
use sim_core::params::ValveParams;
use sim_core::{NoCatalog, RunOptions, Scenario, ScenarioError, ValveResolver, presets, run};

fn base() -> Value {
    presets::scenario_document("axis2_tc1").expect("preset")
}

fn err(d: Value) -> ScenarioError {
    Scenario::from_value(d, &NoCatalog).expect_err("must be rejected")
}

fn edited(edit: impl FnOnce(&mut Value)) -> ScenarioError {
    let mut d = base();
    edit(&mut d);
    err(d)
}

#[test]
fn unknown_fields_are_rejected_with_their_path() {
    let e = edited(|d| d["axis"]["cylinder"]["bore_diameter"] = json!(0.1));
    assert_eq!(e.field, "axis.cylinder.bore_diameter");
    let e = edited(|d| d["sim"]["dt"] = json!(0.001));
    assert_eq!(e.field, "sim.dt");
    let e = edited(|d| d["controller"]["kp2"] = json!(1.0));
    assert!(e.field.starts_with("controller"), "{e}");
    let e = edited(|d| d["extra"] = json!(1));
    assert!(e.message.contains("extra"), "{e}");
}

/// Issue #17 item 11: a valve rated at essentially zero flow was accepted.
#[test]
fn a_valve_with_essentially_no_flow_is_rejected() {
    for q in [1e-12, 9.9e-7] {
        let e = edited(|d| d["axis"]["valve"]["rated_flow_m3_s"] = json!(q));
        assert_eq!(e.field, "axis.valve.rated_flow_m3_s", "{q}: {e}");
    }
    let mut d = base();
    d["axis"]["valve"]["rated_flow_m3_s"] = json!(sim_core::scenario::MIN_RATED_FLOW_M3_S);
    Scenario::from_value(d, &NoCatalog).expect("the floor itself is accepted");
}

#[test]
fn wrong_types_name_the_field() {
    let e = edited(|d| d["axis"]["cylinder"]["stroke_m"] = json!("0.5"));
    assert_eq!(e.field, "axis.cylinder.stroke_m");
    let e = edited(|d| d["axis"]["valve"]["flow_curve"] = json!([[0, 0], [1]]));
    assert!(e.field.starts_with("axis.valve.flow_curve"), "{e}");
    let e = edited(|d| d["events"] = json!({"t_s": 1}));
    assert_eq!(e.field, "events");
}

#[test]
fn missing_required_fields_are_named() {
    let e = edited(|d| {
        d["axis"]
            .as_object_mut()
            .map(|m| m.remove("supply"))
            .map(drop)
            .unwrap_or(())
    });
    assert!(e.field == "axis" && e.message.contains("supply"), "{e}");
    let e = edited(|d| {
        d["axis"]["valve"]
            .as_object_mut()
            .map(|m| m.remove("sigma"))
            .map(drop)
            .unwrap_or(())
    });
    assert_eq!(e.field, "axis.valve.sigma");
    let e = edited(|d| d["axis"]["load"] = json!({"kind": "mass"}));
    assert_eq!(e.field, "axis.load.mass_kg");
}

#[test]
fn out_of_range_numbers_name_field_and_range() {
    let cases: [(&[&str], Value, &str); 8] = [
        (&["axis", "valve", "sigma"], json!(0.0), "axis.valve.sigma"),
        (
            &["axis", "cylinder", "area_b_m2"],
            json!(0.02),
            "axis.cylinder.area_b_m2",
        ),
        (
            &["axis", "cylinder", "dead_volume_a_m3"],
            json!(-1.0),
            "axis.cylinder.dead_volume_a_m3",
        ),
        (
            &["axis", "fluid", "air_fraction"],
            json!(0.9),
            "axis.fluid.air_fraction",
        ),
        (
            &["axis", "supply", "pressure_pa"],
            json!(1e12),
            "axis.supply.pressure_pa",
        ),
        (
            &["axis", "friction", "coulomb_n"],
            json!(-5.0),
            "axis.friction.coulomb_n",
        ),
        (
            &["sim", "control_period_s"],
            json!(1.0),
            "sim.control_period_s",
        ),
        (
            &["axis", "valve", "dynamics", "delay_s"],
            json!(5.0),
            "axis.valve.dynamics.delay_s",
        ),
    ];
    for (path, value, field) in cases {
        let e = edited(|d| {
            let mut node = d;
            for p in &path[..path.len() - 1] {
                node = &mut node[*p];
            }
            node[path[path.len() - 1]] = value;
        });
        assert_eq!(e.field, field);
        assert!(
            e.message.contains('[') || e.message.contains('('),
            "range missing: {e}"
        );
    }
}

#[test]
fn non_finite_numbers_are_rejected() {
    // JSON cannot carry NaN; a number too large for f64 is a parse error.
    let text = serde_json::to_string(&base())
        .expect("json")
        .replace("\"stroke_m\":0.583", "\"stroke_m\":1e999");
    let e = Scenario::from_json(&text, &NoCatalog).expect_err("rejected");
    assert_eq!(e.field, "(document)");
}

#[test]
fn unknown_kinds_list_the_allowed_ones() {
    let e = edited(|d| d["axis"]["load"]["kind"] = json!("spring"));
    assert_eq!(e.field, "axis.load.kind");
    assert!(e.message.contains("boom"));
    let e = edited(|d| d["axis"]["supply"]["kind"] = json!("accumulator"));
    assert_eq!(e.field, "axis.supply.kind");
    let e = edited(|d| d["reference"] = json!({"kind": "preset", "name": "tc9"}));
    assert_eq!(e.field, "reference.name");
    let e = edited(|d| d["events"] = json!([{"t_s": 1.0, "kind": "quake"}]));
    assert_eq!(e.field, "events[0].kind");
    let e = edited(|d| d["controller"] = json!({"kind": "fuzzy"}));
    assert!(e.field.starts_with("controller"), "{e}");
}

#[test]
fn fields_of_another_kind_are_not_allowed() {
    let e = edited(|d| d["axis"]["supply"]["set_pressure_pa"] = json!(1e7));
    assert_eq!(e.field, "axis.supply.set_pressure_pa");
    let e = edited(|d| d["axis"]["load"]["gravity_force_n"] = json!(1.0));
    assert_eq!(e.field, "axis.load.gravity_force_n");
    let e = edited(|d| {
        d["events"] =
            json!([{"t_s": 1.0, "kind": "force_step", "force_n": 1.0, "frequency_hz": 2.0}])
    });
    assert_eq!(e.field, "events[0].frequency_hz");
}

#[test]
fn exclusive_alternatives_are_enforced() {
    let e = edited(|d| d["axis"]["valve"]["catalog_id"] = json!("rexroth-4wrte-10-v1-100l"));
    assert!(e.field.starts_with("axis.valve."), "{e}");
    let e = edited(|d| d["axis"]["cylinder"]["bore_m"] = json!(0.127));
    assert_eq!(e.field, "axis.cylinder");
    let e = edited(|d| d["axis"]["valve"]["deadband"] = json!(0.1));
    assert_eq!(e.field, "axis.valve.deadband");
}

#[test]
fn catalogue_ids_resolve_or_are_rejected() {
    struct Presets;
    impl ValveResolver for Presets {
        fn resolve_valve(&self, id: &str) -> Option<ValveParams> {
            presets::valve(id)
        }
    }
    let mut d = base();
    d["axis"]["valve"] = json!({"catalog_id": "rexroth-4wrte-10-v1-100l"});
    let s = Scenario::from_value(d.clone(), &Presets).expect("resolves");
    assert_eq!(s.plant.valve, presets::axis2().valve);
    assert_eq!(
        s.facts.valve_catalog_id.as_deref(),
        Some("rexroth-4wrte-10-v1-100l")
    );
    // Exported inline: the catalogue's parameters, not a link that could
    // resolve differently later.
    let exported = s.to_document();
    assert!(exported["axis"]["valve"].get("catalog_id").is_none());
    assert_round_trip(&s);
    let e = Scenario::from_value(d, &NoCatalog).expect_err("unknown here");
    assert_eq!(e.field, "axis.valve.catalog_id");
}

#[test]
fn inconsistent_values_are_rejected() {
    // Reference outside the stroke, an open repeated program, a bad flow
    // curve, an event after the end, a boom whose triangle breaks, a wrong schema.
    let e = edited(
        |d| d["reference"] = json!({"kind": "segments", "start_m": 0.1, "segments": [{"type": "quintic", "to_m": 0.9, "duration_s": 2.0}]}),
    );
    assert_eq!(e.field, "reference.segments[0].to_m");
    let e = edited(
        |d| d["reference"] = json!({"kind": "segments", "start_m": 0.1, "repeat": 3, "segments": [{"type": "quintic", "to_m": 0.3, "duration_s": 2.0}]}),
    );
    assert_eq!(e.field, "reference.repeat");
    let e = edited(|d| {
        d["axis"]["valve"]["flow_curve"] = json!([[0.0, 0.0], [0.5, 0.6], [0.4, 0.7], [1.0, 1.0]])
    });
    assert_eq!(e.field, "axis.valve.flow_curve");
    let e = edited(|d| d["events"] = json!([{"t_s": 99.0, "kind": "force_step", "force_n": 1.0}]));
    assert_eq!(e.field, "events[0].t_s");
    let e = edited(|d| d["axis"]["load"]["l_cd_min_m"] = json!(0.5));
    assert_eq!(e.field, "axis.load.l_cd_min_m");
    let e = edited(|d| d["schema"] = json!("hydrotune.scenario/2"));
    assert_eq!(e.field, "schema");
    let e = edited(|d| d["sim"]["initial_position_m"] = json!(0.6));
    assert_eq!(e.field, "sim.initial_position_m");
}

#[test]
fn controller_parameters_are_validated_under_controller() {
    let e = edited(|d| d["controller"]["kf_pos"] = json!(0.0));
    assert!(
        e.field.starts_with("controller") && e.field.contains("kf_pos"),
        "{e}"
    );
}

#[test]
fn events_and_alternative_forms_are_accepted() {
    let mut d = base();
    d["axis"]["cylinder"] = json!({"bore_m": 0.127, "rod_m": 0.063, "stroke_m": 0.583,
                                   "dead_volume_a_m3": 0.0011, "dead_volume_b_m3": 0.0005});
    d["axis"]["supply"] = json!({"kind": "pump", "set_pressure_pa": 1.29e7});
    d["events"] = json!([
        {"t_s": 2.0, "kind": "force_step", "force_n": 5000.0},
        {"t_s": 3.0, "kind": "force_ramp", "force_n": -2000.0, "duration_s": 1.0},
        {"t_s": 4.0, "kind": "mass_change", "factor": 1.5},
        {"t_s": 5.0, "kind": "supply_step", "pressure_pa": 1.1e7},
        {"t_s": 6.0, "kind": "supply_ripple", "amplitude_pa": 5e5, "frequency_hz": 3.0}
    ]);
    d["axis"]["cylinder"]["rated_pressure_pa"] = json!(2.5e7);
    // Relief valves (issue #14) survive the export round trip.
    d["axis"]["relief_valves"] = json!({
        "supply": {"cracking_pressure_pa": 1.6e7, "override_pa": 1e6, "rated_flow_m3_s": 0.005},
        "port_a": {"cracking_pressure_pa": 2.0e7, "override_pa": 2e6, "rated_flow_m3_s": 0.002,
                   "characteristic": "quadratic"},
        "anti_cavitation_b": {"cracking_pressure_pa": 3e4, "override_pa": 2e5, "rated_flow_m3_s": 0.002}
    });
    let s = Scenario::from_value(d, &NoCatalog).unwrap_or_else(|e| panic!("{e}"));
    assert!(s.plant.relief.port_a.is_some() && s.plant.relief.port_b.is_none());
    assert_eq!(s.facts.cylinder_rated_pressure_pa, Some(2.5e7));
    assert_round_trip(&s);
    assert!(
        (s.plant.cylinder.area_a_m2 - std::f64::consts::FRAC_PI_4 * 0.127f64.powi(2)).abs() < 1e-12
    );
    assert_eq!(s.events.len(), 5);
    let r = run(
        &s,
        &RunOptions {
            trace_every: 1,
            max_samples: 20_000,
        },
    )
    .expect("runs");
    assert!(
        r.trace
            .iter()
            .all(|x| x.values().iter().all(|v| v.is_finite()))
    );
    // The pump regulator holds the supply within 10 % of its set pressure before the step.
    let ps: Vec<f64> = r
        .trace
        .iter()
        .filter(|x| x.t_s < 5.0)
        .map(|x| x.p_s_pa)
        .collect();
    assert!(
        ps.iter().all(|p| (p / 1.29e7 - 1.0).abs() < 0.1),
        "P_S {:?}",
        ps.iter()
            .fold((f64::MAX, f64::MIN), |a, &p| (a.0.min(p), a.1.max(p)))
    );
}

// ------------------------------------------------------------ export

/// The exported document validates back to the same scenario (the valve
/// always inline, so only its catalogue id is not carried over), through
/// JSON text as a user would save it.
fn assert_round_trip(s: &Scenario) {
    let text = s.to_document().to_string();
    let back = Scenario::from_json(&text, &NoCatalog)
        .unwrap_or_else(|e| panic!("exported document rejected: {e}\n{text}"));
    let mut expected = s.clone();
    expected.facts.valve_catalog_id = None;
    assert_eq!(back, expected, "{text}");
}

#[test]
fn every_preset_exports_the_scenario_it_simulates() {
    for name in presets::names() {
        let s = Scenario::from_value(presets::scenario_document(name).unwrap(), &NoCatalog)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_round_trip(&s);
        let doc = s.to_document();
        assert_eq!(
            doc["reference"],
            json!({"kind": "preset", "name": &name[6..9]})
        );
    }
}

/// `sim.integrator` (issue #14): a document without it (every stored
/// scenario written before the exponential step was the default) reads as
/// the default, the exponential step, and exports without it; one saying
/// `"rk4"` keeps the reference method through the round trip; one saying
/// `"exponential"` reads as the default.
#[test]
fn the_integrator_is_exported_only_when_not_the_default() {
    use sim_core::plant::Integrator;
    let s = Scenario::from_value(base(), &NoCatalog).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.sim.numerics.integrator, Integrator::Exponential);
    assert!(s.to_document()["sim"].get("integrator").is_none());
    let mut d = base();
    d["sim"]["integrator"] = json!("rk4");
    let s = Scenario::from_value(d, &NoCatalog).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.sim.numerics.integrator, Integrator::Rk4);
    assert_eq!(s.to_document()["sim"]["integrator"], json!("rk4"));
    assert_round_trip(&s);
    let mut d = base();
    d["sim"]["integrator"] = json!("exponential");
    let s = Scenario::from_value(d, &NoCatalog).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.sim.numerics.integrator, Integrator::Exponential);
    assert_round_trip(&s);
}

#[test]
fn defaults_are_written_out_and_alternative_forms_normalised() {
    let mut d = base();
    d["sim"] = json!({});
    d["axis"]["friction"] = json!({});
    d["axis"]["valve"]["deadband"] = json!(0.1);
    d["axis"]["valve"]
        .as_object_mut()
        .unwrap()
        .remove("flow_curve");
    d["axis"]["valve"]["dynamics"] = json!({"omega1_rad_s": 600.0, "zeta": 0.7,
        "slew_per_s": 15.0, "delay_s": 0.001, "order": "second_order"});
    d["axis"]["load"] = json!({"kind": "mass", "mass_kg": 500.0, "incline_deg": 30.0});
    d["reference"] = json!({"kind": "segments", "start_m": 0.1, "repeat": 2, "segments": [
        {"type": "quintic", "to_m": 0.3, "max_velocity_m_s": 0.2},
        {"type": "dwell", "duration_s": 0.5},
        {"type": "quintic", "to_m": 0.1, "duration_s": 2.0}]});
    d["events"] = json!([{"t_s": 1.0, "kind": "mass_change", "mass_kg": 750.0}]);
    let s = Scenario::from_value(d, &NoCatalog).unwrap_or_else(|e| panic!("{e}"));
    assert_round_trip(&s);
    let doc = s.to_document();
    assert_eq!(doc["sim"]["control_period_s"], json!(0.001));
    assert_eq!(doc["sim"]["duration_s"], json!(s.reference.duration_s()));
    assert_eq!(doc["axis"]["friction"]["tanh_gain_s_m"], json!(2000.0));
    // 1.875·|Δx|/v = 1.875 s, written as a duration (tolerance: Δx = 0.3 − 0.1 in binary).
    let move_s = doc["reference"]["segments"][0]["duration_s"]
        .as_f64()
        .unwrap();
    assert!((move_s - 1.875).abs() < 1e-12, "{move_s}");
    assert_eq!(doc["events"][0]["factor"], json!(1.5));
    assert!(
        doc["axis"]["valve"]["dynamics"]
            .get("omega2_rad_s")
            .is_none()
    );
}

// ------------------------------------------------------------ property tests

fn leaf() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        any::<f64>()
            .prop_filter("finite", |f| f.is_finite())
            .prop_map(|f| json!(f)),
        (-1.0e3..1.0e3f64).prop_map(|f| json!(f)),
        any::<i64>().prop_map(Value::from),
        "[a-z_]{0,12}".prop_map(Value::from),
    ]
}

fn any_json() -> impl Strategy<Value = Value> {
    leaf().prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::btree_map("[a-z_]{1,10}", inner, 0..6)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

/// Every leaf's path in a document.
fn leaves(v: &Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Object(m) => m.iter().for_each(|(k, c)| {
            path.push(k.clone());
            leaves(c, path, out);
            path.pop();
        }),
        Value::Array(a) => a.iter().enumerate().for_each(|(i, c)| {
            path.push(format!("#{i}"));
            leaves(c, path, out);
            path.pop();
        }),
        _ => out.push(path.clone()),
    }
}

fn replace(v: &mut Value, path: &[String], new: Value) {
    let mut node = v;
    for p in path {
        node = match p.strip_prefix('#') {
            Some(i) => &mut node[i.parse::<usize>().unwrap_or(0)],
            None => &mut node[p.as_str()],
        };
    }
    *node = new;
}

/// Parse; if valid, run a short simulation: must never panic.
fn exercise(mut d: Value) {
    if let Some(Value::Object(sim)) = d.as_object_mut().and_then(|m| m.get_mut("sim")) {
        sim.insert("duration_s".into(), json!(0.03));
    }
    if let Ok(s) = Scenario::from_value(d, &NoCatalog) {
        assert_round_trip(&s);
        let _ = run(
            &s,
            &RunOptions {
                trace_every: 1,
                max_samples: 10,
            },
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn random_json_never_panics(v in any_json()) {
        let _ = Scenario::from_value(v.clone(), &NoCatalog);
        let _ = Scenario::from_json(&v.to_string(), &NoCatalog);
    }

    #[test]
    fn mutated_valid_documents_never_panic(picks in prop::collection::vec((any::<prop::sample::Index>(), leaf()), 1..4)) {
        let mut d = base();
        for (idx, new) in picks {
            let mut all = Vec::new();
            leaves(&d, &mut Vec::new(), &mut all);
            if all.is_empty() { break; }
            let path = all[idx.index(all.len())].clone();
            replace(&mut d, &path, new);
        }
        exercise(d);
    }

    #[test]
    fn scaled_numbers_never_panic(path_idx in any::<prop::sample::Index>(), scale in prop_oneof![Just(0.0), Just(-1.0), Just(1e-6), Just(1e6), 0.01..100.0f64]) {
        let mut d = base();
        let mut all = Vec::new();
        leaves(&d, &mut Vec::new(), &mut all);
        let path = all[path_idx.index(all.len())].clone();
        let mut node = &d;
        for p in &path {
            node = match p.strip_prefix('#') { Some(i) => &node[i.parse::<usize>().unwrap_or(0)], None => &node[p.as_str()] };
        }
        if let Some(x) = node.as_f64() {
            replace(&mut d, &path, json!(x * scale));
            exercise(d);
        }
    }
}

/// Issue #11: a program move can be given at a velocity limit; its duration
/// is then 1.875·|Δx|/v and its peak speed the limit.
#[test]
fn a_move_at_a_velocity_limit_peaks_at_that_speed() {
    let mut d = base();
    d["reference"] = json!({"kind": "segments", "start_m": 0.05, "segments": [
        {"type": "dwell", "duration_s": 1.0},
        {"type": "quintic", "to_m": 0.35, "max_velocity_m_s": 0.1},
        {"type": "dwell", "duration_s": 1.0}]});
    d["sim"] = json!({});
    let sc = Scenario::from_value(d, &NoCatalog).expect("valid");
    let move_s = sc.reference.segments[1].duration_s();
    assert!((move_s - 1.875 * 0.3 / 0.1).abs() < 1e-12, "{move_s}");
    let peak = (0..=10_000)
        .map(|i| {
            sc.reference
                .sample(1.0 + move_s * i as f64 / 10_000.0)
                .v_m_s
        })
        .fold(0.0f64, f64::max);
    assert!((peak - 0.1).abs() < 1e-6, "peak {peak} m/s");
    assert!((sc.sim.duration_s - (2.0 + move_s)).abs() < 1e-12);
    let e = edited(|d| {
        d["reference"] = json!({"kind": "segments", "start_m": 0.1, "segments": [
        {"type": "quintic", "to_m": 0.1, "max_velocity_m_s": 0.1}]})
    });
    assert_eq!(e.field, "reference.segments[0].max_velocity_m_s");
    let e = edited(|d| {
        d["reference"] = json!({"kind": "segments", "start_m": 0.1, "segments": [
        {"type": "quintic", "to_m": 0.2, "max_velocity_m_s": 0.1, "duration_s": 2.0}]})
    });
    assert_eq!(e.field, "reference.segments[0].max_velocity_m_s");
    let e = edited(|d| {
        d["reference"] = json!({"kind": "segments", "start_m": 0.1, "segments": [
        {"type": "quintic", "to_m": 0.2}]})
    });
    assert_eq!(e.field, "reference.segments[0].duration_s");
}
