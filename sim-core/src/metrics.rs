//! Run metrics (SPEC §6), accumulated sample by sample so the live server
//! can compute them per cycle: RMS and max |e|, steady-state error in
//! dwells, overshoot and settling per move, RMS/max |u|, saturation share,
//! chattering index and limit-cycle detection in dwells.

use serde::{Deserialize, Serialize};

use crate::reference::{ReferenceProgram, Window};
use crate::sim::Sample;

/// Band for the settling time, m: |e| must stay inside it (default 0.5 mm).
pub const DEFAULT_SETTLING_BAND_M: f64 = 5.0e-4;
/// Smallest peak-to-peak error counted as a limit cycle, m (20 µm).
pub const LIMIT_CYCLE_MIN_P2P_M: f64 = 2.0e-5;
/// |u| at or above this counts as saturated.
const SATURATED: f64 = 1.0 - 1e-9;

/// Metrics of one move (a quintic segment and the dwell after it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct MoveMetrics {
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub from_m: f64,
    pub to_m: f64,
    /// Largest |e| during the move, m.
    pub max_error_m: f64,
    /// Largest excursion past the target in the move direction during the
    /// following dwell, m (0 if none or no dwell follows).
    pub overshoot_m: f64,
    /// Time after the move's end until |e| stays within the settling band
    /// for the rest of the following dwell, s (`None`: never settled).
    pub settling_time_s: Option<f64>,
}

/// Metrics of one dwell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct DwellMetrics {
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub position_m: f64,
    /// Mean signed error over the last quarter of the dwell, m.
    pub steady_state_error_m: f64,
    /// Peak-to-peak error in the second half of the dwell, m.
    pub error_p2p_m: f64,
    /// Sustained oscillation found in the second half of the dwell.
    pub limit_cycle: bool,
    /// Oscillation frequency (half the crossing rate), Hz; 0 if none.
    pub oscillation_hz: f64,
}

/// All metrics of a run or of one cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Metrics {
    pub samples: usize,
    pub duration_s: f64,
    pub rms_error_m: f64,
    pub max_error_m: f64,
    /// Largest |steady-state error| over the dwells, m.
    pub steady_state_error_m: f64,
    pub max_overshoot_m: f64,
    /// Longest settling time over the moves, s (`None` if one never settled).
    pub max_settling_time_s: Option<f64>,
    pub rms_u: f64,
    pub max_abs_u: f64,
    /// Share of samples with |u| at the ±1 limit.
    pub saturation_share: f64,
    /// Total variation of u per second, 1/s.
    pub chattering_index_per_s: f64,
    pub limit_cycle_detected: bool,
    /// Largest peak-to-peak error of a dwell flagged as a limit cycle, m.
    pub limit_cycle_p2p_m: f64,
    pub settling_band_m: f64,
    /// Highest chamber pressure P_A or P_B at a control instant, Pa
    /// (absent in metrics logged before issue #14: 0).
    #[serde(default)]
    pub max_chamber_pressure_pa: f64,
    /// Energy dissipated in relief and anti-cavitation valves, J (issue
    /// #14; 0 with none fitted; set by whole runs, see [`MetricsAccumulator::set_relief_energy_j`]).
    #[serde(default)]
    pub relief_energy_j: f64,
    pub moves: Vec<MoveMetrics>,
    pub dwells: Vec<DwellMetrics>,
}

/// Streams samples of one cycle into [`Metrics`]. Times are taken relative
/// to the cycle start given at construction, so one program's windows
/// serve every cycle of a repeating run.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    t0: f64,
    period: f64,
    band: f64,
    dwells: Vec<Window>,
    moves: Vec<Window>,
    n: usize,
    sum_e2: f64,
    max_e: f64,
    sum_u2: f64,
    max_u: f64,
    max_p: f64,
    relief_energy_j: f64,
    n_sat: usize,
    tv_u: f64,
    last_u: Option<f64>,
    move_max: Vec<f64>,
    /// Per dwell: (sum of e over last quarter, count, buffer of e over the second half,
    /// max signed excursion, last time |e| exceeded the band).
    dwell_acc: Vec<DwellAcc>,
}

#[derive(Debug, Clone, Default)]
struct DwellAcc {
    tail_sum: f64,
    tail_n: usize,
    half: Vec<f64>,
    excursion: f64,
    last_outside: Option<f64>,
    seen: bool,
}

/// Longest dwell half that is buffered for limit-cycle analysis (samples).
const HALF_CAP: usize = 1_000_000;

