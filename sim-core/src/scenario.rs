//! The scenario format of SPEC §7: raw serde types exactly as uploaded
//! (unknown fields rejected with their path, see [`raw`]), then validation
//! into the types the simulation trusts, every message naming the JSON
//! path and the allowed range.

mod export;
pub mod raw;

pub use export::{EXPORT_RATED_DP_PA, preset_name, raw_axis, raw_segments_reference};

use serde_json::Value;

use crate::control::ControllerConfig;
use crate::error::ScenarioError;
use crate::params::{
    BoomParams, CylinderParams, FlowCurve, FluidParams, FrictionParams, G_M_S2, LeakageParams,
    LoadParams, PlantParams, PumpParams, ReliefCharacteristic, ReliefParams, ReliefValveParams,
    SensorParams, SupplyParams, ValveDynamics, ValveOrder, ValveParams,
};
use crate::plant::events::Event;
use crate::plant::validate::{in_left_open, in_range};
use crate::plant::{Initial, Numerics};
use crate::presets;
use crate::reference::{ReferenceProgram, Segment};
use raw::*;

/// The schema tag every document carries.
pub const SCHEMA: &str = "hydrotune.scenario/1";

/// Resolves `axis.valve.catalog_id` (implemented by the valve-catalog crate).
pub trait ValveResolver {
    /// The model parameters of a catalogue valve, or `None` if unknown.
    fn resolve_valve(&self, catalog_id: &str) -> Option<ValveParams>;
}

/// A resolver that knows no catalogue ids (inline valves only).
pub struct NoCatalog;

impl ValveResolver for NoCatalog {
    fn resolve_valve(&self, _catalog_id: &str) -> Option<ValveParams> {
        None
    }
}

/// Simulation settings (the `sim` section), validated.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SimSettings {
    pub duration_s: f64,
    pub control_period_s: f64,
    pub initial_position_m: f64,
    pub initial_pressure_a_pa: Option<f64>,
    pub initial_pressure_b_pa: Option<f64>,
    pub numerics: Numerics,
}

impl SimSettings {
    /// Control period when `sim.control_period_s` is absent, s: 1 ms, the
    /// bench PLC's scan time (SPEC §3.7; seed section 2.1, MLC L65).
    pub const DEFAULT_CONTROL_PERIOD_S: f64 = 1e-3;

    pub fn initial(&self) -> Initial {
        Initial {
            x_m: self.initial_position_m,
            p_a_pa: self.initial_pressure_a_pa,
            p_b_pa: self.initial_pressure_b_pa,
        }
    }

    /// Number of control periods of a run.
    pub fn steps(&self) -> usize {
        (self.duration_s / self.control_period_s).round() as usize
    }
}

/// What a document states about its components beyond the simulated model:
/// where the valve came from and ratings the twin does not simulate but
/// the wizard checks and the sheet prints.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ComponentFacts {
    /// `axis.valve.catalog_id` when the valve came from the catalogue (its
    /// parameters are in [`PlantParams::valve`]).
    pub valve_catalog_id: Option<String>,
    /// `axis.cylinder.rated_pressure_pa`: the cylinder's nominal rating, Pa.
    pub cylinder_rated_pressure_pa: Option<f64>,
}

/// A validated scenario: only typed values. The document it came from is
/// not kept; [`Scenario::to_raw`] writes an equivalent one from these.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub plant: PlantParams,
    pub facts: ComponentFacts,
    pub controller: ControllerConfig,
    pub reference: ReferenceProgram,
    pub events: Vec<Event>,
    pub sim: SimSettings,
}

impl Scenario {
    /// Parse and validate a scenario from JSON text.
    pub fn from_json(text: &str, resolver: &dyn ValveResolver) -> Result<Self, ScenarioError> {
        let value: Value = serde_json::from_str(text)
            .map_err(|e| ScenarioError::new("(document)", format!("not valid JSON: {e}")))?;
        Self::from_value(value, resolver)
    }

    /// Parse and validate an already parsed JSON value.
    pub fn from_value(value: Value, resolver: &dyn ValveResolver) -> Result<Self, ScenarioError> {
        Self::from_raw(&RawScenario::from_value(&value)?, resolver)
    }

