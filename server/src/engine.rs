//! The server's one door into sim-core and the valve catalogue: scenario
//! validation, the live plant adapter (cyclic program, per-cycle metrics),
//! batch runs, verification against the PI benchmark and the derived numbers
//! of the wizard's steps. Everything here is synchronous and CPU-bound:
//! callers run it on a live thread or under `spawn_blocking`.

use std::borrow::Cow;
use std::sync::Arc;

use serde::Serialize;
use serde_json::Value;
use sim_core::control::{ControllerConfig, GainCompensator, Measurement};
use sim_core::linear::{self, AnalysisReport, AnalysisRequest, LinearError};
use sim_core::metrics::{Metrics, MetricsAccumulator};
use sim_core::reference::ReferenceProgram;
use sim_core::scenario::raw::RawScenario;
use sim_core::{RunOptions, Sample, Scenario, ScenarioError, SimError, Simulation, ValveResolver};
use thiserror::Error;
use utoipa::ToSchema;

use crate::axis_check::Warning;
use crate::live::{LivePlant, LivePlantError};
use crate::store::SessionScenario;

/// The built-in valve catalogue as a resolver for `axis.valve.catalog_id`.
struct Builtin;

impl ValveResolver for Builtin {
    fn resolve_valve(&self, catalog_id: &str) -> Option<sim_core::params::ValveParams> {
        valve_catalog::Catalog::builtin().resolve_valve(catalog_id)
    }
}

/// The catalogue used to resolve `axis.valve.catalog_id`.
pub fn resolver() -> Arc<dyn ValveResolver + Send + Sync> {
    Arc::new(Builtin)
}

/// A scenario document to validate: the JSON of a request (the edge) or a
/// session's typed document.
pub trait Document {
    /// The document's serde form, or why it is not one (with the JSON path).
    fn raw(&self) -> Result<Cow<'_, RawScenario>, ScenarioError>;
}

impl Document for Value {
    fn raw(&self) -> Result<Cow<'_, RawScenario>, ScenarioError> {
        RawScenario::from_value(self).map(Cow::Owned)
    }
}

impl Document for RawScenario {
    fn raw(&self) -> Result<Cow<'_, RawScenario>, ScenarioError> {
        Ok(Cow::Borrowed(self))
    }
}

impl Document for SessionScenario {
    fn raw(&self) -> Result<Cow<'_, RawScenario>, ScenarioError> {
        SessionScenario::raw(self)
    }
}

/// Validate a scenario document (SPEC §7).
pub fn validate(
    doc: &(impl Document + ?Sized),
    resolver: &dyn ValveResolver,
) -> Result<Scenario, ScenarioError> {
    Scenario::from_raw(&*doc.raw()?, resolver)
}

/// sim-core's `Simulation` cycling its reference program (SPEC §8 live
/// session), with SPEC §6 metrics per pass like `sim::run` computes them.
pub struct SimPlant {
    sim: Simulation,
    single: ReferenceProgram,
    pass_s: f64,
    period: f64,
    cycle: u64,
    acc: MetricsAccumulator,
    /// Relief energy at the start of the current cycle, J (its
    /// `relief_energy_j` is the energy dissipated since then, as in `sim::run`).
    cycle_energy0: f64,
    finished: Option<Metrics>,
}

impl SimPlant {
    pub fn new(scenario: &Scenario) -> Result<Self, LivePlantError> {
        Self::with_drive(
            scenario,
            sim_core::control::DriveModel::from_plant(&scenario.plant),
        )
    }

