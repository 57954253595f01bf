//! `FB_HYDROTUNE_LP4`: the fourth-order Butterworth low-pass filter with
//! its output's derivative that the gain adaptation runs on the measured
//! position, the predicted velocity and the spool position (issue #15;
//! sim-core estimators/filter.rs). Φ and Γ are sim-core's exact
//! zero-order-hold discretisation for the block's cycle time; the update is
//! written in the same row order as `LowPass4::step`, so an `LREAL` PLC gets
//! the same numbers.

use sim_core::control::AdaptationConfig;
use sim_core::estimators::LowPass4;

use super::{Block, Precision, Section, Var, boolean, constant, float, zeroed};
use crate::sheet::{SheetError, invalid};

/// Name of the function block.
pub const NAME: &str = "FB_HYDROTUNE_LP4";

const PHI: [[&str; 4]; 4] = [
    ["PHI_00", "PHI_01", "PHI_02", "PHI_03"],
    ["PHI_10", "PHI_11", "PHI_12", "PHI_13"],
    ["PHI_20", "PHI_21", "PHI_22", "PHI_23"],
    ["PHI_30", "PHI_31", "PHI_32", "PHI_33"],
];
const GAM: [&str; 4] = ["GAM_0", "GAM_1", "GAM_2", "GAM_3"];
const STATE: [&str; 4] = ["X_0", "X_1", "X_2", "X_3"];
const NEXT: [&str; 4] = ["N_0", "N_1", "N_2", "N_3"];

/// Φ and Γ of the adaptation's filters at the cycle time, as sim-core builds
/// them; an error names the field when the corner is too high for the cycle.
pub fn coefficients(
    a: &AdaptationConfig,
    period_s: f64,
) -> Result<([[f64; 4]; 4], [f64; 4]), SheetError> {
    LowPass4::new(a.filter_hz, period_s)
        .map(|f| f.coefficients())
        .map_err(|e| {
            invalid(
                "tuning.adaptation.filter_hz",
                format!("the filter cannot run at this cycle time: {e}"),
            )
        })
}

/// The block for the adaptation's filter corner and the cycle time.
pub fn block(phi: &[[f64; 4]; 4], gamma: &[f64; 4], filter_hz: f64, precision: Precision) -> Block {
    let mut constants = Vec::new();
    for (i, row) in phi.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            constants.push(constant(PHI[i][j], *v, "state matrix of the update, 1"));
        }
    }
    for (i, v) in gamma.iter().enumerate() {
        constants.push(constant(GAM[i], *v, "input vector of the update, 1"));
    }
    Block {
        name: NAME,
        doc: format!(
            "4th-order Butterworth low-pass, corner {} Hz, with the derivative of
   its output (discretised exactly for the cycle time of FB_HYDROTUNE_MSTA;
   do not use at another cycle time). The first call after RESET (or the
   start) sets the filter at rest on its input.",
            super::lit(filter_hz)
        ),
        sections: vec![
            (Section::Input, inputs()),
            (Section::Output, outputs()),
            (Section::Constant, constants),
            (Section::State, state()),
            (Section::Temp, temps()),
        ],
        body: body(),
        precision,
    }
}

fn inputs() -> Vec<Var> {
    vec![
        float("U", "filter input, unit of the filtered signal"),
        boolean("RESET", "TRUE: start again at rest on U this call, BOOL"),
    ]
}

fn outputs() -> Vec<Var> {
    vec![
        float("Y", "filtered signal before this call's update, input unit"),
        float("DY", "derivative of Y, input unit per s"),
    ]
}

fn state() -> Vec<Var> {
    let mut v: Vec<Var> = STATE
        .iter()
        .map(|n| {
            zeroed(
                n,
                "filter state (Y and its derivatives), input unit per s^k",
            )
        })
        .collect();
    v.push(boolean(
        "PRIMED",
        "the filter has seen its first input, BOOL",
    ));
    v
}

fn temps() -> Vec<Var> {
    NEXT.iter()
        .map(|n| float(n, "next filter state, input unit per s^k"))
        .collect()
}

/// `X := PHI * X + GAM * U` row by row, as sim-core's `LowPass4::step`.
fn body() -> String {
    let mut b = String::from(
        "
IF RESET THEN
    PRIMED := FALSE;
END_IF;
IF NOT PRIMED THEN
    X_0 := U;
    X_1 := 0.0;
    X_2 := 0.0;
    X_3 := 0.0;
    PRIMED := TRUE;
END_IF;
Y := X_0;
DY := X_1;
",
    );
    for i in 0..4 {
        let terms: Vec<String> = (0..4)
            .map(|j| format!("{} * {}", PHI[i][j], STATE[j]))
            .collect();
        b.push_str(&format!(
            "{} := {} + {} * U;\n",
            NEXT[i],
            terms.join(" + "),
            GAM[i]
        ));
    }
    for i in 0..4 {
        b.push_str(&format!("{} := {};\n", STATE[i], NEXT[i]));
    }
    b
}