    /// Validate a parsed document (the serde errors are behind it: only the
    /// schema tag, the controller's ranges and the physics are checked here).
    pub fn from_raw(
        raw: &RawScenario,
        resolver: &dyn ValveResolver,
    ) -> Result<Self, ScenarioError> {
        if raw.schema != SCHEMA {
            return Err(ScenarioError::new(
                "schema",
                format!("must be \"{SCHEMA}\", got \"{}\"", raw.schema),
            ));
        }
        let controller = raw.controller.clone();
        controller.validate("controller")?;
        let plant = build_plant(&raw.axis, resolver)?;
        let reference = build_reference(&raw.reference)?;
        let sim = build_sim(&raw.sim, &plant, &reference)?;
        let events = build_events(&raw.events, &plant, &sim)?;
        Ok(Self {
            facts: ComponentFacts {
                valve_catalog_id: raw.axis.valve.catalog_id.clone(),
                cylinder_rated_pressure_pa: raw.axis.cylinder.rated_pressure_pa,
            },
            plant,
            controller,
            reference,
            events,
            sim,
        })
    }
}

impl RawScenario {
    /// The document's serde form; an error names the JSON path (unknown
    /// fields, wrong types, a controller kind that does not exist).
    pub fn from_value(value: &Value) -> Result<Self, ScenarioError> {
        serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            let field = if path == "." {
                "(document)".to_string()
            } else {
                path
            };
            ScenarioError::new(field, e.inner().to_string())
        })
    }
}

// ---------------------------------------------------------------- helpers

fn forbid(field: &str, present: bool, why: &str) -> Result<(), ScenarioError> {
    if present {
        Err(ScenarioError::new(field, format!("not allowed {why}")))
    } else {
        Ok(())
    }
}

fn require(field: &str, v: Option<f64>, why: &str) -> Result<f64, ScenarioError> {
    v.ok_or_else(|| ScenarioError::new(field, format!("required {why}")))
}

fn kind_error(field: &str, got: &str, allowed: &[&str]) -> ScenarioError {
    ScenarioError::new(
        field,
        format!("unknown kind \"{got}\", expected one of {allowed:?}"),
    )
}

// ---------------------------------------------------------------- axis

fn build_plant(a: &RawAxis, resolver: &dyn ValveResolver) -> Result<PlantParams, ScenarioError> {
    let valve = build_valve(&a.valve, resolver)?;
    let cylinder = build_cylinder(&a.cylinder)?;
    let load = build_load(&a.load)?;
    let supply = build_supply(&a.supply)?;
    let plant = PlantParams {
        valve,
        cylinder,
        load,
        friction: build_friction(&a.friction),
        fluid: build_fluid(&a.fluid),
        leakage: LeakageParams {
            cross_port_m3_s_pa: a.leakage.cross_port_m3_s_pa.unwrap_or(0.0),
            external_a_m3_s_pa: a.leakage.external_a_m3_s_pa.unwrap_or(0.0),
            external_b_m3_s_pa: a.leakage.external_b_m3_s_pa.unwrap_or(0.0),
        },
        supply,
        sensors: build_sensors(&a.sensors),
        relief: build_relief(a.relief_valves.as_ref(), &supply)?,
    };
    plant.validate()?;
    Ok(plant)
}

/// Smallest rated flow accepted, m³/s (0.06 l/min; issue #17 item 11: a
/// valve rated at essentially zero flow was accepted and "controlled" an
/// axis that cannot move). The catalogue's smallest valve is rated 5 l/min.
pub const MIN_RATED_FLOW_M3_S: f64 = 1e-6;

