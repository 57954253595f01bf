//! Plant fixtures shared by the integration-test binaries `linear` and
//! `tuning` (each declares this module with `mod support;`).

use sim_core::params::*;

/// An axis-2-like mass load from Table A.2 (areas, volumes, C_L, B_h, β_F,
/// ε_Air0), a 4WRTE 10 V1-100L (100 l/min at 5 bar per edge, σ = 0.5,
/// Table A.5 dynamics, (4.27) delay), 160 bar supply. Independent of the
/// presets so these tests pin the analysis, not the preset values.
pub fn axis2_like(mass_kg: f64, gravity_force_n: f64) -> PlantParams {
    PlantParams {
        valve: ValveParams {
            k_va: 100.0 / 60_000.0 / 5.0e5_f64.sqrt(),
            sigma: 0.5,
            flow_curve: FlowCurve {
                points: vec![(0.0, 0.0), (1.0, 1.0)],
            },
            dynamics: ValveDynamics {
                omega1_rad_s: 150.0 * std::f64::consts::PI,
                omega2_rad_s: 220.0 * std::f64::consts::PI,
                zeta: 0.6,
                slew_per_s: 15.0,
                delay_s: 0.021,
                order: ValveOrder::ThirdOrder,
            },
        },
        cylinder: CylinderParams {
            area_a_m2: 0.0127,
            area_b_m2: 0.0096,
            stroke_m: 0.583,
            dead_volume_a_m3: 0.0011,
            dead_volume_b_m3: 0.0061 - 0.0096 * 0.583,
        },
        load: LoadParams::Mass {
            mass_kg,
            gravity_force_n,
        },
        friction: FrictionParams {
            viscous_ns_m: 10_900.0,
            coulomb_n: 500.0,
            stribeck_n: 300.0,
            stribeck_velocity_m_s: 0.0011,
            tanh_gain_s_m: 2000.0,
        },
        fluid: FluidParams {
            beta_fluid_pa: 5.3e8,
            air_fraction: 0.04,
            constant_bulk_modulus_pa: None,
        },
        leakage: LeakageParams {
            cross_port_m3_s_pa: 2e-12,
            ..Default::default()
        },
        supply: SupplyParams::Constant {
            pressure_pa: 160e5,
            tank_pressure_pa: 0.0,
        },
        sensors: SensorParams::default(),
        relief: Default::default(),
    }
}
