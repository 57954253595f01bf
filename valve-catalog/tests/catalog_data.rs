//! Checks of the built-in data: every entry validates, derived K_vA agrees
//! with the rated flow, the seed's four test-bench valves carry the seed's
//! dynamics, the resolver works, and search filters as documented.

use std::f64::consts::PI;

use sim_core::ValveResolver;
use sim_core::params::ValveOrder;
use valve_catalog::model::{Characteristic, DpBasis, ValveClass};
use valve_catalog::{Catalog, ValveFilter};

const SEED_IDS: [&str; 4] = [
    "rexroth-4wrke-10-e1-100l",
    "rexroth-4wrte-10-v1-100l",
    "rexroth-4wree-10-v50",
    "rexroth-4wree-6-v32",
];

/// Linear interpolation of the catalogue's flow curve at 0 ≤ u ≤ 1 (kept
/// local so this test does not depend on sim-core's evaluator).
fn curve_at(points: &[(f64, f64)], u: f64) -> f64 {
    for w in points.windows(2) {
        let ((u0, f0), (u1, f1)) = (w[0], w[1]);
        if u >= u0 && u <= u1 {
            return f0 + (f1 - f0) * (u - u0) / (u1 - u0);
        }
    }
    f64::NAN
}

/// Issue #17 item 11: a user valve rated at essentially zero flow was accepted.
#[test]
fn a_valve_with_essentially_no_flow_is_rejected() {
    let cat = Catalog::load_builtin().unwrap();
    let mut e = cat.valves().next().unwrap().entry.clone();
    e.rated_flow_l_min.value = 1e-9;
    let err = valve_catalog::validate::validate_entry(&e, &cat.known_sources()).unwrap_err();
    assert_eq!(err.field, "rated_flow_l_min.value", "{err}");
    e.rated_flow_l_min.value = 0.06;
    valve_catalog::validate::validate_entry(&e, &cat.known_sources()).expect("the floor itself");
}

#[test]
fn builtin_data_loads_and_every_entry_validates() {
    let cat = Catalog::load_builtin().expect("built-in data must validate");
    assert!(cat.len() >= 16, "only {} valves", cat.len());
    let others = cat
        .valves()
        .filter(|v| !SEED_IDS.contains(&v.entry.id.as_str()))
        .count();
    assert!(others >= 12, "only {others} valves besides the seed's four");
}

#[test]
fn derived_k_va_reproduces_rated_flow_at_rated_edge_drop() {
    for v in Catalog::builtin().valves() {
        let e = &v.entry;
        let dp_edge_pa = match e.rated_dp_basis.value {
            DpBasis::PerEdge => e.rated_dp_bar.value * 1e5,
            DpBasis::TotalValve => e.rated_dp_bar.value * 1e5 / 2.0,
        };
        let q_rated = e.rated_flow_l_min.value / 60_000.0;
        let p = &v.derived.params;
        let f1 = curve_at(&p.flow_curve.points, 1.0);
        let q = p.k_va * f1 * dp_edge_pa.sqrt();
        assert!(
            (q / q_rated - 1.0).abs() < 1e-12,
            "{}: {q} vs {q_rated}",
            e.id
        );
        assert!(
            p.k_va > 1e-8 && p.k_va < 1e-3,
            "{}: implausible K_vA {}",
            e.id,
            p.k_va
        );
    }
}

#[test]
fn four_wrte_k_va_matches_hand_calculation() {
    // 100 l/min at 5 bar per edge: 1.6667e-3 m³/s / sqrt(5e5 Pa) = 2.357e-6.
    let p = Catalog::builtin()
        .resolve_valve("rexroth-4wrte-10-v1-100l")
        .unwrap();
    assert!((p.k_va - 2.357_022_6e-6).abs() < 1e-12, "{}", p.k_va);
    assert_eq!(p.sigma, 0.5);
}