    /// The compensator keeps `drive` (a data sheet) whatever the plant is:
    /// a true K_vA off the data sheet is a genuine K̂_vA error (issue #15).
    pub fn with_drive(
        scenario: &Scenario,
        drive: sim_core::control::DriveModel,
    ) -> Result<Self, LivePlantError> {
        let mut sim = Simulation::with_drive(scenario, drive).map_err(LivePlantError::Build)?;
        sim.set_cyclic(true);
        let single = scenario.reference.single_pass();
        let period = scenario.sim.control_period_s;
        Ok(Self {
            pass_s: scenario.reference.pass_s().max(period),
            acc: MetricsAccumulator::new(&single, 0.0, period),
            single,
            period,
            sim,
            cycle: 0,
            cycle_energy0: 0.0,
            finished: None,
        })
    }
}

impl LivePlant for SimPlant {
    fn control_period_s(&self) -> f64 {
        self.period
    }

    fn time_s(&self) -> f64 {
        self.sim.time_s()
    }

    fn step(&mut self) -> Result<Sample, LivePlantError> {
        let energy_before = self.sim.plant().relief_energy_j();
        let s = self.sim.step()?;
        // Same cycle assignment as sim::run (a sample at a pass boundary opens the next pass).
        let c = (s.t_s / self.pass_s + 1e-9).floor() as u64;
        if c != self.cycle {
            self.finished = Some(self.acc.finish());
            self.acc = MetricsAccumulator::new(&self.single, c as f64 * self.pass_s, self.period);
            self.cycle = c;
            self.cycle_energy0 = energy_before;
        }
        self.acc.push(&s);
        // Issue #14: the live per-cycle relief energy was never set (always 0).
        self.acc
            .set_relief_energy_j(self.sim.plant().relief_energy_j() - self.cycle_energy0);
        Ok(s)
    }

    fn set_controller(&mut self, config: &ControllerConfig) -> Result<(), LivePlantError> {
        Ok(self.sim.set_controller(config)?)
    }

    fn take_cycle_metrics(&mut self) -> Option<Metrics> {
        self.finished.take()
    }

    fn gain_correction(&self) -> Option<[f64; 2]> {
        self.sim.gain_correction()
    }
}

/// Why a batch run or an analysis has no result (issue #16: a domain error,
/// turned into an HTTP answer in one place, `http/error.rs`).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EngineError {
    /// The scenario does not validate; `prefix` is where the request holds
    /// it (`scenario`, or empty for a bare document).
    #[error("{error}")]
    InvalidScenario {
        error: ScenarioError,
        prefix: String,
    },
    /// The run costs more than the server allows (`--max-sim-duration-s`,
    /// `--max-sim-steps`); `field` is the full path of the setting to change.
    #[error("{message}")]
    TooLong { field: String, message: String },
    /// The simulation failed while it ran (diverged, too stiff, a change
    /// rejected); never `SimError::Cancelled`, which is [`Self::Cancelled`].
    #[error(transparent)]
    Simulation(SimError),
    /// The linear analysis or the PI benchmark design failed.
    #[error(transparent)]
    Analysis(#[from] LinearError),
    /// The request was abandoned or the server is shutting down.
    #[error("the run was cancelled")]
    Cancelled,
}

impl From<SimError> for EngineError {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Cancelled { .. } => Self::Cancelled,
            other => Self::Simulation(other),
        }
    }
}

/// `prefix` + `.` + `path`, without dangling dots (a field's path in a
/// request that holds the scenario at `prefix`).
pub fn join_path(prefix: &str, path: &str) -> String {
    match (prefix.is_empty(), path.is_empty()) {
        (true, _) => path.to_string(),
        (false, true) => prefix.to_string(),
        (false, false) => format!("{prefix}.{path}"),
    }
}

/// The seed's control period (1 kHz, SPEC §3.7): a shorter one is what
/// makes a run unusually expensive, so a refusal names it.
const SEED_CONTROL_PERIOD_S: f64 = 1e-3;

/// What a batch run may cost: SPEC §7.1's server limits.
#[derive(Debug, Clone, Copy)]
pub struct BatchLimits {
    /// `--max-sim-duration-s`.
    pub max_duration_s: f64,
    /// `--max-sim-steps`.
    pub max_steps: usize,
}

