//! Relief and anti-cavitation valves (issue #14): a supply relief P → T,
//! cylinder-port reliefs A → T and B → T and anti-cavitation check valves
//! T → A and T → B, each a [`ReliefValveParams`] characteristic of the
//! pressure difference across it. Their flows enter the chamber equations
//! (2.56), (2.57) and the supply equation (2.62) like any other flow, so
//! oil volume is conserved; the power they dissipate, Q·Δp, is integrated
//! into the run's relief energy.

use crate::params::{ReliefParams, ReliefValveParams};

/// Flows of the fitted valves at one state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReliefFlows {
    /// Net flow into chamber A from its relief and check valve, m³/s.
    pub into_a: f64,
    /// Net flow into chamber B, m³/s.
    pub into_b: f64,
    /// Flow out of the supply over the supply relief, m³/s.
    pub supply_out: f64,
    /// Power dissipated in all of them, W (Σ Q·Δp ≥ 0).
    pub power_w: f64,
}

/// Share of the cracking pressure above which the stiffness guard counts
/// a relief's slope: a relief can open within one control period from
/// there (pressures move by tens of bar per millisecond at most).
const GUARD_FROM_SHARE: f64 = 0.5;

/// The fitted valves.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReliefSet {
    p: ReliefParams,
}

impl ReliefSet {
    pub fn new(p: &ReliefParams) -> Self {
        Self { p: *p }
    }

    /// True if any valve is fitted (the right-hand side skips them otherwise).
    pub fn any(&self) -> bool {
        self.p.any()
    }

    /// The supply relief, if fitted.
    pub fn supply(&self) -> Option<&ReliefValveParams> {
        self.p.supply.as_ref()
    }

    /// Flows at chamber pressures `p_a`, `p_b`, supply `p_s` and tank
    /// `p_t`, Pa. `supply_dissipates`: the supply relief's flow is
    /// simulated (a pump's supply volume); an ideal constant source holds
    /// P_S itself and its relief only caps events (see [`Self::supply_cap`]).
    #[inline]
    pub fn flows(
        &self,
        p_a: f64,
        p_b: f64,
        p_s: f64,
        p_t: f64,
        supply_dissipates: bool,
    ) -> ReliefFlows {
        let through = |v: &Option<ReliefValveParams>, dp: f64| v.map_or(0.0, |v| v.flow_m3_s(dp));
        let (out_a, out_b) = (
            through(&self.p.port_a, p_a - p_t),
            through(&self.p.port_b, p_b - p_t),
        );
        let (in_a, in_b) = (
            through(&self.p.anti_cavitation_a, p_t - p_a),
            through(&self.p.anti_cavitation_b, p_t - p_b),
        );
        let supply_out = if supply_dissipates {
            through(&self.p.supply, p_s - p_t)
        } else {
            0.0
        };
        ReliefFlows {
            into_a: in_a - out_a,
            into_b: in_b - out_b,
            supply_out,
            power_w: (out_a - in_a) * (p_a - p_t)
                + (out_b - in_b) * (p_b - p_t)
                + supply_out * (p_s - p_t),
        }
    }

    /// Largest |∂Q/∂P| of chamber A's and B's valves near pressures
    /// `p_a`, `p_b`, m³/s/Pa, for the stiffness guard: a relief counts from
    /// half its cracking pressure with its slope at the rated point or
    /// beyond, a check valve once the chamber is below tank pressure.
    pub fn chamber_slopes(&self, p_a: f64, p_b: f64, p_t: f64) -> (f64, f64) {
        (
            guard_slope(&self.p.port_a, p_a - p_t)
                + guard_slope(&self.p.anti_cavitation_a, p_t - p_a),
            guard_slope(&self.p.port_b, p_b - p_t)
                + guard_slope(&self.p.anti_cavitation_b, p_t - p_b),
        )
    }

