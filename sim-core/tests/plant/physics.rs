//! Physics of the plant against closed forms (issue #2 verification): steady
//! orifice velocity (2.98), static chamber pressures, β_e (2.58), the exact
//! valve delay, the slew-limited ramp, the first-order stage, boom kinematics.

use serde_json::{Value, json};
use sim_core::params::{FluidParams, LoadParams};
use sim_core::plant::load::boom_point;
use sim_core::{NoCatalog, Sample, Scenario, Simulation, presets};

/// A preset document with `edit` applied.
fn doc(name: &str, edit: impl FnOnce(&mut Value)) -> Value {
    let mut d = presets::scenario_document(name).expect("preset");
    edit(&mut d);
    d
}

fn samples(d: Value, n: usize) -> Vec<Sample> {
    let s = Scenario::from_value(d, &NoCatalog).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(&s).expect("sim");
    (0..n).map(|_| sim.step().expect("step")).collect()
}

/// A frictionless, leak-free mass on a long cylinder (axis-3 valve), open loop.
fn open_loop_axis(u: f64, gravity_n: f64) -> Value {
    doc("axis3_tc3", |d| {
        d["axis"]["cylinder"]["stroke_m"] = json!(20.0);
        d["axis"]["load"] = json!({"kind": "mass", "mass_kg": 300.0, "gravity_force_n": gravity_n});
        d["axis"]["friction"] = json!({});
        d["axis"]["leakage"] = json!({});
        d["axis"]["fluid"] = json!({"bulk_modulus_pa": 1.0e9});
        d["axis"]["sensors"] = json!({});
        d["controller"] = json!({"kind": "open_loop", "command": [[0.0, u]]});
        d["reference"] = json!({"kind": "segments", "start_m": 10.0, "segments": [{"type": "dwell", "duration_s": 3.0}]});
        d["sim"] = json!({"duration_s": 3.0, "initial_position_m": 10.0});
    })
}

/// (2.98): ẋ = x_v-gain·σK_vA f(x_v)/(A_A·sqrt(σ²+μ³))·sqrt(P_S − P_L − μP_T)
/// (x_v > 0) or sqrt(μP_S + P_L − P_T) (x_v < 0), P_L = F_g / A_A at constant velocity.
#[test]
fn steady_velocity_matches_the_orifice_equation() {
    for (u, f_g) in [(0.6, 0.0), (-0.6, 0.0), (0.8, 15_000.0), (-0.4, -8_000.0)] {
        let p = presets::axis3();
        let (k, sigma, a_a, mu, p_s) = (
            p.valve.k_va * p.valve.flow_curve.eval(u).abs(),
            p.valve.sigma,
            p.cylinder.area_a_m2,
            p.cylinder.mu(),
            p.supply.nominal_pressure_pa(),
        );
        let p_l = f_g / a_a;
        let under = if u > 0.0 { p_s - p_l } else { mu * p_s + p_l };
        let expected =
            u.signum() * sigma * k / (a_a * (sigma * sigma + mu.powi(3)).sqrt()) * under.sqrt();
        let tr = samples(open_loop_axis(u, f_g), 3000);
        // Mean velocity over the last second (the lightly damped hydraulic
        // resonance averages out); tolerance 0.5 % (laminar term < 0.25 %).
        let v = (tr[2999].x_m - tr[1999].x_m) / (tr[2999].t_s - tr[1999].t_s);
        let rel = (v - expected).abs() / expected.abs();
        assert!(rel < 5e-3, "u {u} F_g {f_g}: v {v} vs {expected} ({rel:e})");
    }
}

/// SPEC §7's default start, transcribed independently: the operating point
/// (2.72) for P_L0 = F_g/A_A, clamped to [P_T, P_S].
fn spec_7_initial_pressures(f_g: f64) -> (f64, f64) {
    let p = presets::axis3();
    let (a_a, mu, sigma) = (p.cylinder.area_a_m2, p.cylinder.mu(), p.valve.sigma);
    let (p_s, p_t) = (p.supply.nominal_pressure_pa(), p.supply.tank_pressure_pa());
    let p_l0 = f_g / a_a;
    let den = sigma.powi(2) + mu.powi(3);
    let p_a = (mu.powi(3) * p_s + sigma.powi(2) * p_l0 + mu * sigma.powi(2) * p_t) / den;
    let p_b = (mu.powi(2) * p_s - mu.powi(2) * p_l0 + sigma.powi(2) * p_t) / den;
    (p_a.clamp(p_t, p_s), p_b.clamp(p_t, p_s))
}

