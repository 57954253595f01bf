//! Online gain adaptation of the AGC (issue #15): the data-sheet K̂_vA of
//! (3.39) corrected while the axis runs, per motion direction, by the ratio
//! ρ̂ = K_vA/K̂_vA measured from the drive's velocity gain.
//!
//! Measurement model, after the seed's SG-RLS (3.32): identical 4th-order
//! low-pass filters on the measured piston position and on the velocity the
//! data sheet predicts at the measured spool position, v̂ = Ĝ_raw(x)·x_v
//! ((3.39) without its lower bound), attenuate the compression flow F(x) so
//! ẋ_Pf ≈ ρ·v̂_f; identical filters leave the ratio ρ unchanged. ρ̂ follows a
//! normalised-gradient law (the continuous SG-RLS (3.33) with a fixed,
//! normalised gain instead of the covariance of (3.34), so the correction
//! rate does not depend on the axis' speed scale):
//!
//!   dρ̂/dt = v̂_f·(ẋ_Pf − ρ̂·v̂_f) / (T_a·v̂_f²) = (ẋ_Pf/v̂_f − ρ̂) / T_a,
//!
//! clamped in rate (|dρ̂/dt| ≤ `max_rate_per_s`) and in range
//! (|ρ̂ − 1| ≤ `max_correction`). The compensator then divides by ρ̂·Ĝ
//! (for the direction of the demand ū, the same branch rule as (3.39)).
//!
//! Safeguards (every one must hold for ρ̂ to move; otherwise ρ̂ is *held*):
//! - the valve is open enough: |x_vf| ≥ `min_opening` (filtered spool);
//! - the motion is rich enough: |ẋ_Pf| ≥ `min_speed_m_s` and ẋ_Pf, v̂_f and
//!   x_vf share one sign (no reversal inside the filter's memory);
//! - no saturation: the command was not at ±1 within the last `holdoff_s`
//!   (the filters remember the saturated stretch for about that long);
//! - the filters have run for `holdoff_s` since the start or a reset.
//!
//! Reset: ρ̂ = 1 in both directions (the data sheet) and unprimed filters
//! when the controller is built, when adaptation is switched on, and when a
//! retune changes any adaptation setting. A retune of the control law
//! (γ̄, δ, …) keeps ρ̂: the learned drive gain does not depend on them.

use serde::{Deserialize, Serialize};

use super::Measurement;
use super::agc::GainCompensator;
use super::check::{in_closed, positive};
use crate::error::ScenarioError;
use crate::estimators::LowPass4;

/// Settings of the gain adaptation (`"adaptation": {…}` on `msta` and
/// `pi_agc`; every field optional, defaults below).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct AdaptationConfig {
    /// Corner of the identical low-pass filters, Hz (1, the seed's SG-RLS).
    pub filter_hz: f64,
    /// Time constant T_a of the normalised-gradient update, s (1).
    pub time_constant_s: f64,
    /// Smallest |filtered spool position| to adapt at (0.05).
    pub min_opening: f64,
    /// Smallest |filtered piston velocity| to adapt at, m/s (0.005).
    pub min_speed_m_s: f64,
    /// Largest |filtered acceleration / filtered velocity| to adapt at, 1/s
    /// (1: on a quintic stroke of 4 s about its middle 40 %).
    pub max_relative_acceleration_per_s: f64,
    /// Bound of the correction: |ρ̂ − 1| ≤ this (0.4, i.e. K_vA within
    /// 0.6 … 1.4 × the data sheet's).
    pub max_correction: f64,
    /// Bound of the correction rate |dρ̂/dt|, 1/s (0.2).
    pub max_rate_per_s: f64,
    /// Frozen this long after a saturated command and after a reset, s (1,
    /// about the settling time of the 1 Hz filters).
    pub holdoff_s: f64,
}

impl Default for AdaptationConfig {
    fn default() -> Self {
        Self {
            filter_hz: 1.0,
            time_constant_s: 1.0,
            min_opening: 0.05,
            min_speed_m_s: 0.005,
            max_relative_acceleration_per_s: 1.0,
            max_correction: 0.4,
            max_rate_per_s: 0.2,
            holdoff_s: 1.0,
        }
    }
}