    /// The supply relief's guard slope at supply pressure `p_s`, m³/s/Pa.
    pub fn supply_slope(&self, p_s: f64, p_t: f64) -> f64 {
        guard_slope(&self.p.supply, p_s - p_t)
    }

    /// Highest pressure an ideal constant source may be set to by supply
    /// events, Pa: the supply relief's cracking pressure above tank.
    pub fn supply_cap(&self, p_t: f64) -> f64 {
        self.p.supply.map_or(f64::INFINITY, |v| p_t + v.cracking_pa)
    }
}

fn guard_slope(v: &Option<ReliefValveParams>, dp: f64) -> f64 {
    let Some(v) = v else { return 0.0 };
    if dp < GUARD_FROM_SHARE * v.cracking_pa {
        return 0.0;
    }
    let at = dp.max(v.cracking_pa + v.override_pa);
    v.slope_m3_s_pa(at)
}

/// Highest chamber pressures a motion program demands, and when (the
/// sizing check of issue #14: would the program open a port relief?).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PressureDemand {
    /// Highest P_A, Pa, and its program time, s.
    pub chamber_a_pa: f64,
    pub t_a_s: f64,
    /// Highest P_B, Pa, and its program time, s.
    pub chamber_b_pa: f64,
    pub t_b_s: f64,
}

