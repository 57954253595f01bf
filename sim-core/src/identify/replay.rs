//! The twin replayed against a measured trace (issue #12): closed loop with
//! the measured reference through the scenario's controller, or open loop
//! with the measured valve command; the same metrics as a simulated run
//! (SPEC §6) on both, and the residual measured − twin per signal.

use serde::Serialize;

use crate::control::{DriveModel, Measurement, ReferenceSample};
use crate::error::SimError;
use crate::measured::MeasuredTrace;
use crate::metrics::{DEFAULT_SETTLING_BAND_M, Metrics, MetricsAccumulator};
use crate::params::PlantParams;
use crate::plant::sensors::Sensors;
use crate::plant::{Initial, Plant};
use crate::reference::Window;
use crate::scenario::Scenario;
use crate::sim::Sample;

/// How the twin is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum ReplayMode {
    /// The measured command drives the valve (open-loop experiments).
    OpenLoop,
    /// The scenario's controller tracks the measured reference.
    ClosedLoop,
}

impl ReplayMode {
    /// Open loop when the trace has a command but no reference.
    pub fn for_trace(trace: &MeasuredTrace) -> Self {
        if trace.x_ref_m.is_none() && trace.u.is_some() {
            Self::OpenLoop
        } else {
            Self::ClosedLoop
        }
    }
}

/// Extra inputs of a replay that the plant parameters do not carry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReplayInputs {
    /// Valve null offset added to the command before the valve (normalised).
    pub null_offset: f64,
}

/// Replay `plant` against a uniformly sampled trace (see
/// [`MeasuredTrace::resample`]); the controller (closed loop) uses `drive`,
/// the data-sheet model the real controller was commissioned with.
pub fn replay(
    scenario: &Scenario,
    plant_params: &PlantParams,
    drive: &DriveModel,
    trace: &MeasuredTrace,
    mode: ReplayMode,
    inputs: ReplayInputs,
) -> Result<Vec<Sample>, SimError> {
    let period = trace.median_period_s();
    let init = Initial {
        x_m: trace.x_m[0],
        p_a_pa: trace.p_a_pa.as_ref().map(|p| p[0]),
        p_b_pa: trace.p_b_pa.as_ref().map(|p| p[0]),
    };
    let mut plant = Plant::new(
        plant_params,
        &scenario.events,
        scenario.sim.numerics,
        init,
        period,
    );
    let mut sensors = Sensors::new(&plant_params.sensors);
    let mut controller = match mode {
        ReplayMode::ClosedLoop => Some(scenario.controller.build(drive)?),
        ReplayMode::OpenLoop => None,
    };
    let refs = reference_samples(trace, period);
    let mut out = Vec::with_capacity(trace.len());
    for (k, r) in refs.iter().enumerate() {
        let t = k as f64 * period;
        let (x, p_a, p_b, p_s, x_v) = (
            plant.x_m(),
            plant.p_a_pa(),
            plant.p_b_pa(),
            plant.p_s_pa(),
            plant.x_v(),
        );
        let u = match controller.as_mut() {
            Some(c) => {
                let m = sensors.measure(x, p_a, p_b, p_s, x_v);
                let meas = Measurement {
                    t_s: t,
                    x_m: m.x_m,
                    p_a_pa: m.p_a_pa,
                    p_b_pa: m.p_b_pa,
                    p_s_pa: m.p_s_pa,
                    x_v: m.x_v,
                };
                c.update(&meas, r, period)
            }
            None => trace.u.as_ref().map_or(0.0, |u| u[k]),
        };
        if !u.is_finite() {
            return Err(SimError::Diverged {
                t_s: t,
                what: format!("controller output is {u}"),
            });
        }
        let u = u.clamp(-1.0, 1.0);
        out.push(Sample {
            t_s: t,
            x_ref_m: r.x_m,
            x_m: x,
            e_m: x - r.x_m,
            u,
            x_v,
            p_a_pa: p_a,
            p_b_pa: p_b,
            p_s_pa: p_s,
            v_m_s: plant.v_m_s(),
            v_ref_m_s: r.v_m_s,
            gain_true_m_s: plant.true_velocity_gain(),
        });
        plant.advance((u + inputs.null_offset).clamp(-1.0, 1.0), period)?;
        plant.set_time((k + 1) as f64 * period);
    }
    Ok(out)
}

