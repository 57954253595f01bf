//! Identification experiments (issue #12): open-loop valve-command programs
//! a user runs on the machine — per-direction steps that stay in one
//! direction, a low-amplitude chirp and a slow ramp through the null —
//! sized so the travel stays inside the stroke with a safety margin, and
//! runnable on the twin first ([`twin_run`]); plus synthetic "measured"
//! data from a perturbed twin for verification ([`synthetic_measurement`]).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::control::ControllerConfig;
use crate::error::SimError;
use crate::measured::MeasuredTrace;
use crate::params::PlantParams;
use crate::scenario::Scenario;
use crate::sim::{RunOptions, Sample, run};

/// One piece of an excitation program.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Piece {
    /// Constant command.
    Hold { u: f64, duration_s: f64 },
    /// Linear ramp of the command.
    Ramp { u0: f64, u1: f64, duration_s: f64 },
    /// u = a·sin(φ(t)), frequency swept linearly f0 → f1.
    Chirp {
        amplitude: f64,
        f0_hz: f64,
        f1_hz: f64,
        duration_s: f64,
    },
}

impl Piece {
    pub fn duration_s(&self) -> f64 {
        match *self {
            Self::Hold { duration_s, .. }
            | Self::Ramp { duration_s, .. }
            | Self::Chirp { duration_s, .. } => duration_s,
        }
    }

    /// Command at time `tau` into the piece.
    pub fn at(&self, tau: f64) -> f64 {
        match *self {
            Self::Hold { u, .. } => u,
            Self::Ramp { u0, u1, duration_s } => {
                u0 + (u1 - u0) * (tau / duration_s).clamp(0.0, 1.0)
            }
            Self::Chirp {
                amplitude,
                f0_hz,
                f1_hz,
                duration_s,
            } => {
                let k = (f1_hz - f0_hz) / duration_s;
                amplitude * (std::f64::consts::TAU * (f0_hz * tau + 0.5 * k * tau * tau)).sin()
            }
        }
    }
}

/// An excitation program with the bounds it was sized for.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Program {
    pub pieces: Vec<Piece>,
    /// Start position (mid-stroke), m.
    pub start_m: f64,
    /// Allowed position band [lo, hi], m (stroke minus the safety margin).
    pub band_m: (f64, f64),
    /// Fastest velocity assumed per unit command (extend, retract), m/s.
    pub v_max_m_s: (f64, f64),
}

/// Safety margin at both stroke ends: 10 % of the stroke, at least 20 mm.
pub fn margin_m(stroke_m: f64) -> f64 {
    (0.1 * stroke_m).max(0.02)
}

/// Upper bound of the no-load velocity at full command per direction, m/s:
/// all of P_S across one edge (nothing opposes the motion), so travel
/// computed from it is never exceeded.
fn v_bound(p: &PlantParams) -> (f64, f64) {
    let ps = p.supply.nominal_pressure_pa().max(0.0).sqrt();
    (
        p.valve.k_va * ps / p.cylinder.area_a_m2,
        p.valve.k_vb() * ps / p.cylinder.area_b_m2,
    )
}

/// The standard program: per direction, steps at 3 amplitudes (each
/// travelling at most a third of the usable half-stroke, then back);
/// a ±5 % chirp 0.5–8 Hz; a slow ramp −a…+a through the null.
pub fn standard_program(p: &PlantParams) -> Program {
    let stroke = p.cylinder.stroke_m;
    let m = margin_m(stroke);
    let (lo, hi) = (m, stroke - m);
    let mid = 0.5 * (lo + hi);
    let half = 0.5 * (hi - lo);
    let (v_ext, v_ret) = v_bound(p);
    let f = |u: f64| p.valve.flow_curve.eval(u).max(1e-3);
    let mut pieces = vec![Piece::Hold {
        u: 0.0,
        duration_s: 1.0,
    }];
    for a in [0.15, 0.3, 0.5] {
        let travel = half / 3.0;
        let (te, tr) = (travel / (v_ext * f(a)), travel / (v_ret * f(a)));
        pieces.push(Piece::Hold {
            u: a,
            duration_s: te.min(5.0),
        });
        pieces.push(Piece::Hold {
            u: 0.0,
            duration_s: 0.5,
        });
        pieces.push(Piece::Hold {
            u: -a,
            duration_s: tr.min(5.0),
        });
        pieces.push(Piece::Hold {
            u: 0.0,
            duration_s: 0.5,
        });
    }
    pieces.push(Piece::Chirp {
        amplitude: 0.05,
        f0_hz: 0.5,
        f1_hz: 8.0,
        duration_s: 4.0,
    });
    pieces.push(Piece::Hold {
        u: 0.0,
        duration_s: 0.5,
    });
    // Ramp −a → +a over T travels ≤ v·a·T/4 each way; size a for half/3.
    let t_ramp = 6.0;
    let a_ramp = (4.0 * half / 3.0 / (v_ext.max(v_ret) * t_ramp)).clamp(0.02, 0.2);
    pieces.push(Piece::Ramp {
        u0: 0.0,
        u1: -a_ramp,
        duration_s: t_ramp / 4.0,
    });
    pieces.push(Piece::Ramp {
        u0: -a_ramp,
        u1: a_ramp,
        duration_s: t_ramp / 2.0,
    });
    pieces.push(Piece::Ramp {
        u0: a_ramp,
        u1: 0.0,
        duration_s: t_ramp / 4.0,
    });
    pieces.push(Piece::Hold {
        u: 0.0,
        duration_s: 1.0,
    });
    Program {
        pieces,
        start_m: mid,
        band_m: (lo, hi),
        v_max_m_s: (v_ext, v_ret),
    }
}