impl AdaptationConfig {
    /// Validate; errors name `prefix.field` and the allowed range.
    pub fn validate(&self, prefix: &str) -> Result<(), ScenarioError> {
        in_closed(prefix, "filter_hz", self.filter_hz, 0.01, 20.0)?;
        positive(prefix, "time_constant_s", self.time_constant_s)?;
        in_closed(prefix, "time_constant_s", self.time_constant_s, 1e-3, 1e4)?;
        in_closed(prefix, "min_opening", self.min_opening, 0.0, 1.0)?;
        in_closed(prefix, "min_speed_m_s", self.min_speed_m_s, 0.0, 10.0)?;
        in_closed(
            prefix,
            "max_relative_acceleration_per_s",
            self.max_relative_acceleration_per_s,
            0.0,
            1e6,
        )?;
        in_closed(prefix, "max_correction", self.max_correction, 0.0, 0.9)?;
        in_closed(prefix, "max_rate_per_s", self.max_rate_per_s, 0.0, 100.0)?;
        in_closed(prefix, "holdoff_s", self.holdoff_s, 0.0, 100.0)
    }
}

/// Why ρ̂ did not move on a sample (for tests and telemetry).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// It moved (or could have: the measured ratio equalled ρ̂).
    Adapting,
    /// Filters not settled since the start/reset, or a saturation hold-off.
    HoldOff,
    /// The valve is not open enough.
    Closed,
    /// Too slow, or signs disagree (standstill, reversal).
    LowExcitation,
    /// The load accelerates too much for the steady-flow model.
    Accelerating,
}

/// The filters, created on the first sample (the control period is known then).
#[derive(Debug, Clone)]
struct Filters {
    position: LowPass4,
    predicted: LowPass4,
    spool: LowPass4,
}

/// The adaptation state: ρ̂ per direction and its filters.
#[derive(Debug, Clone)]
pub struct GainAdapter {
    cfg: AdaptationConfig,
    /// ρ̂ for extension (index 0, x_v > 0) and retraction (index 1).
    ratio: [f64; 2],
    filters: Option<Filters>,
    /// Filtered velocity of the previous sample (for ẍ_Pf), m/s.
    v_prev: Option<f64>,
    /// Time left frozen, s.
    frozen_s: f64,
    last: Hold,
}

impl GainAdapter {
    pub fn new(cfg: AdaptationConfig) -> Self {
        Self {
            cfg,
            ratio: [1.0; 2],
            filters: None,
            v_prev: None,
            frozen_s: cfg.holdoff_s,
            last: Hold::HoldOff,
        }
    }

    pub fn config(&self) -> &AdaptationConfig {
        &self.cfg
    }

    /// Back to the data sheet (ρ̂ = 1) with unprimed filters.
    pub fn reset(&mut self) {
        *self = Self::new(self.cfg);
    }

    /// ρ̂ for extension and retraction.
    pub fn ratios(&self) -> [f64; 2] {
        self.ratio
    }

    /// What the last sample did.
    pub fn last_hold(&self) -> Hold {
        self.last
    }

    /// ρ̂ for a demand of this sign (the (3.39) branch rule).
    pub fn ratio_for(&self, u_bar: f64) -> f64 {
        self.ratio[usize::from(u_bar < 0.0)]
    }

    /// Feed one control sample: `m` measured, `saturated` whether the
    /// previous command was clamped at ±1, `comp` the data-sheet AGC.
    pub fn observe(&mut self, m: &Measurement, comp: &GainCompensator, saturated: bool, dt_s: f64) {
        let predicted = comp.raw_gain(m, m.x_v) * m.x_v;
        if !(predicted.is_finite() && m.x_m.is_finite() && m.x_v.is_finite()) {
            self.freeze();
            return;
        }
        let Some(f) = self.filters_for(dt_s) else {
            self.last = Hold::HoldOff;
            return;
        };
        let (_, v_f) = f.position.step(m.x_m);
        let (pred_f, _) = f.predicted.step(predicted);
        let (x_vf, _) = f.spool.step(m.x_v);
        let accel = self.v_prev.map_or(f64::INFINITY, |v| (v_f - v) / dt_s);
        self.v_prev = Some(v_f);
        if saturated {
            self.freeze();
        }
        self.last = self.gate(v_f, pred_f, x_vf, accel);
        self.frozen_s = (self.frozen_s - dt_s).max(0.0);
        if self.last == Hold::Adapting {
            self.update(v_f, pred_f, dt_s);
        }
    }

