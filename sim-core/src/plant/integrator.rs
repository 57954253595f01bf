//! Fixed-step classical Runge–Kutta (RK4) on a small fixed-size state, the
//! scheme of Simulink's ode4 (see ECOSYSTEM.md on why no ODE crate).

/// One RK4 step of size `h` from `(t, y)` for ẏ = f(t, y).
#[inline]
pub fn rk4_step<const N: usize>(
    f: &impl Fn(f64, &[f64; N]) -> [f64; N],
    t: f64,
    y: &[f64; N],
    h: f64,
) -> [f64; N] {
    let k1 = f(t, y);
    let k2 = f(t + 0.5 * h, &axpy(y, 0.5 * h, &k1));
    let k3 = f(t + 0.5 * h, &axpy(y, 0.5 * h, &k2));
    let k4 = f(t + h, &axpy(y, h, &k3));
    let mut out = *y;
    for i in 0..N {
        out[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    out
}

#[inline]
fn axpy<const N: usize>(y: &[f64; N], a: f64, k: &[f64; N]) -> [f64; N] {
    let mut out = *y;
    for i in 0..N {
        out[i] += a * k[i];
    }
    out
}

/// φ1(z) … φ4(z) with φ_k(z) = Σ_j z^j/(j+k)! (φ0 = e^z): the series for
/// |z| < 1 (20 terms, below 1 ulp), the recursion φ_(k+1) = (φ_k − 1/k!)/z
/// else (it loses under a digit for |z| ≥ 1).
fn phi14(z: f64) -> [f64; 4] {
    if z.abs() < 1.0 {
        // φ_k(z) = Σ_{j<16} z^j/(j+k)! by Horner on constant coefficients
        // (the first term left out is below 1e−14 of φ_k for |z| < 1).
        let mut p = [0.0; 4];
        for j in (0..16).rev() {
            for (k, pk) in p.iter_mut().enumerate() {
                *pk = *pk * z + INV_FACT[j + k + 1];
            }
        }
        p
    } else {
        let p1 = z.exp_m1() / z;
        let p2 = (p1 - 1.0) / z;
        let p3 = (p2 - 0.5) / z;
        let p4 = (p3 - 1.0 / 6.0) / z;
        [p1, p2, p3, p4]
    }
}

/// 1/n! for n = 0 … 20.
const INV_FACT: [f64; 21] = {
    let mut t = [1.0; 21];
    let mut n = 1;
    while n < 21 {
        t[n] = t[n - 1] / n as f64;
        n += 1;
    }
    t
};

/// The linear part L of an exponential step: ẏ_j = −a·y_j (the stiff
/// component) and ẏ_q = e_q·y_j for the components that integrate it
/// (position, chamber pressures); every other entry of L is zero.
#[derive(Debug, Clone, Copy)]
pub struct StiffPart<const K: usize> {
    pub j: usize,
    pub a: f64,
    pub q: [(usize, f64); K],
}

/// One exponential RK4 step (Cox & Matthews 2002, "ETDRK4") of size `h`
/// for ẏ = L·y + N(t, y) with N = f − L·y and L from [`StiffPart`] (`a` is
/// taken from the scalar `f` returns at y: the friction's rate there).
///
/// φ-functions of L: for M = h·L restricted to (y_q, y_j),
/// M = [[0, h·e_q], [0, z]] with z = −a·h, ψ(M) = [[ψ(0), h·e_q·(ψ(z) −
/// ψ(0))/z], [0, ψ(z)]], and (φ_k(z) − φ_k(0))/z = φ_(k+1)(z): only
/// scalars. The part L·y is integrated exactly, the remainder N by the
/// method's quadrature; components outside L see exactly classical RK4
/// (ETDRK4's weights at L = 0), so the step is fourth order for any a.
/// Returns the new state and the largest |rate − a| over the stages
/// (h times it is the stiffness left in N, which the caller bounds).
#[inline]
pub fn etd_rk4_step<const N: usize, const K: usize>(
    f: &impl Fn(f64, &[f64; N]) -> ([f64; N], f64),
    t: f64,
    y: &[f64; N],
    h: f64,
    part: impl FnOnce(f64) -> StiffPart<K>,
) -> ([f64; N], f64) {
    let (mut k1, r1) = f(t, y);
    let hh = 0.5 * h;
    if (r1 * h).abs() < EXP_MIN_H_RATE {
        // Classical RK4 from the same first stage: as accurate here and
        // without the φ-functions' cost (a moving piston, axis 2).
        let (k2, r2) = f(t + hh, &axpy(y, hh, &k1));
        let (k3, r3) = f(t + hh, &axpy(y, hh, &k2));
        let (k4, r4) = f(t + h, &axpy(y, h, &k3));
        let mut out = *y;
        for i in 0..N {
            out[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        let dr = (r2 - r1).abs().max((r3 - r1).abs()).max((r4 - r1).abs());
        return (out, dr);
    }
    let sp = part(r1);
    let j = sp.j;
    let z = -sp.a * h;
    let e2 = (0.5 * z).exp();
    let e1 = e2 * e2;
    let p = phi14(z);
    let ph = phi14(0.5 * z);
    // Remainder N = f − L·y at a state.
    let remainder = |k: &mut [f64; N], s: &[f64; N]| {
        k[j] += sp.a * s[j];
        for &(i, e) in &sp.q {
            k[i] -= e * s[j];
        }
    };
    // Half-step stage from `base` with forcing `w`:
    // e^(hL/2)·base + h/2·φ1(hL/2)·w; other components base + h/2·w.
    let stage = |base: &[f64; N], w: &[f64; N]| {
        let mut s = axpy(base, hh, w);
        s[j] = e2 * base[j] + hh * ph[0] * w[j];
        for &(i, e) in &sp.q {
            s[i] += hh * e * (ph[0] * base[j] + hh * ph[1] * w[j]);
        }
        s
    };
    remainder(&mut k1, y);
    let a = stage(y, &k1);
    let (mut k2, r2) = f(t + hh, &a);
    remainder(&mut k2, &a);
    let b = stage(y, &k2);
    let (mut k3, r3) = f(t + hh, &b);
    remainder(&mut k3, &b);

    // Fourth stage: RK4's y + h·k3 outside L; inside, Cox–Matthews'
    // e^(hL/2)·a + h/2·φ1(hL/2)·(2·N3 − N1).
    let mut c = axpy(y, h, &k3);
    let wj = 2.0 * k3[j] - k1[j];
    c[j] = e2 * a[j] + hh * ph[0] * wj;
    for &(i, e) in &sp.q {
        let wi = 2.0 * k3[i] - k1[i];
        c[i] = a[i] + hh * wi + hh * e * (ph[0] * a[j] + hh * ph[1] * wj);
    }
    let (mut k4, r4) = f(t + h, &c);
    remainder(&mut k4, &c);

    let mut out = *y;
    for i in 0..N {
        out[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    // b1 = φ1 − 3φ2 + 4φ3, b2 = b3 = 2φ2 − 4φ3, b4 = 4φ3 − φ2, and their
    // divided differences (b(z) − b(0))/z with φ_(k+1) for φ_k.
    let (b1, b2, b4) = (
        p[0] - 3.0 * p[1] + 4.0 * p[2],
        2.0 * p[1] - 4.0 * p[2],
        4.0 * p[2] - p[1],
    );
    let (d1, d2, d4) = (
        p[1] - 3.0 * p[2] + 4.0 * p[3],
        2.0 * p[2] - 4.0 * p[3],
        4.0 * p[3] - p[2],
    );
    let nj = (k1[j], k2[j] + k3[j], k4[j]);
    out[j] = e1 * y[j] + h * (b1 * nj.0 + b2 * nj.1 + b4 * nj.2);
    for &(i, e) in &sp.q {
        out[i] += h * e * (p[0] * y[j] + h * (d1 * nj.0 + d2 * nj.1 + d4 * nj.2));
    }
    let dr = (r2 - r1).abs().max((r3 - r1).abs()).max((r4 - r1).abs());
    (out, dr)
}

/// Largest h·|rate − a| accepted in an exponential substep, where a is the
/// friction's rate at its start and rate that at its stages: the stiffness
/// left in the remainder N. RK4-stable up to 2.78; at 0.03 the breakaway
/// steps (the tanh's slope falling from its peak to B_V/M within a
/// millisecond) are split, which cut the error of a smooth TC3 variant
/// 14× for 8 % more work (docs/model.md, Performance).
pub const EXP_REMAINDER_H_RATE: f64 = 0.03;

/// Below this h·|a| the exponential step is classical RK4 (the linear
/// part's RK4 error, (h·a)⁵/120 relative, is then below 1e−12).
pub const EXP_MIN_H_RATE: f64 = 0.01;

/// Stability bound of RK4 used by the stiffness guard: h·|λ| ≤ this.
/// RK4's stability region reaches 2.78 on the negative real axis and 2.83
/// on the imaginary axis; 2.0 leaves margin for the estimate's error.
pub const RK4_STABLE_H_LAMBDA: f64 = 2.0;

#[cfg(test)]
mod tests {
    use super::*;

    /// RK4 is fourth order: halving h divides the error of ẏ = −y by ≈ 16.
    #[test]
    fn fourth_order_convergence_on_exponential_decay() {
        let f = |_t: f64, y: &[f64; 1]| [-y[0]];
        let err = |n: usize| {
            let h = 1.0 / n as f64;
            let mut y = [1.0];
            for i in 0..n {
                y = rk4_step(&f, i as f64 * h, &y, h);
            }
            (y[0] - (-1.0f64).exp()).abs()
        };
        let ratio = err(10) / err(20);
        assert!((ratio - 16.0).abs() < 1.5, "ratio {ratio}");
    }

    /// φ1…φ4 by a 40-term series (converges for every z).
    fn phi_reference(z: f64) -> [f64; 4] {
        let mut out = [0.0; 4];
        for (k, o) in out.iter_mut().enumerate() {
            let mut term = INV_FACT[k + 1];
            for j in 0..40 {
                *o += term;
                term *= z / (j + k + 2) as f64;
            }
        }
        out
    }

    /// Both branches of `phi14` (series below |z| = 1, recursion above)
    /// agree with the long series to 1e−13 relative, also at the switch.
    #[test]
    fn phi_functions_match_their_series() {
        for z in [
            -3.0, -1.5, -1.0001, -1.0, -0.9999, -0.5, -1e-3, -1e-9, 0.0, 1e-6, 0.3, 0.9999, 1.0,
            2.0,
        ] {
            let (a, b) = (phi14(z), phi_reference(z));
            for k in 0..4 {
                assert!(
                    (a[k] - b[k]).abs() <= 1e-13 * b[k].abs(),
                    "φ{} at {z}: {} vs {}",
                    k + 1,
                    a[k],
                    b[k]
                );
            }
        }
    }

    /// v̇ = −a·v + N(t, v, x), ẋ = v with a nonlinear, time-dependent N:
    /// the exponential step is fourth order (halving h divides the error
    /// by ≈ 16; measured 15.8 at a = 2, h = 1/32 and 15.5 at a = 40,
    /// h = 1/64). At h·a = 2.5 … 5 the ratio is 10.7 … 6.1: the stiff
    /// order reduction of this method (Hochbruck & Ostermann 2005), which
    /// is why TC3's breakaway steps are split (`EXP_REMAINDER_H_RATE`).
    #[test]
    fn exponential_step_is_fourth_order() {
        for (a, n) in [(2.0, 32), (40.0, 64)] {
            let f = |t: f64, y: &[f64; 2]| {
                let n = (3.0 * t).cos() - 0.5 * y[0] * y[0] + 0.2 * y[1];
                ([-a * y[0] + n, y[0]], a)
            };
            let part = |r: f64| StiffPart {
                j: 0,
                a: r,
                q: [(1, 1.0)],
            };
            let solve = |n: usize| {
                let h = 1.0 / n as f64;
                let mut y = [0.3, -0.1];
                for i in 0..n {
                    y = etd_rk4_step(&f, i as f64 * h, &y, h, part).0;
                }
                y
            };
            let exact = solve(4096);
            let err = |n: usize| {
                let y = solve(n);
                (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs())
            };
            let ratio = err(n) / err(2 * n);
            assert!((ratio - 16.0).abs() < 1.5, "a = {a}: ratio {ratio}");
        }
    }

    /// Stiff and stable: v̇ = −a·(v − g(t)) + ġ(t), ẋ = v with h·a = 100
    /// (RK4 would grow by ~4e6 per step) stays on the slow solution v = g,
    /// x = ∫g, from an initial state off it (the stick phase of the
    /// friction, where v relaxes to the force balance within 1/a).
    #[test]
    fn exponential_step_is_stable_and_accurate_when_stiff() {
        let a = 1.0e5;
        let g = |t: f64| 1e-4 * (5.0 * t).sin();
        let dg = |t: f64| 5e-4 * (5.0 * t).cos();
        let f = |t: f64, y: &[f64; 2]| ([-a * (y[0] - g(t)) + dg(t), y[0]], a);
        let part = |r: f64| StiffPart {
            j: 0,
            a: r,
            q: [(1, 1.0)],
        };
        let h = 1e-3;
        let mut y = [3e-4, 0.0];
        for i in 0..2000 {
            y = etd_rk4_step(&f, i as f64 * h, &y, h, part).0;
        }
        let t: f64 = 2.0;
        let x_exact = 1e-4 * (1.0 - (5.0 * t).cos()) / 5.0 + 3e-4 / a;
        assert!((y[0] - g(t)).abs() < 1e-12, "v {} vs {}", y[0], g(t));
        assert!((y[1] - x_exact).abs() < 1e-12, "x {} vs {x_exact}", y[1]);
    }
}