fn build_valve(v: &RawValve, resolver: &dyn ValveResolver) -> Result<ValveParams, ScenarioError> {
    let p = "axis.valve";
    if let Some(id) = &v.catalog_id {
        let why = "together with catalog_id (give either a catalogue id or an inline valve)";
        forbid(
            &format!("{p}.rated_flow_m3_s"),
            v.rated_flow_m3_s.is_some(),
            why,
        )?;
        forbid(
            &format!("{p}.rated_dp_per_edge_pa"),
            v.rated_dp_per_edge_pa.is_some(),
            why,
        )?;
        forbid(&format!("{p}.sigma"), v.sigma.is_some(), why)?;
        forbid(&format!("{p}.deadband"), v.deadband.is_some(), why)?;
        forbid(&format!("{p}.flow_curve"), v.flow_curve.is_some(), why)?;
        forbid(&format!("{p}.dynamics"), v.dynamics.is_some(), why)?;
        return resolver.resolve_valve(id).ok_or_else(|| {
            ScenarioError::new(
                format!("{p}.catalog_id"),
                format!("unknown catalogue id \"{id}\""),
            )
        });
    }
    let why = "for an inline valve (or give catalog_id)";
    let q = require(&format!("{p}.rated_flow_m3_s"), v.rated_flow_m3_s, why)?;
    in_range(&format!("{p}.rated_flow_m3_s"), q, MIN_RATED_FLOW_M3_S, 0.5)?;
    let dp = require(
        &format!("{p}.rated_dp_per_edge_pa"),
        v.rated_dp_per_edge_pa,
        why,
    )?;
    in_range(&format!("{p}.rated_dp_per_edge_pa"), dp, 1e4, 1e7)?;
    let sigma = require(&format!("{p}.sigma"), v.sigma, why)?;
    let curve = match (&v.flow_curve, v.deadband) {
        (Some(_), Some(_)) => {
            return Err(ScenarioError::new(
                format!("{p}.deadband"),
                "not allowed together with flow_curve (put the overlap into the table)",
            ));
        }
        (Some(pts), None) => FlowCurve {
            points: pts.clone(),
        },
        (None, Some(d)) => {
            in_range(&format!("{p}.deadband"), d, 0.0, 0.9)?;
            FlowCurve::with_deadband(d)
        }
        (None, None) => FlowCurve::linear(),
    };
    curve.validate(&format!("{p}.flow_curve"))?;
    let d = v
        .dynamics
        .as_ref()
        .ok_or_else(|| ScenarioError::new(format!("{p}.dynamics"), format!("required {why}")))?;
    Ok(ValveParams {
        k_va: q / dp.sqrt(),
        sigma,
        flow_curve: curve,
        dynamics: build_dynamics(d)?,
    })
}

fn build_dynamics(d: &RawDynamics) -> Result<ValveDynamics, ScenarioError> {
    let p = "axis.valve.dynamics";
    let order = match d.order.as_deref() {
        None | Some("third_order") => ValveOrder::ThirdOrder,
        Some("second_order") => ValveOrder::SecondOrder,
        Some(o) => {
            return Err(kind_error(
                &format!("{p}.order"),
                o,
                &["third_order", "second_order"],
            ));
        }
    };
    let omega2 = match order {
        ValveOrder::ThirdOrder => require(
            &format!("{p}.omega2_rad_s"),
            d.omega2_rad_s,
            "for a third-order valve",
        )?,
        ValveOrder::SecondOrder => {
            forbid(
                &format!("{p}.omega2_rad_s"),
                d.omega2_rad_s.is_some(),
                "for a second-order valve",
            )?;
            0.0
        }
    };
    Ok(ValveDynamics {
        omega1_rad_s: d.omega1_rad_s,
        omega2_rad_s: omega2,
        zeta: d.zeta,
        slew_per_s: d.slew_per_s,
        delay_s: d.delay_s,
        order,
    })
}

fn build_cylinder(c: &RawCylinder) -> Result<CylinderParams, ScenarioError> {
    let p = "axis.cylinder";
    let (area_a, area_b) = match (c.area_a_m2, c.area_b_m2, c.bore_m, c.rod_m) {
        (Some(a), Some(b), None, None) => (a, b),
        (None, None, Some(bore), Some(rod)) => {
            in_range(&format!("{p}.bore_m"), bore, 1e-3, 5.0)?;
            in_range(&format!("{p}.rod_m"), rod, 0.0, bore)?;
            if rod >= bore {
                return Err(ScenarioError::new(
                    format!("{p}.rod_m"),
                    "must be smaller than bore_m",
                ));
            }
            let a = std::f64::consts::FRAC_PI_4 * bore * bore;
            (a, a - std::f64::consts::FRAC_PI_4 * rod * rod)
        }
        _ => {
            return Err(ScenarioError::new(
                p,
                "give either area_a_m2 and area_b_m2, or bore_m and rod_m (not a mix)",
            ));
        }
    };
    if let Some(r) = c.rated_pressure_pa {
        in_range(&format!("{p}.rated_pressure_pa"), r, 1e5, 1e8)?;
    }
    Ok(CylinderParams {
        area_a_m2: area_a,
        area_b_m2: area_b,
        stroke_m: c.stroke_m,
        dead_volume_a_m3: c.dead_volume_a_m3,
        dead_volume_b_m3: c.dead_volume_b_m3,
    })
}

