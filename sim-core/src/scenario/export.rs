//! The validated scenario written back as a SPEC §7 document: derived from
//! the typed values (never a copy of what was uploaded), so what is exported
//! is what is simulated. Every default is written out; the inline valve's
//! rating is chosen so that K_vA survives the round trip bit for bit.

use serde_json::Value;

use super::raw::*;
use super::{SCHEMA, Scenario, SimSettings};
use crate::params::{
    CylinderParams, FluidParams, FrictionParams, LeakageParams, LoadParams, PlantParams,
    ReliefCharacteristic, ReliefParams, ReliefValveParams, SensorParams, SupplyParams,
    ValveDynamics, ValveOrder, ValveParams,
};
use crate::plant::Integrator;
use crate::plant::events::Event;
use crate::reference::{PRESETS, ReferenceProgram, Segment};

/// Δp per edge the exported inline valve is rated at, Pa (2²² Pa ≈ 41.9 bar).
/// Its square root is 2¹¹, so Q = K_vA·2¹¹ and K_vA = Q/2¹¹ are exact in
/// binary floating point: the re-validated document has the same K_vA.
pub const EXPORT_RATED_DP_PA: f64 = 4_194_304.0;

impl Scenario {
    /// The scenario as a raw document (SPEC §7) that validates back to an
    /// equal scenario (the valve always inline: its parameters are the truth).
    pub fn to_raw(&self) -> RawScenario {
        RawScenario {
            schema: SCHEMA.to_string(),
            axis: raw_axis(&self.plant, self.facts.cylinder_rated_pressure_pa),
            controller: self.controller.clone(),
            reference: raw_reference(&self.reference),
            events: self.events.iter().map(raw_event).collect(),
            sim: raw_sim(&self.sim),
        }
    }

    /// [`Scenario::to_raw`] as JSON.
    pub fn to_document(&self) -> Value {
        serde_json::to_value(self.to_raw()).unwrap_or(Value::Null)
    }
}

/// The `axis` section of a plant (the valve inline).
pub fn raw_axis(p: &PlantParams, cylinder_rated_pressure_pa: Option<f64>) -> RawAxis {
    RawAxis {
        valve: raw_valve(&p.valve),
        cylinder: raw_cylinder(&p.cylinder, cylinder_rated_pressure_pa),
        load: raw_load(&p.load),
        friction: raw_friction(&p.friction),
        fluid: raw_fluid(&p.fluid),
        leakage: raw_leakage(&p.leakage),
        supply: raw_supply(&p.supply),
        sensors: raw_sensors(&p.sensors),
        relief_valves: raw_relief(&p.relief),
    }
}

/// `axis.relief_valves`, absent when none is fitted (issue #14).
fn raw_relief(r: &ReliefParams) -> Option<RawReliefValves> {
    let one = |v: &Option<ReliefValveParams>| {
        v.map(|v| RawReliefValve {
            cracking_pressure_pa: v.cracking_pa,
            override_pa: v.override_pa,
            rated_flow_m3_s: v.rated_flow_m3_s,
            characteristic: Some(
                match v.characteristic {
                    ReliefCharacteristic::Linear => "linear",
                    ReliefCharacteristic::Quadratic => "quadratic",
                }
                .to_string(),
            ),
        })
    };
    r.any().then(|| RawReliefValves {
        supply: one(&r.supply),
        port_a: one(&r.port_a),
        port_b: one(&r.port_b),
        anti_cavitation_a: one(&r.anti_cavitation_a),
        anti_cavitation_b: one(&r.anti_cavitation_b),
    })
}

fn raw_valve(v: &ValveParams) -> RawValve {
    RawValve {
        catalog_id: None,
        rated_flow_m3_s: Some(v.k_va * EXPORT_RATED_DP_PA.sqrt()),
        rated_dp_per_edge_pa: Some(EXPORT_RATED_DP_PA),
        sigma: Some(v.sigma),
        deadband: None,
        flow_curve: Some(v.flow_curve.points.clone()),
        dynamics: Some(raw_dynamics(&v.dynamics)),
    }
}

fn raw_dynamics(d: &ValveDynamics) -> RawDynamics {
    let (order, omega2) = match d.order {
        ValveOrder::ThirdOrder => ("third_order", Some(d.omega2_rad_s)),
        ValveOrder::SecondOrder => ("second_order", None),
    };
    RawDynamics {
        omega1_rad_s: d.omega1_rad_s,
        omega2_rad_s: omega2,
        zeta: d.zeta,
        slew_per_s: d.slew_per_s,
        delay_s: d.delay_s,
        order: Some(order.to_string()),
    }
}