/// Validate a scenario held at `prefix` of a request and enforce the batch
/// cost model: the run costs one controller + plant step per control
/// period, so duration ÷ period is its CPU time to a constant.
pub fn validate_for_batch(
    doc: &(impl Document + ?Sized),
    resolver: &dyn ValveResolver,
    limits: BatchLimits,
    prefix: &str,
) -> Result<Scenario, EngineError> {
    let path = |f: &str| join_path(prefix, f);
    let sc = validate(doc, resolver).map_err(|error| EngineError::InvalidScenario {
        error,
        prefix: prefix.to_string(),
    })?;
    let max = limits.max_duration_s;
    if sc.sim.duration_s > max {
        return Err(EngineError::TooLong {
            field: path("sim.duration_s"),
            message: format!(
                "sim.duration_s exceeds the server limit of {max} s (--max-sim-duration-s)"
            ),
        });
    }
    let (steps, max_steps) = (sc.sim.steps(), limits.max_steps);
    if steps > max_steps {
        let (period, duration) = (sc.sim.control_period_s, sc.sim.duration_s);
        let blame = if period < SEED_CONTROL_PERIOD_S {
            "sim.control_period_s"
        } else {
            "sim.duration_s"
        };
        return Err(EngineError::TooLong {
            field: path(blame),
            message: format!(
                "the run needs {steps} control periods (sim.duration_s {duration} s ÷ \
                 sim.control_period_s {period} s); the server allows {max_steps} \
                 (--max-sim-steps): lengthen the period or shorten the run"
            ),
        });
    }
    Ok(sc)
}

/// `sim_core::run` that stops when the request that started it is
/// abandoned or the server shuts down (`crate::cancel`).
pub fn run_cancellable(
    scenario: &Scenario,
    opts: &RunOptions,
) -> Result<sim_core::RunResult, EngineError> {
    let drive = sim_core::control::DriveModel::from_plant(&scenario.plant);
    Ok(sim_core::run_with_cancel(
        scenario,
        drive,
        opts,
        &crate::cancel::cancelled,
    )?)
}

/// Result of a batch run.
pub struct BatchRun {
    pub metrics: Metrics,
    /// Metrics per pass of the reference program.
    pub cycles: Vec<Metrics>,
    pub trace: Vec<Sample>,
    pub trace_truncated: bool,
}

/// `sim::run` with every `keep_every`-th sample kept, at most `max_samples`.
pub fn run_batch(
    scenario: &Scenario,
    keep_every: usize,
    max_samples: usize,
) -> Result<BatchRun, EngineError> {
    let opts = RunOptions {
        trace_every: keep_every.max(1),
        max_samples,
    };
    let r = run_cancellable(scenario, &opts)?;
    Ok(BatchRun {
        metrics: r.metrics,
        cycles: r.cycles,
        trace: r.trace,
        trace_truncated: r.trace_truncated,
    })
}

/// The linear analysis of SPEC §3.9 / §7.1 `analyze` for the scenario.
pub fn analysis(sc: &Scenario) -> Result<AnalysisReport, LinearError> {
    let req = AnalysisRequest {
        plant: &sc.plant,
        controller: &sc.controller,
        position_m: sc.sim.initial_position_m,
        control_period_s: sc.sim.control_period_s,
        bode_points: 0,
    };
    linear::analyze(&req)
}