fn closed_valve_axis(f_g: f64, edit: impl FnOnce(&mut Value)) -> Vec<Sample> {
    let d = doc("axis3_tc3", |d| {
        d["axis"]["load"] = json!({"kind": "mass", "mass_kg": 500.0, "gravity_force_n": f_g});
        d["axis"]["leakage"] = json!({});
        d["controller"] = json!({"kind": "open_loop", "command": [[0.0, 0.0]]});
        edit(d);
    });
    samples(d, 2000)
}

#[test]
fn closed_valve_starts_at_the_2_72_operating_point_and_stays_at_rest() {
    let p = presets::axis3();
    let (a_a, a_b) = (p.cylinder.area_a_m2, p.cylinder.area_b_m2);
    for f_g in [20_000.0, 0.0, -12_000.0] {
        let tr = closed_valve_axis(f_g, |_| {});
        let (p_a, p_b) = spec_7_initial_pressures(f_g);
        assert!(
            (tr[0].p_a_pa - p_a).abs() < 1e-6 && (tr[0].p_b_pa - p_b).abs() < 1e-6,
            "F_g {f_g}: start {} / {} Pa, (2.72) {p_a} / {p_b} Pa",
            tr[0].p_a_pa,
            tr[0].p_b_pa
        );
        for s in [&tr[0], &tr[1999]] {
            let imbalance = s.p_a_pa * a_a - s.p_b_pa * a_b - f_g;
            assert!(
                imbalance.abs() < 1e-6 * f_g.abs().max(1.0),
                "F_g {f_g}: imbalance {imbalance} N at {}",
                s.t_s
            );
            assert!(s.v_m_s.abs() < 1e-9, "v {}", s.v_m_s);
        }
        assert!((tr[1999].x_m - tr[0].x_m).abs() < 1e-9);
    }
}

#[test]
fn one_given_initial_pressure_sets_the_other_by_the_force_balance() {
    let p = presets::axis3();
    let (a_a, a_b) = (p.cylinder.area_a_m2, p.cylinder.area_b_m2);
    let f_g = 20_000.0;
    let tr = closed_valve_axis(f_g, |d| d["sim"]["initial_pressure_b_pa"] = json!(3.0e6));
    assert_eq!(tr[0].p_b_pa, 3.0e6);
    assert!((tr[0].p_a_pa * a_a - 3.0e6 * a_b - f_g).abs() < 1e-6 * f_g);
    let tr = closed_valve_axis(f_g, |d| d["sim"]["initial_pressure_a_pa"] = json!(9.0e6));
    assert_eq!(tr[0].p_a_pa, 9.0e6);
    assert!((9.0e6 * a_a - tr[0].p_b_pa * a_b - f_g).abs() < 1e-6 * f_g);
}

#[test]
fn given_initial_pressures_settle_to_the_static_balance() {
    // Start out of balance with a closed valve: the sealed chambers are
    // compressed until P_A·A_A − P_B·A_B = F_g (viscous friction damps it).
    let f_g = -12_000.0;
    let d = doc("axis3_tc3", |d| {
        d["axis"]["load"] = json!({"kind": "mass", "mass_kg": 300.0, "gravity_force_n": f_g});
        d["axis"]["leakage"] = json!({});
        d["controller"] = json!({"kind": "open_loop", "command": [[0.0, 0.0]]});
        d["sim"]["initial_pressure_a_pa"] = json!(6.0e6);
        d["sim"]["initial_pressure_b_pa"] = json!(4.0e6);
    });
    let tr = samples(d, 3000);
    let p = presets::axis3();
    let s = &tr[2999];
    let imbalance = s.p_a_pa * p.cylinder.area_a_m2 - s.p_b_pa * p.cylinder.area_b_m2 - f_g;
    // Coulomb friction (2045 N, smoothed by tanh) holds part of the imbalance.
    assert!(imbalance.abs() < 2_100.0, "imbalance {imbalance} N");
    assert!(s.v_m_s.abs() < 1e-4);
}