/// Reference samples from the measured x_R (velocity by central
/// differences for the controllers' feed forward); x itself if absent.
fn reference_samples(trace: &MeasuredTrace, period: f64) -> Vec<ReferenceSample> {
    let x = trace.x_ref_m.as_deref().unwrap_or(&trace.x_m);
    let n = x.len();
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            let v = if b > a {
                (x[b] - x[a]) / ((b - a) as f64 * period)
            } else {
                0.0
            };
            ReferenceSample {
                x_m: x[k],
                v_m_s: v,
                a_m_s2: 0.0,
            }
        })
        .collect()
}

/// The measured trace as samples (e from the measured reference, if any).
pub fn measured_samples(trace: &MeasuredTrace) -> Vec<Sample> {
    let get = |s: &Option<Vec<f64>>, k: usize| s.as_ref().map_or(0.0, |v| v[k]);
    (0..trace.len())
        .map(|k| {
            let x = trace.x_m[k];
            let r = trace.x_ref_m.as_ref().map_or(x, |v| v[k]);
            Sample {
                t_s: trace.t_s[k],
                x_ref_m: r,
                x_m: x,
                e_m: x - r,
                u: get(&trace.u, k),
                x_v: get(&trace.x_v, k),
                p_a_pa: get(&trace.p_a_pa, k),
                p_b_pa: get(&trace.p_b_pa, k),
                p_s_pa: get(&trace.p_s_pa, k),
                ..Sample::default()
            }
        })
        .collect()
}

/// Shortest still stretch of the reference counted as a dwell, s.
pub const MIN_DWELL_S: f64 = 0.1;
/// Largest reference step per sample that counts as standing still, m.
const STILL_STEP_M: f64 = 1e-7;

/// Moves and dwells found in the reference: still stretches of at least
/// [`MIN_DWELL_S`] are dwells, everything between them a move.
pub fn windows(t: &[f64], x_ref: &[f64]) -> (Vec<Window>, Vec<Window>) {
    let n = x_ref.len();
    let still: Vec<bool> = (0..n)
        .map(|k| k + 1 >= n || (x_ref[k + 1] - x_ref[k]).abs() <= STILL_STEP_M)
        .collect();
    let mut runs = Vec::new(); // (start, end, still) index ranges [start, end)
    let mut s = 0;
    for k in 1..=n {
        if k == n || still[k] != still[s] {
            runs.push((s, k, still[s]));
            s = k;
        }
    }
    let dur = |a: usize, b: usize| t[b.min(n - 1)] - t[a];
    let is_dwell = |&(a, b, st): &(usize, usize, bool)| st && dur(a, b) >= MIN_DWELL_S;
    let (mut moves, mut dwells) = (Vec::new(), Vec::new());
    let mut move_start: Option<usize> = None;
    for run in &runs {
        let (a, b, _) = *run;
        if is_dwell(run) {
            if let Some(m) = move_start.take() {
                moves.push(window(t, x_ref, m, a));
            }
            dwells.push(window(t, x_ref, a, b));
        } else if move_start.is_none() {
            move_start = Some(a);
        }
    }
    if let Some(m) = move_start {
        moves.push(window(t, x_ref, m, n));
    }
    (moves, dwells)
}

fn window(t: &[f64], x: &[f64], a: usize, b: usize) -> Window {
    let period = if t.len() > 1 { t[1] - t[0] } else { 0.0 };
    Window {
        t_start_s: t[a],
        t_end_s: if b < t.len() {
            t[b]
        } else {
            t[t.len() - 1] + period
        },
        from_m: x[a],
        to_m: x[b.min(x.len()) - 1],
    }
}

/// SPEC §6 metrics of samples whose moves and dwells come from their reference.
pub fn metrics_of(samples: &[Sample], period_s: f64) -> Metrics {
    let t: Vec<f64> = samples.iter().map(|s| s.t_s).collect();
    let r: Vec<f64> = samples.iter().map(|s| s.x_ref_m).collect();
    let (moves, dwells) = windows(&t, &r);
    // Windows carry absolute times, so the accumulator's origin is 0.
    let mut acc =
        MetricsAccumulator::from_windows(moves, dwells, 0.0, period_s, DEFAULT_SETTLING_BAND_M);
    for s in samples {
        acc.push(s);
    }
    acc.finish()
}

