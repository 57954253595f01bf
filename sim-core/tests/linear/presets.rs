//! The linear analysis on the seed's axes (presets): Table 2.2, the
//! critical positions of seed 2.7, the seed's benchmark PI (Table A.6) on
//! its own linear models and on ours, the automatic design, and a check of
//! the linearisation against the nonlinear twin (an open-loop ±1 % step,
//! like the seed's figure 2.17). Numbers are printed for the docs
//! (`cargo test -p sim-core --test linear presets -- --nocapture`).

use serde_json::json;
use sim_core::control::ControllerConfig;
use sim_core::linear::loops::pi_tf;
use sim_core::linear::{
    DEFAULT_OPENING, Direction, FlowGainBasis, LinearModel, LoopOptions, MarginSpec, Root,
    TransferFunction, critical_position, design_pi, linearize, margins, open_loop,
};
use sim_core::params::PlantParams;
use sim_core::{NoCatalog, Scenario, Simulation, presets};

fn model(p: &PlantParams, x: f64, d: Direction) -> LinearModel {
    linearize(p, x, d, DEFAULT_OPENING, FlowGainBasis::Local).expect("operating point")
}

/// Table 2.2: (direction, ω_n rad/s, ζ_s, K_s m/s per unit input).
const TABLE_2_2_AXIS2: [(Direction, f64, f64, f64); 2] = [
    (Direction::Positive, 43.86, 0.12, 0.45),
    (Direction::Negative, 41.91, 0.13, 0.29),
];
const TABLE_2_2_AXIS3: [(Direction, f64, f64, f64); 2] = [
    (Direction::Positive, 121.01, 0.12, 0.34),
    (Direction::Negative, 125.60, 0.11, 0.27),
];

/// Compare with Table 2.2 at the seed's operating position. The presets'
/// M_eq, P_S, P_L0 and (axis 3) flow curve were backed out of this table's
/// ω_n and K_s, so ω_n and K_s must agree closely (a consistency check of
/// the linearisation against the preset derivation); ζ_s is not a fit
/// parameter and is reported, see docs/linear-analysis.md.
fn compare(name: &str, p: &PlantParams, x: f64, table: &[(Direction, f64, f64, f64); 2]) {
    for &(d, wn, zeta, ks) in table {
        let ch = model(p, x, d).characteristics();
        println!(
            "{name} x={x} {d:?}: ω_n {:.2} (seed {wn}), ζ {:.3} (seed {zeta}), K_s {:.3} (seed {ks})",
            ch.omega_n_rad_s, ch.zeta, ch.k_s_m_s
        );
        assert!((ch.omega_n_rad_s / wn - 1.0).abs() < 0.03, "{name} ω_n");
        assert!((ch.k_s_m_s / ks - 1.0).abs() < 0.03, "{name} K_s");
        assert!(ch.zeta > 0.0 && ch.zeta < 1.0, "{name} ζ");
    }
}

#[test]
fn table_2_2_axis2() {
    compare("axis2", &presets::axis2(), 0.5, &TABLE_2_2_AXIS2);
}

#[test]
fn table_2_2_axis3() {
    compare("axis3", &presets::axis3(), 0.565, &TABLE_2_2_AXIS3);
}

/// Seed 2.7: lowest ω_n at x_P ≈ 0.5 m (axis 2) and ≈ 0.565 m (axis 3).
#[test]
fn critical_positions() {
    for (name, p, seed) in [
        ("axis2", presets::axis2(), 0.5),
        ("axis3", presets::axis3(), 0.565),
    ] {
        let c = critical_position(&p).expect("scan");
        println!(
            "{name}: critical x = {:.4} m ({:?}, ω_n {:.2} rad/s); seed ≈ {seed} m",
            c.x_m, c.direction, c.omega_n_rad_s
        );
        assert!((c.x_m - seed).abs() < 0.1, "{name}: {} vs {seed}", c.x_m);
    }
}

