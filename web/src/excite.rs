//! The identification experiment (issue #12) as an IEC 61131-3 function
//! block `HtExcite` for the drive's PLC: it plays the excitation program of
//! `sim_core::identify::excite` open loop and drops the command to 0 % when
//! the position leaves the program's band (`hydrotune excite --format st`).
//! Time is the cycle count times the cycle time, not a running sum, so a
//! 32-bit `REAL` does not drift over a 20 s program.

use sim_core::identify::excite::{Piece, Program};

/// (kind, a, b, c, duration) per piece: hold (0: a = u %), ramp (1: a → b %),
/// chirp (2: a = f0 Hz, b = f1 Hz, c = amplitude %).
fn piece_row(p: &Piece) -> (u8, f64, f64, f64, f64) {
    match *p {
        Piece::Hold { u, duration_s } => (0, 100.0 * u, 0.0, 0.0, duration_s),
        Piece::Ramp { u0, u1, duration_s } => (1, 100.0 * u0, 100.0 * u1, 0.0, duration_s),
        Piece::Chirp {
            amplitude,
            f0_hz,
            f1_hz,
            duration_s,
        } => (2, f0_hz, f1_hz, 100.0 * amplitude, duration_s),
    }
}

fn real_list(values: impl Iterator<Item = f64>) -> String {
    values
        .map(|v| format!("{v:.6}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// An IEC 61131-3 function block playing the program (ASCII only; no
/// reserved names such as EN/ENO; the position band trips it to 0 %).
pub fn excitation_st(program: &Program) -> String {
    let rows: Vec<_> = program.pieces.iter().map(piece_row).collect();
    let n = rows.len();
    let ints = rows
        .iter()
        .map(|r| r.0.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let (lo, hi) = program.band_m;
    format!(
        "(* hydrotune identification experiment (issue 12): open-loop valve command.\n   \
         Run with the position controller switched off; call once per PLC cycle.\n   \
         The command drops to 0 % when the position leaves {lo_mm:.1} .. {hi_mm:.1} mm. *)\n\
FUNCTION_BLOCK HtExcite\n\
VAR_INPUT\n    Run : BOOL;        (* TRUE plays the program from its start *)\n    \
CycleS : REAL;     (* PLC cycle time, s *)\n    PosMm : REAL;      (* measured position, mm *)\nEND_VAR\n\
VAR_OUTPUT\n    CmdPct : REAL;     (* valve command, % *)\n    Finished : BOOL;\n    \
Tripped : BOOL;    (* stopped by the position band *)\nEND_VAR\n\
VAR\n    Cycle : DINT := 0;  (* cycles since Run rose *)\n    ElapsedS : REAL := 0.0;\n    TauS : REAL;\n    Idx : INT;\n    \
PieceKind : ARRAY[1..{n}] OF INT := [{ints}];\n    PieceA : ARRAY[1..{n}] OF REAL := [{a}];\n    \
PieceB : ARRAY[1..{n}] OF REAL := [{b}];\n    PieceC : ARRAY[1..{n}] OF REAL := [{c}];\n    \
PieceDurS : ARRAY[1..{n}] OF REAL := [{d}];\nEND_VAR\n\
VAR CONSTANT\n    PieceCount : INT := {n};\n    LowMm : REAL := {lo_mm:.3};\n    HighMm : REAL := {hi_mm:.3};\n    \
TwoPi : REAL := 6.2831853;\nEND_VAR\n\
IF NOT Run THEN\n    Cycle := 0; ElapsedS := 0.0; CmdPct := 0.0; Finished := FALSE; Tripped := FALSE;\n    RETURN;\nEND_IF;\n\
IF Finished OR Tripped THEN\n    CmdPct := 0.0;\n    RETURN;\nEND_IF;\n\
IF PosMm < LowMm OR PosMm > HighMm THEN\n    Tripped := TRUE; CmdPct := 0.0;\n    RETURN;\nEND_IF;\n\
(* Time from the cycle count: a running REAL sum drifts by ~0.5 % command over the chirp. *)\nElapsedS := DINT_TO_REAL(Cycle) * CycleS;\nTauS := ElapsedS;\nIdx := 1;\n\
WHILE Idx <= PieceCount AND TauS >= PieceDurS[Idx] DO\n    TauS := TauS - PieceDurS[Idx];\n    Idx := Idx + 1;\nEND_WHILE;\n\
IF Idx > PieceCount THEN\n    Finished := TRUE; CmdPct := 0.0;\n    RETURN;\nEND_IF;\n\
CASE PieceKind[Idx] OF\n    0: CmdPct := PieceA[Idx];\n    \
1: CmdPct := PieceA[Idx] + (PieceB[Idx] - PieceA[Idx]) * TauS / PieceDurS[Idx];\n    \
2: CmdPct := PieceC[Idx] * SIN(TwoPi * (PieceA[Idx] * TauS + 0.5 * (PieceB[Idx] - PieceA[Idx]) / PieceDurS[Idx] * TauS * TauS));\n\
END_CASE;\nCycle := Cycle + 1;\nEND_FUNCTION_BLOCK\n",
        lo_mm = lo * 1e3,
        hi_mm = hi * 1e3,
        a = real_list(rows.iter().map(|r| r.1)),
        b = real_list(rows.iter().map(|r| r.2)),
        c = real_list(rows.iter().map(|r| r.3)),
        d = real_list(rows.iter().map(|r| r.4)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::Scenario;
    use sim_core::identify::excite::standard_program;

    fn program() -> Program {
        let sc = Scenario::from_value(
            sim_core::presets::scenario_document("axis3_tc3").unwrap(),
            &sim_core::NoCatalog,
        )
        .unwrap();
        standard_program(&sc.plant)
    }

    #[test]
    fn st_fragment_is_ascii_without_reserved_names_and_lists_every_piece() {
        let p = program();
        let st = excitation_st(&p);
        assert!(st.is_ascii());
        for reserved in ["EN :", "ENO :", " EN,", " ENO,"] {
            assert!(!st.contains(reserved), "{reserved}");
        }
        let n = p.pieces.len();
        assert!(
            st.contains(&format!("PieceKind : ARRAY[1..{n}] OF INT")),
            "{st}"
        );
        assert_eq!(st.matches("FUNCTION_BLOCK").count(), 2);
    }
}
