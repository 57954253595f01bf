//! Controllers (SPEC §4.2), the active gain compensator (§4.1) and the
//! controller part of the scenario format (§7).
//!
//! Every controller is a plain state machine stepped once per control sample
//! on *measured* signals; its parameters are a small serialisable struct and
//! its mutable state (integrators, delays) lives beside them.
//!
//! CONTRACT NOTE (skeleton): `ControllerConfig`'s JSON shape is the public
//! scenario contract of SPEC §7 (field names exactly as in the table there).
//! The kinds are registered in one place, `registry.rs`.

use serde::{Deserialize, Serialize};

pub mod adaptive;
pub mod agc;
mod check;
mod config;
pub mod flow;
mod homogeneous;
mod law;
mod open_loop;
mod pi;
mod registry;
pub mod seed_tables;
pub mod single;
mod sliding;
mod ta3;

pub use adaptive::{AdaptationConfig, GainAdapter};
pub use agc::GainCompensator;
pub use homogeneous::{msta_converges, msta_crossing_ratio_bound, msta_gains};
pub use registry::{ControllerConfig, default_error_unit};
pub use sliding::sta_gains;

use crate::error::ScenarioError;
use crate::params::FlowCurve;

/// What a controller sees at one control sample (measured, not true, values).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// Time of the sample, s.
    pub t_s: f64,
    /// Measured piston position x_P, m.
    pub x_m: f64,
    /// Measured chamber pressures and supply pressure, Pa (gauge).
    pub p_a_pa: f64,
    pub p_b_pa: f64,
    pub p_s_pa: f64,
    /// Measured normalised spool position.
    pub x_v: f64,
}

/// The reference at one control sample (quintic segments give all three analytically).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReferenceSample {
    pub x_m: f64,
    pub v_m_s: f64,
    pub a_m_s2: f64,
}

/// Data-sheet knowledge of the drive used by the AGC (3.39) and by
/// model-based designs: deliberately the *estimated* values K̂_vA etc., which
/// may differ from the simulated plant's true values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct DriveModel {
    /// Estimated flow gain K̂_vA, m³/s/√Pa.
    pub k_va_hat: f64,
    /// σ = K_vB / K_vA.
    pub sigma: f64,
    /// Piston area A_A, m².
    pub area_a_m2: f64,
    /// Area ratio μ = A_B / A_A.
    pub mu: f64,
    /// Flow characteristic used for the secant gain / inversion.
    pub flow_curve: FlowCurve,
    /// Tank pressure, Pa.
    pub tank_pressure_pa: f64,
}

/// How a ū-type controller's velocity demand becomes a valve command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub enum Compensator {
    /// u_v = ū / Ĝ with Ĝ from (3.39) and the secant gain of the flow curve.
    #[default]
    Agc,
    /// Like `agc` but inverts the flow-characteristic table instead of
    /// dividing by its secant gain.
    AgcInverse,
    /// u_v = ū (no compensation).
    None,
}

/// One controller, stepped once per control sample.
pub trait Controller: Send {
    /// Valve command u_v in [−1, 1] for this sample; `dt_s` is the control period.
    fn update(&mut self, m: &Measurement, r: &ReferenceSample, dt_s: f64) -> f64;

    /// Apply new parameters of the *same kind* in place, keeping integrator
    /// state (a live parameter change must not bump the plant). Returns
    /// `Ok(false)` if the kind differs (the caller then builds a new one).
    fn retune(&mut self, config: &ControllerConfig) -> Result<bool, ScenarioError>;

    /// The adaptive AGC's gain corrections ρ̂ = K_vA/K̂_vA for extension and
    /// retraction, if adaptation is on (issue #15).
    fn gain_correction(&self) -> Option<[f64; 2]> {
        None
    }
}

impl ControllerConfig {
    /// The gain adaptation settings, if this controller has them switched on.
    pub fn adaptation(&self) -> Option<&AdaptationConfig> {
        match self {
            Self::Msta { adaptation, .. } | Self::PiAgc { adaptation, .. } => adaptation.as_ref(),
            _ => None,
        }
    }
}
