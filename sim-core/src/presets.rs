//! The seed's test-bench axes and test cases as ready-made parameters and
//! scenario documents (SPEC §5, §9; seed Tables A.2–A.5, 2.2). Every number
//! says where it comes from; assumptions (the seed does not state them) are
//! marked ASSUMPTION and explained in docs/model.md §"Presets".

use serde_json::{Value, json};

use crate::params::{
    BoomParams, CylinderParams, FlowCurve, FluidParams, FrictionParams, LeakageParams, LoadParams,
    PlantParams, PumpParams, SensorParams, SupplyParams, ValveDynamics, ValveOrder, ValveParams,
};
use std::f64::consts::PI;

/// Supply pressure of the bench, Pa. ASSUMPTION: not stated in the seed;
/// backed out of Table 2.2's axis-2 gains K_s+ = 0.45, K_s− = 0.29 m/s per
/// unit (2.87), (2.96) with the 4WRTE's K_vA (5 bar per edge), which gives
/// P_S = 129.3 bar and P_L0 = −31.1 bar at x_P = 0.5 m (docs/model.md).
pub const BENCH_SUPPLY_PA: f64 = 1.292_55e7;

/// A valve as a data sheet states it, with the model parameters it implies.
#[derive(Debug, Clone, PartialEq)]
pub struct ValveSpec {
    pub rated_flow_m3_s: f64,
    pub rated_dp_per_edge_pa: f64,
    pub sigma: f64,
    pub flow_curve: FlowCurve,
    pub dynamics: ValveDynamics,
}

impl ValveSpec {
    /// K_vA = Q_rated / sqrt(Δp_rated per edge) (SPEC §3.1).
    pub fn params(&self) -> ValveParams {
        ValveParams {
            k_va: self.rated_flow_m3_s / self.rated_dp_per_edge_pa.sqrt(),
            sigma: self.sigma,
            flow_curve: self.flow_curve.clone(),
            dynamics: self.dynamics,
        }
    }

    /// The inline `axis.valve` JSON of SPEC §7.
    pub fn document(&self) -> Value {
        let d = &self.dynamics;
        json!({
            "rated_flow_m3_s": self.rated_flow_m3_s,
            "rated_dp_per_edge_pa": self.rated_dp_per_edge_pa,
            "sigma": self.sigma,
            "flow_curve": self.flow_curve.points,
            "dynamics": {
                "omega1_rad_s": d.omega1_rad_s, "omega2_rad_s": d.omega2_rad_s, "zeta": d.zeta,
                "slew_per_s": d.slew_per_s, "delay_s": d.delay_s, "order": "third_order"
            }
        })
    }
}

const L_MIN: f64 = 1.0 / 60_000.0;

/// Progressive characteristic of the 4WREE valves. ASSUMPTION: the seed
/// shows the curve only as figure 2.10; the shape f(u) = a·u + (1 − a)·u³
/// with the small-signal slope a = 0.4067 is backed out of Table 2.2's
/// axis-3 gain K_s+ = 0.34 at the bench supply pressure.
fn progressive_curve() -> FlowCurve {
    let a = 0.4067;
    let points = (0..=10)
        .map(|i| {
            let u = i as f64 / 10.0;
            (
                u,
                if i == 10 {
                    1.0
                } else {
                    a * u + (1.0 - a) * u * u * u
                },
            )
        })
        .collect();
    FlowCurve { points }
}

fn dynamics(omega1: f64, omega2: f64, zeta: f64, slew: f64) -> ValveDynamics {
    ValveDynamics {
        omega1_rad_s: omega1,
        omega2_rad_s: omega2,
        zeta,
        slew_per_s: slew,
        // (4.27), (4.28): τ_vd = 21 ms for the 4WRTE and the 4WREE.
        delay_s: 0.021,
        order: ValveOrder::ThirdOrder,
    }
}

