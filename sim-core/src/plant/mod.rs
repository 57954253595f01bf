//! The valve-controlled differential cylinder plant (SPEC §3): state,
//! right-hand side and the fixed-step integration of one control period
//! with a stiffness guard that picks (or refuses) the substep count.

pub mod events;
pub mod fluid;
pub mod integrator;
pub mod load;
pub mod motion;
pub mod relief;
pub mod sensors;
pub mod supply;
pub mod validate;
pub mod valve;

use crate::error::SimError;
use crate::params::{
    CylinderParams, FrictionParams, LeakageParams, PlantParams, PumpParams, SupplyParams,
};
use events::{Event, Schedule};
use fluid::{BulkModulus, P_FLOOR_GAUGE_PA, chamber_rates, settle_void};
use integrator::{RK4_STABLE_H_LAMBDA, etd_rk4_step, rk4_step};

use load::LoadTable;
use relief::{ReliefFlows, ReliefSet};
use valve::{DelayLine, FlowModel, SpoolModel};

/// Number of states: x, v, P_A, P_B, y1, x_v, ẋ_v, P_S, ψ_s, ψ̇_s, the
/// void volumes of chambers A and B (cavitation, mass-conserving), and the
/// energy dissipated in relief and check valves.
pub const N: usize = 13;
const X: usize = 0;
const V: usize = 1;
const PA: usize = 2;
const PB: usize = 3;
const Y1: usize = 4;
const XV: usize = 5;
const WV: usize = 6;
const PS: usize = 7;
const PSI: usize = 8;
const DPSI: usize = 9;
const VOID_A: usize = 10;
const VOID_B: usize = 11;
const E_RELIEF: usize = 12;

/// Pressures above this (gauge, Pa) can only come from a numerical blow-up.
const P_SANE_MAX_PA: f64 = 1.0e10;

/// Numerical settings (scenario `sim` section).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Numerics {
    /// Largest integration step, s (the guard may pick smaller ones).
    pub max_step_s: f64,
    /// Most substeps per control period before the run is refused.
    pub max_substeps: usize,
    /// Laminar regularisation pressure p_lam of the orifice root, Pa.
    pub laminar_pressure_pa: f64,
    /// Multiplies every substep count the guard picks (1 = default; 2
    /// halves every step, for convergence checks).
    pub substep_multiplier: usize,
    /// The one-step method (scenario `sim.integrator`).
    pub integrator: Integrator,
}

/// The integration method of [`Numerics`] (docs/model.md, Integration).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Classical RK4 everywhere; the guard counts the friction's tanh
    /// slope, so axis 3 takes 8 substeps per millisecond. The reference:
    /// the converged (16×-substep) runs of the accuracy checks use it.
    Rk4,
    /// The default. Exponential RK4 (ETDRK4) with the friction's
    /// linearisation on the velocity and the terms that integrate the
    /// velocity solved exactly, used where the friction's tanh sets the
    /// substep count (axis 3: one substep instead of 8, about 3.5× fewer
    /// instructions); elsewhere classical RK4, the same bits (axis 2).
    /// Accuracy against a 16× RK4 run (SPEC §3.8 and docs/model.md,
    /// Integration): metrics equal to the digits shown, positions within a
    /// tenth of the 1 µm sensor quantum, pressures within 0.01 bar.
    #[default]
    Exponential,
}

impl Default for Numerics {
    fn default() -> Self {
        Self {
            // The guard, not a fixed step, sets the count: at 1 ms the TC1
            // RMS error is within 1.2e-7 (relative) of a 64× finer step.
            max_step_s: 1.0e-3,
            max_substeps: 2000,
            laminar_pressure_pa: 5.0e4,
            substep_multiplier: 1,
            integrator: Integrator::Exponential,
        }
    }
}

/// Initial condition (SPEC §7): at rest, valve centred.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Initial {
    pub x_m: f64,
    pub p_a_pa: Option<f64>,
    pub p_b_pa: Option<f64>,
}

