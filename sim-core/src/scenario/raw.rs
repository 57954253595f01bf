//! The scenario document exactly as uploaded (SPEC §7): serde types with
//! unknown fields rejected. Optional-field structs rather than untagged
//! enums so errors name the field; the parent module checks which fields a
//! `kind` allows and turns these into validated types.

use serde::Deserialize;
use serde_json::Value;

#[derive(Debug, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    pub schema: String,
    pub axis: RawAxis,
    /// Kept as JSON and parsed as `ControllerConfig` under the path `controller`.
    #[cfg_attr(feature = "schema", schema(value_type = crate::control::ControllerConfig))]
    pub controller: Value,
    pub reference: RawReference,
    #[serde(default)]
    pub events: Vec<RawEvent>,
    #[serde(default)]
    pub sim: RawSim,
}

#[derive(Debug, Deserialize)]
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
}

#[derive(Debug, Default, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawValve {
    pub catalog_id: Option<String>,
    pub rated_flow_m3_s: Option<f64>,
    pub rated_dp_per_edge_pa: Option<f64>,
    pub sigma: Option<f64>,
    pub deadband: Option<f64>,
    pub flow_curve: Option<Vec<(f64, f64)>>,
    pub dynamics: Option<RawDynamics>,
}

#[derive(Debug, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawDynamics {
    pub omega1_rad_s: f64,
    pub omega2_rad_s: Option<f64>,
    pub zeta: f64,
    pub slew_per_s: f64,
    pub delay_s: f64,
    /// "third_order" (default) or "second_order".
    pub order: Option<String>,
}

#[derive(Debug, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawCylinder {
    pub area_a_m2: Option<f64>,
    pub area_b_m2: Option<f64>,
    pub bore_m: Option<f64>,
    pub rod_m: Option<f64>,
    pub stroke_m: f64,
    pub dead_volume_a_m3: f64,
    pub dead_volume_b_m3: f64,
    /// Nominal pressure rating (data sheet), Pa: not simulated, the supply
    /// is checked against it (issue #11).
    pub rated_pressure_pa: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawLoad {
    pub kind: String,
    pub mass_kg: Option<f64>,
    pub gravity_force_n: Option<f64>,
    pub incline_deg: Option<f64>,
    pub l_oc_m: Option<f64>,
    pub l_od_m: Option<f64>,
    pub l_cd_min_m: Option<f64>,
    pub inertia_kg_m2: Option<f64>,
    pub cog_radius_m: Option<f64>,
    pub angle_offset_rad: Option<f64>,
    pub gravity_phase_rad: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawFriction {
    pub viscous_ns_m: Option<f64>,
    pub coulomb_n: Option<f64>,
    pub stribeck_n: Option<f64>,
    pub stribeck_velocity_m_s: Option<f64>,
    pub tanh_gain_s_m: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawFluid {
    pub beta_fluid_pa: Option<f64>,
    pub air_fraction: Option<f64>,
    pub bulk_modulus_pa: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawLeakage {
    pub cross_port_m3_s_pa: Option<f64>,
    pub external_a_m3_s_pa: Option<f64>,
    pub external_b_m3_s_pa: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawSupply {
    pub kind: String,
    pub pressure_pa: Option<f64>,
    pub tank_pressure_pa: Option<f64>,
    pub set_pressure_pa: Option<f64>,
    pub displacement_m3_rad: Option<f64>,
    pub shaft_speed_rad_s: Option<f64>,
    pub volume_m3: Option<f64>,
    pub leakage_m3_s_pa: Option<f64>,
    pub swivel_omega_rad_s: Option<f64>,
    pub swivel_zeta: Option<f64>,
    pub regulator_gain_1_pa: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawSensors {
    pub position_resolution_m: Option<f64>,
    pub position_noise_m: Option<f64>,
    pub pressure_noise_pa: Option<f64>,
    pub spool_noise: Option<f64>,
    pub seed: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawReference {
    pub kind: String,
    pub name: Option<String>,
    pub start_m: Option<f64>,
    pub segments: Option<Vec<RawSegment>>,
    pub repeat: Option<u32>,
}

#[derive(Debug, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawSegment {
    #[serde(rename = "type")]
    pub kind: String,
    pub to_m: Option<f64>,
    /// Required for a dwell; for a quintic move give it or `max_velocity_m_s`.
    pub duration_s: Option<f64>,
    /// A quintic move at this peak speed: duration = 1.875·|Δx| / v (issue #11).
    pub max_velocity_m_s: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawEvent {
    pub t_s: f64,
    pub kind: String,
    pub force_n: Option<f64>,
    pub duration_s: Option<f64>,
    pub mass_kg: Option<f64>,
    pub factor: Option<f64>,
    pub pressure_pa: Option<f64>,
    pub amplitude_pa: Option<f64>,
    pub frequency_hz: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct RawSim {
    pub duration_s: Option<f64>,
    pub control_period_s: Option<f64>,
    pub initial_position_m: Option<f64>,
    pub initial_pressure_a_pa: Option<f64>,
    pub initial_pressure_b_pa: Option<f64>,
    pub max_step_s: Option<f64>,
    pub max_substeps: Option<u32>,
    pub laminar_pressure_pa: Option<f64>,
    pub substep_multiplier: Option<u32>,
}