fn build_load(l: &RawLoad) -> Result<LoadParams, ScenarioError> {
    let p = "axis.load";
    match l.kind.as_str() {
        "mass" => {
            let why = "for kind \"mass\"";
            for (name, v) in [
                ("l_oc_m", l.l_oc_m),
                ("l_od_m", l.l_od_m),
                ("l_cd_min_m", l.l_cd_min_m),
                ("inertia_kg_m2", l.inertia_kg_m2),
                ("cog_radius_m", l.cog_radius_m),
                ("angle_offset_rad", l.angle_offset_rad),
                ("gravity_phase_rad", l.gravity_phase_rad),
            ] {
                forbid(&format!("{p}.{name}"), v.is_some(), why)?;
            }
            let mass = require(&format!("{p}.mass_kg"), l.mass_kg, why)?;
            in_range(&format!("{p}.mass_kg"), mass, 1e-3, 1e8)?;
            let gravity = match (l.gravity_force_n, l.incline_deg) {
                (Some(_), Some(_)) => {
                    return Err(ScenarioError::new(
                        format!("{p}.incline_deg"),
                        "not allowed together with gravity_force_n",
                    ));
                }
                (Some(f), None) => f,
                (None, Some(deg)) => {
                    in_range(&format!("{p}.incline_deg"), deg, -90.0, 90.0)?;
                    mass * G_M_S2 * deg.to_radians().sin()
                }
                (None, None) => 0.0,
            };
            Ok(LoadParams::Mass {
                mass_kg: mass,
                gravity_force_n: gravity,
            })
        }
        "boom" => {
            let why = "for kind \"boom\"";
            forbid(
                &format!("{p}.gravity_force_n"),
                l.gravity_force_n.is_some(),
                why,
            )?;
            forbid(&format!("{p}.incline_deg"), l.incline_deg.is_some(), why)?;
            let d = presets::axis2_boom();
            Ok(LoadParams::Boom(BoomParams {
                l_oc_m: l.l_oc_m.unwrap_or(d.l_oc_m),
                l_od_m: l.l_od_m.unwrap_or(d.l_od_m),
                l_cd_min_m: l.l_cd_min_m.unwrap_or(d.l_cd_min_m),
                inertia_kg_m2: l.inertia_kg_m2.unwrap_or(d.inertia_kg_m2),
                mass_kg: l.mass_kg.unwrap_or(d.mass_kg),
                cog_radius_m: l.cog_radius_m.unwrap_or(d.cog_radius_m),
                angle_offset_rad: l.angle_offset_rad.unwrap_or(d.angle_offset_rad),
                gravity_phase_rad: l.gravity_phase_rad.unwrap_or(d.gravity_phase_rad),
            }))
        }
        k => Err(kind_error(&format!("{p}.kind"), k, &["mass", "boom"])),
    }
}

/// Defaults: no friction force; the shape constants of Table A.2
/// (documented on [`FrictionParams`]).
fn build_friction(f: &RawFriction) -> FrictionParams {
    FrictionParams {
        viscous_ns_m: f.viscous_ns_m.unwrap_or(0.0),
        coulomb_n: f.coulomb_n.unwrap_or(0.0),
        stribeck_n: f.stribeck_n.unwrap_or(0.0),
        stribeck_velocity_m_s: f
            .stribeck_velocity_m_s
            .unwrap_or(FrictionParams::DEFAULT_STRIBECK_VELOCITY_M_S),
        tanh_gain_s_m: f
            .tanh_gain_s_m
            .unwrap_or(FrictionParams::DEFAULT_TANH_GAIN_S_M),
    }
}

/// Defaults: the seed's bench fluid (documented on [`FluidParams`]).
fn build_fluid(f: &RawFluid) -> FluidParams {
    FluidParams {
        beta_fluid_pa: f
            .beta_fluid_pa
            .unwrap_or(FluidParams::DEFAULT_BETA_FLUID_PA),
        air_fraction: f.air_fraction.unwrap_or(FluidParams::DEFAULT_AIR_FRACTION),
        constant_bulk_modulus_pa: f.bulk_modulus_pa,
    }
}

