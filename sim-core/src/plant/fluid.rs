//! Chamber fluid: the effective bulk modulus (2.58) as a table the
//! right-hand side reads without `powf`, and the pressure equations
//! (2.56), (2.57) with leakage and the cavitation floor (SPEC §3.3).

use crate::params::{FluidParams, P_ABS_FLOOR_PA, P_ATM_PA};

/// Table nodes are uniform in sqrt(p_abs): fine where (2.58) curves most
/// (low pressure), coarse where β_e ≈ β_F.
const NODES: usize = 2048;
/// Upper end of the table, Pa absolute (1000 bar); above it (2.58) is
/// evaluated exactly.
const P_ABS_MAX_PA: f64 = 1.0e8;

/// β_e(p) for one fluid.
#[derive(Debug, Clone)]
pub enum BulkModulus {
    Constant(f64),
    Table {
        s0: f64,
        ds: f64,
        values: Vec<f64>,
        fluid: FluidParams,
    },
}

impl BulkModulus {
    pub fn new(fluid: &FluidParams) -> Self {
        if let Some(b) = fluid.constant_bulk_modulus_pa {
            return Self::Constant(b);
        }
        if fluid.air_fraction <= 0.0 {
            return Self::Constant(fluid.beta_fluid_pa);
        }
        let s0 = P_ABS_FLOOR_PA.sqrt();
        let ds = (P_ABS_MAX_PA.sqrt() - s0) / (NODES - 1) as f64;
        let values = (0..NODES)
            .map(|i| {
                let s = s0 + i as f64 * ds;
                fluid.effective_bulk_modulus_pa(s * s - P_ATM_PA)
            })
            .collect();
        Self::Table {
            s0,
            ds,
            values,
            fluid: *fluid,
        }
    }

    /// β_e at gauge pressure `p_gauge_pa`, Pa.
    #[inline]
    pub fn at(&self, p_gauge_pa: f64) -> f64 {
        match self {
            Self::Constant(b) => *b,
            Self::Table {
                s0,
                ds,
                values,
                fluid,
            } => {
                let p_abs = (p_gauge_pa + P_ATM_PA).max(P_ABS_FLOOR_PA);
                let pos = (p_abs.sqrt() - s0) / ds;
                if pos >= (NODES - 1) as f64 {
                    return fluid.effective_bulk_modulus_pa(p_gauge_pa);
                }
                let i = pos as usize;
                let w = pos - i as f64;
                values[i] + w * (values[i + 1] - values[i])
            }
        }
    }
}

/// Lowest gauge pressure a chamber may reach (cavitation floor), Pa.
pub const P_FLOOR_GAUGE_PA: f64 = P_ABS_FLOOR_PA - P_ATM_PA;

/// (Ṗ, V̇_void) of one chamber, mass-conserving at the cavitation floor
/// (issue #14): while a void (vapour/air-release cavity) is open, or the
/// chamber sits at the floor and loses oil, the pressure holds and the net
/// oil flow changes the void instead, V̇_void = −q_net; only once the void
/// is refilled does the pressure rise again, Ṗ = β/V·q_net (2.56), (2.57).
/// The crossings inside a step are settled by [`settle_void`].
#[inline]
pub fn chamber_rates(beta: f64, volume: f64, q_net: f64, p: f64, void: f64) -> (f64, f64) {
    if void > 0.0 || (p <= P_FLOOR_GAUGE_PA && q_net < 0.0) {
        (0.0, -q_net)
    } else {
        (beta / volume * q_net, 0.0)
    }
}

/// Settle a chamber after a step so that either the void is empty or the
/// pressure is at the floor, moving volume between the two with the
/// compliance V/β at the floor (where both sides of a crossing are): an
/// overshoot below the floor opens a void of V/β·(P_floor − P); refilling
/// more than the void compresses the excess oil, P = P_floor + β/V·excess.
#[inline]
pub fn settle_void(p: &mut f64, void: &mut f64, beta_floor: f64, volume: f64) {
    if *void < 0.0 {
        *p = p.max(P_FLOOR_GAUGE_PA) - *void * beta_floor / volume;
        *void = 0.0;
    }
    if *p < P_FLOOR_GAUGE_PA {
        *void += (P_FLOOR_GAUGE_PA - *p) * volume / beta_floor;
        *p = P_FLOOR_GAUGE_PA;
    }
}