impl MetricsAccumulator {
    /// `cycle_start_s` is the time of the cycle's first sample;
    /// `period_s` the control period.
    pub fn new(program: &ReferenceProgram, cycle_start_s: f64, period_s: f64) -> Self {
        Self::with_band(program, cycle_start_s, period_s, DEFAULT_SETTLING_BAND_M)
    }

    pub fn with_band(
        program: &ReferenceProgram,
        cycle_start_s: f64,
        period_s: f64,
        band_m: f64,
    ) -> Self {
        let mut dwells = Vec::new();
        let mut moves = Vec::new();
        for r in 0..program.repeat {
            let off = r as f64 * program.pass_s();
            let shift = |w: Window| Window {
                t_start_s: w.t_start_s + off,
                t_end_s: w.t_end_s + off,
                ..w
            };
            dwells.extend(program.dwells().into_iter().map(shift));
            moves.extend(program.moves().into_iter().map(shift));
        }
        Self::from_windows(moves, dwells, cycle_start_s, period_s, band_m)
    }

    /// Windows given directly (a measured trace's moves and dwells, found
    /// in its reference; issue #12), times relative to `cycle_start_s`.
    pub fn from_windows(
        moves: Vec<Window>,
        dwells: Vec<Window>,
        cycle_start_s: f64,
        period_s: f64,
        band_m: f64,
    ) -> Self {
        Self {
            t0: cycle_start_s,
            period: period_s,
            band: band_m,
            dwell_acc: vec![DwellAcc::default(); dwells.len()],
            move_max: vec![0.0; moves.len()],
            dwells,
            moves,
            n: 0,
            sum_e2: 0.0,
            max_e: 0.0,
            sum_u2: 0.0,
            max_u: 0.0,
            max_p: 0.0,
            relief_energy_j: 0.0,
            n_sat: 0,
            tv_u: 0.0,
            last_u: None,
        }
    }

    /// The energy dissipated in relief valves over this run or cycle, J
    /// (a plant quantity the samples do not carry; the runner sets it).
    pub fn set_relief_energy_j(&mut self, j: f64) {
        self.relief_energy_j = j;
    }

    /// Feed one sample.
    pub fn push(&mut self, s: &Sample) {
        let (e, u) = (s.e_m, s.u);
        self.n += 1;
        self.sum_e2 += e * e;
        self.max_e = self.max_e.max(e.abs());
        self.sum_u2 += u * u;
        self.max_u = self.max_u.max(u.abs());
        self.max_p = self.max_p.max(s.p_a_pa).max(s.p_b_pa);
        if u.abs() >= SATURATED {
            self.n_sat += 1;
        }
        if let Some(last) = self.last_u {
            self.tv_u += (u - last).abs();
        }
        self.last_u = Some(u);
        let tau = s.t_s - self.t0;
        for (w, m) in self.moves.iter().zip(self.move_max.iter_mut()) {
            if tau >= w.t_start_s && tau < w.t_end_s {
                *m = m.max(e.abs());
            }
        }
        for (i, w) in self.dwells.iter().enumerate() {
            if tau >= w.t_start_s && tau < w.t_end_s {
                let dir = self.direction_into(i);
                accumulate_dwell(&mut self.dwell_acc[i], w, tau, e, dir, self.band);
            }
        }
    }

    /// Direction (+1/−1/0) of the move that ends where dwell `i` starts.
    fn direction_into(&self, i: usize) -> f64 {
        let w = &self.dwells[i];
        self.moves
            .iter()
            .find(|m| (m.t_end_s - w.t_start_s).abs() < 1e-9)
            .map_or(0.0, |m| (m.to_m - m.from_m).signum())
    }

