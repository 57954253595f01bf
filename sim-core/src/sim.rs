//! The simulation: plant + controller + reference, stepped once per control
//! period (ZOH on u_v), like a physics world; and [`run`] for a whole
//! scenario with metrics per run and per cycle and a bounded trace.

use std::ops::ControlFlow;

use serde::Serialize;

use crate::control::{Controller, ControllerConfig, DriveModel, Measurement};
use crate::error::{ScenarioError, SimError};
use crate::metrics::{Metrics, MetricsAccumulator};
use crate::plant::Plant;
use crate::plant::events::Schedule;
use crate::plant::sensors::Sensors;
use crate::reference::ReferenceProgram;
use crate::scenario::Scenario;

/// One trace row (SPEC §7 columns, SI, gauge pressures) at a control
/// instant t_k: the true state there, the reference, and the command the
/// controller computed from the measurements taken there (applied, after
/// the valve delay, during [t_k, t_k + T)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Sample {
    pub t_s: f64,
    pub x_ref_m: f64,
    pub x_m: f64,
    /// e = x_P − x_R (SPEC §2), m.
    pub e_m: f64,
    pub u: f64,
    pub x_v: f64,
    pub p_a_pa: f64,
    pub p_b_pa: f64,
    pub p_s_pa: f64,
    /// True piston velocity, m/s.
    pub v_m_s: f64,
    /// Reference velocity ẋ_R, m/s.
    pub v_ref_m_s: f64,
    /// True velocity gain of the drive (2.98), m/s per unit x_v.
    pub gain_true_m_s: f64,
}

impl Sample {
    /// Column names in CSV order.
    pub const COLUMNS: [&'static str; 12] = [
        "t_s",
        "x_ref_m",
        "x_m",
        "e_m",
        "u",
        "x_v",
        "p_a_pa",
        "p_b_pa",
        "p_s_pa",
        "v_m_s",
        "v_ref_m_s",
        "gain_true_m_s",
    ];

    /// Values in [`Sample::COLUMNS`] order.
    pub fn values(&self) -> [f64; 12] {
        [
            self.t_s,
            self.x_ref_m,
            self.x_m,
            self.e_m,
            self.u,
            self.x_v,
            self.p_a_pa,
            self.p_b_pa,
            self.p_s_pa,
            self.v_m_s,
            self.v_ref_m_s,
            self.gain_true_m_s,
        ]
    }
}

/// Bounds of the trace a run keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Keep every n-th sample (1 = all).
    pub trace_every: usize,
    /// Keep at most this many samples (0 = no trace).
    pub max_samples: usize,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            trace_every: 1,
            max_samples: 1_000_000,
        }
    }
}

/// Result of a complete run.
#[derive(Debug, Clone, Serialize)]
pub struct RunResult {
    /// Metrics over the whole run.
    pub metrics: Metrics,
    /// Metrics per pass through the program's segments.
    pub cycles: Vec<Metrics>,
    pub trace: Vec<Sample>,
    /// True if `max_samples` cut the trace short.
    pub trace_truncated: bool,
}

/// A running simulation.
pub struct Simulation {
    plant: Plant,
    controller: Box<dyn Controller>,
    config: ControllerConfig,
    drive: DriveModel,
    reference: ReferenceProgram,
    sensors: Sensors,
    schedule: Schedule,
    period: f64,
    k: u64,
    cyclic: bool,
}

impl Simulation {
    pub fn new(scenario: &Scenario) -> Result<Self, SimError> {
        Self::with_drive(scenario, DriveModel::from_plant(&scenario.plant))
    }