fn build_supply(s: &RawSupply) -> Result<SupplyParams, ScenarioError> {
    let p = "axis.supply";
    let tank = s.tank_pressure_pa.unwrap_or(0.0);
    match s.kind.as_str() {
        "constant" => {
            let why = "for kind \"constant\"";
            for (name, v) in [
                ("set_pressure_pa", s.set_pressure_pa),
                ("displacement_m3_rad", s.displacement_m3_rad),
                ("shaft_speed_rad_s", s.shaft_speed_rad_s),
                ("volume_m3", s.volume_m3),
                ("leakage_m3_s_pa", s.leakage_m3_s_pa),
                ("swivel_omega_rad_s", s.swivel_omega_rad_s),
                ("swivel_zeta", s.swivel_zeta),
                ("regulator_gain_1_pa", s.regulator_gain_1_pa),
            ] {
                forbid(&format!("{p}.{name}"), v.is_some(), why)?;
            }
            let pressure = require(&format!("{p}.pressure_pa"), s.pressure_pa, why)?;
            Ok(SupplyParams::Constant {
                pressure_pa: pressure,
                tank_pressure_pa: tank,
            })
        }
        "pump" => {
            let why = "for kind \"pump\"";
            forbid(&format!("{p}.pressure_pa"), s.pressure_pa.is_some(), why)?;
            let set = require(&format!("{p}.set_pressure_pa"), s.set_pressure_pa, why)?;
            let d = presets::bench_pump(set);
            Ok(SupplyParams::Pump {
                pump: PumpParams {
                    set_pressure_pa: set,
                    displacement_m3_rad: s.displacement_m3_rad.unwrap_or(d.displacement_m3_rad),
                    shaft_speed_rad_s: s.shaft_speed_rad_s.unwrap_or(d.shaft_speed_rad_s),
                    volume_m3: s.volume_m3.unwrap_or(d.volume_m3),
                    leakage_m3_s_pa: s.leakage_m3_s_pa.unwrap_or(d.leakage_m3_s_pa),
                    swivel_omega_rad_s: s.swivel_omega_rad_s.unwrap_or(d.swivel_omega_rad_s),
                    swivel_zeta: s.swivel_zeta.unwrap_or(d.swivel_zeta),
                    regulator_gain_1_pa: s.regulator_gain_1_pa.unwrap_or(d.regulator_gain_1_pa),
                },
                tank_pressure_pa: tank,
            })
        }
        k => Err(kind_error(&format!("{p}.kind"), k, &["constant", "pump"])),
    }
}

/// `axis.relief_valves` (issue #14): every valve optional, none by default.
fn build_relief(
    r: Option<&RawReliefValves>,
    supply: &SupplyParams,
) -> Result<ReliefParams, ScenarioError> {
    let Some(r) = r else {
        return Ok(ReliefParams::default());
    };
    let p = "axis.relief_valves";
    let one = |name: &str, v: &Option<RawReliefValve>, lo: f64, hi: f64| {
        v.as_ref()
            .map(|v| build_relief_valve(&format!("{p}.{name}"), v, lo, hi))
            .transpose()
    };
    let relief = ReliefParams {
        supply: one("supply", &r.supply, 1e5, 1e8)?,
        port_a: one("port_a", &r.port_a, 1e5, 1e8)?,
        port_b: one("port_b", &r.port_b, 1e5, 1e8)?,
        anti_cavitation_a: one("anti_cavitation_a", &r.anti_cavitation_a, 0.0, 1e6)?,
        anti_cavitation_b: one("anti_cavitation_b", &r.anti_cavitation_b, 0.0, 1e6)?,
    };
    // An ideal constant source holds P_S: a relief that cracks below it
    // would have to pass the source's (unbounded) flow.
    if let (
        Some(v),
        SupplyParams::Constant {
            pressure_pa,
            tank_pressure_pa,
        },
    ) = (&relief.supply, supply)
    {
        let dp = pressure_pa - tank_pressure_pa;
        if v.cracking_pa < dp {
            return Err(ScenarioError::new(
                format!("{p}.supply.cracking_pressure_pa"),
                format!(
                    "must be at least the supply pressure difference P_S − P_T = {} Pa \
                     ({} bar) for a constant supply, got {} Pa",
                    dp,
                    crate::plant::validate::number(dp * 1e-5),
                    v.cracking_pa
                ),
            ));
        }
    }
    Ok(relief)
}