/// Independent transcription of SPEC §3.3's (2.58).
fn beta_2_58(beta_f: f64, eps0: f64, p_gauge: f64) -> f64 {
    let p = p_gauge + 1e5;
    let eps = 1.0 / ((1.0 - eps0) / eps0 * (1e5 / p).powf(-1.0 / 1.4) + 1.0);
    1.0 / (1.0 / beta_f + eps / (1.4 * p))
}

#[test]
fn bulk_modulus_follows_2_58() {
    for eps0 in [0.005, 0.03, 0.04, 0.1] {
        let fluid = FluidParams {
            beta_fluid_pa: 5.3e8,
            air_fraction: eps0,
            constant_bulk_modulus_pa: None,
        };
        // At atmospheric pressure ε_Air = ε0 and β_Air = C_ad·P_atm exactly.
        let at_atm = 1.0 / (1.0 / 5.3e8 + eps0 / 1.4e5);
        assert!((fluid.effective_bulk_modulus_pa(0.0) / at_atm - 1.0).abs() < 1e-12);
        let table = sim_core::plant::fluid::BulkModulus::new(&fluid);
        for p in [-5e4, 0.0, 1e5, 5e5, 2e6, 1e7, 3e7, 2e8] {
            let expect = beta_2_58(5.3e8, eps0, p);
            let got = fluid.effective_bulk_modulus_pa(p);
            assert!((got / expect - 1.0).abs() < 1e-12, "ε0 {eps0} p {p}");
            // The right-hand side's table: within 0.1 %.
            assert!(
                (table.at(p) / expect - 1.0).abs() < 1e-3,
                "table ε0 {eps0} p {p}: {} vs {expect}",
                table.at(p)
            );
        }
        // β_e rises with pressure towards β_F.
        assert!(fluid.effective_bulk_modulus_pa(1e5) < fluid.effective_bulk_modulus_pa(1e7));
        assert!(fluid.effective_bulk_modulus_pa(1e8) < 5.3e8);
    }
    let none = FluidParams {
        beta_fluid_pa: 5.3e8,
        air_fraction: 0.0,
        constant_bulk_modulus_pa: None,
    };
    assert_eq!(none.effective_bulk_modulus_pa(3e6), 5.3e8);
    let constant = FluidParams {
        constant_bulk_modulus_pa: Some(1.2e9),
        ..none
    };
    assert_eq!(constant.effective_bulk_modulus_pa(-9e4), 1.2e9);
}

/// Open-loop step of `u` at t = 0.1005 s on a valve with the given dynamics.
fn valve_step(u: f64, dynamics: Value, n: usize) -> Vec<Sample> {
    let d = doc("axis3_tc3", |d| {
        d["axis"]["valve"]["dynamics"] = dynamics;
        d["controller"] = json!({"kind": "open_loop", "command": [[0.1005, u]]});
    });
    samples(d, n)
}

fn dynamics(omega1: f64, omega2: Option<f64>, zeta: f64, slew: f64, delay: f64) -> Value {
    match omega2 {
        Some(w2) => {
            json!({"omega1_rad_s": omega1, "omega2_rad_s": w2, "zeta": zeta, "slew_per_s": slew, "delay_s": delay})
        }
        None => {
            json!({"omega1_rad_s": omega1, "zeta": zeta, "slew_per_s": slew, "delay_s": delay, "order": "second_order"})
        }
    }
}

#[test]
fn valve_delay_is_exact() {
    // The command changes at sample 101 (t = 0.101 s); with τ = 21 ms the
    // spool may not move before t = 0.122 s and must have moved after.
    let tr = valve_step(
        0.5,
        dynamics(
            150.0 * std::f64::consts::PI,
            Some(220.0 * std::f64::consts::PI),
            0.6,
            15.0,
            0.021,
        ),
        200,
    );
    assert!(
        tr[..=122].iter().all(|s| s.x_v == 0.0),
        "moved early: {}",
        tr[122].x_v
    );
    assert!(tr[123].x_v > 0.0);
    // A fractional delay shifts the response by exactly the extra time:
    // τ = 20.5 ms and 21.5 ms differ by one period, sample for sample.
    let a = valve_step(0.5, dynamics(500.0, Some(700.0), 0.6, 15.0, 0.0205), 200);
    let b = valve_step(0.5, dynamics(500.0, Some(700.0), 0.6, 15.0, 0.0215), 200);
    assert!(a[122].x_v > 0.0 && b[122].x_v == 0.0);
    for k in 100..199 {
        assert!(
            (b[k + 1].x_v - a[k].x_v).abs() < 1e-12,
            "k {k}: {} vs {}",
            b[k + 1].x_v,
            a[k].x_v
        );
    }
}