    /// Like [`Simulation::new`], but the compensator and model-based laws use
    /// `drive` (data-sheet values that may differ from the simulated plant,
    /// as in the tuning assist's robustness check of a K̂_vA error).
    pub fn with_drive(scenario: &Scenario, drive: DriveModel) -> Result<Self, SimError> {
        let period = scenario.sim.control_period_s;
        let plant = Plant::new(
            &scenario.plant,
            &scenario.events,
            scenario.sim.numerics,
            scenario.sim.initial(),
            period,
        );
        let controller = scenario.controller.build(&drive)?;
        Ok(Self {
            plant,
            controller,
            config: scenario.controller.clone(),
            drive,
            reference: scenario.reference.clone(),
            sensors: Sensors::new(&scenario.plant.sensors),
            schedule: Schedule::new(&scenario.events),
            period,
            k: 0,
            cyclic: false,
        })
    }

    /// Time of the next control instant, s.
    pub fn time_s(&self) -> f64 {
        self.k as f64 * self.period
    }

    pub fn control_period_s(&self) -> f64 {
        self.period
    }

    /// Live mode: the reference program's pass repeats forever.
    pub fn set_cyclic(&mut self, cyclic: bool) {
        self.cyclic = cyclic;
    }

    /// Index of the program pass the next sample belongs to.
    pub fn cycle_index(&self) -> u64 {
        (self.time_s() / self.reference.pass_s()).floor() as u64
    }

    pub fn reference(&self) -> &ReferenceProgram {
        &self.reference
    }

    /// The true plant (state, pressures, …) for estimator comparison and plots.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// True velocity gain of the drive now, m/s per unit x_v.
    pub fn true_velocity_gain(&self) -> f64 {
        self.plant.true_velocity_gain()
    }

    /// The adaptive AGC's corrections ρ̂ = K_vA/K̂_vA (extension, retraction),
    /// if the controller adapts (issue #15).
    pub fn gain_correction(&self) -> Option<[f64; 2]> {
        self.controller.gain_correction()
    }

    pub fn controller_config(&self) -> &ControllerConfig {
        &self.config
    }

    /// Change the controller; takes effect on the next control sample.
    /// Same kind: retuned in place (integrators kept); otherwise rebuilt.
    pub fn set_controller(&mut self, config: &ControllerConfig) -> Result<(), ScenarioError> {
        config.validate("controller")?;
        if !self.controller.retune(config)? {
            self.controller = config.build(&self.drive)?;
        }
        self.config = config.clone();
        Ok(())
    }

    /// Advance one control period; returns the sample of the control
    /// instant that starts it.
    pub fn step(&mut self) -> Result<Sample, SimError> {
        let t = self.time_s();
        let r = if self.cyclic {
            self.reference.sample_cyclic(t)
        } else {
            self.reference.sample(t)
        };
        let p = &self.plant;
        let (x, p_a, p_b, p_s, x_v) = (p.x_m(), p.p_a_pa(), p.p_b_pa(), p.p_s_pa(), p.x_v());
        let meas = self.sensors.measure(x, p_a, p_b, p_s, x_v);
        let m = Measurement {
            t_s: t,
            x_m: meas.x_m,
            p_a_pa: meas.p_a_pa,
            p_b_pa: meas.p_b_pa,
            p_s_pa: meas.p_s_pa,
            x_v: meas.x_v,
        };
        let u = self.controller.update(&m, &r, self.period);
        if !u.is_finite() {
            return Err(SimError::Diverged {
                t_s: t,
                what: format!("controller output is {u}"),
            });
        }
        let u = u.clamp(-1.0, 1.0);
        let sample = Sample {
            t_s: t,
            x_ref_m: r.x_m,
            x_m: x,
            e_m: x - r.x_m,
            u,
            x_v,
            p_a_pa: p_a,
            p_b_pa: p_b,
            p_s_pa: p_s,
            v_m_s: p.v_m_s(),
            v_ref_m_s: r.v_m_s,
            gain_true_m_s: p.true_velocity_gain(),
        };
        self.plant.set_mass_factor(self.schedule.mass_factor_at(t));
        self.plant.advance(u, self.period)?;
        self.k += 1;
        self.plant.set_time(self.time_s());
        Ok(sample)
    }
}

/// Run a scenario for its `sim.duration_s`.
pub fn run(scenario: &Scenario, options: &RunOptions) -> Result<RunResult, SimError> {
    run_with_drive(scenario, DriveModel::from_plant(&scenario.plant), options)
}