    /// The metrics of everything pushed so far.
    pub fn finish(&self) -> Metrics {
        let n = self.n.max(1) as f64;
        let duration = self.n as f64 * self.period;
        let dwells: Vec<DwellMetrics> = self
            .dwells
            .iter()
            .zip(&self.dwell_acc)
            .filter(|(_, a)| a.seen)
            .map(|(w, a)| dwell_metrics(w, a, self.period))
            .collect();
        let moves: Vec<MoveMetrics> = (0..self.moves.len())
            .filter(|&i| self.move_seen(i))
            .map(|i| self.move_metrics(i))
            .collect();
        let lc: Vec<&DwellMetrics> = dwells.iter().filter(|d| d.limit_cycle).collect();
        Metrics {
            samples: self.n,
            duration_s: duration,
            rms_error_m: (self.sum_e2 / n).sqrt(),
            max_error_m: self.max_e,
            steady_state_error_m: dwells
                .iter()
                .map(|d| d.steady_state_error_m.abs())
                .fold(0.0, f64::max),
            max_overshoot_m: moves.iter().map(|m| m.overshoot_m).fold(0.0, f64::max),
            max_settling_time_s: moves
                .iter()
                .try_fold(0.0f64, |acc, m| m.settling_time_s.map(|s| acc.max(s))),
            rms_u: (self.sum_u2 / n).sqrt(),
            max_abs_u: self.max_u,
            saturation_share: self.n_sat as f64 / n,
            chattering_index_per_s: if duration > 0.0 {
                self.tv_u / duration
            } else {
                0.0
            },
            limit_cycle_detected: !lc.is_empty(),
            limit_cycle_p2p_m: lc.iter().map(|d| d.error_p2p_m).fold(0.0, f64::max),
            settling_band_m: self.band,
            max_chamber_pressure_pa: self.max_p,
            relief_energy_j: self.relief_energy_j,
            moves,
            dwells,
        }
    }

    fn move_seen(&self, i: usize) -> bool {
        self.n > 0 && self.moves[i].t_start_s <= self.n as f64 * self.period + 1e-9
    }

    fn move_metrics(&self, i: usize) -> MoveMetrics {
        let m = &self.moves[i];
        let after = self
            .dwells
            .iter()
            .position(|w| (w.t_start_s - m.t_end_s).abs() < 1e-9)
            .filter(|&j| self.dwell_acc[j].seen);
        let (overshoot, settling) = match after {
            Some(j) => {
                let a = &self.dwell_acc[j];
                let settle = match a.last_outside {
                    None => Some(0.0),
                    Some(t) if t + self.period < self.dwells[j].t_end_s - 1e-9 => {
                        Some(t + self.period - m.t_end_s)
                    }
                    Some(_) => None,
                };
                (a.excursion.max(0.0), settle)
            }
            None => (0.0, None),
        };
        MoveMetrics {
            t_start_s: m.t_start_s,
            t_end_s: m.t_end_s,
            from_m: m.from_m,
            to_m: m.to_m,
            max_error_m: self.move_max[i],
            overshoot_m: overshoot,
            settling_time_s: settling,
        }
    }
}

fn accumulate_dwell(a: &mut DwellAcc, w: &Window, tau: f64, e: f64, dir: f64, band: f64) {
    a.seen = true;
    let len = w.t_end_s - w.t_start_s;
    if tau >= w.t_end_s - 0.25 * len {
        a.tail_sum += e;
        a.tail_n += 1;
    }
    if tau >= w.t_start_s + 0.5 * len && a.half.len() < HALF_CAP {
        a.half.push(e);
    }
    // e = x − x_R: past the target in the move direction is dir·e > 0.
    a.excursion = a.excursion.max(dir * e);
    if e.abs() > band {
        a.last_outside = Some(tau);
    }
}

fn dwell_metrics(w: &Window, a: &DwellAcc, period: f64) -> DwellMetrics {
    let (p2p, crossings) = oscillation(&a.half);
    let half_s = a.half.len() as f64 * period;
    // Sustained: at least 4 hysteresis crossings (two full periods).
    let limit_cycle = p2p >= LIMIT_CYCLE_MIN_P2P_M && crossings >= 4;
    DwellMetrics {
        t_start_s: w.t_start_s,
        t_end_s: w.t_end_s,
        position_m: w.to_m,
        steady_state_error_m: if a.tail_n > 0 {
            a.tail_sum / a.tail_n as f64
        } else {
            0.0
        },
        error_p2p_m: p2p,
        limit_cycle,
        oscillation_hz: if limit_cycle && half_s > 0.0 {
            crossings as f64 / 2.0 / half_s
        } else {
            0.0
        },
    }
}

/// Peak-to-peak and the number of crossings of the mean with a hysteresis
/// of ±25 % of the peak-to-peak (so a slow drift or noise is not counted).
fn oscillation(e: &[f64]) -> (f64, usize) {
    if e.len() < 4 {
        return (0.0, 0);
    }
    let (lo, hi) = e
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    let p2p = hi - lo;
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    let hyst = 0.25 * p2p;
    let mut state = 0i8;
    let mut crossings = 0;
    for &v in e {
        let s = if v > mean + hyst {
            1
        } else if v < mean - hyst {
            -1
        } else {
            0
        };
        if s != 0 && s != state {
            if state != 0 {
                crossings += 1;
            }
            state = s;
        }
    }
    (p2p, crossings)
}