/// Valves of the bench by catalogue id (the catalogue carries the same ids).
/// Rated flows per valve at Δp = 10 bar, i.e. 5 bar per edge (Rexroth data
/// sheets as summarised in SPEC §3.1); "V1"/"E1" spools σ = 0.5; Table A.5
/// dynamics; slew (4.27) 1500 %/s 4WRTE, (4.28) 2400 %/s 4WREE.
pub fn valve_spec(id: &str) -> Option<ValveSpec> {
    let (q, sigma, curve, dyn_) = match id {
        "rexroth-4wrte-10-v1-100l" => (
            100.0,
            0.5,
            FlowCurve::linear(),
            dynamics(150.0 * PI, 220.0 * PI, 0.6, 15.0),
        ),
        "rexroth-4wree-10-v50" => (
            50.0,
            1.0,
            progressive_curve(),
            dynamics(120.0 * PI, 138.0 * PI, 0.6, 24.0),
        ),
        // 4WRKE 10 E1-100L: 15 % overlap (seed 2.4.2); slew and delay not in
        // the seed: ASSUMPTION, those of the similar pilot-operated 4WRTE.
        "rexroth-4wrke-10-e1-100l" => (
            100.0,
            0.5,
            FlowCurve::with_deadband(0.15),
            dynamics(150.0 * PI, 220.0 * PI, 1.0, 15.0),
        ),
        "rexroth-4wree-6-v32" => (
            32.0,
            1.0,
            progressive_curve(),
            dynamics(90.0 * PI, 200.0 * PI, 0.6, 24.0),
        ),
        _ => return None,
    };
    Some(ValveSpec {
        rated_flow_m3_s: q * L_MIN,
        rated_dp_per_edge_pa: 5.0e5,
        sigma,
        flow_curve: curve,
        dynamics: dyn_,
    })
}

/// Valve model parameters by catalogue id.
pub fn valve(id: &str) -> Option<ValveParams> {
    valve_spec(id).map(|s| s.params())
}

/// Axis 2's boom (link 2 with links 3, 4 carried). Geometry L_CO1 = 1.220 m,
/// L_DO1 = 0.350 m, L_CDmin = 0.930 m (Table A.3); mass m2 + m3 + m4 =
/// 674.8 kg (Table A.3). ASSUMPTIONS, calibrated at x_P = 0.5 m where
/// d_τ = 0.2572 m: inertia J = M_eq·d_τ² with M_eq = 23 909 kg backed out of
/// Table 2.2's ω_n (mean of both directions); r and φ put the gravity
/// moment's largest magnitude (10.16 kN·m, from P_L0 = −31.1 bar) at x_P = 0.5 m.
pub fn axis2_boom() -> BoomParams {
    BoomParams {
        l_oc_m: 1.220,
        l_od_m: 0.350,
        l_cd_min_m: 0.930,
        // 23 909 kg · (0.2571678 m)² = 1581.2 kg·m².
        inertia_kg_m2: 1581.2,
        mass_kg: 674.8,
        cog_radius_m: 1.5352,
        angle_offset_rad: 0.0,
        // φ = π − ψ(0.5 m) with ψ(0.5 m) = 2.103886 rad.
        gravity_phase_rad: 1.037_707,
    }
}

/// The bench pump (Table A.4) with a regulator set to `set_pressure_pa`.
/// ASSUMPTION: the regulator gain (full swivel 5 bar below the set
/// pressure) is not in the seed.
pub fn bench_pump(set_pressure_pa: f64) -> PumpParams {
    PumpParams {
        set_pressure_pa,
        displacement_m3_rad: 3.18e-5,
        shaft_speed_rad_s: 152.0,
        volume_m3: 0.0030,
        leakage_m3_s_pa: 1.0e-10,
        swivel_omega_rad_s: 5.45 * PI,
        swivel_zeta: 10.0,
        regulator_gain_1_pa: 2.0e-6,
    }
}

/// Seed axis 2 (boom: inertia and gravity, 4WRTE 10 V1-100L), Table A.2.
pub fn axis2() -> PlantParams {
    let (a_a, a_b, stroke) = (0.0127, 0.0096, 0.583);
    PlantParams {
        valve: valve("rexroth-4wrte-10-v1-100l").unwrap_or_else(default_valve),
        cylinder: CylinderParams {
            area_a_m2: a_a,
            area_b_m2: a_b,
            stroke_m: stroke,
            dead_volume_a_m3: 0.0011,
            // Table A.2's V_0B = 0.0061 m³ is V_B at x_P = 0 (2.57):
            // 0.0061 − A_B·stroke = 0.0061 − 0.0096·0.583.
            dead_volume_b_m3: 5.032e-4,
        },
        load: LoadParams::Boom(axis2_boom()),
        friction: FrictionParams {
            // B_V = B_h + B_m/d_τ² (2.55) at x_P = 0.5 m: 10 900 + 6830/d_τ²
            // = 114 173 N·s/m (B_m folded in at the calibration point).
            viscous_ns_m: 114_173.0,
            // Joint torques F_fC = 500, F_fS = 300 N·m, divided by d_τ(x).
            coulomb_n: 500.0,
            stribeck_n: 300.0,
            stribeck_velocity_m_s: 0.0011,
            tanh_gain_s_m: 2000.0,
        },
        fluid: bench_fluid(0.04),
        leakage: bench_leakage(),
        supply: bench_supply(),
        sensors: bench_sensors(),
        relief: Default::default(),
    }
}