/// SPEC §8 verify: the session's controller and the automatically designed
/// PI benchmark (GM 8–9 dB, PM 75–85°, (2.100)) on the same program.
pub fn verify(sc: &Scenario) -> Result<Verification, EngineError> {
    let pi = linear::benchmark_pi(&sc.plant)?;
    let pi_config = pi.pi_config();
    let mut pi_sc = sc.clone();
    pi_sc.controller = pi_config.clone();
    let ours = run_batch(sc, VERIFY_TRACE_EVERY, usize::MAX)?;
    let bench = run_batch(&pi_sc, VERIFY_TRACE_EVERY, usize::MAX)?;
    let ratio_to_pi = crate::log::RatioToPi::of(&ours.metrics, &bench.metrics);
    let summary = crate::log::Verified {
        controller: crate::log::VerifiedRun {
            config: sc.controller.clone(),
            metrics: ours.metrics,
        },
        pi_benchmark: crate::log::BenchmarkRun {
            config: pi_config,
            design: pi,
            metrics: bench.metrics,
        },
        ratio_to_pi,
        param_set: None,
    };
    Ok(Verification {
        summary,
        controller_trace: trace_columns(&ours.trace),
        pi_trace: trace_columns(&bench.trace),
    })
}

/// The M-STA against the PI benchmark: what the log keeps, and the traces
/// the page plots.
pub struct Verification {
    pub summary: crate::log::Verified,
    pub controller_trace: TraceColumns,
    pub pi_trace: TraceColumns,
}

impl Verification {
    /// The response of `POST …/verify`: the summary with each side's trace.
    pub fn to_response(&self) -> VerifyResponse {
        let s = &self.summary;
        VerifyResponse {
            controller: TracedVerifiedRun {
                run: s.controller.clone(),
                trace: self.controller_trace.clone(),
            },
            pi_benchmark: TracedBenchmarkRun {
                run: s.pi_benchmark.clone(),
                trace: self.pi_trace.clone(),
            },
            ratio_to_pi: s.ratio_to_pi.clone(),
            param_set: s.param_set,
        }
    }
}

/// `POST …/verify`: the comparison the log keeps, each side with its trace.
#[derive(Debug, Serialize, ToSchema)]
pub struct VerifyResponse {
    pub controller: TracedVerifiedRun,
    pub pi_benchmark: TracedBenchmarkRun,
    pub ratio_to_pi: crate::log::RatioToPi,
    /// The parameter set verified.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub param_set: Option<i64>,
}

/// The session's controller run with its trace.
#[derive(Debug, Serialize, ToSchema)]
pub struct TracedVerifiedRun {
    #[serde(flatten)]
    pub run: crate::log::VerifiedRun,
    /// Column-major (`Sample::COLUMNS`), every `VERIFY_TRACE_EVERY`-th sample.
    pub trace: TraceColumns,
}

/// The PI benchmark run with its trace.
#[derive(Debug, Serialize, ToSchema)]
pub struct TracedBenchmarkRun {
    #[serde(flatten)]
    pub run: crate::log::BenchmarkRun,
    /// Column-major (`Sample::COLUMNS`), every `VERIFY_TRACE_EVERY`-th sample.
    pub trace: TraceColumns,
}

/// A trace column-major: one array per SPEC §7 column, all of one length,
/// SI units and gauge pressures (`sim_core::sim::Sample`).
#[derive(Debug, Clone, Default, Serialize, ToSchema)]
pub struct TraceColumns {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Reference position x_R, m.
    pub x_ref_m: Vec<f64>,
    /// Piston position x_P, m.
    pub x_m: Vec<f64>,
    /// Error e = x_P − x_R (SPEC §2), m.
    pub e_m: Vec<f64>,
    /// Valve command, normalised (−1 … 1).
    pub u: Vec<f64>,
    /// Spool position, normalised.
    pub x_v: Vec<f64>,
    /// Chamber A pressure, Pa.
    pub p_a_pa: Vec<f64>,
    /// Chamber B pressure, Pa.
    pub p_b_pa: Vec<f64>,
    /// Supply pressure, Pa.
    pub p_s_pa: Vec<f64>,
    /// Piston velocity, m/s.
    pub v_m_s: Vec<f64>,
    /// Reference velocity ẋ_R, m/s.
    pub v_ref_m_s: Vec<f64>,
    /// True velocity gain of the drive (2.98), m/s per unit x_v.
    pub gain_true_m_s: Vec<f64>,
}

