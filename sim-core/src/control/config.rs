//! Validation of the §7 controller configuration and construction of the
//! controller it names; the drive model the compensator is built from.

use super::check::{greater_than, in_closed, in_left_open, non_negative, path, positive};
use super::homogeneous::{Mp, Msta, Mta};
use super::law::Driven;
use super::open_loop::OpenLoop;
use super::pi::{BenchmarkPi, PiAgc};
use super::sliding::{Pca, Smc1E, Smc1S, Sta, Ta};
use super::ta3::Ta3;
use super::{AdaptationConfig, Compensator, Controller, ControllerConfig, DriveModel};
use crate::error::ScenarioError;
use crate::params::{PlantParams, SupplyParams};

/// Upper sanity cap on the homogeneity parameter δ (10⁶ is "linear" to
/// within 1e-6 in every exponent).
const DELTA_MAX: f64 = 1.0e6;
/// Sanity cap on gains (1/s, 1/s², m/s …): anything larger is a typo.
const GAIN_MAX: f64 = 1.0e6;

impl DriveModel {
    /// The data-sheet view of a plant: its own K_vA, σ, A_A, μ, flow curve
    /// and tank pressure (a perfect K̂_vA; see [`DriveModel::with_k_va_error`]).
    pub fn from_plant(p: &PlantParams) -> Self {
        let tank_pressure_pa = match p.supply {
            SupplyParams::Constant {
                tank_pressure_pa, ..
            }
            | SupplyParams::Pump {
                tank_pressure_pa, ..
            } => tank_pressure_pa,
        };
        Self {
            k_va_hat: p.valve.k_va,
            sigma: p.valve.sigma,
            area_a_m2: p.cylinder.area_a_m2,
            mu: p.cylinder.area_b_m2 / p.cylinder.area_a_m2,
            flow_curve: p.valve.flow_curve.clone(),
            tank_pressure_pa,
        }
    }

    /// The same drive with K̂_vA = factor·K_vA (a data-sheet error).
    pub fn with_k_va_error(mut self, factor: f64) -> Self {
        self.k_va_hat *= factor;
        self
    }

    /// Check the values the compensator divides by.
    pub fn validate(&self, prefix: &str) -> Result<(), ScenarioError> {
        positive(prefix, "k_va_hat", self.k_va_hat)?;
        positive(prefix, "sigma", self.sigma)?;
        positive(prefix, "area_a_m2", self.area_a_m2)?;
        positive(prefix, "mu", self.mu)?;
        non_negative(prefix, "tank_pressure_pa", self.tank_pressure_pa)
    }
}

impl ControllerConfig {
    /// Validate every parameter; errors name `field_prefix.field`. Fields are
    /// checked in declaration order, so the first bad one is reported.
    pub fn validate(&self, field_prefix: &str) -> Result<(), ScenarioError> {
        let f = field_prefix;
        match self {
            Self::OpenLoop { command } => validate_command(f, command),
            Self::Pi {
                kp,
                ki,
                kf_pos,
                kf_neg,
                integral_window_m,
            } => {
                gains(f, &[("kp", *kp), ("ki", *ki)])?;
                positive_gain(f, "kf_pos", *kf_pos)?;
                positive_gain(f, "kf_neg", *kf_neg)?;
                non_negative(f, "integral_window_m", *integral_window_m)
            }
            Self::PiAgc {
                kp,
                ki,
                integral_window_m,
                compensator,
                adaptation,
            } => {
                gains(f, &[("kp", *kp), ("ki", *ki)])?;
                non_negative(f, "integral_window_m", *integral_window_m)?;
                adaptive(f, *compensator, adaptation.as_ref())
            }
            Self::Smc1E {
                alpha,
                reaching_gain,
                reaching_exponent,
                boundary_layer_m,
                ..
            } => {
                gain(f, "alpha", *alpha)?;
                reaching(f, *reaching_gain, *reaching_exponent, *boundary_layer_m)
            }
            Self::Smc1S {
                alpha,
                lambda,
                reaching_gain,
                reaching_exponent,
                boundary_layer_m,
                ..
            } => {
                gains(f, &[("alpha", *alpha), ("lambda", *lambda)])?;
                reaching(f, *reaching_gain, *reaching_exponent, *boundary_layer_m)
            }
            Self::Pca {
                alpha,
                lambda,
                gamma,
                reaching_gain,
                reaching_exponent,
                boundary_layer_m,
                ..
            } => {
                gains(f, &[("alpha", *alpha), ("lambda", *lambda)])?;
                in_left_open(f, "gamma", *gamma, 0.0, 1.0)?;
                reaching(f, *reaching_gain, *reaching_exponent, *boundary_layer_m)
            }
            Self::Ta {
                alpha1,
                alpha2,
                reaching_gain,
                reaching_exponent,
                boundary_layer_m,
                ..
            } => {
                gain(f, "alpha1", *alpha1)?;
                positive_gain(f, "alpha2", *alpha2)?;
                reaching(f, *reaching_gain, *reaching_exponent, *boundary_layer_m)
            }
            Self::Sta { c_bar, .. } => positive_gain(f, "c_bar", *c_bar),
            Self::StaB {
                c_bar,
                boundary_layer_m,
                ..
            } => {
                positive_gain(f, "c_bar", *c_bar)?;
                positive(f, "boundary_layer_m", *boundary_layer_m)
            }
            Self::Mp {
                alpha,
                gamma,
                error_unit_m,
                ..
            } => {
                positive_gain(f, "alpha", *alpha)?;
                in_left_open(f, "gamma", *gamma, 0.0, 1.0)?;
                positive(f, "error_unit_m", *error_unit_m)
            }
            Self::Mta {
                alpha1,
                alpha2,
                delta,
                error_unit_m,
                ..
            } => {
                gain(f, "alpha1", *alpha1)?;
                positive_gain(f, "alpha2", *alpha2)?;
                homogeneity(f, *delta)?;
                positive(f, "error_unit_m", *error_unit_m)
            }
            Self::Msta {
                gamma_bar,
                delta,
                integral_window_m,
                error_unit_m,
                compensator,
                adaptation,
            } => {
                positive_gain(f, "gamma_bar", *gamma_bar)?;
                homogeneity(f, *delta)?;
                non_negative(f, "integral_window_m", *integral_window_m)?;
                positive(f, "error_unit_m", *error_unit_m)?;
                adaptive(f, *compensator, adaptation.as_ref())
            }
            Self::Ta3 {
                alpha,
                lambda,
                reaching_gain,
                reaching_exponent,
                boundary_layer_m,
                filter_time_constant_s,
                ..
            } => {
                gains(f, &[("alpha", *alpha), ("lambda", *lambda)])?;
                reaching(f, *reaching_gain, *reaching_exponent, *boundary_layer_m)?;
                positive(f, "filter_time_constant_s", *filter_time_constant_s)
            }
        }
    }