/// Chamber pressures (P_A, P_B) of the operating point (2.72) for the load
/// pressure `p_l0` = P_A − μ·P_B: P_A = (μ³P_S + σ²P_L0 + μσ²P_T)/(σ² + μ³),
/// P_B = (μ²P_S − μ²P_L0 + σ²P_T)/(σ² + μ³) (SPEC §7), unclamped.
pub fn operating_point_2_72(sigma: f64, mu: f64, p_s: f64, p_t: f64, p_l0: f64) -> (f64, f64) {
    let (s2, mu2, mu3) = (sigma * sigma, mu * mu, mu * mu * mu);
    let den = s2 + mu3;
    (
        (mu3 * p_s + s2 * p_l0 + mu * s2 * p_t) / den,
        (mu2 * p_s - mu2 * p_l0 + s2 * p_t) / den,
    )
}

/// The plant with its state.
#[derive(Debug, Clone)]
pub struct Plant {
    cyl: CylinderParams,
    friction: FrictionParams,
    leak: LeakageParams,
    pump: Option<PumpParams>,
    flow: FlowModel,
    spool: SpoolModel,
    beta: BulkModulus,
    /// β_e at the cavitation floor (the compliance of a void crossing).
    beta_floor: f64,
    load: LoadTable,
    relief: ReliefSet,
    /// Highest pressure supply events may set a constant source to, Pa.
    p_s_cap: f64,
    schedule: Schedule,
    p_t: f64,
    p_s_nominal: f64,
    numerics: Numerics,
    delay: DelayLine,
    state: [f64; N],
    t: f64,
    last_substeps: usize,
}

impl Plant {
    /// Build the plant at its initial state. `period_s` is the control period.
    pub fn new(
        p: &PlantParams,
        events: &[Event],
        numerics: Numerics,
        init: Initial,
        period_s: f64,
    ) -> Self {
        let pump = match p.supply {
            SupplyParams::Pump { pump, .. } => Some(pump),
            SupplyParams::Constant { .. } => None,
        };
        let beta = BulkModulus::new(&p.fluid);
        let mut plant = Self {
            cyl: p.cylinder,
            friction: p.friction,
            leak: p.leakage,
            pump,
            flow: FlowModel::new(&p.valve, numerics.laminar_pressure_pa),
            spool: SpoolModel::new(&p.valve.dynamics),
            beta_floor: beta.at(P_FLOOR_GAUGE_PA),
            beta,
            load: LoadTable::new(&p.load, p.cylinder.stroke_m),
            relief: ReliefSet::new(&p.relief),
            p_s_cap: ReliefSet::new(&p.relief).supply_cap(p.supply.tank_pressure_pa()),
            schedule: Schedule::new(events),
            p_t: p.supply.tank_pressure_pa(),
            p_s_nominal: p.supply.nominal_pressure_pa(),
            numerics,
            delay: DelayLine::new(p.valve.dynamics.delay_s, period_s),
            state: [0.0; N],
            t: 0.0,
            last_substeps: 0,
        };
        plant.state = plant.initial_state(init);
        plant
    }

    fn initial_state(&self, init: Initial) -> [f64; N] {
        // A supply relief below the pump's set pressure holds P_S at cracking.
        let p_s = self.p_s_nominal.min(self.p_s_cap);
        let f_g = self.load.at(init.x_m).gravity_n;
        let (p_a, p_b) = self.initial_pressures(init, f_g, p_s);
        let mut s = [0.0; N];
        s[X] = init.x_m;
        s[PA] = p_a;
        s[PB] = p_b;
        s[PS] = p_s;
        if let Some(pump) = &self.pump {
            s[PSI] = supply::swivel_for_flow(pump, pump.leakage_m3_s_pa * p_s);
        }
        s
    }