/// One relief or check valve; `lo`, `hi` bound its cracking pressure, Pa.
fn build_relief_valve(
    p: &str,
    v: &RawReliefValve,
    lo: f64,
    hi: f64,
) -> Result<ReliefValveParams, ScenarioError> {
    in_range(
        &format!("{p}.cracking_pressure_pa"),
        v.cracking_pressure_pa,
        lo,
        hi,
    )?;
    in_left_open(&format!("{p}.override_pa"), v.override_pa, 0.0, 1e7)?;
    in_left_open(&format!("{p}.rated_flow_m3_s"), v.rated_flow_m3_s, 0.0, 0.5)?;
    let characteristic = match v.characteristic.as_deref() {
        None | Some("linear") => ReliefCharacteristic::Linear,
        Some("quadratic") => ReliefCharacteristic::Quadratic,
        Some(k) => {
            return Err(kind_error(
                &format!("{p}.characteristic"),
                k,
                &["linear", "quadratic"],
            ));
        }
    };
    Ok(ReliefValveParams {
        cracking_pa: v.cracking_pressure_pa,
        override_pa: v.override_pa,
        rated_flow_m3_s: v.rated_flow_m3_s,
        characteristic,
    })
}

fn build_sensors(s: &RawSensors) -> SensorParams {
    SensorParams {
        position_resolution_m: s.position_resolution_m.unwrap_or(0.0),
        position_noise_m: s.position_noise_m.unwrap_or(0.0),
        pressure_noise_pa: s.pressure_noise_pa.unwrap_or(0.0),
        spool_noise: s.spool_noise.unwrap_or(0.0),
        seed: s.seed.unwrap_or(0),
    }
}

// ---------------------------------------------------------------- reference, sim, events

fn build_reference(r: &RawReference) -> Result<ReferenceProgram, ScenarioError> {
    let p = "reference";
    match r.kind.as_str() {
        "preset" => {
            let why = "for kind \"preset\"";
            forbid(&format!("{p}.start_m"), r.start_m.is_some(), why)?;
            forbid(&format!("{p}.segments"), r.segments.is_some(), why)?;
            let name = r.name.as_deref().ok_or_else(|| {
                ScenarioError::new(format!("{p}.name"), format!("required {why}"))
            })?;
            let mut prog = ReferenceProgram::preset(name).ok_or_else(|| {
                ScenarioError::new(
                    format!("{p}.name"),
                    format!(
                        "unknown preset \"{name}\", expected one of {:?}",
                        crate::reference::PRESETS
                    ),
                )
            })?;
            if let Some(n) = r.repeat {
                prog = ReferenceProgram::new(prog.start_m, prog.segments.clone(), n, p)?;
            }
            Ok(prog)
        }
        "segments" => {
            forbid(
                &format!("{p}.name"),
                r.name.is_some(),
                "for kind \"segments\"",
            )?;
            let start = require(&format!("{p}.start_m"), r.start_m, "for kind \"segments\"")?;
            let raw = r.segments.as_ref().ok_or_else(|| {
                ScenarioError::new(format!("{p}.segments"), "required for kind \"segments\"")
            })?;
            let mut at = start;
            let segs = raw
                .iter()
                .enumerate()
                .map(|(i, s)| build_segment(i, s, &mut at))
                .collect::<Result<Vec<_>, _>>()?;
            ReferenceProgram::new(start, segs, r.repeat.unwrap_or(1), p)
        }
        k => Err(kind_error(&format!("{p}.kind"), k, &["preset", "segments"])),
    }
}

/// One segment; `at` is the position the segment starts from (a move at a
/// velocity limit needs its distance).
fn build_segment(i: usize, s: &RawSegment, at: &mut f64) -> Result<Segment, ScenarioError> {
    let p = format!("reference.segments[{i}]");
    match s.kind.as_str() {
        "quintic" => {
            let to_m = require(&format!("{p}.to_m"), s.to_m, "for a quintic segment")?;
            let duration_s = quintic_duration(&p, s, to_m - *at)?;
            *at = to_m;
            Ok(Segment::Quintic { to_m, duration_s })
        }
        "dwell" => {
            forbid(&format!("{p}.to_m"), s.to_m.is_some(), "for a dwell")?;
            forbid(
                &format!("{p}.max_velocity_m_s"),
                s.max_velocity_m_s.is_some(),
                "for a dwell",
            )?;
            Ok(Segment::Dwell {
                duration_s: require(&format!("{p}.duration_s"), s.duration_s, "for a dwell")?,
            })
        }
        k => Err(kind_error(&format!("{p}.type"), k, &["quintic", "dwell"])),
    }
}

