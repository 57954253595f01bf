//! Linear drive model and loop analysis (SPEC §3.9, seed sections 2.7, 2.9
//! and (3.40)): operating-point linearisation, ω_n/ζ_s/K_s per direction,
//! the AGC-compensated variant, the critical-position scan, Bode data,
//! gain/phase margins of loops closed by a linear controller, and the
//! automatic design of the benchmark PI. See `docs/linear-analysis.md`.

use thiserror::Error;

use crate::error::ScenarioError;

pub mod design;
mod facts;
pub mod loops;
pub mod margins;
pub mod model;
pub mod poly;
pub mod report;
pub mod scan;
pub mod tf;

pub use design::{MarginSpec, PiDesign, design_pi, design_pi_agc, design_pi_with_basis};
pub use loops::{LoopOptions, open_loop};
pub use margins::{Margins, margins};
pub use model::{
    Characteristics, DEFAULT_OPENING, Direction, FlowGainBasis, LinearModel, linearize,
};
pub use report::{AnalysisReport, AnalysisRequest, analyze, benchmark_pi};
pub use scan::{CriticalPosition, critical_position};
pub use tf::{BodePoint, Root, TransferFunction, log_space};

/// Why an analysis could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LinearError {
    /// Bad user input (names the field).
    #[error(transparent)]
    Invalid(#[from] ScenarioError),
    /// The plant has no operating point there (e.g. the supply cannot hold the load).
    #[error("no operating point: {0}")]
    Infeasible(String),
    /// A numerical step failed.
    #[error("linear analysis failed: {0}")]
    Failed(String),
}