    /// Chamber pressures at rest (SPEC §7). Both unset: the operating point
    /// (2.72) for the static load pressure P_L0 = F_g/A_A, i.e. the
    /// pressures a zero-lapped valve holds the load at, each clamped to
    /// [P_T, P_S]. One given: the other from the force balance
    /// P_A·A_A − P_B·A_B = F_g, clamped. Both given: as given.
    fn initial_pressures(&self, init: Initial, f_g: f64, p_s: f64) -> (f64, f64) {
        let (a_a, a_b, p_t) = (self.cyl.area_a_m2, self.cyl.area_b_m2, self.p_t);
        let clamp = |p: f64| p.clamp(p_t, p_s);
        match (init.p_a_pa, init.p_b_pa) {
            (Some(a), Some(b)) => (a, b),
            (None, Some(b)) => (clamp((f_g + b * a_b) / a_a), b),
            (Some(a), None) => (a, clamp((a * a_a - f_g) / a_b)),
            (None, None) => {
                let (pa, pb) = operating_point_2_72(
                    self.flow.k_vb / self.flow.k_va,
                    self.cyl.mu(),
                    p_s,
                    p_t,
                    f_g / a_a,
                );
                (clamp(pa), clamp(pb))
            }
        }
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.t
    }
    pub fn state(&self) -> &[f64; N] {
        &self.state
    }
    pub fn x_m(&self) -> f64 {
        self.state[X]
    }
    pub fn v_m_s(&self) -> f64 {
        self.state[V]
    }
    pub fn p_a_pa(&self) -> f64 {
        self.state[PA]
    }
    pub fn p_b_pa(&self) -> f64 {
        self.state[PB]
    }
    pub fn x_v(&self) -> f64 {
        self.state[XV]
    }
    /// Void (cavity) volumes of chambers A and B, m³: oil missing from a
    /// chamber held at the cavitation floor, refilled before it pressurises.
    pub fn void_volumes_m3(&self) -> (f64, f64) {
        (self.state[VOID_A], self.state[VOID_B])
    }
    /// Energy dissipated in the relief and check valves since the start, J.
    pub fn relief_energy_j(&self) -> f64 {
        self.state[E_RELIEF]
    }
    /// Chamber volumes V_A(x), V_B(x) now, m³.
    pub fn chamber_volumes_m3(&self) -> (f64, f64) {
        let x = self.state[X];
        (self.cyl.volume_a_m3(x), self.cyl.volume_b_m3(x))
    }
    /// Effective bulk moduli β_e(P_A), β_e(P_B) now, Pa.
    pub fn bulk_moduli_pa(&self) -> (f64, f64) {
        (self.beta.at(self.state[PA]), self.beta.at(self.state[PB]))
    }
    /// Net oil flows into chambers A and B now (valve flow, piston
    /// displacement, leakage: the right-hand sides of (2.56), (2.57)), m³/s.
    pub fn net_chamber_flows_m3_s(&self) -> (f64, f64) {
        self.net_flows(self.t, &self.state)
    }
    /// Supply pressure at the current time, Pa.
    pub fn p_s_pa(&self) -> f64 {
        self.supply_pressure(self.t, &self.state)
    }
    pub fn tank_pressure_pa(&self) -> f64 {
        self.p_t
    }
    /// External force F_ext now, N (positive opposing extension).
    pub fn external_force_n(&self) -> f64 {
        self.schedule.force_at(self.t)
    }
    /// Equivalent mass now, kg.
    pub fn equivalent_mass_kg(&self) -> f64 {
        self.load.at(self.state[X]).mass_kg
    }
    /// Multiply mass and gravity by `factor` (mass-change events).
    pub fn set_mass_factor(&mut self, factor: f64) {
        self.load.factor = factor;
    }

    /// Set the clock to the exact control instant (avoids summing rounding).
    pub fn set_time(&mut self, t_s: f64) {
        self.t = t_s;
    }

    /// Substeps used for the last integrated sub-interval.
    pub fn last_substeps(&self) -> usize {
        self.last_substeps
    }

