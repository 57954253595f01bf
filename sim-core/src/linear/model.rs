//! Operating-point linearisation of the drive (seed section 2.7): the
//! coefficients K_q, K_qp (2.87), (2.88), Λ and C_Ll (2.84), (2.91), the
//! state matrices A, B (2.92), the characteristics ω_n, ζ_s, K_s (2.95),
//! (2.96) and the AGC-compensated variant (3.40).

use nalgebra::{Complex, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::LinearError;
use super::facts;
use super::tf::{Root, TransferFunction};
use crate::params::PlantParams;

/// Small-signal spool opening of the operating point beyond the overlap
/// (SPEC §7.1: x_v0 = ±0.01, least damping, section 2.7).
pub const DEFAULT_OPENING: f64 = 0.01;

/// Direction of motion at the operating point (selects the branch of (2.87)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// x_v > 0, extension.
    Positive,
    /// x_v < 0, retraction.
    Negative,
}

impl Direction {
    /// Both directions, positive first.
    pub const BOTH: [Direction; 2] = [Direction::Positive, Direction::Negative];

    /// +1 or −1.
    pub fn sign(self) -> f64 {
        match self {
            Self::Positive => 1.0,
            Self::Negative => -1.0,
        }
    }
}

/// Which valve flow gain enters K_q.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum FlowGainBasis {
    /// The local slope of the flow curve at the operating opening (a true linearisation).
    #[default]
    Local,
    /// The highest slope of the flow curve (seed 2.9: K_f± of progressive valves).
    Highest,
}

/// The linearised drive at one operating point; everything SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinearModel {
    /// Piston position x_P0, m.
    pub x_m: f64,
    pub direction: Direction,
    /// Signed spool opening x_v0 (beyond any overlap).
    pub x_v0: f64,
    /// Static load pressure P_L0 = F_g / A_A holding the load, Pa.
    pub p_l0_pa: f64,
    /// Chamber pressures of steady motion from (2.72), Pa.
    pub p_a0_pa: f64,
    pub p_b0_pa: f64,
    /// Flow gain K_q (2.87), m³/s per unit opening.
    pub k_q: f64,
    /// Flow-pressure coefficient K_qp (2.88), m³/s/Pa.
    pub k_qp: f64,
    /// Reduced cross-port leakage C_Ll, m³/s/Pa (2.84) with external leakage folded in.
    pub c_ll: f64,
    /// Hydraulic capacitance factor Λ, Pa/m³ (2.91).
    pub lambda: f64,
    /// Equivalent mass, kg, viscous coefficient B_v, N·s/m, area A_A, m².
    pub mass_kg: f64,
    pub b_v: f64,
    pub area_a_m2: f64,
}

/// ω_n, ζ_s, K_s of the standard form (2.94).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Characteristics {
    pub omega_n_rad_s: f64,
    pub zeta: f64,
    /// Velocity gain, m/s per unit input (2.96).
    pub k_s_m_s: f64,
}

/// Linearise at position `x_m`, moving in `direction`, with opening
/// `opening` (> 0) beyond the overlap (use [`DEFAULT_OPENING`]).
pub fn linearize(
    p: &PlantParams,
    x_m: f64,
    direction: Direction,
    opening: f64,
    basis: FlowGainBasis,
) -> Result<LinearModel, LinearError> {
    check_position(p, x_m)?;
    let c = &p.cylinder;
    let mu = facts::mu(c);
    let sigma = p.valve.sigma;
    let (ps, pt) = (
        facts::supply_pressure(&p.supply),
        facts::tank_pressure(&p.supply),
    );
    let fg = facts::gravity_force(&p.load, x_m);
    let p_l0 = fg / c.area_a_m2;
    let den = sigma * sigma + mu.powi(3);
    let (p_a0, p_b0, root_arg) = steady_pressures(direction, ps, pt, p_l0, sigma, mu);
    if root_arg <= 0.0 {
        return Err(LinearError::Infeasible(format!(
            "supply pressure {ps:.4e} Pa cannot move a load pressure of {p_l0:.4e} Pa in the {direction:?} direction"
        )));
    }
    let curve = &p.valve.flow_curve;
    let u0 = facts::deadband(curve) + opening;
    let slope = match basis {
        FlowGainBasis::Local => facts::flow_slope(curve, u0),
        FlowGainBasis::Highest => facts::max_flow_slope(curve),
    };
    let k0 = sigma * p.valve.k_va / den.sqrt();
    // (2.87) with K_vA·x_v → K_vA·f(x_v): the derivative brings in f'(x_v0).
    let k_q = k0 * slope * root_arg.sqrt();
    // (2.88): ∂Q_A/∂P_L = ∓K_vA f(x_v0)/(2√·); positive in both directions.
    let k_qp = k0 * facts::flow_fraction(curve, u0) / (2.0 * root_arg.sqrt());
    let (lambda, c_ll) = capacitance_and_leakage(p, x_m, p_a0, p_b0)?;
    let mass_kg = facts::equivalent_mass(&p.load, x_m);
    // Viscous friction acts on the piston directly (friction_scale only
    // converts the boom's joint Coulomb/Stribeck torques).
    let b_v = p.friction.viscous_ns_m;
    Ok(LinearModel {
        x_m,
        direction,
        x_v0: direction.sign() * u0,
        p_l0_pa: p_l0,
        p_a0_pa: p_a0,
        p_b0_pa: p_b0,
        k_q,
        k_qp,
        c_ll,
        lambda,
        mass_kg,
        b_v,
        area_a_m2: c.area_a_m2,
    })
}

