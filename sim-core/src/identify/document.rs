//! The calibrated scenario (issue #12): the user's SPEC §7 document with the
//! identified values written into it. The valve becomes an inline valve
//! (a catalogue entry cannot carry a corrected K_vA), keeping the data-sheet
//! provenance under no new field — the sheet cites the calibration instead.

use serde_json::{Value, json};

use super::Identification;
use super::params::Param;
use crate::params::{LoadParams, PlantParams, ValveOrder};

/// Reference pressure drop per edge of the inline valve written, Pa
/// (any value gives the same K_vA = Q/√Δp).
const DP_REF_PA: f64 = 5.0e5;

/// `doc` with the identified parameters of `id` written in. Only
/// identifiable estimates change the document; the rest keep their values.
pub fn calibrated_document(doc: &Value, id: &Identification) -> Value {
    let mut out = doc.clone();
    let p = &id.plant;
    let changed = |q: Param| id.estimates.iter().any(|e| e.param == q && e.identifiable);
    let valve_params = [
        Param::KvaScale,
        Param::KvbScale,
        Param::Deadband,
        Param::DelayS,
        Param::BandwidthScale,
    ];
    if valve_params.into_iter().any(changed) {
        out["axis"]["valve"] = inline_valve(p);
    }
    if changed(Param::CoulombN) {
        out["axis"]["friction"]["coulomb_n"] = json!(p.friction.coulomb_n);
    }
    if changed(Param::ViscousNsM) {
        out["axis"]["friction"]["viscous_ns_m"] = json!(p.friction.viscous_ns_m);
    }
    if changed(Param::AirContent) {
        match p.fluid.constant_bulk_modulus_pa {
            Some(b) => out["axis"]["fluid"]["bulk_modulus_pa"] = json!(b),
            None => out["axis"]["fluid"]["air_fraction"] = json!(p.fluid.air_fraction),
        }
    }
    if changed(Param::MassScale) {
        match p.load {
            LoadParams::Mass { mass_kg, .. } => out["axis"]["load"]["mass_kg"] = json!(mass_kg),
            LoadParams::Boom(b) => out["axis"]["load"]["inertia_kg_m2"] = json!(b.inertia_kg_m2),
        }
    }
    out
}

fn inline_valve(p: &PlantParams) -> Value {
    let v = &p.valve;
    let d = &v.dynamics;
    let order = match d.order {
        ValveOrder::ThirdOrder => "third_order",
        ValveOrder::SecondOrder => "second_order",
    };
    let mut dynamics = json!({
        "omega1_rad_s": d.omega1_rad_s, "zeta": d.zeta, "slew_per_s": d.slew_per_s,
        "delay_s": d.delay_s, "order": order,
    });
    if d.order == ValveOrder::ThirdOrder {
        dynamics["omega2_rad_s"] = json!(d.omega2_rad_s);
    }
    json!({
        "rated_flow_m3_s": v.k_va * DP_REF_PA.sqrt(),
        "rated_dp_per_edge_pa": DP_REF_PA,
        "sigma": v.sigma,
        "flow_curve": v.flow_curve.points,
        "dynamics": dynamics,
    })
}