    /// True velocity gain of the drive, m/s per unit x_v: (2.98) with the
    /// plant's own K_vA, flow-curve secant gain at the true spool position
    /// and true pressures (what the AGC's Ĝ (3.39) estimates).
    pub fn true_velocity_gain(&self) -> f64 {
        let s = &self.state;
        let (sigma, mu) = (self.flow.k_vb / self.flow.k_va, self.cyl.mu());
        let p_s = self.p_s_pa();
        let p_l = s[PA] - mu * s[PB];
        let under = if s[XV] >= 0.0 {
            p_s - p_l - mu * self.p_t
        } else {
            mu * p_s + p_l - self.p_t
        };
        let k = sigma * self.flow.k_va * self.flow.lookup.secant_gain(s[XV]);
        k / (self.cyl.area_a_m2 * (sigma * sigma + mu * mu * mu).sqrt()) * under.max(0.0).sqrt()
    }

    #[inline]
    fn supply_pressure(&self, t: f64, s: &[f64; N]) -> f64 {
        if self.pump.is_some() {
            s[PS]
        } else if self.schedule.supply_is_constant() {
            self.p_s_nominal
        } else {
            // A supply relief caps what an event may set (SPEC §3.6 events).
            self.schedule
                .supply_at(t, self.p_s_nominal)
                .min(self.p_s_cap)
        }
    }

    /// Right-hand side of (2.53), (2.56), (2.57), (2.61), (2.62)–(2.64)
    /// for the delayed valve input `u_d`.
    #[inline]
    fn rhs(&self, t: f64, s: &[f64; N], u_d: f64) -> [f64; N] {
        self.rhs_with::<false>(t, s, u_d, &mut 0.0)
    }

    /// [`Self::rhs`] and the friction's rate ∂F_f/∂v / M_eq at `s`, 1/s,
    /// for the exponential step (one load lookup, exp and tanh for both).
    #[inline]
    fn rhs_and_friction_rate(&self, t: f64, s: &[f64; N], u_d: f64) -> ([f64; N], f64) {
        let mut rate = 0.0;
        let d = self.rhs_with::<true>(t, s, u_d, &mut rate);
        (d, rate)
    }

    /// The right-hand side; with `RATE` also the friction's rate into
    /// `rate` (an out-parameter, so RK4's [`Self::rhs`] compiles as before).
    #[inline(always)]
    fn rhs_with<const RATE: bool>(
        &self,
        t: f64,
        s: &[f64; N],
        u_d: f64,
        rate: &mut f64,
    ) -> [f64; N] {
        let (x, v, p_a, p_b) = (s[X], s[V], s[PA], s[PB]);
        let p_s = self.supply_pressure(t, s);
        let q = self.flow.flows(s[XV], p_a, p_b, p_s, self.p_t);
        let c = &self.cyl;
        let r = self.relief_flows(p_a, p_b, p_s);
        let (qa_net, qb_net) = self.net_of_port_flows(s, q, &r);
        let mut d = [0.0; N];
        d[E_RELIEF] = r.power_w;
        (d[PA], d[VOID_A]) =
            chamber_rates(self.beta.at(p_a), c.volume_a_m3(x), qa_net, p_a, s[VOID_A]);
        (d[PB], d[VOID_B]) =
            chamber_rates(self.beta.at(p_b), c.volume_b_m3(x), qb_net, p_b, s[VOID_B]);
        let ld = self.load.at(x);
        let f_f = if RATE {
            let (f_f, slope) =
                motion::friction_force_and_slope(&self.friction, ld.friction_scale, v);
            *rate = slope / ld.mass_kg;
            f_f
        } else {
            motion::friction_force(&self.friction, ld.friction_scale, v)
        };
        let f_ext = self.schedule.force_at(t);
        let f_stop = motion::stop_force(x, v, c.stroke_m, ld.mass_kg);
        let f_net = p_a * c.area_a_m2
            - p_b * c.area_b_m2
            - f_f
            - ld.gravity_n
            - ld.velocity_sq * v * v
            - f_ext
            + f_stop;
        d[X] = v;
        d[V] = f_net / ld.mass_kg;
        let [dy1, dxv, dw] = self.spool.derivatives(u_d, s[Y1], s[XV], s[WV]);
        d[Y1] = dy1;
        d[XV] = dxv;
        d[WV] = dw;
        if let Some(pump) = &self.pump {
            let q_v = FlowModel::supply_flow(s[XV], q) + r.supply_out;
            let p_set = self.schedule.supply_at(t, self.p_s_nominal);
            let [dp, dpsi, ddpsi] = supply::pump_derivatives(
                pump,
                supply::BETA_PS_PA,
                [s[PS], s[PSI], s[DPSI]],
                q_v,
                p_set,
            );
            d[PS] = dp;
            d[PSI] = dpsi;
            d[DPSI] = ddpsi;
        }
        d
    }