/// The bench's mineral oil (Table A.2: β_F = 5.3e8 Pa) with the axis's air
/// content ε_Air0; β_e from (2.58).
fn bench_fluid(air_fraction: f64) -> FluidParams {
    FluidParams {
        beta_fluid_pa: 5.3e8,
        air_fraction,
        constant_bulk_modulus_pa: None,
    }
}

/// Cross-port leakage C_L = 2e−12 m³/s/Pa of both bench cylinders (Table A.2).
fn bench_leakage() -> LeakageParams {
    LeakageParams {
        cross_port_m3_s_pa: 2e-12,
        ..LeakageParams::default()
    }
}

/// Constant supply at the backed-out bench pressure, tank at 0 bar gauge.
fn bench_supply() -> SupplyParams {
    SupplyParams::Constant {
        pressure_pa: BENCH_SUPPLY_PA,
        tank_pressure_pa: 0.0,
    }
}

/// Seed axis 3 (horizontal extender: friction, 4WREE 10 V50), Table A.2.
pub fn axis3() -> PlantParams {
    let (a_a, a_b, stroke) = (0.0045, 0.0030, 1.050);
    PlantParams {
        valve: valve("rexroth-4wree-10-v50").unwrap_or_else(default_valve),
        cylinder: CylinderParams {
            area_a_m2: a_a,
            area_b_m2: a_b,
            stroke_m: stroke,
            dead_volume_a_m3: 0.0011,
            // 0.0035 − A_B·stroke = 0.0035 − 0.0030·1.050 (as for axis 2).
            dead_volume_b_m3: 3.5e-4,
        },
        // M_eq backed out of Table 2.2's ω_n (121.0 / 125.6 rad/s at
        // x_P = 0.565 m, mean 317 kg); Table A.3's m3 + m4 = 362.3 kg is within
        // 15 %. Horizontal: no gravity ("ideally no gravity force impact", 2.8).
        load: LoadParams::Mass {
            mass_kg: 317.0,
            gravity_force_n: 0.0,
        },
        friction: FrictionParams {
            viscous_ns_m: 30_129.0,
            coulomb_n: 2_045.0,
            stribeck_n: 174.0,
            stribeck_velocity_m_s: 0.0010,
            tanh_gain_s_m: 2000.0,
        },
        fluid: bench_fluid(0.03),
        leakage: bench_leakage(),
        supply: bench_supply(),
        sensors: bench_sensors(),
        relief: Default::default(),
    }
}

/// ASSUMPTION: 1 µm position resolution (a typical magnetostrictive
/// transducer), no noise; the seed does not state its sensors' resolution.
fn bench_sensors() -> SensorParams {
    SensorParams {
        position_resolution_m: 1.0e-6,
        ..SensorParams::default()
    }
}

fn default_valve() -> ValveParams {
    ValveParams {
        k_va: 1e-6,
        sigma: 1.0,
        flow_curve: FlowCurve::linear(),
        dynamics: dynamics(150.0 * PI, 220.0 * PI, 0.6, 15.0),
    }
}

/// Names accepted by [`scenario_document`].
pub fn names() -> &'static [&'static str] {
    &[
        "axis2_tc1",
        "axis2_tc2",
        "axis3_tc3",
        "axis2_tc1_msta",
        "axis3_tc3_mp",
    ]
}

/// A complete SPEC §7 scenario document (inline valve) by name. Controllers:
/// the benchmark PI of Table A.6 (K_f in m/s per unit input; δ_isw = 1 mm
/// as SPEC §5 suggests), or the seed's final M-STA / M-P for the variants.
pub fn scenario_document(name: &str) -> Option<Value> {
    let (axis, valve_id, tc, controller) = match name {
        "axis2_tc1" => (axis2(), "rexroth-4wrte-10-v1-100l", "tc1", pi_axis2()),
        "axis2_tc2" => (axis2(), "rexroth-4wrte-10-v1-100l", "tc2", pi_axis2()),
        "axis3_tc3" => (axis3(), "rexroth-4wree-10-v50", "tc3", pi_axis3()),
        "axis2_tc1_msta" => (
            axis2(),
            "rexroth-4wrte-10-v1-100l",
            "tc1",
            json!({"kind": "msta", "gamma_bar": 4.0, "delta": 8.0, "integral_window_m": 0.0002,
                   "error_unit_m": 0.001, "compensator": "agc"}),
        ),
        "axis3_tc3_mp" => (
            axis3(),
            "rexroth-4wree-10-v50",
            "tc3",
            json!({"kind": "mp", "alpha": 11.62, "gamma": 0.8, "error_unit_m": 0.001, "compensator": "agc"}),
        ),
        _ => return None,
    };
    let program = crate::reference::ReferenceProgram::preset(tc)?;
    let spec = valve_spec(valve_id)?;
    Some(json!({
        "schema": crate::scenario::SCHEMA,
        "axis": axis_document(&axis, spec.document()),
        "controller": controller,
        "reference": {"kind": "preset", "name": tc},
        "events": [],
        "sim": {
            "duration_s": program.duration_s(),
            "control_period_s": 0.001,
            "initial_position_m": program.start_m,
            "initial_pressure_a_pa": null,
            "initial_pressure_b_pa": null
        }
    }))
}

