//! Single-precision (IEEE 754 binary32) models of the two controllers the
//! parameter sheet exports as PLC code with `REAL` instead of `LREAL`
//! (issue #13): the M-STA (9.1)–(9.3) through the AGC (3.39) and the
//! benchmark PI (2.100)/(2.101). They follow the exported blocks operation
//! by operation as matiec's C compiles them — every variable, constant and
//! intermediate a binary32 value, `EXPT` as the binary64 `pow` of the f32
//! operands rounded back (matiec's `__expt`), comparisons with literals in
//! binary64 — so a 32-bit PLC's valve commands can be computed here, and the
//! closed loop with single-precision control simulated in the twin
//! ([`crate::sim::run_with_controller`]).
//!
//! Constants are rounded from the same f64 values the sheet writes (λ, α,
//! exponents, μ as computed by sim-core and `web::sheet`), so the binary32
//! literals of the `REAL` export are exactly these numbers.

use super::homogeneous::msta_gains;
use super::{Controller, ControllerConfig, DriveModel, Measurement, ReferenceSample};
use crate::error::ScenarioError;

/// The single-precision controller for `config`, if it is an exported kind
/// (`msta` with `compensator: "agc"`, or `pi`); `period_s` is the block's
/// cycle time constant `T_S`.
pub fn build(
    config: &ControllerConfig,
    drive: &DriveModel,
    period_s: f64,
) -> Result<Option<Box<dyn Controller>>, ScenarioError> {
    config.validate("controller")?;
    drive.validate("drive")?;
    Ok(match *config {
        ControllerConfig::Msta {
            gamma_bar,
            delta,
            integral_window_m,
            error_unit_m,
            compensator: super::Compensator::Agc,
            // The exported block has no gain adaptation (issue #15).
            adaptation: None,
        } => Some(Box::new(MstaF32::new(
            MstaConstants {
                gamma_bar,
                delta,
                integral_window_m,
                error_unit_m,
                period_s,
            },
            drive,
        ))),
        ControllerConfig::Pi {
            kp,
            ki,
            kf_pos,
            kf_neg,
            integral_window_m,
        } => Some(Box::new(PiF32 {
            kp: kp as f32,
            ki: ki as f32,
            kf_pos: kf_pos as f32,
            kf_neg: kf_neg as f32,
            window: integral_window_m as f32,
            t_s: period_s as f32,
            integ: 0.0,
            sat_prev: 0.0,
        })),
        _ => None,
    })
}

/// The f64 tuning the M-STA's binary32 constants are rounded from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MstaConstants {
    pub gamma_bar: f64,
    pub delta: f64,
    pub integral_window_m: f64,
    pub error_unit_m: f64,
    pub period_s: f64,
}

/// `FB_HYDROTUNE_MSTA` in `REAL`.
#[derive(Debug, Clone)]
pub struct MstaF32 {
    t_s: f32,
    lambda: f32,
    alpha: f32,
    gamma_p: f32,
    gamma_i: f32,
    window: f32,
    e_unit: f32,
    k_va_hat: f32,
    sigma: f32,
    area_a: f32,
    mu: f32,
    p_t: f32,
    g_min_fraction: f32,
    p_s_floor: f32,
    flow_u: Vec<f32>,
    flow_f: Vec<f32>,
    integ: f32,
    sat_prev: f32,
}

impl MstaF32 {
    pub fn new(c: MstaConstants, drive: &DriveModel) -> Self {
        let (lambda, alpha) = msta_gains(c.gamma_bar);
        let linear = [(0.0, 0.0), (1.0, 1.0)];
        // sim-core treats a degenerate table as the linear curve; so does the sheet.
        let points: &[(f64, f64)] = if drive.flow_curve.points.len() < 2 {
            &linear
        } else {
            &drive.flow_curve.points
        };
        Self {
            t_s: c.period_s as f32,
            lambda: lambda as f32,
            alpha: alpha as f32,
            gamma_p: (c.delta / (c.delta + 1.0)) as f32,
            gamma_i: ((c.delta - 1.0) / (c.delta + 1.0)) as f32,
            window: c.integral_window_m as f32,
            e_unit: c.error_unit_m as f32,
            k_va_hat: drive.k_va_hat as f32,
            sigma: drive.sigma as f32,
            area_a: drive.area_a_m2 as f32,
            mu: drive.mu as f32,
            p_t: drive.tank_pressure_pa as f32,
            g_min_fraction: super::agc::G_MIN_FRACTION as f32,
            p_s_floor: super::agc::P_S_FLOOR_PA as f32,
            flow_u: points.iter().map(|p| p.0 as f32).collect(),
            flow_f: points.iter().map(|p| p.1 as f32).collect(),
            integ: 0.0,
            sat_prev: 0.0,
        }
    }

