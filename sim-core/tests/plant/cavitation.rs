//! Mass-conserving cavitation (issue #14): a chamber held at the
//! cavitation floor opens a void instead of creating oil, and refills it
//! before its pressure rises. Checked by the oil volume balance of each
//! chamber, integrated from the plant's own states over a run:
//!
//!     ∫ Q_net dt − ∫ V/β_e(P) dP + ΔV_void = 0
//!
//! (Q_net = valve flow − A·v − leakage, the right-hand side of (2.56),
//! (2.57)), with the ∫ dP/β_e of the plant's (2.58) table by quadrature
//! between samples.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use serde_json::{Value, json};
use sim_core::plant::fluid::BulkModulus;
use sim_core::{NoCatalog, Scenario, Simulation, presets};

/// Control period of these runs: the balance is integrated per sample.
const T_S: f64 = 1.0e-4;

/// Axis 3 with a mass load `gravity_n` (negative pulls out), the given air
/// fraction, and a piecewise-constant open-loop command.
fn axis(gravity_n: f64, mass_kg: f64, air: f64, command: &[(f64, f64)], duration_s: f64) -> Value {
    let mut d = presets::scenario_document("axis3_tc3").expect("preset");
    d["axis"]["load"] = json!({"kind": "mass", "mass_kg": mass_kg, "gravity_force_n": gravity_n});
    d["axis"]["fluid"] = json!({"beta_fluid_pa": 5.3e8, "air_fraction": air});
    d["controller"] = json!({"kind": "open_loop", "command": command});
    d["reference"] = json!({"kind": "segments", "start_m": 0.5,
                            "segments": [{"type": "dwell", "duration_s": duration_s}]});
    d["sim"] =
        json!({"duration_s": duration_s, "control_period_s": T_S, "initial_position_m": 0.5});
    d
}