fn check_position(p: &PlantParams, x_m: f64) -> Result<(), LinearError> {
    let stroke = p.cylinder.stroke_m;
    if x_m.is_finite() && (0.0..=stroke).contains(&x_m) {
        Ok(())
    } else {
        Err(LinearError::Infeasible(format!(
            "operating position {x_m} m outside the stroke 0 … {stroke} m"
        )))
    }
}

/// Chamber pressures of steady motion (2.72) and the argument of the root
/// in (2.77) for the given direction.
fn steady_pressures(
    d: Direction,
    ps: f64,
    pt: f64,
    pl: f64,
    sigma: f64,
    mu: f64,
) -> (f64, f64, f64) {
    let (s2, m2, m3) = (sigma * sigma, mu * mu, mu.powi(3));
    let den = s2 + m3;
    match d {
        Direction::Positive => (
            (m3 * ps + s2 * pl + mu * s2 * pt) / den,
            (m2 * ps - m2 * pl + s2 * pt) / den,
            ps - pl - mu * pt,
        ),
        // Same continuity argument with P→B and A→T (derived like (2.72)).
        Direction::Negative => (
            (s2 * pl + mu * s2 * ps + m3 * pt) / den,
            (s2 * ps - m2 * pl + m2 * pt) / den,
            mu * ps + pl - pt,
        ),
    }
}

/// Λ of (2.91) and C_Ll of (2.84), generalised to different bulk moduli in
/// the two chambers (β_A at P_A0, β_B at P_B0) and to external leakage;
/// both reduce to the seed's expressions for β_A = β_B and no external leakage.
/// Small-signal chamber pressures follow p_L along (2.72):
/// dP_A = σ²/(σ²+μ³)·dp_L, dP_B = −μ²/(σ²+μ³)·dp_L.
fn capacitance_and_leakage(
    p: &PlantParams,
    x_m: f64,
    p_a0: f64,
    p_b0: f64,
) -> Result<(f64, f64), LinearError> {
    let c = &p.cylinder;
    let (va, vb) = (facts::volume_a(c, x_m), facts::volume_b(c, x_m));
    if va <= 0.0 || vb <= 0.0 {
        return Err(LinearError::Infeasible(format!(
            "chamber volume not positive at x = {x_m} m (V_A = {va:.3e}, V_B = {vb:.3e} m³)"
        )));
    }
    let mu = facts::mu(c);
    let sigma = p.valve.sigma;
    let ga = facts::bulk_modulus(&p.fluid, p_a0) / va;
    let gb = facts::bulk_modulus(&p.fluid, p_b0) / vb;
    let lambda = ga + mu * mu * gb;
    let (s2, m3) = (sigma * sigma, mu.powi(3));
    let l = &p.leakage;
    let leak = (ga + mu * gb) * l.cross_port_m3_s_pa * (s2 + mu * mu)
        + ga * l.external_a_m3_s_pa * s2
        + gb * l.external_b_m3_s_pa * m3;
    Ok((lambda, leak / (lambda * (s2 + m3))))
}

impl LinearModel {
    /// K_qp + C_Ll, the total flow-pressure coefficient.
    fn k_total(&self) -> f64 {
        self.k_qp + self.c_ll
    }

    /// State matrices of (2.92), state (x_P, ẋ_P, p_L), input x_v.
    pub fn state_space(&self) -> (Matrix3<f64>, Vector3<f64>) {
        let (m, l, a) = (self.mass_kg, self.lambda, self.area_a_m2);
        #[rustfmt::skip]
        let am = Matrix3::new(
            0.0, 1.0, 0.0,
            0.0, -self.b_v / m, a / m,
            0.0, -l * a, -l * self.k_total(),
        );
        (am, Vector3::new(0.0, 0.0, l * self.k_q))
    }

    /// ω_n, ζ_s, K_s by (2.95), (2.96) (and (3.40) for a compensated model).
    pub fn characteristics(&self) -> Characteristics {
        let (m, l, a, b, k) = (
            self.mass_kg,
            self.lambda,
            self.area_a_m2,
            self.b_v,
            self.k_total(),
        );
        let stiff = a * a + b * k;
        Characteristics {
            omega_n_rad_s: (l * stiff / m).sqrt(),
            zeta: 0.5 * (l * m * k + b) / (l * m * stiff).sqrt(),
            k_s_m_s: a * self.k_q / stiff,
        }
    }

    /// The ideally compensated drive of (3.40): u_v = ū/Ĝ with Ĝ = G makes
    /// the flow A_A·ū independent of p_L, i.e. K_q → A_A (input ū in m/s) and K_qp → 0.
    pub fn compensated(&self) -> LinearModel {
        LinearModel {
            k_q: self.area_a_m2,
            k_qp: 0.0,
            ..*self
        }
    }

    /// H1(s) = X_P(s)/X_v(s) of (2.93), (2.94): K_s·ω_n²/(s·(s² + 2ζω_n s + ω_n²)).
    pub fn h1(&self) -> TransferFunction {
        let ch = self.characteristics();
        let mut poles = vec![Root::Real(0.0)];
        poles.extend(Root::quadratic(ch.omega_n_rad_s, ch.zeta));
        TransferFunction::new(ch.k_s_m_s * ch.omega_n_rad_s.powi(2), vec![], poles)
    }

    /// H1(jω) straight from the state space, C·(jωI − A)⁻¹·B (first row):
    /// an independent route used to check [`Self::h1`].
    pub fn h1_from_state_space(&self, omega: f64) -> Option<Complex<f64>> {
        let (a, b) = self.state_space();
        let jw = Matrix3::from_diagonal_element(Complex::new(0.0, omega));
        let m = jw - a.map(|v| Complex::new(v, 0.0));
        let x = m.lu().solve(&b.map(|v| Complex::new(v, 0.0)))?;
        Some(x[0])
    }
}
