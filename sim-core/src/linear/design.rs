//! Automatic design of the "best industrial practice" PI (seed 2.9, SPEC
//! §4.2): GM 8–9 dB, PM 75–85° at the critical operating position, K_f±
//! from the direction-dependent velocity gains taken at the highest flow
//! gain of the valve. The same search designs the PI-AGC on the
//! compensated drive (3.40).
//!
//! With C(s) = K_p·(s + r)/s (r = K_i/K_p) the phase crossover does not
//! depend on K_p, so for each r, K_p follows in closed form from the
//! target gain margin; r is then bisected (in ln r) for the target phase
//! margin, which falls monotonically as r grows. Targets: GM 8.5 dB and
//! PM 80° (the middles of the box); when delay or damping make PM ≥ 75° + 5°
//! (5° reserved for the integrator) unreachable at 8.5 dB, the smallest GM
//! that reaches it is used instead and the design is flagged `meets_spec = false`.

use serde::{Deserialize, Serialize};

use super::LinearError;
use super::loops::{LoopOptions, pi_tf, plant_path};
use super::margins::{Margins, margins};
use super::model::{DEFAULT_OPENING, Direction, FlowGainBasis, linearize};
use super::scan::critical_position;
use super::tf::TransferFunction;
use crate::control::{Compensator, ControllerConfig};
use crate::params::PlantParams;

/// The margin box of the design (seed 2.9: "GM = 8–9 dB, PM = 75–85°").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MarginSpec {
    pub gain_margin_db: (f64, f64),
    pub phase_margin_deg: (f64, f64),
}

impl Default for MarginSpec {
    fn default() -> Self {
        Self {
            gain_margin_db: (8.0, 9.0),
            phase_margin_deg: (75.0, 85.0),
        }
    }
}

impl MarginSpec {
    /// Whether margins lie in the box.
    pub fn contains(&self, m: &Margins) -> bool {
        let inside = |v: Option<f64>, (lo, hi): (f64, f64)| v.is_some_and(|v| v >= lo && v <= hi);
        inside(m.gain_margin_db, self.gain_margin_db)
            && inside(m.phase_margin_deg, self.phase_margin_deg)
    }
}

/// Margins of one direction of motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct DirectionalMargins {
    pub direction: Direction,
    pub margins: Margins,
}

/// A designed PI (benchmark or PI-AGC).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct PiDesign {
    pub kp: f64,
    pub ki: f64,
    /// K_f± of the benchmark (m/s per unit input); 1 for the PI-AGC.
    pub kf_pos: f64,
    pub kf_neg: f64,
    pub integral_window_m: f64,
    /// Position the design was made at (the critical position), m.
    pub design_position_m: f64,
    pub margins: Vec<DirectionalMargins>,
    /// Whether the worst-case margins (smallest GM, smallest PM over the two
    /// directions) lie in the spec box; the other direction has more margin.
    pub meets_spec: bool,
    pub options: LoopOptions,
    /// Flow gain K_f± were taken from (benchmark PI only; `local` for the PI-AGC).
    pub kf_basis: FlowGainBasis,
}

impl PiDesign {
    /// As the benchmark controller of the scenario format.
    pub fn pi_config(&self) -> ControllerConfig {
        ControllerConfig::Pi {
            kp: self.kp,
            ki: self.ki,
            kf_pos: self.kf_pos,
            kf_neg: self.kf_neg,
            integral_window_m: self.integral_window_m,
        }
    }

    /// As a PI-AGC with the same K_p, K_i.
    pub fn pi_agc_config(&self) -> ControllerConfig {
        ControllerConfig::PiAgc {
            kp: self.kp,
            ki: self.ki,
            integral_window_m: self.integral_window_m,
            compensator: Compensator::Agc,
            adaptation: None,
        }
    }
}