    /// Flows of the relief and check valves (zero when none is fitted).
    #[inline]
    fn relief_flows(&self, p_a: f64, p_b: f64, p_s: f64) -> ReliefFlows {
        if self.relief.any() {
            self.relief
                .flows(p_a, p_b, p_s, self.p_t, self.pump.is_some())
        } else {
            ReliefFlows::default()
        }
    }

    /// Net flows into the chambers for the port flows `q` and relief flows
    /// `r` at state `s`.
    #[inline]
    fn net_of_port_flows(&self, s: &[f64; N], q: valve::PortFlows, r: &ReliefFlows) -> (f64, f64) {
        let (v, p_a, p_b) = (s[V], s[PA], s[PB]);
        let c = &self.cyl;
        let leak_ab = self.leak.cross_port_m3_s_pa * (p_a - p_b);
        (
            q.q_a - c.area_a_m2 * v - leak_ab - self.leak.external_a_m3_s_pa * p_a + r.into_a,
            -q.q_b + c.area_b_m2 * v + leak_ab - self.leak.external_b_m3_s_pa * p_b + r.into_b,
        )
    }

    fn net_flows(&self, t: f64, s: &[f64; N]) -> (f64, f64) {
        let p_s = self.supply_pressure(t, s);
        let q = self.flow.flows(s[XV], s[PA], s[PB], p_s, self.p_t);
        let r = self.relief_flows(s[PA], s[PB], p_s);
        self.net_of_port_flows(s, q, &r)
    }

    /// Keep the state inside its physical set after a step.
    #[inline]
    fn project(&self, s: &mut [f64; N]) {
        let (mut xv, mut w) = (s[XV], s[WV]);
        self.spool.project(&mut xv, &mut w);
        s[XV] = xv;
        s[WV] = w;
        let beta_floor = self.beta_floor;
        let (va, vb) = (self.cyl.volume_a_m3(s[X]), self.cyl.volume_b_m3(s[X]));
        let (mut pa, mut void_a) = (s[PA], s[VOID_A]);
        settle_void(&mut pa, &mut void_a, beta_floor, va);
        let (mut pb, mut void_b) = (s[PB], s[VOID_B]);
        settle_void(&mut pb, &mut void_b, beta_floor, vb);
        (s[PA], s[VOID_A], s[PB], s[VOID_B]) = (pa, void_a, pb, void_b);
        if self.pump.is_some() {
            s[PS] = s[PS].max(P_FLOOR_GAUGE_PA);
            s[PSI] = s[PSI].clamp(0.0, 1.0);
        }
    }

    /// Advance one control period of length `period_s` with command `u`
    /// (zero-order hold, through the exact delay line).
    pub fn advance(&mut self, u: f64, period_s: f64) -> Result<(), SimError> {
        let (u_old, u_new) = self.delay.push(u);
        let r = self.delay.frac_s.min(period_s);
        if r > 0.0 {
            self.integrate(u_old, r)?;
        }
        self.integrate(u_new, period_s - r)
    }

