//! The open loop of a linear controller around the linearised drive:
//! controller × valve dynamics × delays × H1(s), for the benchmark PI
//! (2.100) and the PI-AGC (3.42) on the compensated drive (3.40).
//! The velocity feed forward ẋ_R/K_f acts outside the loop and is left out.

use serde::{Deserialize, Serialize};

use super::LinearError;
use super::model::{Direction, LinearModel};
use super::tf::{Root, TransferFunction};
use crate::control::ControllerConfig;
use crate::error::ScenarioError;
use crate::params::{ValveDynamics, ValveOrder};

/// What the loop model includes besides the controller and H1(s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct LoopOptions {
    /// Spool dynamics of SPEC §3.2 (first-order ω_v2 and second-order ω_v1, ζ_v stages).
    pub valve_dynamics: bool,
    /// The valve's pure input delay τ_vd.
    pub valve_delay: bool,
    /// Control period T, s: the zero-order hold adds a delay of T/2
    /// (its magnitude droop sinc(ωT/2) is < 0.01 % below 50 rad/s at 1 ms and is ignored).
    pub control_period_s: Option<f64>,
}

impl LoopOptions {
    /// Everything the digital twin simulates that is linear: the default.
    pub fn twin(control_period_s: f64) -> Self {
        Self {
            valve_dynamics: true,
            valve_delay: true,
            control_period_s: Some(control_period_s),
        }
    }

    /// The seed's design model: H1(s) only, "assuming the valve dynamics negligible" (2.92).
    pub fn seed() -> Self {
        Self {
            valve_dynamics: false,
            valve_delay: false,
            control_period_s: None,
        }
    }

    /// Total pure delay of the loop, s.
    pub fn delay_s(&self, v: &ValveDynamics) -> f64 {
        let valve = if self.valve_delay { v.delay_s } else { 0.0 };
        valve + self.control_period_s.map_or(0.0, |t| 0.5 * t)
    }
}

/// Unit-gain spool dynamics x_v/u_v (no delay, no slew limit).
pub fn valve_tf(v: &ValveDynamics) -> TransferFunction {
    let mut poles = Root::quadratic(v.omega1_rad_s, v.zeta);
    let mut gain = v.omega1_rad_s * v.omega1_rad_s;
    if v.order == ValveOrder::ThirdOrder {
        poles.push(Root::Real(-v.omega2_rad_s));
        gain *= v.omega2_rad_s;
    }
    TransferFunction::new(gain, vec![], poles)
}

/// PI (K_p·s + K_i)/s, scaled by `scale`.
pub fn pi_tf(kp: f64, ki: f64, scale: f64) -> TransferFunction {
    match (kp > 0.0, ki > 0.0) {
        (true, true) => TransferFunction::new(
            kp * scale,
            vec![Root::Real(-ki / kp)],
            vec![Root::Real(0.0)],
        ),
        (true, false) => TransferFunction::new(kp * scale, vec![], vec![]),
        _ => TransferFunction::new(ki * scale, vec![], vec![Root::Real(0.0)]),
    }
}

/// Plant path from the controller output to x_P: valve (if included) × delay × H1.
pub fn plant_path(
    h1: &TransferFunction,
    v: &ValveDynamics,
    opts: &LoopOptions,
) -> TransferFunction {
    let path = if opts.valve_dynamics {
        valve_tf(v).series(h1)
    } else {
        h1.clone()
    };
    path.delayed(opts.delay_s(v))
}

/// The open loop L(s) of `controller` at the operating point `model`, or
/// `None` for controllers that are not linear (only `pi` and `pi_agc` are).
pub fn open_loop(
    controller: &ControllerConfig,
    model: &LinearModel,
    valve: &ValveDynamics,
    opts: &LoopOptions,
) -> Result<Option<TransferFunction>, LinearError> {
    let (c, h1) = match controller {
        ControllerConfig::Pi {
            kp,
            ki,
            kf_pos,
            kf_neg,
            ..
        } => {
            let (kf, name) = match model.direction {
                Direction::Positive => (*kf_pos, "kf_pos"),
                Direction::Negative => (*kf_neg, "kf_neg"),
            };
            check_gains(*kp, *ki)?;
            check_positive(kf, name)?;
            (pi_tf(*kp, *ki, 1.0 / kf), model.h1())
        }
        ControllerConfig::PiAgc { kp, ki, .. } => {
            check_gains(*kp, *ki)?;
            (pi_tf(*kp, *ki, 1.0), model.compensated().h1())
        }
        _ => return Ok(None),
    };
    Ok(Some(c.series(&plant_path(&h1, valve, opts))))
}

fn check_gains(kp: f64, ki: f64) -> Result<(), LinearError> {
    for (v, name) in [(kp, "kp"), (ki, "ki")] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(invalid(name, format!("must be finite and ≥ 0, got {v}")));
        }
    }
    if kp == 0.0 && ki == 0.0 {
        return Err(invalid("kp", "kp and ki must not both be 0".into()));
    }
    Ok(())
}

fn check_positive(v: f64, name: &str) -> Result<(), LinearError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(name, format!("must be finite and > 0, got {v}")))
    }
}

fn invalid(name: &str, message: String) -> LinearError {
    LinearError::Invalid(ScenarioError::new(format!("controller.{name}"), message))
}