fn raw_cylinder(c: &CylinderParams, rated_pressure_pa: Option<f64>) -> RawCylinder {
    RawCylinder {
        area_a_m2: Some(c.area_a_m2),
        area_b_m2: Some(c.area_b_m2),
        bore_m: None,
        rod_m: None,
        stroke_m: c.stroke_m,
        dead_volume_a_m3: c.dead_volume_a_m3,
        dead_volume_b_m3: c.dead_volume_b_m3,
        rated_pressure_pa,
    }
}

fn raw_load(l: &LoadParams) -> RawLoad {
    let mut r = RawLoad {
        kind: String::new(),
        mass_kg: None,
        gravity_force_n: None,
        incline_deg: None,
        l_oc_m: None,
        l_od_m: None,
        l_cd_min_m: None,
        inertia_kg_m2: None,
        cog_radius_m: None,
        angle_offset_rad: None,
        gravity_phase_rad: None,
    };
    match *l {
        LoadParams::Mass {
            mass_kg,
            gravity_force_n,
        } => {
            r.kind = "mass".into();
            r.mass_kg = Some(mass_kg);
            r.gravity_force_n = Some(gravity_force_n);
        }
        LoadParams::Boom(b) => {
            r.kind = "boom".into();
            r.mass_kg = Some(b.mass_kg);
            r.l_oc_m = Some(b.l_oc_m);
            r.l_od_m = Some(b.l_od_m);
            r.l_cd_min_m = Some(b.l_cd_min_m);
            r.inertia_kg_m2 = Some(b.inertia_kg_m2);
            r.cog_radius_m = Some(b.cog_radius_m);
            r.angle_offset_rad = Some(b.angle_offset_rad);
            r.gravity_phase_rad = Some(b.gravity_phase_rad);
        }
    }
    r
}

fn raw_friction(f: &FrictionParams) -> RawFriction {
    RawFriction {
        viscous_ns_m: Some(f.viscous_ns_m),
        coulomb_n: Some(f.coulomb_n),
        stribeck_n: Some(f.stribeck_n),
        stribeck_velocity_m_s: Some(f.stribeck_velocity_m_s),
        tanh_gain_s_m: Some(f.tanh_gain_s_m),
    }
}

fn raw_fluid(f: &FluidParams) -> RawFluid {
    RawFluid {
        beta_fluid_pa: Some(f.beta_fluid_pa),
        air_fraction: Some(f.air_fraction),
        bulk_modulus_pa: f.constant_bulk_modulus_pa,
    }
}

fn raw_leakage(l: &LeakageParams) -> RawLeakage {
    RawLeakage {
        cross_port_m3_s_pa: Some(l.cross_port_m3_s_pa),
        external_a_m3_s_pa: Some(l.external_a_m3_s_pa),
        external_b_m3_s_pa: Some(l.external_b_m3_s_pa),
    }
}

fn raw_supply(s: &SupplyParams) -> RawSupply {
    let mut r = RawSupply {
        kind: String::new(),
        pressure_pa: None,
        tank_pressure_pa: None,
        set_pressure_pa: None,
        displacement_m3_rad: None,
        shaft_speed_rad_s: None,
        volume_m3: None,
        leakage_m3_s_pa: None,
        swivel_omega_rad_s: None,
        swivel_zeta: None,
        regulator_gain_1_pa: None,
    };
    match *s {
        SupplyParams::Constant {
            pressure_pa,
            tank_pressure_pa,
        } => {
            r.kind = "constant".into();
            r.pressure_pa = Some(pressure_pa);
            r.tank_pressure_pa = Some(tank_pressure_pa);
        }
        SupplyParams::Pump {
            pump,
            tank_pressure_pa,
        } => {
            r.kind = "pump".into();
            r.tank_pressure_pa = Some(tank_pressure_pa);
            r.set_pressure_pa = Some(pump.set_pressure_pa);
            r.displacement_m3_rad = Some(pump.displacement_m3_rad);
            r.shaft_speed_rad_s = Some(pump.shaft_speed_rad_s);
            r.volume_m3 = Some(pump.volume_m3);
            r.leakage_m3_s_pa = Some(pump.leakage_m3_s_pa);
            r.swivel_omega_rad_s = Some(pump.swivel_omega_rad_s);
            r.swivel_zeta = Some(pump.swivel_zeta);
            r.regulator_gain_1_pa = Some(pump.regulator_gain_1_pa);
        }
    }
    r
}