/// ∫ dP/β_e(P) from `p0` to `p1` (Simpson, 32 intervals), with the plant's
/// own β_e table: this is a test of conservation, not of the table's
/// accuracy against (2.58) (`plant_physics`; it is up to 1.2 % off near
/// vacuum, which in a chamber held there for long — a relief letting an
/// overrunning load run — would show as a 0.3 % residual).
fn compliance_integral(beta: &BulkModulus, p0: f64, p1: f64) -> f64 {
    if p0 == p1 {
        return 0.0;
    }
    let n = 32;
    let h = (p1 - p0) / n as f64;
    let f = |p: f64| 1.0 / beta.at(p);
    let inner: f64 = (1..n)
        .map(|i| f(p0 + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    h / 3.0 * (f(p0) + inner + f(p1))
}

/// Balance of one run: (largest |residual| of A and B, oil throughput
/// ∫|Q_net| dt, largest void volume), m³, and the relief energy, J.
struct Balance {
    residual_m3: f64,
    throughput_m3: f64,
    max_void_m3: f64,
    relief_energy_j: f64,
}

impl Balance {
    /// Whether the residual is within [`TOLERANCE`] of the oil moved plus
    /// the largest void.
    fn closes(&self) -> bool {
        self.residual_m3 < TOLERANCE * (self.throughput_m3 + self.max_void_m3)
    }
}

/// Port reliefs A → T, B → T cracking at `cracking_pa` (10 bar override,
/// 200 l/min) and anti-cavitation check valves T → A, T → B (0.3 bar):
/// their flows are part of Q_net (issue #14).
fn with_reliefs(mut d: Value, cracking_pa: f64) -> Value {
    let r = |c: f64, o: f64| json!({"cracking_pressure_pa": c, "override_pa": o, "rated_flow_m3_s": 200.0 / 60_000.0});
    d["axis"]["relief_valves"] = json!({
        "port_a": r(cracking_pa, 1e6), "port_b": r(cracking_pa, 1e6),
        "anti_cavitation_a": r(3e4, 2e5), "anti_cavitation_b": r(3e4, 2e5),
    });
    d
}

fn balance(d: Value) -> Balance {
    let s = Scenario::from_value(d, &NoCatalog).unwrap_or_else(|e| panic!("{e}"));
    let fluid = BulkModulus::new(&s.plant.fluid);
    let mut sim = Simulation::new(&s).expect("sim");
    let read = |sim: &Simulation| {
        let p = sim.plant();
        let (q, v, void) = (
            p.net_chamber_flows_m3_s(),
            p.chamber_volumes_m3(),
            p.void_volumes_m3(),
        );
        (
            [q.0, q.1],
            [v.0, v.1],
            [p.p_a_pa(), p.p_b_pa()],
            [void.0, void.1],
        )
    };
    let mut prev = read(&sim);
    let (mut res, mut through, mut max_void) = ([0.0f64; 2], 0.0, 0.0f64);
    for _ in 0..s.sim.steps() {
        sim.step().expect("step");
        let now = read(&sim);
        for (c, r) in res.iter_mut().enumerate() {
            let q = 0.5 * (prev.0[c] + now.0[c]) * T_S;
            let v_mid = 0.5 * (prev.1[c] + now.1[c]);
            let compressed = v_mid * compliance_integral(&fluid, prev.2[c], now.2[c]);
            *r += q - compressed + (now.3[c] - prev.3[c]);
            through += q.abs();
            max_void = max_void.max(now.3[c]);
        }
        prev = now;
    }
    Balance {
        residual_m3: res[0].abs().max(res[1].abs()),
        throughput_m3: through,
        max_void_m3: max_void,
        relief_energy_j: sim.plant().relief_energy_j(),
    }
}

/// The balance closes to this share of the oil moved plus the largest void
/// (trapezoidal flow integral at 0.1 ms, β_e table within 0.1 % of (2.58)).
const TOLERANCE: f64 = 2.0e-3;

/// 60 kN pulling the piston out, valve fully open P→A: chamber A cannot be
/// filled as fast as the load pulls, so it cavitates; then the valve
/// reverses and the void has to be refilled before A pressurises.
fn overrunning() -> Value {
    axis(
        -60_000.0,
        800.0,
        0.0,
        &[(0.0, 1.0), (0.15, -0.3), (0.3, 0.0)],
        0.6,
    )
}

#[test]
fn overrunning_load_opens_a_void_and_pays_it_back() {
    let b = balance(overrunning());
    eprintln!(
        "void {:.3e} m³, residual {:.3e} m³, throughput {:.3e} m³",
        b.max_void_m3, b.residual_m3, b.throughput_m3
    );
    assert!(
        b.max_void_m3 > 1.0e-5,
        "no void opened: {:e}",
        b.max_void_m3
    );
    assert!(b.closes(), "residual {:e} m³", b.residual_m3);
}

/// The overrunning case with port reliefs (they open: the load drives B
/// above 160 bar) and check valves (they feed A): the balance, relief and
/// check flows included, still closes.
#[test]
fn balance_closes_with_reliefs_and_check_valves_open() {
    let b = balance(with_reliefs(overrunning(), 1.6e7));
    eprintln!(
        "void {:.3e} m³, residual {:.3e} m³, throughput {:.3e} m³, relief {:.0} J",
        b.max_void_m3, b.residual_m3, b.throughput_m3, b.relief_energy_j
    );
    assert!(
        b.relief_energy_j > 100.0,
        "no relief opened: {} J",
        b.relief_energy_j
    );
    assert!(b.closes(), "residual {:e} m³", b.residual_m3);
}

proptest! {
    #![proptest_config(Config {
        cases: 24,
        rng_seed: RngSeed::Fixed(14),
        failure_persistence: None,
        ..Config::default()
    })]

    /// Random loads (pulling and pushing), masses, air contents and valve
    /// programs, many of them cavitating: the oil volume balance closes.
    #[test]
    fn oil_volume_balance_closes_in_random_runs(
        gravity_n in -80_000.0..80_000.0f64,
        mass_kg in 100.0..3000.0f64,
        air in prop_oneof![Just(0.0), 0.001..0.05f64],
        u in proptest::collection::vec(-1.0..1.0f64, 4),
    ) {
        let command: Vec<(f64, f64)> = u.iter().enumerate().map(|(i, &u)| (i as f64 * 0.08, u)).collect();
        let b = balance(axis(gravity_n, mass_kg, air, &command, 0.32));
        prop_assert!(
            b.closes(),
            "residual {:e} m³ of throughput {:e} m³, void {:e} m³",
            b.residual_m3, b.throughput_m3, b.max_void_m3
        );
    }

    /// The same with port reliefs (cracking 40–200 bar, so many runs open
    /// them) and anti-cavitation check valves fitted.
    #[test]
    fn oil_volume_balance_closes_with_reliefs(
        gravity_n in -80_000.0..80_000.0f64,
        mass_kg in 100.0..3000.0f64,
        air in prop_oneof![Just(0.0), 0.001..0.05f64],
        cracking_pa in 4.0e6..2.0e7f64,
        u in proptest::collection::vec(-1.0..1.0f64, 4),
    ) {
        let command: Vec<(f64, f64)> = u.iter().enumerate().map(|(i, &u)| (i as f64 * 0.08, u)).collect();
        let b = balance(with_reliefs(axis(gravity_n, mass_kg, air, &command, 0.32), cracking_pa));
        prop_assert!(
            b.closes(),
            "residual {:e} m³ of throughput {:e} m³, void {:e} m³",
            b.residual_m3, b.throughput_m3, b.max_void_m3
        );
    }
}
