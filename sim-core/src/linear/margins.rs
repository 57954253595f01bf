//! Gain and phase margins with their crossover frequencies.
//!
//! Closed form for the rational part: |L(jω)|² = 1 is a polynomial equation
//! in ω² and Im(N(jω)·conj D(jω)) = 0 one in ω, both solved as companion
//! eigenvalues ([`Poly::roots`]) and polished by Newton steps on the exact
//! factored expressions. A pure delay leaves |L| unchanged, so gain
//! crossovers stay closed-form; its phase crossovers are bracketed on a
//! logarithmic grid of the continuous phase and refined by bisection.
//! With several crossovers the smallest margin is reported.

use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

use super::LinearError;
use super::poly::Poly;
use super::tf::TransferFunction;

/// Stability margins of an open loop L(s) (negative feedback).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Margins {
    /// −20·log10|L(jω_pc)|, dB; `None` if the phase never reaches −180° (infinite).
    pub gain_margin_db: Option<f64>,
    /// 180° + ∠L(jω_gc) wrapped to (−180°, 180°]; `None` without a gain crossover.
    pub phase_margin_deg: Option<f64>,
    /// ω where |L| = 1, rad/s.
    pub gain_crossover_rad_s: Option<f64>,
    /// ω where ∠L = −180° (mod 360°), rad/s.
    pub phase_crossover_rad_s: Option<f64>,
}

