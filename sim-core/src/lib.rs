//! Pure simulation core of hydrotune (no I/O, no async): the valve-controlled
//! differential cylinder plant (SPEC §3), the controller family and the active
//! gain compensator (§4), reference programs (§5), metrics (§6) and the
//! scenario format (§7).
//!
//! Everything here is deterministic: the same scenario and seed give
//! bit-identical results on the same build.

pub mod control;
pub mod error;
pub mod estimators;
pub mod identify;
pub mod linear;
pub mod measured;
pub mod metrics;
pub mod params;
pub mod plant;
pub mod presets;
pub mod reference;
pub mod scenario;
pub mod sim;
pub mod tuning;

pub use error::{ScenarioError, SimError};
pub use params::PlantParams;
pub use scenario::{NoCatalog, Scenario, ValveResolver};
pub use sim::{
    RunOptions, RunResult, Sample, Simulation, run, run_with_cancel, run_with_controller,
};
