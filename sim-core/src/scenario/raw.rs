//! The scenario document exactly as uploaded (SPEC §7): serde types with
//! unknown fields rejected. Optional-field structs rather than untagged
//! enums so errors name the field; the parent module checks which fields a
//! `kind` allows and turns these into validated types.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    pub schema: String,
    pub axis: RawAxis,
    /// The controller section (SPEC §7 table): `kind` and that kind's parameters.
    pub controller: crate::control::ControllerConfig,
    pub reference: RawReference,
    #[serde(default)]
    pub events: Vec<RawEvent>,
    #[serde(default)]
    pub sim: RawSim,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawAxis {
    pub valve: RawValve,
    pub cylinder: RawCylinder,
    pub load: RawLoad,
    #[serde(default)]
    pub friction: RawFriction,
    #[serde(default)]
    pub fluid: RawFluid,
    #[serde(default)]
    pub leakage: RawLeakage,
    pub supply: RawSupply,
    #[serde(default)]
    pub sensors: RawSensors,
    /// Relief and anti-cavitation valves (issue #14); absent = none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relief_valves: Option<RawReliefValves>,
}

/// `axis.relief_valves`: each valve optional (absent = not fitted).
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawReliefValves {
    /// Supply relief P → T, cracking at P_S − P_T above `cracking_pressure_pa`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub supply: Option<RawReliefValve>,
    /// Cylinder-port relief A → T.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub port_a: Option<RawReliefValve>,
    /// Cylinder-port relief B → T.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub port_b: Option<RawReliefValve>,
    /// Anti-cavitation check valve T → A (opens at P_T − P_A > cracking).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anti_cavitation_a: Option<RawReliefValve>,
    /// Anti-cavitation check valve T → B.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub anti_cavitation_b: Option<RawReliefValve>,
}

/// One relief or check valve: opens above `cracking_pressure_pa` (pressure
/// difference across it) and passes `rated_flow_m3_s` at cracking + `override_pa`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawReliefValve {
    pub cracking_pressure_pa: f64,
    pub override_pa: f64,
    pub rated_flow_m3_s: f64,
    /// "linear" (default) or "quadratic" flow above cracking.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub characteristic: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawValve {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub catalog_id: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rated_flow_m3_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rated_dp_per_edge_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deadband: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flow_curve: Option<Vec<(f64, f64)>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<RawDynamics>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawDynamics {
    pub omega1_rad_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega2_rad_s: Option<f64>,
    pub zeta: f64,
    pub slew_per_s: f64,
    pub delay_s: f64,
    /// "third_order" (default) or "second_order".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub order: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawCylinder {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area_a_m2: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area_b_m2: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bore_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rod_m: Option<f64>,
    pub stroke_m: f64,
    pub dead_volume_a_m3: f64,
    pub dead_volume_b_m3: f64,
    /// Nominal pressure rating (data sheet), Pa: not simulated, the supply
    /// is checked against it (issue #11).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rated_pressure_pa: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawLoad {
    pub kind: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity_force_n: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub incline_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub l_oc_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub l_od_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub l_cd_min_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia_kg_m2: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cog_radius_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle_offset_rad: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity_phase_rad: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawFriction {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub viscous_ns_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coulomb_n: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stribeck_n: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stribeck_velocity_m_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tanh_gain_s_m: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawFluid {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beta_fluid_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub air_fraction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bulk_modulus_pa: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawLeakage {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cross_port_m3_s_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub external_a_m3_s_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub external_b_m3_s_pa: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawSupply {
    pub kind: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pressure_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tank_pressure_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub set_pressure_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub displacement_m3_rad: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shaft_speed_rad_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volume_m3: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leakage_m3_s_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub swivel_omega_rad_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub swivel_zeta: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regulator_gain_1_pa: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawSensors {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position_resolution_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position_noise_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pressure_noise_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spool_noise: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawReference {
    pub kind: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub segments: Option<Vec<RawSegment>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub repeat: Option<u32>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawSegment {
    #[serde(rename = "type")]
    pub kind: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub to_m: Option<f64>,
    /// Required for a dwell; for a quintic move give it or `max_velocity_m_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// A quintic move at this peak speed: duration = 1.875·|Δx| / v (issue #11).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_velocity_m_s: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawEvent {
    pub t_s: f64,
    pub kind: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_n: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub factor: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pressure_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency_hz: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawSim {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control_period_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_position_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_pressure_a_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_pressure_b_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_step_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_substeps: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub laminar_pressure_pa: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub substep_multiplier: Option<u32>,
    /// "exponential" (default) or "rk4" (docs/model.md, Integration).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub integrator: Option<crate::plant::Integrator>,
}