impl TraceColumns {
    pub fn of(trace: &[Sample]) -> Self {
        let mut c = Self::default();
        for s in trace {
            // Destructured so a new Sample field fails to compile here.
            let Sample {
                t_s,
                x_ref_m,
                x_m,
                e_m,
                u,
                x_v,
                p_a_pa,
                p_b_pa,
                p_s_pa,
                v_m_s,
                v_ref_m_s,
                gain_true_m_s,
            } = *s;
            c.t_s.push(t_s);
            c.x_ref_m.push(x_ref_m);
            c.x_m.push(x_m);
            c.e_m.push(e_m);
            c.u.push(u);
            c.x_v.push(x_v);
            c.p_a_pa.push(p_a_pa);
            c.p_b_pa.push(p_b_pa);
            c.p_s_pa.push(p_s_pa);
            c.v_m_s.push(v_m_s);
            c.v_ref_m_s.push(v_ref_m_s);
            c.gain_true_m_s.push(gain_true_m_s);
        }
        c
    }
}

/// The trace column-major (verify, simulate, robustness case).
pub fn trace_columns(trace: &[Sample]) -> TraceColumns {
    TraceColumns::of(trace)
}

/// Every n-th control sample goes into the verify traces.
const VERIFY_TRACE_EVERY: usize = 10;

/// Peak reference speeds of one pass (extending ≥ 0, retracting ≤ 0), m/s.
pub(crate) fn peak_speeds(program: &ReferenceProgram, dt: f64) -> (f64, f64) {
    let n = (program.pass_s() / dt).ceil() as usize;
    (0..=n)
        .map(|i| program.sample(i as f64 * dt).v_m_s)
        .fold((0.0, 0.0), |(hi, lo), v| (v.max(hi), v.min(lo)))
}

/// Ĝ (3.39) at full opening at the static load pressure P_L0, per direction.
fn gain_at_rest(sc: &Scenario, p_l0: f64) -> (f64, f64) {
    let drive = sim_core::control::DriveModel::from_plant(&sc.plant);
    let agc = GainCompensator::new(&drive, sim_core::control::Compensator::Agc);
    let p_s = supply_pa(&sc.plant);
    let mu = drive.mu;
    // Ĝ depends on P_L only, so any (P_A, P_B) with P_A − μ·P_B = P_L0 will do.
    let p_b = p_s / 2.0;
    let m = Measurement {
        p_a_pa: p_l0 + mu * p_b,
        p_b_pa: p_b,
        p_s_pa: p_s,
        x_v: 1.0,
        ..Default::default()
    };
    (
        agc.flow_fraction_gain(&m, 1.0),
        agc.flow_fraction_gain(&m, -1.0),
    )
}

fn supply_pa(p: &sim_core::PlantParams) -> f64 {
    match p.supply {
        sim_core::params::SupplyParams::Constant { pressure_pa, .. } => pressure_pa,
        sim_core::params::SupplyParams::Pump { pump, .. } => pump.set_pressure_pa,
    }
}

/// A pair of values per direction of motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
pub struct PerDirection {
    pub extending: f64,
    pub retracting: f64,
}

/// The wizard's derived numbers of a session's scenario (`derived` of
/// `GET …/step`): the error when the scenario does not validate.
#[derive(Debug, Clone, Serialize, ToSchema)]
#[serde(untagged)]
pub enum Derived {
    Invalid { error: ScenarioError },
    Numbers(Box<DerivedNumbers>),
}