#[test]
fn seed_valves_carry_table_a5_and_4_27_4_28() {
    let cat = Catalog::builtin();
    let expect = [
        (SEED_IDS[0], 150.0, 220.0, 1.0, 15.0),
        (SEED_IDS[1], 150.0, 220.0, 0.6, 15.0),
        (SEED_IDS[2], 120.0, 138.0, 0.6, 24.0),
        (SEED_IDS[3], 90.0, 200.0, 0.6, 24.0),
    ];
    for (id, w1, w2, zeta, slew) in expect {
        let d = cat
            .resolve_valve(id)
            .unwrap_or_else(|| panic!("{id} missing"))
            .dynamics;
        assert!((d.omega1_rad_s - w1 * PI).abs() < 1e-9, "{id} omega1");
        assert!((d.omega2_rad_s - w2 * PI).abs() < 1e-9, "{id} omega2");
        assert_eq!(d.zeta, zeta, "{id} zeta");
        assert_eq!(d.slew_per_s, slew, "{id} slew");
        assert_eq!(d.delay_s, 0.021, "{id} delay");
        assert_eq!(d.order, ValveOrder::ThirdOrder);
    }
}

#[test]
fn four_wrke_deadband_is_fifteen_percent() {
    let p = Catalog::builtin().resolve_valve(SEED_IDS[0]).unwrap();
    let pts = &p.flow_curve.points;
    assert_eq!(curve_at(pts, 0.15), 0.0);
    assert_eq!(curve_at(pts, 0.1), 0.0);
    // The seed: a 25 % command gives effectively about 10 % opening.
    let f = curve_at(pts, 0.25);
    assert!(
        (f - 0.1 / 0.85).abs() < 1e-12 && f > 0.09 && f < 0.13,
        "f(0.25) = {f}"
    );
}

#[test]
fn flow_curves_are_monotone_from_origin_to_one() {
    for v in Catalog::builtin().valves() {
        let pts = &v.derived.params.flow_curve.points;
        assert_eq!(pts.first(), Some(&(0.0, 0.0)), "{}", v.entry.id);
        assert_eq!(pts.last(), Some(&(1.0, 1.0)), "{}", v.entry.id);
        for w in pts.windows(2) {
            assert!(
                w[1].0 > w[0].0 && w[1].1 >= w[0].1,
                "{}: {:?}",
                v.entry.id,
                w
            );
        }
    }
}

#[test]
fn progressive_valves_get_the_documented_estimated_shape() {
    let v = Catalog::builtin().get("rexroth-4wree-10-v50").unwrap();
    assert!(v.derived.flow_curve.estimated);
    let f = curve_at(&v.derived.params.flow_curve.points, 0.5);
    assert!(
        (f - (0.4067 * 0.5 + 0.5933 * 0.125)).abs() < 1e-12,
        "f(0.5) = {f}"
    );
}

#[test]
fn estimates_are_flagged_and_dynamics_of_others_are_derived() {
    let cat = Catalog::builtin();
    let d661 = cat.get("moog-d661-5628c").unwrap();
    // 1 / (6.5 ms - 1 ms class delay)
    assert!((d661.derived.slew_per_s.value - 1.0 / 0.0055).abs() < 1e-9);
    assert!(d661.derived.slew_per_s.method.contains("step-0-100"));
    let d136 = cat.get("moog-d136-001-008").unwrap();
    assert!(d136.derived.omega1_rad_s.method.contains("phase-90"));
    assert!(
        (d136.derived.model_phase_90_hz - 60.0).abs() < 1e-6,
        "{}",
        d136.derived.model_phase_90_hz
    );
    let seed = cat.get("rexroth-4wrte-10-v1-100l").unwrap();
    assert!(!seed.derived.omega1_rad_s.estimated && !seed.derived.slew_per_s.estimated);
    let wrpeh = cat.get("rexroth-4wrpeh-6-c-40l").unwrap();
    assert!(wrpeh.derived.omega1_rad_s.estimated);
    assert!(
        cat.list()
            .iter()
            .find(|s| s.id == wrpeh.entry.id)
            .unwrap()
            .has_estimates
    );
}

#[test]
fn seed_valves_agree_with_sim_core_bench_presets() {
    // The plant helper's presets build the same four valves inline; a
    // scenario with catalog_id must simulate the same valve.
    for id in SEED_IDS {
        let ours = Catalog::builtin().resolve_valve(id).unwrap();
        let theirs = sim_core::presets::valve(id).unwrap();
        assert!((ours.k_va / theirs.k_va - 1.0).abs() < 1e-12, "{id} k_va");
        assert_eq!(ours.sigma, theirs.sigma, "{id}");
        assert_eq!(ours.dynamics, theirs.dynamics, "{id}");
        for u in [0.05, 0.1, 0.15, 0.2, 0.35, 0.5, 0.77, 1.0] {
            let (a, b) = (ours.flow_curve.eval(u), theirs.flow_curve.eval(u));
            assert!((a - b).abs() < 1e-12, "{id} f({u}) {a} vs {b}");
        }
    }
}