fn raw_sensors(s: &SensorParams) -> RawSensors {
    RawSensors {
        position_resolution_m: Some(s.position_resolution_m),
        position_noise_m: Some(s.position_noise_m),
        pressure_noise_pa: Some(s.pressure_noise_pa),
        spool_noise: Some(s.spool_noise),
        seed: Some(s.seed),
    }
}

/// The SPEC §5 preset a program is one pass of, if any (compared as values,
/// so a program built from segments that equal a preset is named after it).
pub fn preset_name(r: &ReferenceProgram) -> Option<&'static str> {
    let single = r.single_pass();
    PRESETS
        .into_iter()
        .find(|n| ReferenceProgram::preset(n).is_some_and(|p| p == single))
}

/// The `reference` section: a preset by name when it is one, else segments.
pub fn raw_reference(r: &ReferenceProgram) -> RawReference {
    let repeat = (r.repeat != 1).then_some(r.repeat);
    if let Some(name) = preset_name(r) {
        return RawReference {
            kind: "preset".into(),
            name: Some(name.into()),
            start_m: None,
            segments: None,
            repeat,
        };
    }
    RawReference {
        repeat,
        ..raw_segments_reference(r)
    }
}

/// The `reference` section of kind `segments` (an editable copy of any
/// program, presets too), with `repeat` always given.
pub fn raw_segments_reference(r: &ReferenceProgram) -> RawReference {
    RawReference {
        kind: "segments".into(),
        name: None,
        start_m: Some(r.start_m),
        segments: Some(r.segments.iter().map(raw_segment).collect()),
        repeat: Some(r.repeat),
    }
}

fn raw_segment(s: &Segment) -> RawSegment {
    let (kind, to_m) = match *s {
        Segment::Quintic { to_m, .. } => ("quintic", Some(to_m)),
        Segment::Dwell { .. } => ("dwell", None),
    };
    RawSegment {
        kind: kind.into(),
        to_m,
        duration_s: Some(s.duration_s()),
        max_velocity_m_s: None,
    }
}

fn raw_event(e: &Event) -> RawEvent {
    let mut r = RawEvent {
        t_s: e.t_s(),
        kind: String::new(),
        force_n: None,
        duration_s: None,
        mass_kg: None,
        factor: None,
        pressure_pa: None,
        amplitude_pa: None,
        frequency_hz: None,
    };
    match *e {
        Event::ForceStep { force_n, .. } => {
            r.kind = "force_step".into();
            r.force_n = Some(force_n);
        }
        Event::ForceRamp {
            duration_s,
            force_n,
            ..
        } => {
            r.kind = "force_ramp".into();
            r.force_n = Some(force_n);
            r.duration_s = Some(duration_s);
        }
        Event::MassChange { factor, .. } => {
            r.kind = "mass_change".into();
            r.factor = Some(factor);
        }
        Event::SupplyStep { pressure_pa, .. } => {
            r.kind = "supply_step".into();
            r.pressure_pa = Some(pressure_pa);
        }
        Event::SupplyRipple {
            amplitude_pa,
            frequency_hz,
            ..
        } => {
            r.kind = "supply_ripple".into();
            r.amplitude_pa = Some(amplitude_pa);
            r.frequency_hz = Some(frequency_hz);
        }
    }
    r
}

fn raw_sim(s: &SimSettings) -> RawSim {
    let n = &s.numerics;
    RawSim {
        duration_s: Some(s.duration_s),
        control_period_s: Some(s.control_period_s),
        initial_position_m: Some(s.initial_position_m),
        initial_pressure_a_pa: s.initial_pressure_a_pa,
        initial_pressure_b_pa: s.initial_pressure_b_pa,
        max_step_s: Some(n.max_step_s),
        max_substeps: u32::try_from(n.max_substeps).ok(),
        laminar_pressure_pa: Some(n.laminar_pressure_pa),
        substep_multiplier: u32::try_from(n.substep_multiplier).ok(),
        // Written only when not the default, so documents stay as they were.
        integrator: (n.integrator != Integrator::default()).then_some(n.integrator),
    }
}
