//! `FB_HYDROTUNE_MSTA`: the M-STA (9.1)–(9.3) through the active gain
//! compensator (3.39) (SPEC §4.1: μ inside the root, secant gain of the flow
//! table, positive lower bound) with the sheet's parameters and the valve's
//! flow table. Every body line corresponds to a line of sim-core's `msta`
//! controller with `compensator: "agc"` (control/homogeneous.rs, law.rs,
//! agc.rs, flow.rs), in the same operation order.

use super::{Block, Init, Precision, Section, Ty, Var, boolean, constant, float, zeroed};
use crate::sheet::Sheet;

/// Name of the function block.
pub const NAME: &str = "FB_HYDROTUNE_MSTA";

/// The block for a sheet.
pub fn block(s: &Sheet, precision: Precision) -> Block {
    Block {
        name: NAME,
        doc: DOC.into(),
        sections: vec![
            (Section::Input, inputs()),
            (Section::Output, outputs()),
            (Section::Constant, constants(s)),
            (Section::State, state()),
            (Section::Temp, temps()),
        ],
        body: BODY.into(),
        precision,
    }
}

const DOC: &str = "M-STA position controller with active gain compensator.
   Call once per cycle, every T_S seconds (the cycle time the parameters
   were tuned at; a different cycle time changes the integral and needs
   re-tuning). Units: SI (m, m/s, Pa gauge); spool position and command
   normalised to -1 .. +1 (100 %). An instance starts with INTEG = 0 and
   SAT_PREV = 0; set RESET for one call to clear them (e.g. when the drive
   is enabled after a stop).

   Law (Schmidt 2013, eqs. 9.1-9.3, 3.39):
     E     = X_ACT - X_REF
     <e>^g = E_UNIT * |E / E_UNIT|^g * sgn(E)
     U_BAR = V_REF - LAMBDA * <e>^GAMMA_P - ALPHA * INTEG
     INTEG = sum of <e>^GAMMA_I * T_S while |E| <= DELTA_ISW (held outside
             the window; a step that would drive a saturated command
             further into saturation is skipped: anti-windup)
     G_HAT = max(G_COEFF * SECANT(|XV_ACT|) * ROOT, G_MIN) with
             G_COEFF = SIGMA*KVA_HAT / (AREA_A*sqrt(SIGMA^2 + MU^3)),
             ROOT = sqrt(P_S - P_L - MU*P_T) for U_BAR >= 0,
                    sqrt(MU*P_S + P_L - P_T) for U_BAR < 0, P_L = P_A - MU*P_B,
             SECANT(a) = f(a)/a of the valve's flow table (slope of the
             first segment at a = 0),
             G_MIN = G_MIN_FRACTION*G_COEFF*sqrt(min(1, MU)*max(P_S, P_S_FLOOR))
     U_V   = limit(-1, U_BAR / G_HAT, +1)";

fn inputs() -> Vec<Var> {
    vec![
        float("X_REF", "reference position x_R, m"),
        float("V_REF", "reference velocity dx_R/dt (feed forward), m/s"),
        float("X_ACT", "measured piston position x_P, m"),
        float(
            "P_A",
            "measured pressure of chamber A (piston side), Pa gauge",
        ),
        float("P_B", "measured pressure of chamber B (rod side), Pa gauge"),
        float("P_S", "measured supply pressure, Pa gauge"),
        float("XV_ACT", "measured spool position, 1 (-1 .. +1)"),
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
        float("U_BAR", "velocity demand before the compensator, m/s"),
        float("G_HAT", "gain estimate, m/s per unit command"),
        boolean("SATURATED", "command limited to +-1 in this call, BOOL"),
    ]
}

fn constants(s: &Sheet) -> Vec<Var> {
    let (m, t, d) = (&s.model, &s.tuning, &s.derived);
    let n = m.flow_table.len();
    vec![
        constant("T_S", t.control_period_s, "cycle time, s"),
        constant("LAMBDA", d.lambda, "3.5*sqrt(gamma_bar), 1/s"),
        constant("ALPHA", d.alpha, "1.1*gamma_bar, 1/s^2"),
        constant("GAMMA_P", d.p_exponent, "delta/(delta+1), 1"),
        constant("GAMMA_I", d.i_exponent, "(delta-1)/(delta+1), 1"),
        constant("DELTA_ISW", t.integral_window_m, "integral window, m"),
        constant("E_UNIT", t.error_unit_m, "error unit of the power laws, m"),
        constant(
            "KVA_HAT",
            m.k_va_hat,
            "valve flow gain per edge, m^3/s/sqrt(Pa)",
        ),
        constant("SIGMA", m.sigma, "K_vB/K_vA, 1"),
        constant("AREA_A", m.area_a_m2, "piston area, m^2"),
        constant("MU", d.mu, "A_B/A_A, 1"),
        constant("P_T", m.tank_pressure_pa, "tank pressure, Pa gauge"),
        constant(
            "G_MIN_FRACTION",
            m.g_min_fraction,
            "lower bound of G_HAT, fraction of full gain, 1",
        ),
        constant(
            "P_S_FLOOR",
            m.p_s_floor_pa,
            "supply floor in the lower bound, Pa",
        ),
        Var {
            name: "N_FLOW",
            ty: Ty::Int,
            init: Some(Init::Int(n as i64)),
            doc: "points of the flow table, 1".into(),
        },
        Var {
            name: "FLOW_U",
            ty: Ty::FloatArray(n),
            init: Some(Init::FloatArray(m.flow_table.iter().map(|p| p.0).collect())),
            doc: "flow table: command, 1 (0 .. 1)".into(),
        },
        Var {
            name: "FLOW_F",
            ty: Ty::FloatArray(n),
            init: Some(Init::FloatArray(m.flow_table.iter().map(|p| p.1).collect())),
            doc: "flow table: flow fraction, 1 (0 .. 1)".into(),
        },
    ]
}