/// The chamber pressures one pass of `program` needs on plant `p`, sampled
/// every `dt`: the force M_eq·ẍ_R + F_g + h·ẋ_R² + F_f(ẋ_R) gives the load
/// pressure P_L = F/A_A, split into P_A, P_B by the valve's flow balance
/// for the direction of motion — (2.72) while extending or at rest,
/// σ²·(P_S − P_B) = μ²·(P_A − P_T) while retracting — at the nominal P_S.
/// Not clamped to [P_T, P_S]: a decelerating load drives the outflow
/// chamber above P_S, which is exactly what opens a port relief.
pub fn program_pressure_demand(
    p: &crate::params::PlantParams,
    program: &crate::reference::ReferenceProgram,
    dt: f64,
) -> PressureDemand {
    let load = super::load::LoadTable::new(&p.load, p.cylinder.stroke_m);
    let (sigma, mu, a_a) = (p.valve.sigma, p.cylinder.mu(), p.cylinder.area_a_m2);
    let (p_s, p_t) = (p.supply.nominal_pressure_pa(), p.supply.tank_pressure_pa());
    let n = (program.pass_s() / dt).ceil() as usize;
    let mut d = PressureDemand {
        chamber_a_pa: f64::NEG_INFINITY,
        t_a_s: 0.0,
        chamber_b_pa: f64::NEG_INFINITY,
        t_b_s: 0.0,
    };
    for i in 0..=n {
        let t = i as f64 * dt;
        let r = program.sample(t);
        let ld = load.at(r.x_m);
        let force = ld.mass_kg * r.a_m_s2
            + ld.gravity_n
            + ld.velocity_sq * r.v_m_s * r.v_m_s
            + super::motion::friction_force(&p.friction, ld.friction_scale, r.v_m_s);
        let p_l = force / a_a;
        let (pa, pb) = if r.v_m_s >= 0.0 {
            super::operating_point_2_72(sigma, mu, p_s, p_t, p_l)
        } else {
            let den = sigma * sigma + mu * mu * mu;
            let pb = (sigma * sigma * p_s - mu * mu * p_l + mu * mu * p_t) / den;
            (p_l + mu * pb, pb)
        };
        if pa > d.chamber_a_pa {
            (d.chamber_a_pa, d.t_a_s) = (pa, t);
        }
        if pb > d.chamber_b_pa {
            (d.chamber_b_pa, d.t_b_s) = (pb, t);
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ReliefCharacteristic;

    fn valve(c: ReliefCharacteristic) -> ReliefValveParams {
        ReliefValveParams {
            cracking_pa: 1.6e7,
            override_pa: 1.0e6,
            rated_flow_m3_s: 1.0e-3,
            characteristic: c,
        }
    }

    #[test]
    fn characteristics_pass_cracking_and_the_rated_point() {
        for c in [
            ReliefCharacteristic::Linear,
            ReliefCharacteristic::Quadratic,
        ] {
            let v = valve(c);
            assert_eq!(v.flow_m3_s(1.6e7), 0.0);
            assert_eq!(v.flow_m3_s(1.0e7), 0.0);
            assert!((v.flow_m3_s(1.7e7) - 1.0e-3).abs() < 1e-15);
        }
        let half = 1.65e7;
        assert!((valve(ReliefCharacteristic::Linear).flow_m3_s(half) - 0.5e-3).abs() < 1e-15);
        assert!((valve(ReliefCharacteristic::Quadratic).flow_m3_s(half) - 0.25e-3).abs() < 1e-15);
    }

    /// Retracting, the flow balance σ²(P_S − P_B) = μ²(P_A − P_T) and the
    /// load pressure P_A − μ·P_B hold; at rest (2.72) holds.
    #[test]
    fn pressure_demand_satisfies_the_flow_balance() {
        use crate::reference::{ReferenceProgram, Segment};
        let mut p = crate::presets::axis3();
        p.load = crate::params::LoadParams::Mass {
            mass_kg: 500.0,
            gravity_force_n: 2000.0,
        };
        p.friction.coulomb_n = 0.0;
        p.friction.stribeck_n = 0.0;
        p.friction.viscous_ns_m = 0.0;
        let dwell = Segment::Dwell { duration_s: 1.0 };
        let prog = ReferenceProgram::new(0.5, vec![dwell], 1, "reference").expect("program");
        let d = program_pressure_demand(&p, &prog, 1e-3);
        let (sigma, mu) = (p.valve.sigma, p.cylinder.mu());
        let p_s = p.supply.nominal_pressure_pa();
        let (pa, pb) =
            crate::plant::operating_point_2_72(sigma, mu, p_s, 0.0, 2000.0 / p.cylinder.area_a_m2);
        assert!((d.chamber_a_pa - pa).abs() < 1e-6 && (d.chamber_b_pa - pb).abs() < 1e-6);
        // A fast retraction: decelerating it drives P_A up.
        let prog = ReferenceProgram::new(
            0.9,
            vec![Segment::Quintic {
                to_m: 0.1,
                duration_s: 0.5,
            }],
            1,
            "reference",
        )
        .expect("program");
        let d = program_pressure_demand(&p, &prog, 1e-3);
        let r = prog.sample(d.t_a_s);
        assert!(r.v_m_s < 0.0 && r.a_m_s2 > 0.0, "{r:?}");
        let p_l = 500.0 * r.a_m_s2 / p.cylinder.area_a_m2 + 2000.0 / p.cylinder.area_a_m2;
        let pb = (sigma * sigma * p_s - mu * mu * p_l) / (sigma * sigma + mu.powi(3));
        assert!((d.chamber_a_pa - (p_l + mu * pb)).abs() < 1e-3 * p_s);
        assert!((sigma * sigma * (p_s - pb) - mu * mu * (p_l + mu * pb)).abs() < 1e-6 * p_s);
    }

    #[test]
    fn power_is_flow_times_pressure_drop() {
        let set = ReliefSet::new(&ReliefParams {
            port_a: Some(valve(ReliefCharacteristic::Linear)),
            anti_cavitation_b: Some(ReliefValveParams {
                cracking_pa: 5e4,
                ..valve(ReliefCharacteristic::Linear)
            }),
            ..ReliefParams::default()
        });
        let f = set.flows(1.7e7, -0.5e5 - 1e6, 1e7, 0.0, true);
        assert!((f.into_a + 1e-3).abs() < 1e-15);
        assert!((f.into_b - 1e-3).abs() < 1e-15);
        let expected = 1e-3 * 1.7e7 + 1e-3 * (0.5e5 + 1e6);
        assert!((f.power_w - expected).abs() < 1e-6 * expected);
    }
}
