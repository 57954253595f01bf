//! Fourth-order Butterworth low-pass filter with the output's derivative,
//! discretised exactly for a zero-order-hold input (matrix exponential).
//! Used with identical copies on every signal of an estimator (SPEC §4.3):
//! identical filters leave the gain between their inputs unchanged.

use nalgebra::{Matrix4, Matrix5, Vector4};

use crate::error::ScenarioError;

/// Normalised 4th-order Butterworth denominator s⁴ + b3·s³ + b2·s² + b1·s + 1.
const BUTTER4: [f64; 3] = [
    2.613_125_929_752_753,
    3.414_213_562_373_095,
    2.613_125_929_752_753,
];

#[derive(Debug, Clone, PartialEq)]
pub struct LowPass4 {
    /// x = [y, ẏ, ÿ, y⃛]; x_{k+1} = Φ·x_k + Γ·u_k.
    phi: Matrix4<f64>,
    gamma: Vector4<f64>,
    x: Vector4<f64>,
    primed: bool,
}

impl LowPass4 {
    /// A filter with corner `cutoff_hz` sampled every `dt_s`.
    pub fn new(cutoff_hz: f64, dt_s: f64) -> Result<Self, ScenarioError> {
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0) {
            return Err(ScenarioError::new(
                "cutoff_hz",
                format!("must be > 0 (got {cutoff_hz})"),
            ));
        }
        if !(dt_s.is_finite() && dt_s > 0.0 && cutoff_hz * dt_s < 0.25) {
            return Err(ScenarioError::new(
                "dt_s",
                format!("must be > 0 and below 1/(4·cutoff) (got {dt_s})"),
            ));
        }
        let w = 2.0 * std::f64::consts::PI * cutoff_hz;
        let a = [
            w.powi(4),
            BUTTER4[2] * w.powi(3),
            BUTTER4[1] * w * w,
            BUTTER4[0] * w,
        ];
        // Augmented [[A, B], [0, 0]]·T: its exponential holds Φ and Γ.
        let mut m = Matrix5::<f64>::zeros();
        for i in 0..3 {
            m[(i, i + 1)] = 1.0;
        }
        for (j, aj) in a.iter().enumerate() {
            m[(3, j)] = -aj;
        }
        m[(3, 4)] = a[0];
        let e = (m * dt_s).exp();
        Ok(Self {
            phi: e.fixed_view::<4, 4>(0, 0).into_owned(),
            gamma: e.fixed_view::<4, 1>(0, 4).into_owned(),
            x: Vector4::zeros(),
            primed: false,
        })
    }

    /// Feed one sample; returns (y, ẏ) *before* the update, i.e. the filter
    /// output at the sample instant. The first sample initialises the filter
    /// at steady state on it (no start-up transient).
    ///
    /// The update is written out row by row, x'_i = Φ_i0·x_0 + Φ_i1·x_1 +
    /// Φ_i2·x_2 + Φ_i3·x_3 + Γ_i·u summed left to right, so the exported PLC
    /// block (web/src/sheet/st/lowpass.rs) computes the same binary64 numbers.
    pub fn step(&mut self, u: f64) -> (f64, f64) {
        if !self.primed {
            self.x = Vector4::new(u, 0.0, 0.0, 0.0);
            self.primed = true;
        }
        let out = (self.x[0], self.x[1]);
        let (p, g, x) = (&self.phi, &self.gamma, self.x);
        self.x = Vector4::from_fn(|i, _| {
            p[(i, 0)] * x[0] + p[(i, 1)] * x[1] + p[(i, 2)] * x[2] + p[(i, 3)] * x[3] + g[i] * u
        });
        out
    }

    /// The discrete state matrix Φ (rows) and input vector Γ of the update.
    pub fn coefficients(&self) -> ([[f64; 4]; 4], [f64; 4]) {
        let phi = std::array::from_fn(|i| std::array::from_fn(|j| self.phi[(i, j)]));
        (phi, std::array::from_fn(|i| self.gamma[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dc_gain_is_one_and_derivative_of_a_ramp_is_its_slope() {
        let mut f = LowPass4::new(40.0, 1e-3).unwrap();
        let mut last = (0.0, 0.0);
        for k in 0..2000 {
            last = f.step(0.5 * k as f64 * 1e-3);
        }
        assert!((last.1 - 0.5).abs() < 1e-4, "ramp slope {}", last.1);
        let mut g = LowPass4::new(1.0, 1e-3).unwrap();
        g.step(0.0);
        let mut y = 0.0;
        for _ in 0..20_000 {
            y = g.step(2.0).0;
        }
        assert!((y - 2.0).abs() < 1e-9);
    }

    #[test]
    fn attenuates_at_the_corner_by_3_db() {
        let dt = 1e-4;
        let mut f = LowPass4::new(40.0, dt).unwrap();
        let w = 2.0 * std::f64::consts::PI * 40.0;
        let mut peak = 0.0_f64;
        for k in 0..100_000 {
            let y = f.step((w * k as f64 * dt).sin()).0;
            if k > 50_000 {
                peak = peak.max(y.abs());
            }
        }
        assert!(
            (peak - 0.5_f64.sqrt()).abs() < 0.01,
            "gain at corner {peak}"
        );
    }
}
