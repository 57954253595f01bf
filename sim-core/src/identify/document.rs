//! The calibrated scenario (issue #12): the user's SPEC §7 axis with the
//! identified values written into it. The valve becomes an inline valve
//! (a catalogue entry cannot carry a corrected K_vA), keeping the data-sheet
//! provenance under no new field — the sheet cites the calibration instead.

use serde::Deserialize;
use serde_json::Value;

use super::Identification;
use super::params::Param;
use crate::params::{LoadParams, PlantParams, ValveOrder};
use crate::scenario::raw::{RawAxis, RawDynamics, RawValve};

/// Reference pressure drop per edge of the inline valve written, Pa
/// (any value gives the same K_vA = Q/√Δp).
const DP_REF_PA: f64 = 5.0e5;

/// `axis` with the identified parameters of `id` written in. Only
/// identifiable estimates change it; the rest keep their values.
pub fn calibrated_axis(axis: &RawAxis, id: &Identification) -> RawAxis {
    let mut out = axis.clone();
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
        out.valve = inline_valve(p);
    }
    if changed(Param::CoulombN) {
        out.friction.coulomb_n = Some(p.friction.coulomb_n);
    }
    if changed(Param::ViscousNsM) {
        out.friction.viscous_ns_m = Some(p.friction.viscous_ns_m);
    }
    if changed(Param::AirContent) {
        match p.fluid.constant_bulk_modulus_pa {
            Some(b) => out.fluid.bulk_modulus_pa = Some(b),
            None => out.fluid.air_fraction = Some(p.fluid.air_fraction),
        }
    }
    if changed(Param::MassScale) {
        match p.load {
            LoadParams::Mass { mass_kg, .. } => out.load.mass_kg = Some(mass_kg),
            LoadParams::Boom(b) => out.load.inertia_kg_m2 = Some(b.inertia_kg_m2),
        }
    }
    out
}

/// `doc` (a SPEC §7 document as JSON) with [`calibrated_axis`] as its axis;
/// `doc` itself when nothing identifiable changed it (or it has no axis
/// that reads).
pub fn calibrated_document(doc: &Value, id: &Identification) -> Value {
    let mut out = doc.clone();
    let Ok(axis) = RawAxis::deserialize(&doc["axis"]) else {
        return out;
    };
    let calibrated = calibrated_axis(&axis, id);
    if calibrated != axis
        && let Ok(v) = serde_json::to_value(calibrated)
    {
        out["axis"] = v;
    }
    out
}

fn inline_valve(p: &PlantParams) -> RawValve {
    let v = &p.valve;
    let d = &v.dynamics;
    let (order, omega2_rad_s) = match d.order {
        ValveOrder::ThirdOrder => ("third_order", Some(d.omega2_rad_s)),
        ValveOrder::SecondOrder => ("second_order", None),
    };
    RawValve {
        catalog_id: None,
        rated_flow_m3_s: Some(v.k_va * DP_REF_PA.sqrt()),
        rated_dp_per_edge_pa: Some(DP_REF_PA),
        sigma: Some(v.sigma),
        deadband: None,
        flow_curve: Some(v.flow_curve.points.clone()),
        dynamics: Some(RawDynamics {
            omega1_rad_s: d.omega1_rad_s,
            omega2_rad_s,
            zeta: d.zeta,
            slew_per_s: d.slew_per_s,
            delay_s: d.delay_s,
            order: Some(order.to_string()),
        }),
    }
}