fn state() -> Vec<Var> {
    vec![
        zeroed("INTEG", "switching integral of <e>^GAMMA_I, m*s"),
        zeroed("SAT_PREV", "sign of last call's saturation (0 if none), 1"),
    ]
}

fn temps() -> Vec<Var> {
    vec![
        float("E_NORM", "|E| / E_UNIT, 1"),
        float("E_POW_P", "<e>^GAMMA_P, m"),
        float("E_POW_I", "<e>^GAMMA_I, m"),
        float("INTEG_STEP", "increment of INTEG, m*s"),
        float("XV_ABS", "|XV_ACT| limited to 1, 1"),
        float("FLOW_AT", "flow fraction at XV_ABS, 1"),
        float("SECANT", "secant gain of the flow table, 1"),
        float("P_L", "load pressure P_A - MU*P_B, Pa"),
        float("RADICAND", "pressure drop under the root, Pa"),
        float("G_COEFF", "constant factor of G_HAT, m/s/sqrt(Pa)"),
        float("G_MIN", "lower bound of G_HAT, m/s per unit command"),
        float("U_RAW", "command before the limit, 1"),
        Var {
            name: "K",
            ty: Ty::Int,
            init: None,
            doc: "flow table index, 1".into(),
        },
    ]
}

/// The body; every line corresponds to a line of sim-core's controller.
const BODY: &str = "
IF RESET THEN
    INTEG := 0.0;
    SAT_PREV := 0.0;
END_IF;

(* power laws on the normalised error, SPEC 2 *)
E := X_ACT - X_REF;
IF E = 0.0 THEN
    E_POW_P := 0.0;
    E_POW_I := 0.0;
ELSE
    E_NORM := ABS(E) / E_UNIT;
    E_POW_P := E_UNIT * EXPT(E_NORM, GAMMA_P);
    E_POW_I := E_UNIT * EXPT(E_NORM, GAMMA_I);
    IF E < 0.0 THEN
        E_POW_P := -E_POW_P;
        E_POW_I := -E_POW_I;
    END_IF;
END_IF;

(* switching integrator (9.3) with conditional-integration anti-windup *)
INTEG_STEP := E_POW_I * T_S;
IF ABS(E) <= DELTA_ISW AND SAT_PREV * INTEG_STEP >= 0.0 THEN
    INTEG := INTEG + INTEG_STEP;
END_IF;
U_BAR := V_REF - LAMBDA * E_POW_P - ALPHA * INTEG;

(* secant gain f(a)/a of the flow table at the measured spool position *)
XV_ABS := MIN(ABS(XV_ACT), 1.0);
IF XV_ABS < 1.0E-9 THEN
    SECANT := FLOW_F[1] / FLOW_U[1];
ELSE
    K := 1;
    WHILE K < N_FLOW - 1 AND FLOW_U[K] < XV_ABS DO
        K := K + 1;
    END_WHILE;
    FLOW_AT := FLOW_F[K - 1] + (FLOW_F[K] - FLOW_F[K - 1]) * (XV_ABS - FLOW_U[K - 1]) / (FLOW_U[K] - FLOW_U[K - 1]);
    SECANT := FLOW_AT / XV_ABS;
END_IF;

(* gain estimate (3.39), branch by the sign of the demand *)
G_COEFF := SIGMA * KVA_HAT / (AREA_A * SQRT(SIGMA * SIGMA + MU * MU * MU));
P_L := P_A - MU * P_B;
IF U_BAR >= 0.0 THEN
    RADICAND := P_S - P_L - MU * P_T;
ELSE
    RADICAND := MU * P_S + P_L - P_T;
END_IF;
G_MIN := G_MIN_FRACTION * G_COEFF * SQRT(MIN(1.0, MU) * MAX(P_S, P_S_FLOOR));
G_HAT := MAX(G_COEFF * SECANT * SQRT(MAX(RADICAND, 0.0)), G_MIN);

(* compensator (3.30) and output limit *)
U_RAW := U_BAR / G_HAT;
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