fn pi_axis2() -> Value {
    json!({"kind": "pi", "kp": 4.0, "ki": 4.0, "kf_pos": 0.45, "kf_neg": 0.29, "integral_window_m": 0.001})
}

fn pi_axis3() -> Value {
    json!({"kind": "pi", "kp": 11.62, "ki": 8.30, "kf_pos": 0.34, "kf_neg": 0.27, "integral_window_m": 0.001})
}

/// The `axis` section of a document for a plant and an inline valve JSON.
pub fn axis_document(p: &PlantParams, valve: Value) -> Value {
    let c = &p.cylinder;
    let f = &p.friction;
    let mut fluid =
        json!({"beta_fluid_pa": p.fluid.beta_fluid_pa, "air_fraction": p.fluid.air_fraction});
    if let Some(b) = p.fluid.constant_bulk_modulus_pa {
        fluid["bulk_modulus_pa"] = json!(b);
    }
    json!({
        "valve": valve,
        "cylinder": {"area_a_m2": c.area_a_m2, "area_b_m2": c.area_b_m2, "stroke_m": c.stroke_m,
                     "dead_volume_a_m3": c.dead_volume_a_m3, "dead_volume_b_m3": c.dead_volume_b_m3},
        "load": load_document(&p.load),
        "friction": {"viscous_ns_m": f.viscous_ns_m, "coulomb_n": f.coulomb_n, "stribeck_n": f.stribeck_n,
                     "stribeck_velocity_m_s": f.stribeck_velocity_m_s, "tanh_gain_s_m": f.tanh_gain_s_m},
        "fluid": fluid,
        "leakage": {"cross_port_m3_s_pa": p.leakage.cross_port_m3_s_pa,
                    "external_a_m3_s_pa": p.leakage.external_a_m3_s_pa,
                    "external_b_m3_s_pa": p.leakage.external_b_m3_s_pa},
        "supply": supply_document(&p.supply),
        "sensors": {"position_resolution_m": p.sensors.position_resolution_m,
                    "position_noise_m": p.sensors.position_noise_m,
                    "pressure_noise_pa": p.sensors.pressure_noise_pa,
                    "spool_noise": p.sensors.spool_noise, "seed": p.sensors.seed}
    })
}

fn load_document(l: &LoadParams) -> Value {
    match l {
        LoadParams::Mass {
            mass_kg,
            gravity_force_n,
        } => {
            json!({"kind": "mass", "mass_kg": mass_kg, "gravity_force_n": gravity_force_n})
        }
        LoadParams::Boom(b) => json!({
            "kind": "boom", "l_oc_m": b.l_oc_m, "l_od_m": b.l_od_m, "l_cd_min_m": b.l_cd_min_m,
            "inertia_kg_m2": b.inertia_kg_m2, "mass_kg": b.mass_kg, "cog_radius_m": b.cog_radius_m,
            "angle_offset_rad": b.angle_offset_rad, "gravity_phase_rad": b.gravity_phase_rad
        }),
    }
}

fn supply_document(s: &SupplyParams) -> Value {
    match s {
        SupplyParams::Constant {
            pressure_pa,
            tank_pressure_pa,
        } => {
            json!({"kind": "constant", "pressure_pa": pressure_pa, "tank_pressure_pa": tank_pressure_pa})
        }
        SupplyParams::Pump {
            pump: p,
            tank_pressure_pa,
        } => json!({
            "kind": "pump", "set_pressure_pa": p.set_pressure_pa, "tank_pressure_pa": tank_pressure_pa,
            "displacement_m3_rad": p.displacement_m3_rad, "shaft_speed_rad_s": p.shaft_speed_rad_s,
            "volume_m3": p.volume_m3, "leakage_m3_s_pa": p.leakage_m3_s_pa,
            "swivel_omega_rad_s": p.swivel_omega_rad_s, "swivel_zeta": p.swivel_zeta,
            "regulator_gain_1_pa": p.regulator_gain_1_pa
        }),
    }
}
