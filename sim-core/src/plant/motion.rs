//! Piston motion (2.53): friction (2.54) and stiff end stops (SPEC §3.4).

use crate::params::FrictionParams;

/// End-stop natural frequency with the load's own mass, rad/s. The stop
/// stiffness is k = M_eq·ω², so its penetration under the full hydraulic
/// force stays well below a millimetre for any valid load while the
/// integrator never sees anything faster than this (documented in docs/model.md).
pub const STOP_OMEGA_RAD_S: f64 = 1000.0;
/// End-stop damping ratio.
pub const STOP_ZETA: f64 = 0.7;

/// F_f(v) = B_V·v + s·(F_C + F_S·exp(−|v|/c_f1))·tanh(c_f2·v), N, where
/// s = friction scale of the load (1/d_τ for a boom's joint torques).
#[inline]
pub fn friction_force(f: &FrictionParams, scale: f64, v: f64) -> f64 {
    let stribeck = if f.stribeck_n > 0.0 && f.stribeck_velocity_m_s > 0.0 {
        f.stribeck_n * (-v.abs() / f.stribeck_velocity_m_s).exp()
    } else {
        0.0
    };
    let dry = if f.coulomb_n > 0.0 || stribeck > 0.0 {
        scale * (f.coulomb_n + stribeck) * tanh(f.tanh_gain_s_m * v)
    } else {
        0.0
    };
    f.viscous_ns_m * v + dry
}

/// [`friction_force`] (same bits) and ∂F_f/∂v, N·s/m, at once, sharing the
/// exp and tanh (the exponential step needs both at every stage). The slope
/// is the friction's part of the velocity Jacobian that the exponential
/// step integrates exactly,
/// B_V + s·[(F_C + F_S·e)·c_f2·sech²(c_f2·v) − F_S/c_f1·e·|tanh(c_f2·v)|]
/// with e = exp(−|v|/c_f1) (the Stribeck term's slope is negative). Any
/// value is a valid linear part (the remainder takes the rest), so its
/// terms are dropped where they are below 1e−15 of F_S/c_f1 (e at
/// |v| > 35·c_f1) or exactly zero (sech² where tanh is ±1).
#[inline]
pub fn friction_force_and_slope(f: &FrictionParams, scale: f64, v: f64) -> (f64, f64) {
    let has_stribeck = f.stribeck_n > 0.0 && f.stribeck_velocity_m_s > 0.0;
    let r = v.abs() / f.stribeck_velocity_m_s;
    // exp(−|v|/c_f1): the force keeps it at any |v|, the slope drops it
    // beyond 35·c_f1.
    let ex = if has_stribeck { (-r).exp() } else { 0.0 };
    let x = f.tanh_gain_s_m * v;
    let th = tanh(x);
    let stribeck = f.stribeck_n * ex;
    let dry = if f.coulomb_n > 0.0 || stribeck > 0.0 {
        scale * (f.coulomb_n + stribeck) * th
    } else {
        0.0
    };
    let e = if has_stribeck && r < 35.0 { ex } else { 0.0 };
    let sech2 = if x.abs() >= 22.0 { 0.0 } else { 1.0 - th * th };
    let level = scale * (f.coulomb_n + f.stribeck_n * e);
    let stribeck_slope = if e > 0.0 {
        scale * f.stribeck_n * e / f.stribeck_velocity_m_s * th.abs()
    } else {
        0.0
    };
    (
        f.viscous_ns_m * v + dry,
        f.viscous_ns_m + level * f.tanh_gain_s_m * sech2 - stribeck_slope,
    )
}

/// tanh with its saturated range answered without the libm call: for
/// |x| ≥ 22 (|v| ≥ 11 mm/s at c_f2 = 2000 s/m) tanh(x) = ±(1 − 2·e^(−2|x|)),
/// within 1e−19 of ±1, rounds to exactly ±1 — what libm returns there —
/// so the friction keeps its bits while a moving piston skips the call.
#[inline]
fn tanh(x: f64) -> f64 {
    if x.abs() >= 22.0 {
        1.0f64.copysign(x)
    } else {
        x.tanh()
    }
}

/// Largest |∂F_f/∂v| (at v = 0), N·s/m, for the stiffness guard.
pub fn friction_stiffness(f: &FrictionParams, scale: f64) -> f64 {
    f.viscous_ns_m + scale * (f.coulomb_n + f.stribeck_n) * f.tanh_gain_s_m
}

/// End-stop force pushing towards extension (positive) at x < 0, towards
/// retraction (negative) at x > stroke; a compression-only spring–damper.
#[inline]
pub fn stop_force(x: f64, v: f64, stroke: f64, mass: f64) -> f64 {
    if x >= 0.0 && x <= stroke {
        return 0.0;
    }
    let k = mass * STOP_OMEGA_RAD_S * STOP_OMEGA_RAD_S;
    let c = 2.0 * STOP_ZETA * mass * STOP_OMEGA_RAD_S;
    if x < 0.0 {
        (k * -x - c * v).max(0.0)
    } else {
        -(k * (x - stroke) + c * v).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The slope of the exponential step is the derivative of the force
    /// (central difference), through standstill, pre-sliding and sliding.
    #[test]
    fn slope_is_the_derivative_of_the_force() {
        let presets = [
            FrictionParams {
                viscous_ns_m: 30129.0,
                coulomb_n: 2045.0,
                stribeck_n: 174.0,
                stribeck_velocity_m_s: 1e-3,
                tanh_gain_s_m: 2000.0,
            },
            FrictionParams {
                viscous_ns_m: 114173.0,
                coulomb_n: 500.0,
                stribeck_n: 0.0,
                stribeck_velocity_m_s: 0.0,
                tanh_gain_s_m: 2000.0,
            },
        ];
        for f in &presets {
            for i in -400..=400 {
                let v = i as f64 * 5e-5 + 1e-7;
                let slope = friction_force_and_slope(f, 1.3, v).1;
                let dv = 1e-9;
                let num =
                    (friction_force(f, 1.3, v + dv) - friction_force(f, 1.3, v - dv)) / (2.0 * dv);
                assert!(
                    (slope - num).abs() <= 1e-4 * num.abs().max(f.viscous_ns_m),
                    "v = {v}: {slope} vs {num}"
                );
            }
        }
        let f = &presets[0];
        assert_eq!(
            friction_force_and_slope(f, 1.0, 0.0).1,
            friction_stiffness(f, 1.0)
        );
        // The shared evaluation's force has the bits of friction_force,
        // through the tanh's saturation and the Stribeck cut-off at 35·c_f1.
        let no_stribeck = FrictionParams {
            stribeck_n: 174.0,
            stribeck_velocity_m_s: 0.0,
            ..presets[0]
        };
        for f in presets.iter().chain([&no_stribeck]) {
            for i in -2000..=2000 {
                let v = i as f64 * 3.3e-5 * (1.0 + (i as f64).abs() * 1e-3);
                let force = friction_force_and_slope(f, 1.3, v).0;
                assert_eq!(
                    force.to_bits(),
                    friction_force(f, 1.3, v).to_bits(),
                    "v = {v}"
                );
            }
        }
    }
}
