//! The twin's uncertain parameters that grey-box identification estimates
//! (issue #12), each with how it is read from and written into
//! [`PlantParams`], its internal coordinate (log for positive physical
//! values, so steps are relative and the sign cannot flip) and its bounds.

use serde::{Deserialize, Serialize};

use crate::params::{FlowCurve, LoadParams, PlantParams};

/// One identifiable parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Param {
    /// Correction factor of K_vA (P→A and A→T edges): scales the flow
    /// gain of chamber A in both directions.
    #[serde(rename = "k_va_scale")]
    KvaScale,
    /// Correction factor of K_vB = σ·K_vA (the B edges). With
    /// `KvaScale` it sets the extend and retract velocity gains separately
    /// (each direction's gain (2.96) depends on both edges), i.e. the
    /// per-direction K_vA correction of the issue in the model's own terms.
    #[serde(rename = "k_vb_scale")]
    KvbScale,
    /// Valve null offset added to the command (normalised). Not part of
    /// the scenario format: compensate it in the drive (bias) instead.
    NullOffset,
    /// Extra overlap beyond the data-sheet flow curve (normalised command).
    Deadband,
    /// Coulomb friction F_C, N.
    CoulombN,
    /// Viscous friction B_V, N·s/m.
    ViscousNsM,
    /// Air content ε_Air0 of (2.58) (or the constant β_e if one is set).
    AirContent,
    /// Valve input delay τ_vd, s.
    DelayS,
    /// Scale of the spool bandwidth (ω_v1 and ω_v2 together).
    BandwidthScale,
    /// Scale of the equivalent mass (mass load) or link inertia (boom).
    MassScale,
}

/// The default set, in report order.
pub const ALL: [Param; 10] = [
    Param::KvaScale,
    Param::KvbScale,
    Param::NullOffset,
    Param::Deadband,
    Param::CoulombN,
    Param::ViscousNsM,
    Param::AirContent,
    Param::DelayS,
    Param::BandwidthScale,
    Param::MassScale,
];

/// Smallest value of a log-coordinate parameter's physical value (so the
/// log stays finite when a data sheet says 0, e.g. zero delay).
const LOG_FLOOR: f64 = 1e-9;

impl Param {
    pub fn name(self) -> &'static str {
        match self {
            Self::KvaScale => "k_va_scale",
            Self::KvbScale => "k_vb_scale",
            Self::NullOffset => "null_offset",
            Self::Deadband => "deadband",
            Self::CoulombN => "coulomb_n",
            Self::ViscousNsM => "viscous_ns_m",
            Self::AirContent => "air_content",
            Self::DelayS => "delay_s",
            Self::BandwidthScale => "bandwidth_scale",
            Self::MassScale => "mass_scale",
        }
    }

    /// Log coordinate (relative steps) or linear (offsets).
    pub fn is_log(self) -> bool {
        !matches!(self, Self::NullOffset | Self::Deadband)
    }

    /// The physical value in `p` (scales are 1 in the nominal plant).
    pub fn nominal(self, p: &PlantParams) -> f64 {
        match self {
            Self::KvaScale | Self::KvbScale | Self::BandwidthScale | Self::MassScale => 1.0,
            Self::NullOffset | Self::Deadband => 0.0,
            Self::CoulombN => p.friction.coulomb_n,
            Self::ViscousNsM => p.friction.viscous_ns_m,
            Self::AirContent => p
                .fluid
                .constant_bulk_modulus_pa
                .unwrap_or(p.fluid.air_fraction),
            Self::DelayS => p.valve.dynamics.delay_s,
        }
    }

    /// Physical bounds (the fit clamps to them).
    pub fn bounds(self, p: &PlantParams) -> (f64, f64) {
        match self {
            Self::KvaScale | Self::KvbScale | Self::MassScale => (0.2, 5.0),
            Self::BandwidthScale => (0.1, 10.0),
            Self::NullOffset => (-0.2, 0.2),
            Self::Deadband => (0.0, 0.5),
            Self::CoulombN => (1.0, 1e6),
            Self::ViscousNsM => (1.0, 1e8),
            Self::AirContent if p.fluid.constant_bulk_modulus_pa.is_some() => (1e7, 5e9),
            Self::AirContent => (1e-5, 0.5),
            Self::DelayS => (1e-5, 0.2),
        }
    }

    /// Physical value → internal coordinate.
    pub fn to_internal(self, v: f64) -> f64 {
        if self.is_log() {
            v.max(LOG_FLOOR).ln()
        } else {
            v
        }
    }

    /// Internal coordinate → physical value, clamped to the bounds.
    pub fn to_physical(self, z: f64, p: &PlantParams) -> f64 {
        let (lo, hi) = self.bounds(p);
        let v = if self.is_log() { z.exp() } else { z };
        if v.is_finite() { v.clamp(lo, hi) } else { lo }
    }

    /// Write value `v` into `out`, starting from the nominal plant `base`
    /// (scales multiply the nominal values). `NullOffset` is not a plant
    /// parameter (the replay applies it).
    pub fn apply(self, v: f64, base: &PlantParams, out: &mut PlantParams) {
        match self {
            Self::KvaScale => {
                // σ = K_vB/K_vA: keep K_vB unless KvbScale changes it.
                let k_vb = out.valve.k_vb();
                out.valve.k_va = base.valve.k_va * v;
                out.valve.sigma = k_vb / out.valve.k_va;
            }
            Self::KvbScale => out.valve.sigma = base.valve.k_vb() * v / out.valve.k_va,
            Self::NullOffset => {}
            Self::Deadband => out.valve.flow_curve = with_extra_overlap(&base.valve.flow_curve, v),
            Self::CoulombN => out.friction.coulomb_n = v,
            Self::ViscousNsM => out.friction.viscous_ns_m = v,
            Self::AirContent => match base.fluid.constant_bulk_modulus_pa {
                Some(_) => out.fluid.constant_bulk_modulus_pa = Some(v),
                None => out.fluid.air_fraction = v,
            },
            Self::DelayS => out.valve.dynamics.delay_s = v,
            Self::BandwidthScale => {
                out.valve.dynamics.omega1_rad_s = base.valve.dynamics.omega1_rad_s * v;
                out.valve.dynamics.omega2_rad_s = base.valve.dynamics.omega2_rad_s * v;
            }
            Self::MassScale => out.load = scaled_load(&base.load, v),
        }
    }
}