/// The seed's Table A.6 PI on the seed's own linear models (Table 2.2 →
/// (2.94)) reproduces its design statement "GM 8–9 dB, PM 75–85°" (2.9)
/// to the table's rounding, and only without valve dynamics and delay:
/// the seed designed on H1(s) alone.
#[test]
fn seed_pi_on_table_2_2_models() {
    let rows = [
        ("axis2", TABLE_2_2_AXIS2, 4.0, 4.0, [0.45, 0.29]),
        ("axis3", TABLE_2_2_AXIS3, 11.62, 8.30, [0.34, 0.27]),
    ];
    for (name, table, kp, ki, kf) in rows {
        for (i, (d, wn, zeta, ks)) in table.into_iter().enumerate() {
            let mut poles = vec![Root::Real(0.0)];
            poles.extend(Root::quadratic(wn, zeta));
            let h1 = TransferFunction::new(ks * wn * wn, vec![], poles);
            let l = pi_tf(kp, ki, 1.0 / kf[i]).series(&h1);
            let m = margins(&l).expect("margins");
            let md = margins(&l.delayed(0.0215)).expect("margins");
            let (gm, pm) = (
                m.gain_margin_db.expect("GM"),
                m.phase_margin_deg.expect("PM"),
            );
            println!(
                "{name} {d:?}: GM {gm:.2} dB, PM {pm:.2}° (ω_gc {:.2}, ω_pc {:.2}); with 21.5 ms delay GM {:.2} dB, PM {:.2}°",
                m.gain_crossover_rad_s.expect("gc"),
                m.phase_crossover_rad_s.expect("pc"),
                md.gain_margin_db.expect("GM"),
                md.phase_margin_deg.expect("PM")
            );
            assert!((7.4..=9.0).contains(&gm), "{name} GM {gm}");
            assert!((74.9..=85.5).contains(&pm), "{name} PM {pm}");
            assert!(
                md.phase_margin_deg.expect("PM") < 72.0,
                "the delay costs phase"
            );
        }
    }
}

/// Table A.6's PI on the presets' linear models at the critical position:
/// stable on both loop models (positive margins), numbers for the docs.
#[test]
fn seed_pi_on_preset_models() {
    let cases = [
        ("axis2", presets::axis2(), 4.0, 4.0, 0.45, 0.29),
        ("axis3", presets::axis3(), 11.62, 8.30, 0.34, 0.27),
    ];
    for (name, p, kp, ki, kf_pos, kf_neg) in cases {
        let pi = ControllerConfig::Pi {
            kp,
            ki,
            kf_pos,
            kf_neg,
            integral_window_m: 0.001,
        };
        let x = critical_position(&p).expect("scan").x_m;
        for (opts, what) in [
            (LoopOptions::seed(), "seed model"),
            (LoopOptions::twin(0.001), "twin"),
        ] {
            for d in Direction::BOTH {
                let l = open_loop(&pi, &model(&p, x, d), &p.valve.dynamics, &opts)
                    .expect("valid")
                    .expect("linear");
                let m = margins(&l).expect("margins");
                println!("{name} Table A.6 PI at {x:.3} m, {what}, {d:?}: {m:?}");
                assert!(
                    m.gain_margin_db.expect("GM") > 0.0 && m.phase_margin_deg.expect("PM") > 0.0
                );
            }
        }
    }
}

/// The automatic design on the presets: never below the box's lower
/// edges; on axis 2 inside the box on both loop models.
#[test]
fn designed_pi_on_presets() {
    let spec = MarginSpec::default();
    for (name, p) in [("axis2", presets::axis2()), ("axis3", presets::axis3())] {
        for (opts, what) in [
            (LoopOptions::seed(), "seed model"),
            (LoopOptions::twin(0.001), "twin"),
        ] {
            let d = design_pi(&p, &opts, &spec, 0.001).expect("design");
            let w = sim_core::linear::report::worst(&d.margins);
            let (gm, pm) = (
                w.gain_margin_db.expect("GM"),
                w.phase_margin_deg.expect("PM"),
            );
            println!(
                "{name} {what}: kp {:.3} ki {:.3} kf± {:.4}/{:.4} at {:.3} m → GM {gm:.2} dB, PM {pm:.2}°, meets {}",
                d.kp, d.ki, d.kf_pos, d.kf_neg, d.design_position_m, d.meets_spec
            );
            assert!(gm >= 8.0 - 1e-9 && pm >= 75.0 - 1e-9, "{name} {what}");
            if name == "axis2" {
                assert!(d.meets_spec, "{name} {what}");
            }
        }
    }
}