/// Margins of the loop `l`.
pub fn margins(l: &TransferFunction) -> Result<Margins, LinearError> {
    if !(l.gain.is_finite() && l.delay_s.is_finite() && l.delay_s >= 0.0) || l.gain == 0.0 {
        return Err(LinearError::Failed(format!(
            "loop gain {} / delay {} s not usable for margins",
            l.gain, l.delay_s
        )));
    }
    let gc = gain_crossovers(l)?;
    let pc = phase_crossovers(l)?;
    let pm = gc
        .iter()
        .map(|&w| (w, phase_margin_at(l, w)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let gm = pc
        .iter()
        .map(|&w| (w, -20.0 * l.log_magnitude(w).0 / std::f64::consts::LN_10))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    Ok(Margins {
        gain_margin_db: gm.map(|g| g.1),
        phase_margin_deg: pm.map(|p| p.1),
        gain_crossover_rad_s: pm.map(|p| p.0),
        phase_crossover_rad_s: gm.map(|g| g.0),
    })
}

/// 180° + ∠L(jω), wrapped to (−180°, 180°], degrees.
fn phase_margin_at(l: &TransferFunction, w: f64) -> f64 {
    let pm = l.phase(w).0 + PI;
    let wrapped = pm - TAU * ((pm + PI) / TAU).ceil() + TAU;
    wrapped.to_degrees()
}

/// All ω > 0 with |L(jω)| = 1.
pub fn gain_crossovers(l: &TransferFunction) -> Result<Vec<f64>, LinearError> {
    let num = l
        .zeros
        .iter()
        .fold(Poly::constant(l.gain * l.gain), |acc, r| {
            acc.mul(&r.magnitude_squared_poly())
        });
    let den = l.poles.iter().fold(Poly::constant(1.0), |acc, r| {
        acc.mul(&r.magnitude_squared_poly())
    });
    let roots = num.sub(&den).roots().ok_or_else(no_roots)?;
    let candidates = roots
        .iter()
        .filter(|r| r.re > 0.0 && r.im.abs() <= 1e-6 * r.re)
        .map(|r| r.re.sqrt());
    Ok(polish_all(candidates, |w| l.log_magnitude(w)))
}

/// All ω > 0 with ∠L(jω) = −180° (mod 360°).
pub fn phase_crossovers(l: &TransferFunction) -> Result<Vec<f64>, LinearError> {
    let level = |w: f64| {
        let (ph, d) = l.phase(w);
        let k = ((ph + PI) / TAU).round();
        (ph + PI - k * TAU, d)
    };
    if l.delay_s > 0.0 {
        return Ok(bracketed_phase_crossovers(l));
    }
    let (n, d) = l.polynomials();
    let (im, re) = cross_products(&n, &d);
    let roots = im.roots().ok_or_else(no_roots)?;
    let candidates: Vec<f64> = roots
        .iter()
        .filter(|r| r.re > 0.0 && r.im.abs() <= 1e-6 * r.re)
        .map(|r| r.re)
        // Im = 0 also where ∠L = 0°: keep the points with Re(L) < 0.
        .filter(|&w| re.eval_complex(w.into()).re < 0.0)
        .collect();
    Ok(polish_all(candidates.into_iter(), level))
}

/// Im and Re of N(jω)·conj(D(jω)) as real polynomials in ω; j^m is split
/// by m mod 4 so structurally zero coefficients are exactly zero.
fn cross_products(n: &Poly, d: &Poly) -> (Poly, Poly) {
    let len = n.coeffs.len() + d.coeffs.len() - 1;
    let (mut im, mut re) = (vec![0.0; len], vec![0.0; len]);
    for (i, a) in n.coeffs.iter().enumerate() {
        for (k, b) in d.coeffs.iter().enumerate() {
            // j^i·(−j)^k = (−1)^k·j^(i+k)
            let v = a * b * if k % 2 == 0 { 1.0 } else { -1.0 };
            match (i + k) % 4 {
                0 => re[i + k] += v,
                1 => im[i + k] += v,
                2 => re[i + k] -= v,
                _ => im[i + k] -= v,
            }
        }
    }
    (Poly::new(im), Poly::new(re))
}

/// Newton-polish candidate roots of `f` (value, derivative in ω) in the
/// variable ln ω, keep converged ones, sorted and de-duplicated.
fn polish_all(candidates: impl Iterator<Item = f64>, f: impl Fn(f64) -> (f64, f64)) -> Vec<f64> {
    let mut out: Vec<f64> = candidates.filter_map(|w| polish(w, &f)).collect();
    out.sort_by(f64::total_cmp);
    out.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs());
    out
}

fn polish(mut w: f64, f: &impl Fn(f64) -> (f64, f64)) -> Option<f64> {
    for _ in 0..50 {
        let (v, d) = f(w);
        if v.abs() < 1e-13 {
            break;
        }
        let step = v / (w * d);
        if !step.is_finite() {
            return None;
        }
        w *= (-step.clamp(-0.5, 0.5)).exp();
    }
    (w.is_finite() && f(w).0.abs() < 1e-8).then_some(w)
}

/// Phase crossovers with a delay: walk a logarithmic grid whose step keeps
/// the delay's phase change per step ≤ 0.3 rad, bracket each −180° − k·360°
/// level and bisect. The walk ends one decade past the largest root, beyond
/// which |L| only falls (the loops here are strictly proper).
fn bracketed_phase_crossovers(l: &TransferFunction) -> Vec<f64> {
    let mags = l.root_magnitudes();
    let lo = mags.iter().copied().fold(1.0 / l.delay_s, f64::min) * 1e-3;
    let hi = mags.iter().copied().fold(1.0 / l.delay_s, f64::max) * 10.0;
    let phase = |w: f64| l.phase(w).0;
    let mut out = Vec::new();
    let (mut w0, mut p0) = (lo, phase(lo));
    while w0 < hi {
        let w1 = w0 * (0.3 / (1.0 + w0 * l.delay_s)).min(0.01).exp();
        let p1 = phase(w1);
        // levels −π − 2πk strictly between the two phases
        let (a, b) = (p0.min(p1), p0.max(p1));
        let mut k = ((-PI - b) / TAU).ceil();
        while -PI - k * TAU >= a {
            out.push(bisect(&phase, w0, w1, -PI - k * TAU));
            k += 1.0;
        }
        (w0, p0) = (w1, p1);
    }
    out
}

fn bisect(f: &impl Fn(f64) -> f64, mut a: f64, mut b: f64, level: f64) -> f64 {
    let fa = f(a) - level;
    for _ in 0..80 {
        let m = 0.5 * (a + b);
        if (f(m) - level).signum() == fa.signum() {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

fn no_roots() -> LinearError {
    LinearError::Failed("polynomial root finding did not converge".into())
}