/// A quintic's peak speed is 1.875·|Δx|/T (the maximum of 30s²−60s³+30s⁴
/// at s = ½), so a velocity limit v gives T = 1.875·|Δx|/v.
fn quintic_duration(p: &str, s: &RawSegment, distance_m: f64) -> Result<f64, ScenarioError> {
    match (s.duration_s, s.max_velocity_m_s) {
        (Some(d), None) => Ok(d),
        (None, Some(v)) => {
            let field = format!("{p}.max_velocity_m_s");
            in_left_open(&field, v, 0.0, 10.0)?;
            if distance_m.abs() < 1e-9 {
                return Err(ScenarioError::new(
                    field,
                    "a move at a velocity limit needs a distance (use a dwell to hold)",
                ));
            }
            Ok(1.875 * distance_m.abs() / v)
        }
        (Some(_), Some(_)) => Err(ScenarioError::new(
            format!("{p}.max_velocity_m_s"),
            "give either duration_s or max_velocity_m_s, not both",
        )),
        (None, None) => Err(ScenarioError::new(
            format!("{p}.duration_s"),
            "required for a quintic segment (or give max_velocity_m_s)",
        )),
    }
}

fn build_sim(
    s: &RawSim,
    plant: &PlantParams,
    r: &ReferenceProgram,
) -> Result<SimSettings, ScenarioError> {
    let p = "sim";
    let period = s
        .control_period_s
        .unwrap_or(SimSettings::DEFAULT_CONTROL_PERIOD_S);
    in_range(&format!("{p}.control_period_s"), period, 1e-5, 0.1)?;
    let duration = s.duration_s.unwrap_or_else(|| r.duration_s());
    in_range(&format!("{p}.duration_s"), duration, period, 86_400.0)?;
    let stroke = plant.cylinder.stroke_m;
    let x0 = s.initial_position_m.unwrap_or(r.start_m);
    let x0_field = if s.initial_position_m.is_some() {
        "sim.initial_position_m"
    } else {
        "reference.start_m"
    };
    in_range(x0_field, x0, 0.0, stroke)?;
    check_reference_in_stroke(r, stroke)?;
    for (name, v) in [
        ("initial_pressure_a_pa", s.initial_pressure_a_pa),
        ("initial_pressure_b_pa", s.initial_pressure_b_pa),
    ] {
        if let Some(v) = v {
            in_range(&format!("{p}.{name}"), v, -0.9e5, 1e8)?;
        }
    }
    let d = Numerics::default();
    let max_step = s.max_step_s.unwrap_or(d.max_step_s.min(period));
    in_left_open(&format!("{p}.max_step_s"), max_step, 1e-7, period)?;
    let max_substeps = s.max_substeps.unwrap_or(d.max_substeps as u32);
    if !(1..=1_000_000).contains(&max_substeps) {
        return Err(ScenarioError::new(
            format!("{p}.max_substeps"),
            format!("must be in [1, 1000000], got {max_substeps}"),
        ));
    }
    let p_lam = s.laminar_pressure_pa.unwrap_or(d.laminar_pressure_pa);
    in_range(&format!("{p}.laminar_pressure_pa"), p_lam, 1e2, 1e6)?;
    let multiplier = s.substep_multiplier.unwrap_or(1);
    if !(1..=1000).contains(&multiplier) {
        return Err(ScenarioError::new(
            format!("{p}.substep_multiplier"),
            format!("must be in [1, 1000], got {multiplier}"),
        ));
    }
    Ok(SimSettings {
        duration_s: duration,
        control_period_s: period,
        initial_position_m: x0,
        initial_pressure_a_pa: s.initial_pressure_a_pa,
        initial_pressure_b_pa: s.initial_pressure_b_pa,
        numerics: Numerics {
            max_step_s: max_step,
            max_substeps: max_substeps as usize,
            laminar_pressure_pa: p_lam,
            substep_multiplier: multiplier as usize,
            integrator: s.integrator.unwrap_or_default(),
        },
    })
}

/// Every target of the program must lie inside the stroke.
fn check_reference_in_stroke(r: &ReferenceProgram, stroke: f64) -> Result<(), ScenarioError> {
    in_range("reference.start_m", r.start_m, 0.0, stroke)?;
    for (i, s) in r.segments.iter().enumerate() {
        if let Segment::Quintic { to_m, .. } = s {
            in_range(&format!("reference.segments[{i}].to_m"), *to_m, 0.0, stroke)?;
        }
    }
    Ok(())
}

const EVENT_KINDS: [&str; 5] = [
    "force_step",
    "force_ramp",
    "mass_change",
    "supply_step",
    "supply_ripple",
];