/// [`run`] with the compensator's drive model given (see [`Simulation::with_drive`]).
pub fn run_with_drive(
    scenario: &Scenario,
    drive: DriveModel,
    options: &RunOptions,
) -> Result<RunResult, SimError> {
    run_with_cancel(scenario, drive, options, &|| false)
}

/// [`run`] with a controller built outside the scenario's configuration —
/// e.g. the single-precision model of the exported PLC block
/// ([`crate::control::single`]); the scenario's `controller` is only used
/// for validation.
pub fn run_with_controller(
    scenario: &Scenario,
    controller: Box<dyn Controller>,
    options: &RunOptions,
) -> Result<RunResult, SimError> {
    let mut sim = Simulation::new(scenario)?;
    sim.controller = controller;
    run_simulation(sim, scenario, options, &|| false)
}

/// Steps between two looks at the cancel check of [`run_with_cancel`]
/// (a few milliseconds of CPU at most, so an abandoned run stops promptly
/// while the check costs nothing measurable).
pub const CANCEL_CHECK_EVERY: usize = 1024;

/// [`run_with_drive`] that stops with [`SimError::Cancelled`] once
/// `cancelled()` returns true, looked at every [`CANCEL_CHECK_EVERY`] steps.
/// The caller decides what cancels (a client gone, a server shutting down);
/// the simulation stays free of I/O and clocks.
pub fn run_with_cancel(
    scenario: &Scenario,
    drive: DriveModel,
    options: &RunOptions,
    cancelled: &dyn Fn() -> bool,
) -> Result<RunResult, SimError> {
    let sim = Simulation::with_drive(scenario, drive)?;
    run_simulation(sim, scenario, options, cancelled)
}

/// [`run`] that hands each trace sample to `sink` as soon as it is
/// computed instead of keeping it: every `trace_every`-th sample, at most
/// `max_samples` of them (the returned trace is empty; `trace_truncated`
/// tells whether `max_samples` cut it short). A sink that answers
/// [`ControlFlow::Break`] stops the run with [`SimError::Cancelled`] — a
/// caller writing the trace as the run goes (issue #14: `simulate --trace`)
/// stops at its first write error. The sink does whatever I/O it likes;
/// the simulation itself stays free of it.
pub fn run_with_sink(
    scenario: &Scenario,
    options: &RunOptions,
    sink: &mut dyn FnMut(&Sample) -> ControlFlow<()>,
) -> Result<RunResult, SimError> {
    let sim = Simulation::new(scenario)?;
    run_simulation_with_sink(sim, scenario, options, &|| false, sink)
}

/// The run keeping its trace in the result (at most `max_samples`).
fn run_simulation(
    sim: Simulation,
    scenario: &Scenario,
    options: &RunOptions,
    cancelled: &dyn Fn() -> bool,
) -> Result<RunResult, SimError> {
    let mut trace = Vec::new();
    let mut result = run_simulation_with_sink(sim, scenario, options, cancelled, &mut |s| {
        trace.push(*s);
        ControlFlow::Continue(())
    })?;
    result.trace = trace;
    Ok(result)
}