    /// Integrate `dt` with constant delayed input, picking the substep count
    /// from the stiffness estimate; on a non-physical result retry with
    /// twice the substeps, and refuse beyond `max_substeps`.
    fn integrate(&mut self, u_d: f64, dt: f64) -> Result<(), SimError> {
        if dt <= 0.0 {
            return Ok(());
        }
        let [(lam_all, what_all), (lam_rest, what_rest)] = self.stiffness(u_d, dt);
        let by_step = (dt / self.numerics.max_step_s).ceil();
        let multiplier = self.numerics.substep_multiplier.max(1) as f64;
        let count = |lambda: f64| {
            by_step
                .max((dt * lambda / RK4_STABLE_H_LAMBDA).ceil())
                .max(1.0)
                * multiplier
        };
        // The exponential step where the friction's tanh is what sets the
        // count (axis 3); elsewhere RK4 takes as few substeps, so it runs
        // RK4 itself (axis 2: the same bits as the default).
        let exponential =
            self.numerics.integrator == Integrator::Exponential && count(lam_rest) < count(lam_all);
        let (mut n, what) = if exponential {
            (count(lam_rest), what_rest)
        } else {
            (count(lam_all), what_all)
        };
        let max = self.numerics.max_substeps as f64;
        if n > max {
            return Err(SimError::TooStiff(format!(
                "at t = {:.4} s {what} needs {n:.0} substeps per {:.3} ms (> sim.max_substeps = {max:.0}); \
                 increase the dead volumes or sim.laminar_pressure_pa",
                self.t,
                dt * 1e3
            )));
        }
        loop {
            if let Some(s) = self.try_integrate(u_d, dt, n as usize, exponential) {
                self.state = s;
                self.t += dt;
                self.last_substeps = n as usize;
                return Ok(());
            }
            n *= 2.0;
            if n > max {
                return Err(SimError::Diverged {
                    t_s: self.t,
                    what: format!("state left its physical range even with {max:.0} substeps"),
                });
            }
        }
    }

    /// `n` substeps of RK4 or the exponential step over `dt`; None if the
    /// state leaves its physical range or, for the exponential step, if the
    /// friction's rate changed within a substep by more than
    /// [`integrator::EXP_REMAINDER_H_RATE`]/h (what is left of the
    /// friction's stiffness in the remainder; the last allowed refinement
    /// is always accepted, its h·Δrate is below 1 for any preset).
    fn try_integrate(&self, u_d: f64, dt: f64, n: usize, exponential: bool) -> Option<[f64; N]> {
        let h = dt / n as f64;
        let mut s = self.state;
        if exponential {
            let f = |t: f64, s: &[f64; N]| self.rhs_and_friction_rate(t, s, u_d);
            let last = 2 * n > self.numerics.max_substeps;
            for i in 0..n {
                let part = |rate: f64| self.stiff_part(&s, rate);
                let (next, d_rate) = etd_rk4_step(&f, self.t + i as f64 * h, &s, h, part);
                if !last && h * d_rate > integrator::EXP_REMAINDER_H_RATE {
                    return None;
                }
                s = next;
                self.project(&mut s);
            }
        } else {
            let f = |t: f64, s: &[f64; N]| self.rhs(t, s, u_d);
            for i in 0..n {
                s = rk4_step(&f, self.t + i as f64 * h, &s, h);
                self.project(&mut s);
            }
        }
        self.sane(&s).then_some(s)
    }

    /// The linear part of the exponential step at state `s`: the friction's
    /// rate on v and the position and chamber pressures that integrate v
    /// (ẋ = v, Ṗ_A ∋ −β_A·A_A/V_A·v, Ṗ_B ∋ β_B·A_B/V_B·v, (2.56), (2.57)).
    #[inline]
    fn stiff_part(&self, s: &[f64; N], rate: f64) -> integrator::StiffPart<3> {
        let c = &self.cyl;
        let e_a = if s[VOID_A] > 0.0 || s[PA] <= P_FLOOR_GAUGE_PA {
            0.0
        } else {
            -self.beta.at(s[PA]) * c.area_a_m2 / c.volume_a_m3(s[X])
        };
        let e_b = if s[VOID_B] > 0.0 || s[PB] <= P_FLOOR_GAUGE_PA {
            0.0
        } else {
            self.beta.at(s[PB]) * c.area_b_m2 / c.volume_b_m3(s[X])
        };
        integrator::StiffPart {
            j: V,
            a: rate,
            q: [(X, 1.0), (PA, e_a), (PB, e_b)],
        }
    }