/// Step numbers: μ, σ, K̂_vA, Ĝ range, the linear model and critical
/// position, the PI benchmark design and sizing warnings.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct DerivedNumbers {
    pub mu: f64,
    pub sigma: f64,
    pub k_va_hat_m3_s_sqrt_pa: f64,
    pub area_a_m2: f64,
    pub area_b_m2: f64,
    pub supply_pressure_pa: f64,
    /// Load pressure at rest at the initial position, Pa (null without a linear model).
    pub static_load_pressure_pa: Option<f64>,
    /// Ĝ at full opening, m/s.
    pub g_hat_full_opening_m_s: PerDirection,
    /// Peak speeds of the program, m/s (retracting as a magnitude).
    pub reference_peak_speed_m_s: PerDirection,
    /// The linear analysis (null if it failed: see `warnings`).
    pub linear: Option<AnalysisReport>,
    pub pi_benchmark: Option<sim_core::linear::PiDesign>,
    /// The catalogue's sizing check (null if it failed: see `warnings`).
    pub sizing: Option<ProgramSizing>,
    pub limits: crate::axis_check::AxisLimits,
    pub switching_chatter: crate::axis_check::SwitchingChatter,
    pub warnings: Vec<Warning>,
}

/// The sizing check at each direction's worst load over the program.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ProgramSizing {
    #[serde(flatten)]
    pub report: valve_catalog::sizing::SizingReport,
    /// The gravity load force range over the program, N.
    pub load_force_n: LoadRange,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
pub struct LoadRange {
    pub min: f64,
    pub max: f64,
}

/// Step numbers: μ, σ, K̂_vA, Ĝ range, the linear model and critical
/// position, the PI benchmark design and sizing warnings.
pub fn derived(
    doc: &(impl Document + ?Sized),
    resolver: &dyn ValveResolver,
    cat: &valve_catalog::Catalog,
) -> Derived {
    let checked = doc
        .raw()
        .and_then(|raw| Scenario::from_raw(&raw, resolver).map(|sc| (raw, sc)));
    let (raw, sc) = match checked {
        Ok(pair) => pair,
        Err(error) => return Derived::Invalid { error },
    };
    let p = &sc.plant;
    let (a_a, a_b) = (p.cylinder.area_a_m2, p.cylinder.area_b_m2);
    let report = analysis(&sc);
    let p_l0 = report
        .as_ref()
        .ok()
        .and_then(|r| r.operating_points.first())
        .map(|o| o.p_l0_pa);
    let (g_ext, g_ret) = gain_at_rest(&sc, p_l0.unwrap_or(0.0));
    let (v_ext, v_ret) = peak_speeds(&sc.reference, sc.sim.control_period_s);
    let (sizing, _) = sizing(&sc, v_ext, -v_ret);
    // Sizing, pressure-rating and stale-setting warnings (issue #11).
    let limits = crate::axis_check::check(&raw, &sc, cat);
    let mut warnings = limits.warnings.clone();
    let (linear, pi_benchmark) = match report {
        Ok(r) => {
            let pi = r.benchmark_pi.clone();
            (Some(r), Some(pi))
        }
        Err(e) => {
            warnings.push(Warning::new("linear_analysis_failed", e.to_string()));
            (None, None)
        }
    };
    Derived::Numbers(Box::new(DerivedNumbers {
        mu: a_b / a_a,
        sigma: p.valve.sigma,
        k_va_hat_m3_s_sqrt_pa: p.valve.k_va,
        area_a_m2: a_a,
        area_b_m2: a_b,
        supply_pressure_pa: supply_pa(p),
        static_load_pressure_pa: p_l0,
        g_hat_full_opening_m_s: PerDirection {
            extending: g_ext,
            retracting: g_ret,
        },
        reference_peak_speed_m_s: PerDirection {
            extending: v_ext,
            retracting: -v_ret,
        },
        linear,
        pi_benchmark,
        sizing,
        switching_chatter: crate::axis_check::switching_chatter(&sc, g_ext.max(g_ret)),
        limits,
        warnings,
    }))
}