#[test]
fn slew_limited_ramp_has_the_slew_slope() {
    let slew = 2.0;
    let tr = valve_step(1.0, dynamics(600.0, Some(900.0), 0.7, slew, 0.0), 700);
    // From 0.1 to 0.6 the spool must ramp at exactly `slew` once saturated.
    let (s1, s2) = (&tr[300], &tr[400]);
    let slope = (s2.x_v - s1.x_v) / (s2.t_s - s1.t_s);
    assert!((slope - slew).abs() < 1e-9, "slope {slope}");
    assert!(tr.iter().all(|s| s.x_v <= 1.0));
}

#[test]
fn first_order_stage_has_its_time_constant() {
    // ω2 = 50 rad/s (τ = 20 ms) ahead of a 5000 rad/s second-order stage:
    // x_v ≈ u·(1 − exp(−ω2·t)) (the fast stage lags by ≈ 2ζ/ω1 = 0.28 ms).
    let (u, w2) = (0.1, 50.0);
    let tr = valve_step(u, dynamics(5000.0, Some(w2), 0.7, 1000.0, 0.0), 300);
    let t0 = 0.101 + 2.0 * 0.7 / 5000.0;
    for k in [111, 121, 141, 181] {
        let t = tr[k].t_s - t0;
        let expect = u * (1.0 - (-w2 * t).exp());
        assert!(
            (tr[k].x_v - expect).abs() < 0.01 * u,
            "t {t}: {} vs {expect}",
            tr[k].x_v
        );
    }
    let k63 = tr
        .iter()
        .position(|s| s.x_v >= u * (1.0 - (-1.0f64).exp()))
        .expect("reached");
    assert!(
        (tr[k63].t_s - t0 - 1.0 / w2).abs() < 1.5e-3,
        "63 % at {}",
        tr[k63].t_s - t0
    );
}

#[test]
fn boom_kinematics_are_consistent() {
    let LoadParams::Boom(b) = presets::axis2().load else {
        panic!("axis 2 is a boom")
    };
    let h = 1e-6;
    for x in [0.02, 0.1, 0.25, 0.4, 0.5, 0.57] {
        let p = boom_point(&b, x);
        let (p0, p1) = (boom_point(&b, x - h), boom_point(&b, x + h));
        // dψ/dx = 1/d_τ (the torque arm is the lever of the piston force).
        assert!(((p1.psi_rad - p0.psi_rad) / (2.0 * h) * p.d_tau_m - 1.0).abs() < 1e-6);
        // F_g = dU/dx with U = m·g·r·sin(θ + φ).
        let u = |q: &sim_core::plant::load::BoomPoint| {
            b.mass_kg
                * sim_core::params::G_M_S2
                * b.cog_radius_m
                * (q.psi_rad + b.angle_offset_rad + b.gravity_phase_rad).sin()
        };
        assert!(
            ((u(&p1) - u(&p0)) / (2.0 * h) - p.gravity_n).abs() < 1e-4 * p.gravity_n.abs().max(1.0)
        );
        // Lagrange: h = ½·dM_eq/dx.
        assert!(
            ((p1.mass_kg - p0.mass_kg) / (4.0 * h) - p.velocity_sq_n_s2_m2).abs()
                < 1e-4 * p.velocity_sq_n_s2_m2.abs().max(1.0)
        );
    }
    // Calibration point of the preset: M_eq(0.5) ≈ 23 909 kg, F_g(0.5) ≈ −39.5 kN.
    let l = presets::axis2().load;
    assert!((l.equivalent_mass_kg(0.5) / 23_909.0 - 1.0).abs() < 1e-3);
    assert!(
        (l.gravity_force_n(0.5) / -39_504.0 - 1.0).abs() < 2e-3,
        "{}",
        l.gravity_force_n(0.5)
    );
    assert!((l.friction_scale(0.5) - 1.0 / 0.257_167_8).abs() < 1e-3);
}