fn build_events(
    raw: &[RawEvent],
    plant: &PlantParams,
    sim: &SimSettings,
) -> Result<Vec<Event>, ScenarioError> {
    if raw.len() > 10_000 {
        return Err(ScenarioError::new("events", "at most 10000 events"));
    }
    raw.iter()
        .enumerate()
        .map(|(i, e)| build_event(i, e, plant, sim))
        .collect()
}

fn build_event(
    i: usize,
    e: &RawEvent,
    plant: &PlantParams,
    sim: &SimSettings,
) -> Result<Event, ScenarioError> {
    let p = format!("events[{i}]");
    let f = |name: &str| format!("{p}.{name}");
    in_range(&f("t_s"), e.t_s, 0.0, sim.duration_s)?;
    let fields = [
        ("force_n", e.force_n),
        ("duration_s", e.duration_s),
        ("mass_kg", e.mass_kg),
        ("factor", e.factor),
        ("pressure_pa", e.pressure_pa),
        ("amplitude_pa", e.amplitude_pa),
        ("frequency_hz", e.frequency_hz),
    ];
    let allowed: &[&str] = match e.kind.as_str() {
        "force_step" => &["force_n"],
        "force_ramp" => &["force_n", "duration_s"],
        "mass_change" => &["mass_kg", "factor"],
        "supply_step" => &["pressure_pa"],
        "supply_ripple" => &["amplitude_pa", "frequency_hz"],
        k => return Err(kind_error(&f("kind"), k, &EVENT_KINDS)),
    };
    for (name, v) in fields {
        forbid(
            &f(name),
            v.is_some() && !allowed.contains(&name),
            &format!("for kind \"{}\"", e.kind),
        )?;
    }
    let why = format!("for kind \"{}\"", e.kind);
    let p_s = plant.supply.nominal_pressure_pa();
    Ok(match e.kind.as_str() {
        "force_step" => {
            let force = require(&f("force_n"), e.force_n, &why)?;
            in_range(&f("force_n"), force, -1e9, 1e9)?;
            Event::ForceStep {
                t_s: e.t_s,
                force_n: force,
            }
        }
        "force_ramp" => {
            let force = require(&f("force_n"), e.force_n, &why)?;
            in_range(&f("force_n"), force, -1e9, 1e9)?;
            let d = require(&f("duration_s"), e.duration_s, &why)?;
            in_left_open(&f("duration_s"), d, 0.0, 86_400.0)?;
            Event::ForceRamp {
                t_s: e.t_s,
                duration_s: d,
                force_n: force,
            }
        }
        "mass_change" => Event::MassChange {
            t_s: e.t_s,
            factor: mass_factor(e, plant, &f, &why)?,
        },
        "supply_step" => {
            let pressure = require(&f("pressure_pa"), e.pressure_pa, &why)?;
            in_range(&f("pressure_pa"), pressure, 1e5, 1e8)?;
            Event::SupplyStep {
                t_s: e.t_s,
                pressure_pa: pressure,
            }
        }
        _ => {
            let amp = require(&f("amplitude_pa"), e.amplitude_pa, &why)?;
            in_range(&f("amplitude_pa"), amp, 0.0, 0.9 * p_s)?;
            let hz = require(&f("frequency_hz"), e.frequency_hz, &why)?;
            in_left_open(&f("frequency_hz"), hz, 0.0, 1e3)?;
            Event::SupplyRipple {
                t_s: e.t_s,
                amplitude_pa: amp,
                frequency_hz: hz,
            }
        }
    })
}

/// A mass change is a `factor` for any load, or a new `mass_kg` for a mass load.
fn mass_factor(
    e: &RawEvent,
    plant: &PlantParams,
    f: &dyn Fn(&str) -> String,
    why: &str,
) -> Result<f64, ScenarioError> {
    match (e.mass_kg, e.factor, &plant.load) {
        (Some(_), Some(_), _) => Err(ScenarioError::new(
            f("factor"),
            "give either mass_kg or factor",
        )),
        (None, Some(k), _) => {
            in_left_open(&f("factor"), k, 0.0, 100.0)?;
            Ok(k)
        }
        (Some(m), None, LoadParams::Mass { mass_kg, .. }) => {
            in_range(&f("mass_kg"), m, 1e-3, 1e8)?;
            Ok(m / mass_kg)
        }
        (Some(_), None, LoadParams::Boom(_)) => Err(ScenarioError::new(
            f("mass_kg"),
            "not allowed for a boom load (use factor)",
        )),
        (None, None, _) => Err(ScenarioError::new(
            f("factor"),
            format!("mass_kg or factor required {why}"),
        )),
    }
}