/// Design the benchmark PI (2.100) for `p`, K_f± from the small-signal
/// velocity gain K_s± at the design position.
///
/// Why not the steepest slope of the flow curve (the seed's wording in 2.9,
/// `FlowGainBasis::Highest`)? K_f is a *feed-forward* gain, u = ẋ_R/K_f: it
/// must match the velocity per unit command over the opening the program
/// uses. On a progressive curve the steepest local slope, at full opening,
/// is several times the velocity gain at any smaller opening (4.9× on the
/// axis-3 preset), so the feed forward under-drives by that factor and the
/// benchmark lags by tens of millimetres on TC3 (measured: 80 mm max error
/// in the verify step). The small-signal gain reproduces the seed's own
/// Table A.6 K_f± (0.34/0.27 = Table 2.2's K_s±), which is what the bench's
/// benchmark actually ran with.
pub fn design_pi(
    p: &PlantParams,
    opts: &LoopOptions,
    spec: &MarginSpec,
    integral_window_m: f64,
) -> Result<PiDesign, LinearError> {
    design_pi_with_basis(p, opts, spec, integral_window_m, FlowGainBasis::Local)
}

/// [`design_pi`] with a choice of the flow gain K_f± come from; for a
/// linear valve both bases agree.
pub fn design_pi_with_basis(
    p: &PlantParams,
    opts: &LoopOptions,
    spec: &MarginSpec,
    integral_window_m: f64,
    kf_basis: FlowGainBasis,
) -> Result<PiDesign, LinearError> {
    let x = critical_position(p)?.x_m;
    let mut kf = [0.0; 2];
    let mut shapes = Vec::new();
    for (i, d) in Direction::BOTH.into_iter().enumerate() {
        // The loop gain K_p·K_s/K_f is designed where it is largest, K_s = K_f.
        let m = linearize(p, x, d, DEFAULT_OPENING, kf_basis)?;
        kf[i] = m.characteristics().k_s_m_s;
        let path = plant_path(&m.h1(), &p.valve.dynamics, opts);
        shapes.push((d, path.scaled(1.0 / kf[i])));
    }
    let (kp, ki, margins, meets_spec) = search(&shapes, spec)?;
    Ok(PiDesign {
        kp,
        ki,
        kf_pos: kf[0],
        kf_neg: kf[1],
        integral_window_m,
        design_position_m: x,
        margins,
        meets_spec,
        options: *opts,
        kf_basis,
    })
}

/// Design the PI-AGC (3.42) on the ideally compensated drive (3.40).
pub fn design_pi_agc(
    p: &PlantParams,
    opts: &LoopOptions,
    spec: &MarginSpec,
    integral_window_m: f64,
) -> Result<PiDesign, LinearError> {
    let x = critical_position(p)?.x_m;
    let shapes = Direction::BOTH
        .into_iter()
        .map(|d| {
            let m = linearize(p, x, d, DEFAULT_OPENING, FlowGainBasis::Local)?.compensated();
            Ok((d, plant_path(&m.h1(), &p.valve.dynamics, opts)))
        })
        .collect::<Result<Vec<_>, LinearError>>()?;
    let (kp, ki, margins, meets_spec) = search(&shapes, spec)?;
    Ok(PiDesign {
        kp,
        ki,
        kf_pos: 1.0,
        kf_neg: 1.0,
        integral_window_m,
        design_position_m: x,
        margins,
        meets_spec,
        options: *opts,
        kf_basis: FlowGainBasis::Local,
    })
}

type Found = (f64, f64, Vec<DirectionalMargins>, bool);