/// Fit of one signal: residual = measured − twin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct SignalFit {
    pub signal: &'static str,
    /// rms(residual) / std(measured) (0 = perfect; 1 = no better than the mean).
    pub nrmse: f64,
    /// Variance accounted for, % (100 · (1 − var(residual)/var(measured))).
    pub vaf_percent: f64,
    pub rms_residual: f64,
    pub max_abs_residual: f64,
}

/// Fit of every signal the trace has (position, pressures, spool; the
/// command too in closed loop).
pub fn signal_fits(trace: &MeasuredTrace, twin: &[Sample], mode: ReplayMode) -> Vec<SignalFit> {
    let twin_of = |name: &str, s: &Sample| match name {
        "x_m" => s.x_m,
        "u" => s.u,
        "x_v" => s.x_v,
        "p_a_pa" => s.p_a_pa,
        "p_b_pa" => s.p_b_pa,
        _ => s.p_s_pa,
    };
    trace
        .signals()
        .into_iter()
        .filter(|(n, _)| *n != "x_ref_m" && !(*n == "u" && mode == ReplayMode::OpenLoop))
        .filter_map(|(name, sig)| {
            let m = sig?;
            let res: Vec<f64> = m
                .iter()
                .zip(twin)
                .map(|(a, s)| a - twin_of(name, s))
                .collect();
            Some(fit_of(name, m, &res))
        })
        .collect()
}

fn fit_of(signal: &'static str, measured: &[f64], res: &[f64]) -> SignalFit {
    let n = measured.len().max(1) as f64;
    let mean = measured.iter().sum::<f64>() / n;
    let var_m = measured.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let mean_r = res.iter().sum::<f64>() / n;
    let var_r = res.iter().map(|v| (v - mean_r).powi(2)).sum::<f64>() / n;
    let ms_r = res.iter().map(|v| v * v).sum::<f64>() / n;
    let var_m = var_m.max(f64::MIN_POSITIVE);
    SignalFit {
        signal,
        nrmse: (ms_r / var_m).sqrt(),
        vaf_percent: 100.0 * (1.0 - var_r / var_m),
        rms_residual: ms_r.sqrt(),
        max_abs_residual: res.iter().fold(0.0, |a: f64, v| a.max(v.abs())),
    }
}

/// Twin against machine: both traces, their metrics and the fit.
#[derive(Debug, Clone, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Comparison {
    pub mode: ReplayMode,
    pub period_s: f64,
    /// Metrics of the measurement (closed loop only: they need a reference).
    pub measured_metrics: Option<Metrics>,
    pub twin_metrics: Option<Metrics>,
    pub fit: Vec<SignalFit>,
    #[serde(skip)]
    pub measured: MeasuredTrace,
    #[serde(skip)]
    pub twin: Vec<Sample>,
}

/// Resample `trace` at its median period, replay the scenario's twin
/// (data-sheet drive model), compute metrics and fits.
pub fn compare(scenario: &Scenario, trace: &MeasuredTrace) -> Result<Comparison, SimError> {
    trace.validate("measurement")?;
    let period = trace.median_period_s();
    let uniform = trace.resample(period);
    let mode = ReplayMode::for_trace(&uniform);
    let drive = DriveModel::from_plant(&scenario.plant);
    let twin = replay(
        scenario,
        &scenario.plant,
        &drive,
        &uniform,
        mode,
        ReplayInputs::default(),
    )?;
    let closed = mode == ReplayMode::ClosedLoop && uniform.x_ref_m.is_some();
    Ok(Comparison {
        mode,
        period_s: period,
        measured_metrics: closed.then(|| metrics_of(&measured_samples(&uniform), period)),
        twin_metrics: closed.then(|| metrics_of(&twin, period)),
        fit: signal_fits(&uniform, &twin, mode),
        measured: uniform,
        twin,
    })
}