    fn freeze(&mut self) {
        self.frozen_s = self.cfg.holdoff_s;
        self.last = Hold::HoldOff;
    }

    fn filters_for(&mut self, dt_s: f64) -> Option<&mut Filters> {
        if self.filters.is_none() {
            let lp = || LowPass4::new(self.cfg.filter_hz, dt_s).ok();
            self.filters = Some(Filters {
                position: lp()?,
                predicted: lp()?,
                spool: lp()?,
            });
        }
        self.filters.as_mut()
    }

    fn gate(&self, v_f: f64, pred_f: f64, x_vf: f64, accel: f64) -> Hold {
        let c = &self.cfg;
        if self.frozen_s > 0.0 {
            Hold::HoldOff
        } else if x_vf.abs() < c.min_opening.max(1e-6) {
            Hold::Closed
        } else if v_f.abs() < c.min_speed_m_s
            || v_f.signum() != pred_f.signum()
            || v_f.signum() != x_vf.signum()
        {
            Hold::LowExcitation
        } else if accel.abs() > c.max_relative_acceleration_per_s * v_f.abs() {
            Hold::Accelerating
        } else {
            Hold::Adapting
        }
    }

    /// One normalised-gradient step of the module doc's law, bounded.
    fn update(&mut self, v_f: f64, pred_f: f64, dt_s: f64) {
        let c = &self.cfg;
        let k = usize::from(pred_f < 0.0);
        let rho = self.ratio[k];
        let rate =
            ((v_f / pred_f - rho) / c.time_constant_s).clamp(-c.max_rate_per_s, c.max_rate_per_s);
        let next = (rho + rate * dt_s).clamp(1.0 - c.max_correction, 1.0 + c.max_correction);
        if next.is_finite() {
            self.ratio[k] = next;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Compensator, DriveModel};
    use crate::params::FlowCurve;

    fn comp() -> GainCompensator {
        let drive = DriveModel {
            k_va_hat: 1.0e-5,
            sigma: 1.0,
            area_a_m2: 0.01,
            mu: 1.0,
            flow_curve: FlowCurve {
                points: vec![(0.0, 0.0), (1.0, 1.0)],
            },
            tank_pressure_pa: 0.0,
        };
        GainCompensator::new(&drive, Compensator::Agc)
    }

    /// A symmetric cylinder at mid pressure: Ĝ_raw is the same both ways.
    fn meas(x_m: f64, x_v: f64) -> Measurement {
        Measurement {
            x_m,
            x_v,
            p_a_pa: 8e6,
            p_b_pa: 8e6,
            p_s_pa: 16e6,
            ..Default::default()
        }
    }

    /// Drive an ideal integrator plant ẋ = ρ(t)·Ĝ·x_v with a spool signal
    /// `x_v(t)`; returns the adapter after `t_end` s at 1 ms.
    fn run(
        a: &mut GainAdapter,
        t_end: f64,
        x_v: impl Fn(f64) -> f64,
        rho: impl Fn(f64) -> f64,
        saturated: bool,
    ) {
        let c = comp();
        let dt = 1e-3;
        let mut x = 0.0;
        for k in 0..(t_end / dt) as usize {
            let t = k as f64 * dt;
            let u = x_v(t);
            let m = meas(x, u);
            a.observe(&m, &c, saturated, dt);
            x += rho(t) * c.raw_gain(&m, u) * u * dt;
        }
    }

    fn move_profile(t: f64) -> f64 {
        // Out and back, 4 s per direction, never below 0.3 opening for long.
        0.5 * (std::f64::consts::PI * t / 4.0).sin().signum()
    }

    #[test]
    fn converges_to_the_true_ratio_in_both_directions() {
        let mut a = GainAdapter::new(AdaptationConfig::default());
        run(&mut a, 16.0, move_profile, |_| 1.15, false);
        let [up, down] = a.ratios();
        assert!((up - 1.15).abs() < 0.01, "extension ρ̂ {up}");
        assert!((down - 1.15).abs() < 0.01, "retraction ρ̂ {down}");
    }

    #[test]
    fn holds_at_standstill_small_openings_and_saturation() {
        let cfg = AdaptationConfig::default();
        for (what, x_v, sat) in [
            ("standstill", 0.0, false),
            ("small opening", 0.5 * cfg.min_opening, false),
            ("saturated", 0.5, true),
        ] {
            let mut a = GainAdapter::new(cfg);
            run(&mut a, 5.0, |_| x_v, |_| 1.3, sat);
            assert_eq!(a.ratios(), [1.0, 1.0], "{what}: ρ̂ moved");
        }
        let mut a = GainAdapter::new(cfg);
        run(&mut a, 5.0, |_| 0.0, |_| 1.3, false);
        assert_eq!(a.last_hold(), Hold::Closed);
    }

    #[test]
    fn holds_at_speeds_below_the_threshold() {
        // Open valve but a stalled piston (load holds it): no velocity.
        let mut a = GainAdapter::new(AdaptationConfig::default());
        run(&mut a, 5.0, |_| 0.5, |_| 0.0, false);
        assert_eq!(a.ratios(), [1.0, 1.0]);
        assert_eq!(a.last_hold(), Hold::LowExcitation);
    }

    #[test]
    fn holds_while_the_load_accelerates() {
        // Exponentially growing opening: |ẍ/ẋ| = 1.5/s > the default 1/s.
        let mut a = GainAdapter::new(AdaptationConfig::default());
        run(&mut a, 2.0, |t| 0.02 * (1.5 * t).exp(), |_| 1.3, false);
        assert_eq!(a.ratios(), [1.0, 1.0]);
        assert_eq!(a.last_hold(), Hold::Accelerating);
    }

    #[test]
    fn tracks_a_gain_jump_within_bounds_of_rate_and_range() {
        let cfg = AdaptationConfig::default();
        let mut a = GainAdapter::new(cfg);
        run(&mut a, 16.0, move_profile, |_| 1.15, false);
        // Continue with a gain that fell to 0.8 of the data sheet.
        let mut b = a.clone();
        run(&mut b, 16.0, move_profile, |_| 0.8, false);
        let [up, down] = b.ratios();
        assert!(
            (up - 0.8).abs() < 0.01 && (down - 0.8).abs() < 0.01,
            "{up} {down}"
        );
        // A ratio outside the range is clamped at its bound.
        let mut c = GainAdapter::new(cfg);
        run(&mut c, 16.0, move_profile, |_| 2.0, false);
        assert_eq!(c.ratios(), [1.0 + cfg.max_correction; 2]);
    }

    #[test]
    fn rate_is_bounded() {
        let cfg = AdaptationConfig {
            max_rate_per_s: 0.01,
            ..Default::default()
        };
        let mut a = GainAdapter::new(cfg);
        run(&mut a, 4.0, |_| 0.5, |_| 1.3, false);
        // At most 0.01/s over the 3 s after the 1 s hold-off.
        let up = a.ratios()[0];
        assert!(up > 1.0 && up <= 1.0 + 0.03 + 1e-9, "ρ̂ {up}");
    }

    #[test]
    fn reset_returns_to_the_data_sheet() {
        let mut a = GainAdapter::new(AdaptationConfig::default());
        run(&mut a, 8.0, move_profile, |_| 1.2, false);
        assert!(a.ratios()[0] > 1.1);
        a.reset();
        assert_eq!(a.ratios(), [1.0, 1.0]);
    }

    #[test]
    fn validation_names_the_field() {
        let bad = AdaptationConfig {
            max_correction: 2.0,
            ..Default::default()
        };
        let e = bad.validate("controller.adaptation").unwrap_err();
        assert!(
            e.to_string()
                .contains("controller.adaptation.max_correction"),
            "{e}"
        );
    }
}
