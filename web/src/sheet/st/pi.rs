//! `FB_HYDROTUNE_PI`: the benchmark PI "best industrial practice" (2.100),
//! (2.101) of the verify step — ū = ẋ_R − K_p·e − K_i·∫e dt with the
//! switching integral window and the direction-dependent feed-forward gains
//! K_f± — so the comparison the wizard shows can run on the machine too.
//! Every body line corresponds to sim-core's `pi` controller
//! (control/pi.rs, law.rs), in the same operation order.

use sim_core::control::ControllerConfig;

use super::servo::{self, OUTPUT_LIMIT, RESET_INTEGRATOR};
use super::{Block, Precision, Section, Var, constant};
use crate::sheet::Sheet;

/// Name of the function block.
pub const NAME: &str = "FB_HYDROTUNE_PI";

/// The benchmark PI's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiParams {
    /// K_p, 1/s.
    pub kp: f64,
    /// K_i, 1/s².
    pub ki: f64,
    /// K_f+, m/s per unit command (extending).
    pub kf_pos: f64,
    /// K_f−, m/s per unit command (retracting).
    pub kf_neg: f64,
    /// δ_isw, m.
    pub integral_window_m: f64,
}

impl PiParams {
    /// The parameters of a `pi` controller configuration.
    pub fn from_config(c: &ControllerConfig) -> Option<Self> {
        match *c {
            ControllerConfig::Pi {
                kp,
                ki,
                kf_pos,
                kf_neg,
                integral_window_m,
            } => Some(Self {
                kp,
                ki,
                kf_pos,
                kf_neg,
                integral_window_m,
            }),
            _ => None,
        }
    }

    /// As a scenario `controller` object.
    pub fn to_config(self) -> ControllerConfig {
        ControllerConfig::Pi {
            kp: self.kp,
            ki: self.ki,
            kf_pos: self.kf_pos,
            kf_neg: self.kf_neg,
            integral_window_m: self.integral_window_m,
        }
    }
}

/// The sheet's benchmark as PI parameters, if it is a valid `pi`.
pub fn benchmark_params(s: &Sheet) -> Option<PiParams> {
    let c = &s.benchmark.as_ref()?.controller;
    // A sheet read back from JSON is typed but not validated.
    c.validate("benchmark.controller").ok()?;
    PiParams::from_config(c)
}

/// The block for the given parameters and cycle time.
pub fn block(p: &PiParams, control_period_s: f64, precision: Precision) -> Block {
    Block {
        name: NAME,
        doc: DOC.into(),
        sections: vec![
            (Section::Input, inputs()),
            (Section::Output, outputs()),
            (Section::Constant, constants(p, control_period_s)),
            (Section::State, state()),
            (Section::Temp, temps()),
        ],
        body: body(),
        precision,
    }
}

const DOC: &str = "benchmark PI with feed forward (Schmidt 2013, eqs. 2.100, 2.101).
   Call once per cycle, every T_S seconds. Units: SI (m, m/s); command
   normalised to -1 .. +1 (100 %). An instance starts with INTEG = 0 and
   SAT_PREV = 0; set RESET for one call to clear them.

   Law:
     E     = X_ACT - X_REF
     INTEG = sum of E * T_S while |E| <= DELTA_ISW (held outside the
             window; anti-windup as in FB_HYDROTUNE_MSTA)
     U_BAR = V_REF - KP * E - KI * INTEG
     U_V   = limit(-1, U_BAR / KF_POS (U_BAR >= 0) or U_BAR / KF_NEG, +1)";

fn inputs() -> Vec<Var> {
    let mut v = servo::motion_inputs().to_vec();
    v.push(servo::reset_input());
    v
}

fn outputs() -> Vec<Var> {
    let mut v =
        servo::command_outputs("velocity demand before the feed-forward gain, m/s").to_vec();
    v.push(servo::saturated_output());
    v
}

fn constants(p: &PiParams, t_s: f64) -> Vec<Var> {
    vec![
        servo::cycle_time(t_s),
        constant("KP", p.kp, "proportional gain K_p, 1/s"),
        constant("KI", p.ki, "integral gain K_i, 1/s^2"),
        constant(
            "KF_POS",
            p.kf_pos,
            "feed-forward gain K_f+ (extending), m/s per unit command",
        ),
        constant(
            "KF_NEG",
            p.kf_neg,
            "feed-forward gain K_f- (retracting), m/s per unit command",
        ),
        servo::integral_window(p.integral_window_m),
    ]
}

fn state() -> Vec<Var> {
    servo::integrator_state("E").to_vec()
}

fn temps() -> Vec<Var> {
    vec![servo::integ_step_temp(), servo::u_raw_temp()]
}

/// The body; every line corresponds to a line of sim-core's `pi`.
fn body() -> String {
    let integral = servo::switching_integral("2.101", "E", "V_REF - KP * E - KI * INTEG");
    format!(
        "{RESET_INTEGRATOR}END_IF;

E := X_ACT - X_REF;

{integral}
(* direction-dependent feed-forward gain (2.100) and output limit *)
IF U_BAR >= 0.0 THEN
    U_RAW := U_BAR / KF_POS;
ELSE
    U_RAW := U_BAR / KF_NEG;
END_IF;
{OUTPUT_LIMIT}"
    )
}