    fn sane(&self, s: &[f64; N]) -> bool {
        let stroke = self.cyl.stroke_m;
        s.iter().all(|v| v.is_finite())
            && s[X] > -0.5 * stroke - 0.1
            && s[X] < 1.5 * stroke + 0.1
            && s[V].abs() < 1.0e3
            && s[PA] < P_SANE_MAX_PA
            && s[PB] < P_SANE_MAX_PA
            && s[PS] < P_SANE_MAX_PA
    }

    /// Largest eigenvalue magnitude expected during the next `dt`, 1/s, and
    /// the term that sets it: of all terms, and of all but the friction's
    /// tanh (which the exponential step integrates exactly). Chamber terms use β/V·(∂Q/∂p + leakage) at a
    /// quarter of the present pressure drops (a drop may shrink within the
    /// interval) and the largest spool opening reachable at the slew limit.
    fn stiffness(&self, u_d: f64, dt: f64) -> [(f64, &'static str); 2] {
        let s = &self.state;
        let c = &self.cyl;
        let p_s = self.supply_pressure(self.t, s);
        let reach = s[XV]
            .abs()
            .max(s[Y1].abs())
            .max(u_d.abs())
            .min(s[XV].abs() + self.spool.slew * dt);
        let xv = reach
            .min(1.0)
            .copysign(if s[XV] != 0.0 { s[XV] } else { u_d });
        let q = |p_a: f64, p_b: f64| self.flow.pressure_slopes(xv, p_a, p_b, p_s, self.p_t);
        // Pressure drops shrunk to a quarter around their edge pressures.
        let (sa, sb) = if xv >= 0.0 {
            q(
                p_s - 0.25 * (p_s - s[PA]),
                self.p_t + 0.25 * (s[PB] - self.p_t),
            )
        } else {
            q(
                self.p_t + 0.25 * (s[PA] - self.p_t),
                p_s - 0.25 * (p_s - s[PB]),
            )
        };
        let (ba, bb) = (self.beta.at(s[PA]), self.beta.at(s[PB]));
        let (va, vb) = (c.volume_a_m3(s[X]), c.volume_b_m3(s[X]));
        let lk = &self.leak;
        let (ra, rb) = self.relief.chamber_slopes(s[PA], s[PB], self.p_t);
        let lam_a = ba / va * (sa + lk.cross_port_m3_s_pa + lk.external_a_m3_s_pa + ra);
        let lam_b = bb / vb * (sb + lk.cross_port_m3_s_pa + lk.external_b_m3_s_pa + rb);
        let ld = self.load.at(s[X]);
        let k_h = ba * c.area_a_m2 * c.area_a_m2 / va + bb * c.area_b_m2 * c.area_b_m2 / vb;
        let lam_mech = (k_h / ld.mass_kg).sqrt();
        let lam_fric = motion::friction_stiffness(&self.friction, ld.friction_scale) / ld.mass_kg;
        let near_stop = s[X] < 1e-3 || s[X] > c.stroke_m - 1e-3;
        let lam_stop = if near_stop {
            motion::STOP_OMEGA_RAD_S * (1.0 + motion::STOP_ZETA)
        } else {
            0.0
        };
        let lam_pump = self.pump.map_or(0.0, |p| {
            let w = p.swivel_omega_rad_s * (2.0 * p.swivel_zeta + 1.0);
            let relief = self.relief.supply_slope(p_s, self.p_t);
            w.max(supply::BETA_PS_PA / p.volume_m3 * (p.leakage_m3_s_pa + sa.max(sb) + relief))
        });
        let terms = [
            (self.spool.stiffness(), "the spool dynamics"),
            (lam_a, "chamber A (β/V·∂Q/∂p)"),
            (lam_b, "chamber B (β/V·∂Q/∂p)"),
            (lam_mech, "the hydraulic spring"),
            (lam_fric, "the friction's tanh"),
            (lam_stop, "the end stop"),
            (lam_pump, "the pump"),
        ];
        let largest = |skip: Option<usize>| {
            terms
                .iter()
                .enumerate()
                .filter(|(i, _)| Some(*i) != skip)
                .fold(
                    (0.0, "nothing"),
                    |acc, (_, &t)| if t.0 > acc.0 { t } else { acc },
                )
        };
        // Index 4 is the friction's tanh.
        [largest(None), largest(Some(4))]
    }
}

#[cfg(test)]
mod tests {
    use crate::sim::{RunOptions, Simulation, run};
    use crate::{NoCatalog, Scenario, presets};