/// The data-sheet curve with an extra overlap `d`: f_new(u) = f((|u|−d)/(1−d))
/// beyond d, 0 inside (for a linear curve this is `FlowCurve::with_deadband`).
pub fn with_extra_overlap(curve: &FlowCurve, d: f64) -> FlowCurve {
    if d <= 0.0 {
        return curve.clone();
    }
    let mut points = vec![(0.0, 0.0)];
    points.extend(
        curve
            .points
            .iter()
            .filter(|(u, _)| *u > 0.0)
            .map(|&(u, f)| (d + u * (1.0 - d), f)),
    );
    points.insert(1, (d, 0.0));
    FlowCurve { points }
}

fn scaled_load(load: &LoadParams, s: f64) -> LoadParams {
    match *load {
        LoadParams::Mass {
            mass_kg,
            gravity_force_n,
        } => LoadParams::Mass {
            mass_kg: mass_kg * s,
            gravity_force_n,
        },
        LoadParams::Boom(mut b) => {
            b.inertia_kg_m2 *= s;
            LoadParams::Boom(b)
        }
    }
}

/// `base` with every (parameter, physical value) applied, in `ALL` order
/// so `KvaScale` is applied before `KvbScale`.
pub fn plant_with(base: &PlantParams, values: &[(Param, f64)]) -> PlantParams {
    let mut out = base.clone();
    for p in ALL {
        if let Some(&(_, v)) = values.iter().find(|(q, _)| *q == p) {
            p.apply(v, base, &mut out);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serde_names_are_the_cli_names() {
        for p in ALL {
            assert_eq!(serde_json::to_value(p).unwrap(), p.name());
        }
    }

    #[test]
    fn extra_overlap_of_a_linear_curve_is_the_deadband_curve() {
        let c = with_extra_overlap(&FlowCurve::linear(), 0.1);
        assert_eq!(c, FlowCurve::with_deadband(0.1));
    }

    #[test]
    fn internal_coordinates_round_trip_and_clamp() {
        let p = crate::presets::scenario_document("axis3_tc3")
            .and_then(|d| crate::Scenario::from_value(d, &crate::NoCatalog).ok())
            .expect("preset")
            .plant;
        for q in ALL {
            let v = q.nominal(&p).max(q.bounds(&p).0);
            assert!(
                (q.to_physical(q.to_internal(v), &p) - v).abs() <= 1e-9 * v.abs().max(1.0),
                "{q:?}"
            );
        }
        assert_eq!(Param::KvaScale.to_physical(100.0, &p), 5.0);
    }

    #[test]
    fn kva_and_kvb_scales_are_independent() {
        let p = crate::Scenario::from_value(
            crate::presets::scenario_document("axis3_tc3").unwrap(),
            &crate::NoCatalog,
        )
        .unwrap()
        .plant;
        let q = plant_with(&p, &[(Param::KvaScale, 1.2), (Param::KvbScale, 0.9)]);
        assert!((q.valve.k_va / p.valve.k_va - 1.2).abs() < 1e-12);
        assert!((q.valve.k_vb() / p.valve.k_vb() - 0.9).abs() < 1e-12);
    }
}