    /// Validate and build the controller for a drive.
    pub fn build(&self, drive: &DriveModel) -> Result<Box<dyn Controller>, ScenarioError> {
        self.validate("controller")?;
        drive.validate("drive")?;
        if let Self::OpenLoop { command } = self {
            return Ok(Box::new(OpenLoop::new(command)));
        }
        let built = Driven::<BenchmarkPi>::boxed(self, drive)
            .or_else(|| Driven::<PiAgc>::boxed(self, drive))
            .or_else(|| Driven::<Smc1E>::boxed(self, drive))
            .or_else(|| Driven::<Smc1S>::boxed(self, drive))
            .or_else(|| Driven::<Pca>::boxed(self, drive))
            .or_else(|| Driven::<Ta>::boxed(self, drive))
            .or_else(|| Driven::<Sta<false>>::boxed(self, drive))
            .or_else(|| Driven::<Sta<true>>::boxed(self, drive))
            .or_else(|| Driven::<Mp>::boxed(self, drive))
            .or_else(|| Driven::<Mta>::boxed(self, drive))
            .or_else(|| Driven::<Msta>::boxed(self, drive))
            .or_else(|| Driven::<Ta3>::boxed(self, drive));
        built.ok_or_else(|| {
            ScenarioError::new(
                "controller.kind",
                format!("controller kind `{}` is not implemented", self.kind()),
            )
        })
    }
}

/// Gain adaptation corrects the AGC's K̂_vA, so it needs an AGC to correct.
fn adaptive(
    prefix: &str,
    compensator: Compensator,
    adaptation: Option<&AdaptationConfig>,
) -> Result<(), ScenarioError> {
    let Some(a) = adaptation else { return Ok(()) };
    if compensator == Compensator::None {
        return Err(ScenarioError::new(
            path(prefix, "adaptation"),
            "needs a gain compensator (compensator `agc` or `agc_inverse`, not `none`)",
        ));
    }
    a.validate(&path(prefix, "adaptation"))
}

/// A non-negative gain below the sanity cap.
fn gain(prefix: &str, name: &str, v: f64) -> Result<(), ScenarioError> {
    in_closed(prefix, name, v, 0.0, GAIN_MAX)
}

/// Each `(field, value)` in order is a [`gain`].
fn gains(prefix: &str, fields: &[(&str, f64)]) -> Result<(), ScenarioError> {
    fields
        .iter()
        .try_for_each(|&(name, v)| gain(prefix, name, v))
}

/// A strictly positive gain below the sanity cap.
fn positive_gain(prefix: &str, name: &str, v: f64) -> Result<(), ScenarioError> {
    greater_than(prefix, name, v, 0.0, GAIN_MAX)
}

/// The homogeneity parameter `delta`: 1 < δ ≤ [`DELTA_MAX`].
fn homogeneity(prefix: &str, delta: f64) -> Result<(), ScenarioError> {
    greater_than(prefix, "delta", delta, 1.0, DELTA_MAX)
}

/// Power-rate reaching law δ·|·|^γ of (5.4) with its boundary layer φ_b
/// (4.31): δ ≥ 0, 0 ≤ γ ≤ 1, φ_b ≥ 0.
fn reaching(
    prefix: &str,
    gain_v: f64,
    exponent: f64,
    boundary_layer_m: f64,
) -> Result<(), ScenarioError> {
    gain(prefix, "reaching_gain", gain_v)?;
    in_closed(prefix, "reaching_exponent", exponent, 0.0, 1.0)?;
    non_negative(prefix, "boundary_layer_m", boundary_layer_m)
}

fn validate_command(prefix: &str, command: &[(f64, f64)]) -> Result<(), ScenarioError> {
    let mut last_t = f64::NEG_INFINITY;
    for (i, &(t, u)) in command.iter().enumerate() {
        let item = path(prefix, &format!("command[{i}]"));
        if !t.is_finite() || t < last_t {
            return Err(ScenarioError::new(
                item,
                format!("time must be finite and non-decreasing (got {t})"),
            ));
        }
        in_closed(&item, "u", u, -1.0, 1.0)
            .map_err(|e| ScenarioError::new(item.clone(), e.message))?;
        last_t = t;
    }
    Ok(())
}