#[test]
fn every_valve_passes_sim_core_validation() {
    for v in Catalog::builtin().valves() {
        let p = &v.derived.params;
        p.flow_curve
            .validate("flow_curve")
            .unwrap_or_else(|e| panic!("{}: {e}", v.entry.id));
        assert!(p.flow_curve.secant_gain(0.5) > 0.0);
    }
}

#[test]
fn resolver_returns_none_for_unknown_ids() {
    assert!(Catalog::builtin().resolve_valve("no-such-valve").is_none());
}

#[test]
fn search_filters_by_each_criterion() {
    let cat = Catalog::builtin();
    let all = cat.list().len();
    let moog = cat.search(&ValveFilter {
        manufacturer: Some("moog".into()),
        ..Default::default()
    });
    assert!(!moog.is_empty() && moog.iter().all(|s| s.manufacturer == "Moog"));
    let ng6 = cat.search(&ValveFilter {
        size: Some("6".into()),
        ..Default::default()
    });
    assert!(ng6.iter().any(|s| s.id == "rexroth-4wree-6-v32"));
    assert!(ng6.iter().all(|s| s.size == "NG6"));
    let range = ValveFilter {
        min_rated_flow_l_min: Some(50.0),
        max_rated_flow_l_min: Some(100.0),
        ..Default::default()
    };
    let mid = cat.search(&range);
    assert!(
        mid.iter()
            .all(|s| (50.0..=100.0).contains(&s.rated_flow_l_min))
            && !mid.is_empty()
    );
    let asym = cat.search(&ValveFilter {
        symmetric: Some(false),
        ..Default::default()
    });
    assert!(asym.iter().all(|s| s.sigma == 0.5) && asym.iter().any(|s| s.id == SEED_IDS[1]));
    let sym = cat.search(&ValveFilter {
        symmetric: Some(true),
        ..Default::default()
    });
    assert_eq!(sym.len() + asym.len(), all);
    let prog = cat.search(&ValveFilter {
        characteristic: Some(Characteristic::Progressive),
        ..Default::default()
    });
    assert_eq!(prog.len(), 2);
    let servo = cat.search(&ValveFilter {
        class: Some(ValveClass::TwoStageServo),
        ..Default::default()
    });
    assert_eq!(servo.len(), 2);
}

#[test]
fn detail_resolves_cited_sources() {
    let cat = Catalog::builtin();
    let d = cat.detail("rexroth-4wrte-10-v1-100l").unwrap();
    let ids: Vec<&str> = d.sources.iter().map(|s| s.id.as_str()).collect();
    assert!(ids.contains(&"S4") && ids.contains(&"seed"), "{ids:?}");
    let json = serde_json::to_value(&d).unwrap();
    assert!(
        json["derived"]["k_va"]["method"]
            .as_str()
            .unwrap()
            .contains("K_vA")
    );
    assert!(json["entry"]["rated_flow_l_min"]["source"] == "S4");
}

#[test]
fn the_seed_source_names_its_author_in_full() {
    let seed: Vec<_> = Catalog::builtin()
        .sources()
        .filter(|s| s.title.contains("Schmidt"))
        .collect();
    assert!(!seed.is_empty(), "the seed dissertation is a source");
    for s in seed {
        assert!(
            s.title.contains("Lasse Schmidt") && s.title.contains("Aalborg University"),
            "{}: {}",
            s.id,
            s.title
        );
    }
}

/// Issue #11: four of five series had no bore/rod pairs. The ISO 6020/2
/// series now carry that standard's two rod rows (the press's Ø100/Ø70 among
/// them); a series still without pairs says so in its notes.
#[test]
fn every_series_has_pairs_or_says_why_not() {
    for s in valve_catalog::cylinder::series() {
        let notes = s.notes.join(" ");
        if s.pairs.is_empty() {
            assert!(
                notes.contains("No bore/rod pairs on file"),
                "{}: {notes}",
                s.id
            );
        } else {
            assert!(s.standard.contains("6020/2"), "{}", s.id);
            let has = |b: f64, r: f64| {
                s.pairs
                    .iter()
                    .any(|p| p.bore_mm == b && p.rods_mm.contains(&r))
            };
            assert!(has(100.0, 70.0) && has(25.0, 12.0), "{}", s.id);
        }
    }
}