/// Smallest and largest gravity load force, and the largest Coulomb
/// friction force, at the positions one pass of the program visits, N
/// (a boom's load and joint friction change with the lever arm, SPEC §3.5).
fn program_loads(sc: &Scenario) -> (f64, f64, f64) {
    let program = &sc.reference;
    let dt = sc.sim.control_period_s.max(1e-3);
    let n = (program.pass_s() / dt).ceil() as usize;
    let load = &sc.plant.load;
    let coulomb = sc.plant.friction.coulomb_n;
    (0..=n).map(|i| program.sample(i as f64 * dt).x_m).fold(
        (f64::INFINITY, f64::NEG_INFINITY, 0.0),
        |(lo, hi, fr), x| {
            let f = load.gravity_force_n(x);
            (
                lo.min(f),
                hi.max(f),
                fr.max(coulomb * load.friction_scale(x)),
            )
        },
    )
}

/// The catalogue's sizing check (capacity per direction at full opening,
/// SPEC §5 margin) at each direction's worst load over the program.
pub(crate) fn sizing(
    sc: &Scenario,
    peak_ext: f64,
    peak_ret: f64,
) -> (Option<ProgramSizing>, Vec<Warning>) {
    use sim_core::params::SupplyParams;
    let p = &sc.plant;
    let (load_min, load_max, friction) = program_loads(sc);
    let (SupplyParams::Constant {
        tank_pressure_pa, ..
    }
    | SupplyParams::Pump {
        tank_pressure_pa, ..
    }) = p.supply;
    let input = valve_catalog::sizing::SizingInput {
        k_va: p.valve.k_va,
        sigma: p.valve.sigma,
        max_flow_m3_s: None,
        max_pressure_pa: None,
        area_a_m2: p.cylinder.area_a_m2,
        area_b_m2: p.cylinder.area_b_m2,
        supply_pressure_pa: supply_pa(p),
        tank_pressure_pa,
        load_force_n: load_max,
        friction_n: friction,
        peak_extend_m_s: peak_ext,
        peak_retract_m_s: peak_ret,
    };
    match valve_catalog::sizing::check_load_range(&input, load_min, load_max) {
        Ok(report) => {
            let w = report
                .warnings
                .iter()
                .map(|m| Warning::new("sizing", m.clone()))
                .collect();
            let load_force_n = LoadRange {
                min: load_min,
                max: load_max,
            };
            (
                Some(ProgramSizing {
                    report,
                    load_force_n,
                }),
                w,
            )
        }
        Err(e) => (None, vec![Warning::new("sizing_failed", e.to_string())]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn preset(name: &str) -> Scenario {
        let doc = sim_core::presets::scenario_document(name).expect("preset");
        Scenario::from_value(doc, &sim_core::NoCatalog).expect("valid")
    }

    /// Issue #14: a live session's per-cycle `relief_energy_j` is the
    /// energy dissipated in the relief valves during that cycle, the same
    /// as `sim::run`'s cycles (it was always 0). The relay case on axis 2
    /// with 160 bar port reliefs opens them on every pass.
    #[test]
    fn live_cycles_report_the_relief_energy_of_the_cycle() {
        let mut doc = sim_core::presets::scenario_document("axis2_tc1").expect("preset");
        doc["controller"] = json!({"kind": "smc1_e", "alpha": 1.0, "reaching_gain": 0.0,
                                   "reaching_exponent": 0.0, "boundary_layer_m": 0.0,
                                   "compensator": "none"});
        let r = json!({"cracking_pressure_pa": 1.6e7, "override_pa": 1.0e6,
                       "rated_flow_m3_s": 200.0 / 60_000.0, "characteristic": "linear"});
        doc["axis"]["relief_valves"] = json!({"port_a": r, "port_b": r});
        doc["reference"]["repeat"] = json!(2);
        doc["sim"]["duration_s"] = json!(2.0 * 11.0);
        let sc = Scenario::from_value(doc, &sim_core::NoCatalog).expect("valid");
        let batch = sim_core::run(&sc, &RunOptions::default()).expect("run");
        assert_eq!(batch.cycles.len(), 2);
        let mut live = SimPlant::new(&sc).expect("live");
        let mut cycles = Vec::new();
        for _ in 0..sc.sim.steps() + 1 {
            live.step().expect("step");
            cycles.extend(live.take_cycle_metrics());
        }
        assert_eq!(cycles.len(), 2, "two finished passes");
        for (c, (l, b)) in cycles.iter().zip(&batch.cycles).enumerate() {
            let l = l.relief_energy_j;
            assert!(b.relief_energy_j > 1.0, "pass {c}: {} J", b.relief_energy_j);
            let rel = (l - b.relief_energy_j).abs() / b.relief_energy_j;
            assert!(
                rel < 1e-9,
                "pass {c}: live {l} J, run {} J",
                b.relief_energy_j
            );
        }
        let total: f64 = batch.cycles.iter().map(|c| c.relief_energy_j).sum();
        assert!((total - batch.metrics.relief_energy_j).abs() <= 1e-9 * total);
    }

    /// The batch limits name the setting to change, under the request's
    /// path of the scenario (the checks moved here from the HTTP layer).
    #[test]
    fn batch_limits_name_the_field_to_change() {
        let mut doc = sim_core::presets::scenario_document("axis2_tc1").expect("preset");
        let limits = BatchLimits {
            max_duration_s: 60.0,
            max_steps: 30_000,
        };
        let check = |doc: &Value, prefix: &str| {
            validate_for_batch(doc, &sim_core::NoCatalog, limits, prefix).map(|_| ())
        };
        assert_eq!(check(&doc, "scenario"), Ok(()));
        doc["sim"]["duration_s"] = json!(61.0);
        let field = |r: Result<(), EngineError>| match r {
            Err(EngineError::TooLong { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(check(&doc, "scenario")), "scenario.sim.duration_s");
        doc["sim"]["duration_s"] = json!(20.0);
        doc["sim"]["control_period_s"] = json!(1e-4);
        assert_eq!(field(check(&doc, "")), "sim.control_period_s");
        doc["sim"]["control_period_s"] = json!(1e-3);
        doc["sim"]["duration_s"] = json!(50.0);
        assert_eq!(field(check(&doc, "")), "sim.duration_s");
        doc["sim"]["duration_s"] = json!(-1.0);
        assert!(matches!(
            check(&doc, "scenario"),
            Err(EngineError::InvalidScenario { prefix, .. }) if prefix == "scenario"
        ));
    }

    #[test]
    fn the_boom_axis_is_sized_at_its_worst_lever_arm() {
        let sc = preset("axis2_tc1");
        let (v_ext, v_ret) = peak_speeds(&sc.reference, sc.sim.control_period_s);
        let (report, warnings) = sizing(&sc, v_ext, -v_ret);
        let report = report.expect("sized");
        let (lo, hi) = (report.load_force_n.min, report.load_force_n.max);
        assert!(hi - lo > 1e3, "the boom's load varies: {lo} … {hi} N");
        let at_half = sc.plant.load.gravity_force_n(0.5);
        assert!((lo..=hi).contains(&at_half));
        // At x = 0.5 m the bench supply gives Table 2.2's 0.45 / 0.29 m/s;
        // each direction's worst case over 0.1 … 0.5 m can only be slower.
        let (ext, ret) = (
            report.report.extend.capacity_m_s,
            report.report.retract.capacity_m_s,
        );
        assert!(ext > 0.3 && ext <= 0.45 + 1e-3, "extend {ext}");
        assert!(ret > 0.2 && ret <= 0.29 + 1e-3, "retract {ret}");
        // TC1 is sized to ~85 % of the slower direction (SPEC §5).
        let used = report.report.retract.utilisation;
        println!(
            "axis 2 / TC1: load {lo:.0} … {hi:.0} N, capacity extend {ext:.3} / retract {ret:.3} m/s, retract utilisation {used:.3}"
        );
        assert!(
            used > 0.5 && used < 1.0,
            "retract utilisation {used}: {warnings:?}"
        );
    }
}