/// The (K_p, K_i) search over normalised plant paths (one per direction).
fn search(
    shapes: &[(Direction, TransferFunction)],
    spec: &MarginSpec,
) -> Result<Found, LinearError> {
    let (gm_lo, gm_hi) = spec.gain_margin_db;
    let (pm_lo, pm_hi) = spec.phase_margin_deg;
    let (gm_mid, pm_mid) = (0.5 * (gm_lo + gm_hi), 0.5 * (pm_lo + pm_hi));
    // P-only phase margin at a given GM target (r → 0).
    let pm_max = |gm: f64| -> Result<f64, LinearError> { Ok(eval(shapes, R_LO, gm)?.1) };
    // Aim at the middle of the GM box. If the PM box cannot be reached there
    // with INTEGRAL_RESERVE_DEG left for the integrator, give up gain
    // (the smallest larger GM that can) rather than phase.
    let gm_t = if pm_max(gm_mid)? >= pm_lo + INTEGRAL_RESERVE_DEG {
        gm_mid
    } else {
        if pm_max(GM_CEILING_DB)? < pm_lo + INTEGRAL_RESERVE_DEG {
            return Err(LinearError::Failed(format!(
                "no PI reaches a phase margin of {pm_lo}° even with a gain margin of {GM_CEILING_DB} dB"
            )));
        }
        bisect(
            |g| Ok(pm_max(g)? - pm_lo - INTEGRAL_RESERVE_DEG),
            gm_mid,
            GM_CEILING_DB,
        )?
    };
    let pm_t = pm_mid.min(pm_max(gm_t)? - INTEGRAL_RESERVE_DEG);
    let r = bisect_ln(|r| Ok(eval(shapes, r, gm_t)?.1 - pm_t), R_LO, R_HI)?;
    let (kp, _, ms) = eval(shapes, r, gm_t)?;
    if !kp.is_finite() {
        return Err(LinearError::Failed(
            "PI design search lost its bracket".into(),
        ));
    }
    let ok = spec.contains(&super::report::worst(&ms));
    Ok((kp, kp * r, ms, ok))
}

/// Search range of the PI corner r = K_i/K_p, rad/s.
const R_LO: f64 = 1e-6;
const R_HI: f64 = 1e3;
/// Phase the integral action may always take from the P-only margin, degrees:
/// keeps a real integrator (corner ≈ 0.09·ω_gc at least) when the box is tight.
const INTEGRAL_RESERVE_DEG: f64 = 5.0;
/// Largest gain margin the search will give up gain to, dB.
const GM_CEILING_DB: f64 = 40.0;

/// Root of an increasing function on [lo, hi] by bisection.
fn bisect(
    f: impl Fn(f64) -> Result<f64, LinearError>,
    mut lo: f64,
    mut hi: f64,
) -> Result<f64, LinearError> {
    for _ in 0..50 {
        let m = 0.5 * (lo + hi);
        if f(m)? < 0.0 {
            lo = m;
        } else {
            hi = m;
        }
    }
    Ok(hi)
}

/// For zero ratio r and target GM: K_p, the worst PM, and all margins.
/// A loop whose phase never reaches −180° from above (the PI corner r is
/// so high that the integrator lag wins at once) has no usable design:
/// its worst PM is reported as −∞ so the search moves to smaller r.
fn eval(
    shapes: &[(Direction, TransferFunction)],
    r: f64,
    gm_target_db: f64,
) -> Result<(f64, f64, Vec<DirectionalMargins>), LinearError> {
    let mut gm1 = f64::INFINITY;
    for (_, s) in shapes {
        match margins(&pi_tf(1.0, r, 1.0).series(s))?.gain_margin_db {
            Some(g) => gm1 = gm1.min(g),
            None => return Ok((f64::NAN, f64::NEG_INFINITY, Vec::new())),
        }
    }
    let kp = 10f64.powf((gm1 - gm_target_db) / 20.0);
    let mut worst = f64::INFINITY;
    let mut out = Vec::new();
    for (d, s) in shapes {
        let m = margins(&pi_tf(kp, kp * r, 1.0).series(s))?;
        worst = worst.min(m.phase_margin_deg.unwrap_or(f64::NEG_INFINITY));
        out.push(DirectionalMargins {
            direction: *d,
            margins: m,
        });
    }
    Ok((kp, worst, out))
}

/// Root of a decreasing function of r by bisection in ln r; the ends must bracket it.
fn bisect_ln(
    f: impl Fn(f64) -> Result<f64, LinearError>,
    lo: f64,
    hi: f64,
) -> Result<f64, LinearError> {
    let (mut a, mut b) = (lo.ln(), hi.ln());
    if f(hi)? > 0.0 {
        return Ok(hi);
    }
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if f(m.exp())? > 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    Ok((0.5 * (a + b)).exp())
}