    /// matiec's EXPT on REAL operands: binary64 `pow`, rounded to binary32.
    fn expt(a: f32, b: f32) -> f32 {
        (a as f64).powf(b as f64) as f32
    }

    /// The secant gain of the flow table at |x_v| (the block's WHILE loop).
    fn secant(&self, xv: f32) -> f32 {
        let a = xv.abs().min(1.0);
        let (u, f) = (&self.flow_u, &self.flow_f);
        // The literal 1.0E-9 is a binary64 constant in matiec's C.
        if (a as f64) < 1.0e-9 {
            return f[1] / u[1];
        }
        let mut k = 1;
        while k < u.len() - 1 && u[k] < a {
            k += 1;
        }
        let fa = f[k - 1] + (f[k] - f[k - 1]) * (a - u[k - 1]) / (u[k] - u[k - 1]);
        fa / a
    }

    /// One call of the block; returns U_V.
    pub fn call(&mut self, m: &Measurement, r: &ReferenceSample) -> f32 {
        let (x_ref, v_ref, x_act) = (r.x_m as f32, r.v_m_s as f32, m.x_m as f32);
        let (p_a, p_b, p_s, xv) = (
            m.p_a_pa as f32,
            m.p_b_pa as f32,
            m.p_s_pa as f32,
            m.x_v as f32,
        );
        let e = x_act - x_ref;
        let (mut ep, mut ei) = (0.0f32, 0.0f32);
        if e != 0.0 {
            let en = e.abs() / self.e_unit;
            ep = self.e_unit * Self::expt(en, self.gamma_p);
            ei = self.e_unit * Self::expt(en, self.gamma_i);
            if e < 0.0 {
                ep = -ep;
                ei = -ei;
            }
        }
        let d = ei * self.t_s;
        if e.abs() <= self.window && self.sat_prev * d >= 0.0 {
            self.integ += d;
        }
        let u_bar = v_ref - self.lambda * ep - self.alpha * self.integ;
        let secant = self.secant(xv);
        let (s, mu) = (self.sigma, self.mu);
        let g_coeff = s * self.k_va_hat / (self.area_a * (s * s + mu * mu * mu).sqrt());
        let p_l = p_a - mu * p_b;
        let rad = if u_bar >= 0.0 {
            p_s - p_l - mu * self.p_t
        } else {
            mu * p_s + p_l - self.p_t
        };
        let g_min =
            self.g_min_fraction * g_coeff * (1.0f32.min(mu) * p_s.max(self.p_s_floor)).sqrt();
        let g_hat = (g_coeff * secant * rad.max(0.0).sqrt()).max(g_min);
        limit(u_bar / g_hat, &mut self.sat_prev)
    }
}

/// The block's output limit; remembers the sign of saturation.
fn limit(raw: f32, sat_prev: &mut f32) -> f32 {
    if raw > 1.0 {
        *sat_prev = 1.0;
        1.0
    } else if raw < -1.0 {
        *sat_prev = -1.0;
        -1.0
    } else {
        *sat_prev = 0.0;
        raw
    }
}

impl Controller for MstaF32 {
    fn update(&mut self, m: &Measurement, r: &ReferenceSample, _dt_s: f64) -> f64 {
        finite_or_zero(self.call(m, r))
    }

    fn retune(&mut self, _config: &ControllerConfig) -> Result<bool, ScenarioError> {
        Ok(false)
    }
}

/// `FB_HYDROTUNE_PI` in `REAL`.
#[derive(Debug, Clone)]
pub struct PiF32 {
    kp: f32,
    ki: f32,
    kf_pos: f32,
    kf_neg: f32,
    window: f32,
    t_s: f32,
    integ: f32,
    sat_prev: f32,
}

impl PiF32 {
    /// One call of the block; returns U_V.
    pub fn call(&mut self, m: &Measurement, r: &ReferenceSample) -> f32 {
        let e = m.x_m as f32 - r.x_m as f32;
        let d = e * self.t_s;
        if e.abs() <= self.window && self.sat_prev * d >= 0.0 {
            self.integ += d;
        }
        let u_bar = r.v_m_s as f32 - self.kp * e - self.ki * self.integ;
        let raw = if u_bar >= 0.0 {
            u_bar / self.kf_pos
        } else {
            u_bar / self.kf_neg
        };
        limit(raw, &mut self.sat_prev)
    }
}

impl Controller for PiF32 {
    fn update(&mut self, m: &Measurement, r: &ReferenceSample, _dt_s: f64) -> f64 {
        finite_or_zero(self.call(m, r))
    }

    fn retune(&mut self, _config: &ControllerConfig) -> Result<bool, ScenarioError> {
        Ok(false)
    }
}

/// A PLC's output is finite for finite inputs; the twin still never lets a
/// NaN reach the plant.
fn finite_or_zero(u: f32) -> f64 {
    if u.is_finite() { u as f64 } else { 0.0 }
}
