//! `FB_HYDROTUNE_SCALE`: raw sensor signals (position transducer counts,
//! 4–20 mA pressure transmitters, ±10 V spool feedback) to the SI inputs of
//! `FB_HYDROTUNE_MSTA`, configured from the sheet's sensor data
//! ([`crate::sheet::SensorScaling`]). With zero offset the position is
//! counts·resolution: exactly the quantised value sim-core's sensor model
//! (SPEC §3.7) hands the controller.

use super::{Block, Precision, Section, Ty, Var, boolean, constant, float};
use crate::sheet::Sheet;

/// Name of the function block.
pub const NAME: &str = "FB_HYDROTUNE_SCALE";

/// Live-zero limits of a 4–20 mA loop (NAMUR NE 43): below 3.6 mA or above
/// 21 mA the signal is a fault (wire break, short), not a pressure.
pub const CURRENT_FAULT_LOW_MA: f64 = 3.6;
/// Upper fault limit of a 4–20 mA loop, mA.
pub const CURRENT_FAULT_HIGH_MA: f64 = 21.0;

/// The block for a sheet.
pub fn block(s: &Sheet, precision: Precision) -> Block {
    Block {
        name: NAME,
        doc: DOC.into(),
        sections: vec![
            (Section::Input, inputs()),
            (Section::Output, outputs()),
            (Section::Constant, constants(s)),
        ],
        body: BODY.replace("{FLOAT}", precision.type_name()),
        precision,
    }
}

const DOC: &str = "scaling of raw sensor signals to the SI inputs of FB_HYDROTUNE_MSTA.
   Call once per cycle before FB_HYDROTUNE_MSTA and connect X_ACT, P_A,
   P_B, P_S and XV_ACT. The constants come from the sheet's sensor data
   (section sensors of the sheet); check them against the installed transducers:
     X_ACT  = X_OFFSET + X_COUNTS * X_PER_COUNT
     P_x    = (I_x - I_ZERO) / I_SPAN * P_RANGE     (4 .. 20 mA = 0 .. P_RANGE)
     XV_ACT = XV_VOLT / XV_VOLT_FULL                (+-10 V = +-100 %)
   SIGNAL_FAULT is TRUE while a loop current is outside 3.6 .. 21 mA
   (NAMUR NE 43: wire break or short); the outputs are then not valid.";

fn inputs() -> Vec<Var> {
    vec![
        Var {
            name: "X_COUNTS",
            ty: Ty::Dint,
            init: None,
            doc: "position transducer reading, counts".into(),
        },
        float("P_A_CURRENT", "chamber A pressure transmitter, mA"),
        float("P_B_CURRENT", "chamber B pressure transmitter, mA"),
        float("P_S_CURRENT", "supply pressure transmitter, mA"),
        float("XV_VOLT", "spool position feedback, V"),
    ]
}

fn outputs() -> Vec<Var> {
    vec![
        float("X_ACT", "piston position x_P, m"),
        float("P_A", "pressure of chamber A, Pa gauge"),
        float("P_B", "pressure of chamber B, Pa gauge"),
        float("P_S", "supply pressure, Pa gauge"),
        float("XV_ACT", "spool position, 1 (-1 .. +1)"),
        boolean(
            "SIGNAL_FAULT",
            "a loop current is outside 3.6 .. 21 mA, BOOL",
        ),
    ]
}

fn constants(s: &Sheet) -> Vec<Var> {
    let c = &s.sensors;
    vec![
        constant(
            "X_PER_COUNT",
            c.position_m_per_count,
            "position resolution, m/count",
        ),
        constant("X_OFFSET", c.position_offset_m, "position at 0 counts, m"),
        constant(
            "P_RANGE",
            c.pressure_range_pa,
            "pressure at 20 mA, Pa gauge",
        ),
        constant("I_ZERO", 4.0, "current at zero pressure, mA"),
        constant("I_SPAN", 16.0, "current span 4 .. 20 mA, mA"),
        constant(
            "I_FAULT_LOW",
            CURRENT_FAULT_LOW_MA,
            "lowest valid loop current, mA",
        ),
        constant(
            "I_FAULT_HIGH",
            CURRENT_FAULT_HIGH_MA,
            "highest valid loop current, mA",
        ),
        constant(
            "XV_VOLT_FULL",
            c.spool_volt_full_scale,
            "spool feedback at 100 % opening, V",
        ),
    ]
}

const BODY: &str = "
X_ACT := X_OFFSET + DINT_TO_{FLOAT}(X_COUNTS) * X_PER_COUNT;
P_A := (P_A_CURRENT - I_ZERO) / I_SPAN * P_RANGE;
P_B := (P_B_CURRENT - I_ZERO) / I_SPAN * P_RANGE;
P_S := (P_S_CURRENT - I_ZERO) / I_SPAN * P_RANGE;
XV_ACT := XV_VOLT / XV_VOLT_FULL;
SIGNAL_FAULT := P_A_CURRENT < I_FAULT_LOW OR P_A_CURRENT > I_FAULT_HIGH
    OR P_B_CURRENT < I_FAULT_LOW OR P_B_CURRENT > I_FAULT_HIGH
    OR P_S_CURRENT < I_FAULT_LOW OR P_S_CURRENT > I_FAULT_HIGH;
";