/// The nonlinear twin around the operating point (seed figure 2.17): an
/// open-loop step to x_v0 (±1 %) rings at ≈ ω_d, and a further step of
/// x_v0/4 changes the steady velocity by K_s·x_v0/4. The increment is
/// measured, not v/x_v: at the operating point the cross-port leakage
/// C_L·(P_B − P_A) adds a velocity bias that the small-signal model (2.92)
/// rightly does not contain (it is the F(x) term of (2.99)). Started at
/// rest with the steady-motion chamber pressures (2.72).
#[test]
fn linearisation_matches_the_nonlinear_twin() {
    // Axis 3 at 1 % barely moves: its 2 kN Coulomb friction sits in the
    // tanh's linear region at mm/s speeds and the leakage bias is of the
    // same size as the valve flow (the seed leaves both out of (2.89) for
    // this reason). At 5 % both are small against the valve flow.
    for (name, p, doc, x0, opening) in [
        ("axis2", presets::axis2(), "axis2_tc1", 0.5, DEFAULT_OPENING),
        ("axis3", presets::axis3(), "axis3_tc3", 0.565, 0.05),
    ] {
        for d in Direction::BOTH {
            let m = linearize(&p, x0, d, opening, FlowGainBasis::Local).expect("operating point");
            let ch = m.characteristics();
            let v = step_response(doc, x0, &m);
            let mean = |a: usize, b: usize| v[a..b].iter().sum::<f64>() / (b - a) as f64;
            // Two ringing periods of axis 2 (0.28 s) before each step.
            let (v1, v2) = (mean(620, 900), mean(1620, 1900));
            let ks = (v2 - v1) / (0.25 * m.x_v0);
            let w = ringing_frequency(&v[130..900], v1, 1e-3);
            let wd = ch.omega_n_rad_s * (1.0 - ch.zeta * ch.zeta).sqrt();
            println!(
                "{name} {d:?} x_v0 {opening}: twin incremental K_s {ks:.4} vs linear {:.4}; ringing {w:.2?} rad/s vs ω_d {wd:.2} (ω_n {:.2}, ζ {:.3}); v/x_v {:.4}",
                ch.k_s_m_s,
                ch.omega_n_rad_s,
                ch.zeta,
                v1 / m.x_v0
            );
            assert!((ks / ch.k_s_m_s - 1.0).abs() < 0.05, "{name} {d:?} K_s");
            // Ringing is only measurable when lightly damped (axis 2, ζ ≈ 0.07);
            // axis 3 (ζ ≈ 0.4) settles within about one period.
            if ch.zeta < 0.2 {
                let w = w.expect("a lightly damped step rings");
                assert!((w / wd - 1.0).abs() < 0.02, "{name} {d:?} ω {w} vs {wd}");
            }
        }
    }
}

/// True piston velocity, one sample per 1 ms control period: x_v0 from
/// t = 0.1 s, 1.25·x_v0 from t = 1.1 s, 1.9 s in all.
fn step_response(preset: &str, x0: f64, m: &LinearModel) -> Vec<f64> {
    let mut doc = presets::scenario_document(preset).expect("preset");
    let command = json!([[0.0, 0.0], [0.1, m.x_v0], [1.1, 1.25 * m.x_v0]]);
    doc["controller"] = json!({"kind": "open_loop", "command": command});
    doc["sim"]["initial_position_m"] = json!(x0);
    doc["sim"]["initial_pressure_a_pa"] = json!(m.p_a0_pa);
    doc["sim"]["initial_pressure_b_pa"] = json!(m.p_b0_pa);
    doc["sim"]["duration_s"] = json!(1.9);
    let s = Scenario::from_value(doc, &NoCatalog).expect("scenario");
    let mut sim = Simulation::new(&s).expect("simulation");
    (0..1900).map(|_| sim.step().expect("step").v_m_s).collect()
}

/// Mean angular frequency of the oscillation about `v_ss` from the upward
/// crossings (None if it crosses fewer than three times).
fn ringing_frequency(v: &[f64], v_ss: f64, dt: f64) -> Option<f64> {
    let ups: Vec<f64> = v
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[0] < v_ss && w[1] >= v_ss)
        .map(|(i, w)| (i as f64 + (v_ss - w[0]) / (w[1] - w[0])) * dt)
        .collect();
    (ups.len() >= 3).then(|| {
        let period = (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64;
        2.0 * std::f64::consts::PI / period
    })
}