/// The run: metrics per run and per cycle; every `trace_every`-th sample,
/// at most `max_samples`, goes to `sink` (the result's trace is left empty).
fn run_simulation_with_sink(
    mut sim: Simulation,
    scenario: &Scenario,
    options: &RunOptions,
    cancelled: &dyn Fn() -> bool,
    sink: &mut dyn FnMut(&Sample) -> ControlFlow<()>,
) -> Result<RunResult, SimError> {
    let period = scenario.sim.control_period_s;
    let program = &scenario.reference;
    let single = program.single_pass();
    let mut overall = MetricsAccumulator::new(program, 0.0, period);
    let mut cycle: Option<(u64, MetricsAccumulator)> = None;
    // Relief energy at the start of the current cycle, J.
    let mut cycle_energy0 = 0.0;
    let mut cycles = Vec::new();
    let every = options.trace_every.max(1);
    let mut handed = 0;
    let mut truncated = false;
    for i in 0..scenario.sim.steps() {
        if i % CANCEL_CHECK_EVERY == 0 && cancelled() {
            return Err(SimError::Cancelled { t_s: sim.time_s() });
        }
        let energy_before = sim.plant().relief_energy_j();
        let s = sim.step()?;
        let energy = sim.plant().relief_energy_j();
        overall.push(&s);
        overall.set_relief_energy_j(energy);
        let c = (s.t_s / program.pass_s() + 1e-9).floor() as u64;
        if c < program.repeat as u64 {
            if cycle.as_ref().is_none_or(|(idx, _)| *idx != c) {
                if let Some((_, acc)) = cycle.take() {
                    cycles.push(acc.finish());
                }
                cycle_energy0 = energy_before;
                cycle = Some((
                    c,
                    MetricsAccumulator::new(&single, c as f64 * program.pass_s(), period),
                ));
            }
            if let Some((_, acc)) = cycle.as_mut() {
                acc.push(&s);
                acc.set_relief_energy_j(energy - cycle_energy0);
            }
        }
        if i % every == 0 {
            if handed == options.max_samples {
                truncated = options.max_samples > 0;
            } else {
                handed += 1;
                if sink(&s).is_break() {
                    return Err(SimError::Cancelled { t_s: s.t_s });
                }
            }
        }
    }
    if let Some((_, acc)) = cycle.take() {
        cycles.push(acc.finish());
    }
    Ok(RunResult {
        metrics: overall.finish(),
        cycles,
        trace: Vec::new(),
        trace_truncated: truncated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NoCatalog, presets};

    fn tc1() -> Scenario {
        let doc = presets::scenario_document("axis2_tc1").expect("preset");
        Scenario::from_value(doc, &NoCatalog).expect("valid")
    }

    /// What the sink is handed, and the run's figures.
    fn sunk(s: &Scenario, options: &RunOptions) -> (Vec<Sample>, RunResult) {
        let mut got = Vec::new();
        let r = run_with_sink(s, options, &mut |x| {
            got.push(*x);
            ControlFlow::Continue(())
        })
        .expect("run");
        (got, r)
    }

    /// The sink sees the trace [`run`] keeps, bounded the same way, and the
    /// metrics are the same.
    #[test]
    fn the_sink_gets_the_trace_run_keeps() {
        let s = tc1();
        for (every, max) in [(1, usize::MAX), (7, usize::MAX), (3, 100), (1, 0)] {
            let options = RunOptions {
                trace_every: every,
                max_samples: max,
            };
            let kept = run(&s, &options).expect("run");
            let (got, r) = sunk(&s, &options);
            assert_eq!(got, kept.trace, "every {every}, max {max}");
            assert!(r.trace.is_empty());
            assert_eq!(r.trace_truncated, kept.trace_truncated);
            assert_eq!(
                serde_json::to_value(&r.metrics).expect("metrics"),
                serde_json::to_value(&kept.metrics).expect("metrics")
            );
            assert_eq!(r.cycles.len(), kept.cycles.len());
        }
        assert!(
            run(
                &s,
                &RunOptions {
                    trace_every: 1,
                    max_samples: 100
                }
            )
            .expect("run")
            .trace_truncated
        );
    }

    /// A sink that answers Break stops the run at that sample.
    #[test]
    fn a_sink_that_breaks_stops_the_run() {
        let s = tc1();
        let mut seen = 0;
        let r = run_with_sink(&s, &RunOptions::default(), &mut |_| {
            seen += 1;
            if seen == 50 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        let t_49 = 49.0 * s.sim.control_period_s;
        assert!(
            matches!(r, Err(SimError::Cancelled { t_s }) if (t_s - t_49).abs() < 1e-12),
            "{r:?}"
        );
        assert_eq!(seen, 50);
    }
}