    fn scenario(name: &str, integrator: &str) -> Scenario {
        let mut doc = presets::scenario_document(name).expect("preset");
        doc["sim"]["integrator"] = serde_json::json!(integrator);
        Scenario::from_value(doc, &NoCatalog).expect("valid preset")
    }

    /// The exponential step on axis 3 (issue #14): one substep in nearly
    /// every period, stable through TC3's stick-slip dwells (v ≈ 0, where
    /// the friction's rate is 1.4e4 1/s, h·rate = 14), and the run agrees
    /// with classical RK4 at the guard's 8 substeps: RMS and maximum error
    /// to 1e−4 (the UI shows 4 digits), x_P to 2e−7 m at every sample
    /// (measured 8.1e−8 / 5.5e−8 m on TC3 PI / M-P, mostly from the 1 µm
    /// position quantiser rounding the other way at a few samples).
    #[test]
    fn exponential_step_matches_rk4_on_axis3_with_one_substep() {
        let opts = RunOptions {
            trace_every: 1,
            max_samples: usize::MAX,
        };
        for name in ["axis3_tc3", "axis3_tc3_mp"] {
            let rk4 = run(&scenario(name, "rk4"), &opts).expect("rk4 run");
            let exp_s = scenario(name, "exponential");
            let exp = run(&exp_s, &opts).expect("exponential run");
            let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
            assert!(rel(exp.metrics.rms_error_m, rk4.metrics.rms_error_m) < 1e-4);
            assert!(rel(exp.metrics.max_error_m, rk4.metrics.max_error_m) < 1e-4);
            assert_eq!(exp.trace.len(), rk4.trace.len());
            let dx = exp
                .trace
                .iter()
                .zip(&rk4.trace)
                .map(|(a, b)| (a.x_m - b.x_m).abs())
                .fold(0.0, f64::max);
            assert!(dx < 2e-7, "{name}: max |Δx| {dx:e} m");
            let mut sim = Simulation::new(&exp_s).expect("sim");
            let (mut one, mut most) = (0usize, 0usize);
            for _ in 0..exp_s.sim.steps() {
                sim.step().expect("step");
                let n = sim.plant().last_substeps();
                one += usize::from(n == 1);
                most = most.max(n);
            }
            assert!(
                one as f64 >= 0.9 * exp_s.sim.steps() as f64,
                "{name}: {one} of {} periods in one substep",
                exp_s.sim.steps()
            );
            assert!(most <= 8, "{name}: {most} substeps");
        }
    }

    /// Where the friction does not set the substep count (axis 2), the
    /// exponential setting runs classical RK4: the same bits.
    #[test]
    fn exponential_setting_is_rk4_where_the_friction_does_not_bind() {
        let opts = RunOptions {
            trace_every: 1,
            max_samples: usize::MAX,
        };
        let rk4 = run(&scenario("axis2_tc1", "rk4"), &opts).expect("rk4 run");
        let exp = run(&scenario("axis2_tc1", "exponential"), &opts).expect("exponential run");
        assert_eq!(
            exp.metrics.rms_error_m.to_bits(),
            rk4.metrics.rms_error_m.to_bits()
        );
        assert!(
            exp.trace
                .iter()
                .zip(&rk4.trace)
                .all(|(a, b)| a.x_m.to_bits() == b.x_m.to_bits()
                    && a.p_a_pa.to_bits() == b.p_a_pa.to_bits())
        );
    }
}
