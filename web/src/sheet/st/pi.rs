//! `FB_HYDROTUNE_PI`: the benchmark PI "best industrial practice" (2.100),
//! (2.101) of the verify step — ū = ẋ_R − K_p·e − K_i·∫e dt with the
//! switching integral window and the direction-dependent feed-forward gains
//! K_f± — so the comparison the wizard shows can run on the machine too.
//! Every body line corresponds to sim-core's `pi` controller
//! (control/pi.rs, law.rs), in the same operation order.

use sim_core::control::ControllerConfig;

use super::{Block, Precision, Section, Var, boolean, constant, float, zeroed};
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
    let b = s.benchmark.as_ref()?;
    let c: ControllerConfig = serde_json::from_value(b.controller.clone()).ok()?;
    c.validate("benchmark.controller").ok()?;
    PiParams::from_config(&c)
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
        body: BODY.into(),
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
    vec![
        float("X_REF", "reference position x_R, m"),
        float("V_REF", "reference velocity dx_R/dt (feed forward), m/s"),
        float("X_ACT", "measured piston position x_P, m"),
        boolean(
            "RESET",
            "TRUE: clear integrator and anti-windup memory this call, BOOL",
        ),
    ]
}

fn outputs() -> Vec<Var> {
    vec![
        float("U_V", "valve command, 1 (-1 .. +1)"),
        float("E", "position error x_P - x_R, m"),
        float("U_BAR", "velocity demand before the feed-forward gain, m/s"),
        boolean("SATURATED", "command limited to +-1 in this call, BOOL"),
    ]
}

fn constants(p: &PiParams, t_s: f64) -> Vec<Var> {
    vec![
        constant("T_S", t_s, "cycle time, s"),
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
        constant("DELTA_ISW", p.integral_window_m, "integral window, m"),
    ]
}

fn state() -> Vec<Var> {
    vec![
        zeroed("INTEG", "switching integral of E, m*s"),
        zeroed("SAT_PREV", "sign of last call's saturation (0 if none), 1"),
    ]
}

fn temps() -> Vec<Var> {
    vec![
        float("INTEG_STEP", "increment of INTEG, m*s"),
        float("U_RAW", "command before the limit, 1"),
    ]
}

const BODY: &str = "
IF RESET THEN
    INTEG := 0.0;
    SAT_PREV := 0.0;
END_IF;

E := X_ACT - X_REF;

(* switching integrator (2.101) with conditional-integration anti-windup *)
INTEG_STEP := E * T_S;
IF ABS(E) <= DELTA_ISW AND SAT_PREV * INTEG_STEP >= 0.0 THEN
    INTEG := INTEG + INTEG_STEP;
END_IF;
U_BAR := V_REF - KP * E - KI * INTEG;

(* direction-dependent feed-forward gain (2.100) and output limit *)
IF U_BAR >= 0.0 THEN
    U_RAW := U_BAR / KF_POS;
ELSE
    U_RAW := U_BAR / KF_NEG;
END_IF;
IF U_RAW > 1.0 THEN
    SAT_PREV := 1.0;
    U_V := 1.0;
ELSIF U_RAW < -1.0 THEN
    SAT_PREV := -1.0;
    U_V := -1.0;
ELSE
    SAT_PREV := 0.0;
    U_V := U_RAW;
END_IF;
SATURATED := SAT_PREV <> 0.0;
";