/// A short step experiment (2.5 s): ±30 % command steps with holds, inside
/// the standard program's band. Small enough for quick fits, tests and the
/// browser walk, where the standard program's 30 s would be too slow.
pub fn short_step_program(p: &PlantParams) -> Program {
    let hold = |u: f64, duration_s: f64| Piece::Hold { u, duration_s };
    Program {
        pieces: vec![
            hold(0.0, 0.3),
            hold(0.3, 0.6),
            hold(0.0, 0.3),
            hold(-0.3, 0.6),
            hold(0.0, 0.3),
            hold(0.3, 0.4),
        ],
        ..standard_program(p)
    }
}

impl Program {
    pub fn duration_s(&self) -> f64 {
        self.pieces.iter().map(Piece::duration_s).sum()
    }

    /// Command at time `t` (0 after the end).
    pub fn at(&self, t: f64) -> f64 {
        let mut t0 = 0.0;
        for piece in &self.pieces {
            let d = piece.duration_s();
            if t < t0 + d {
                return piece.at(t - t0).clamp(-1.0, 1.0);
            }
            t0 += d;
        }
        0.0
    }

    /// The step table: the command at every control instant.
    pub fn step_table(&self, period_s: f64) -> Vec<(f64, f64)> {
        let n = (self.duration_s() / period_s).round() as usize;
        (0..n)
            .map(|k| {
                let t = k as f64 * period_s;
                (t, self.at(t))
            })
            .collect()
    }

    /// A scenario that plays this program open loop on `base`'s axis.
    pub fn scenario(&self, base: &Scenario) -> Scenario {
        let mut s = base.clone();
        let period = s.sim.control_period_s;
        s.controller = ControllerConfig::OpenLoop {
            command: self.step_table(period),
        };
        s.sim.duration_s = self.duration_s();
        s.sim.initial_position_m = self.start_m;
        s.sim.initial_pressure_a_pa = None;
        s.sim.initial_pressure_b_pa = None;
        s
    }
}

/// Run the program on the twin of `base` with plant `plant`; the trace.
pub fn twin_run(
    program: &Program,
    base: &Scenario,
    plant: &PlantParams,
) -> Result<Vec<Sample>, SimError> {
    let mut s = program.scenario(base);
    s.plant = plant.clone();
    Ok(run(
        &s,
        &RunOptions {
            trace_every: 1,
            max_samples: usize::MAX,
        },
    )?
    .trace)
}

/// Sensor imperfections of synthetic measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorModel {
    pub position_resolution_m: f64,
    pub position_noise_m: f64,
    pub pressure_noise_pa: f64,
    pub seed: u64,
}

/// A "measured" trace from twin samples: position quantised and noisy,
/// chamber pressures noisy, command exact (as a PLC logs its own output).
pub fn synthetic_measurement(
    samples: &[Sample],
    sensors: &SensorModel,
    closed_loop: bool,
) -> MeasuredTrace {
    let mut rng = ChaCha8Rng::seed_from_u64(sensors.seed);
    let mut normal = move || {
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let q = sensors.position_resolution_m;
    let mut x = Vec::with_capacity(samples.len());
    let (mut pa, mut pb) = (
        Vec::with_capacity(samples.len()),
        Vec::with_capacity(samples.len()),
    );
    for s in samples {
        let xm = s.x_m + sensors.position_noise_m * normal();
        x.push(if q > 0.0 { (xm / q).round() * q } else { xm });
        pa.push(s.p_a_pa + sensors.pressure_noise_pa * normal());
        pb.push(s.p_b_pa + sensors.pressure_noise_pa * normal());
    }
    MeasuredTrace {
        t_s: samples.iter().map(|s| s.t_s).collect(),
        x_m: x,
        x_ref_m: closed_loop.then(|| samples.iter().map(|s| s.x_ref_m).collect()),
        u: Some(samples.iter().map(|s| s.u).collect()),
        x_v: None,
        p_a_pa: Some(pa),
        p_b_pa: Some(pb),
        p_s_pa: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis3() -> Scenario {
        Scenario::from_value(
            crate::presets::scenario_document("axis3_tc3").unwrap(),
            &crate::NoCatalog,
        )
        .unwrap()
    }

    #[test]
    fn the_program_stays_inside_the_stroke_margin_on_the_twin() {
        let sc = axis3();
        let prog = standard_program(&sc.plant);
        let trace = twin_run(&prog, &sc, &sc.plant).unwrap();
        let (lo, hi) = prog.band_m;
        let (min, max) = trace
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
                (a.min(s.x_m), b.max(s.x_m))
            });
        assert!(
            min > lo && max < hi,
            "travel {min}..{max} outside {lo}..{hi}"
        );
        assert!(
            max - min > 0.1 * (hi - lo),
            "the program hardly moves the axis: {min}..{max}"
        );
        assert!(trace.iter().any(|s| s.u > 0.4) && trace.iter().any(|s| s.u < -0.4));
    }
}
