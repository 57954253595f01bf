//! Limits of an axis against its program (issue #11): the valve's velocity
//! capacity per direction against the program's peak speeds, the supply
//! pressure against the valve's and the cylinder's ratings, and stale
//! simulation settings. A program the valve cannot follow *blocks* the
//! wizard's step 1 and the tuning assist, with the way out in words.

use serde::Serialize;
use sim_core::Scenario;
use sim_core::scenario::raw::{RawScenario, RawSim};
use utoipa::ToSchema;
use valve_catalog::sizing::MARGIN_SHARE;

use crate::engine;

/// Why the program cannot be followed, and what to change.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Blocker {
    /// What is wrong, per direction, in mm/s.
    pub message: String,
    /// The two ways out: a bigger valve or a slower program.
    pub way_out: String,
}

/// The limits report of one scenario.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct AxisLimits {
    /// Program peak speed, mm/s, extending and retracting (magnitudes).
    pub peak_mm_s: [f64; 2],
    /// Steady speed at full opening with this load and supply, mm/s.
    pub capacity_mm_s: [f64; 2],
    /// Peak / capacity per direction (∞ if the load cannot be moved; JSON
    /// has no ∞: null there).
    #[schema(value_type = [Option<f64>; 2])]
    pub utilisation: [f64; 2],
    /// Set when the program cannot be followed (utilisation > 1).
    pub blocker: Option<Blocker>,
    /// Warnings that do not block (pressure ratings, margins, stale values).
    pub warnings: Vec<Warning>,
}

/// A finding that does not block a run: a stable code and a sentence for
/// the engineer.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Warning {
    /// E.g. `sizing`, `relief_opens`, `cylinder_pressure_rating`.
    pub code: String,
    pub message: String,
}

impl Warning {
    pub fn new(code: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            code: code.into(),
            message: message.into(),
        }
    }
}

/// Check a validated scenario; its document says which settings the user
/// gave (a stale one is warned about, a default is not).
pub fn check(doc: &RawScenario, sc: &Scenario, cat: &valve_catalog::Catalog) -> AxisLimits {
    let (v_ext, v_ret) = engine::peak_speeds(&sc.reference, sc.sim.control_period_s);
    let (sizing, mut warnings) = engine::sizing(sc, v_ext, -v_ret);
    let side = |extend: bool| {
        sizing.as_ref().map(|s| {
            if extend {
                s.report.extend
            } else {
                s.report.retract
            }
        })
    };
    let cap = |extend: bool| side(extend).map_or(0.0, |d| d.capacity_m_s);
    let util = |extend: bool| side(extend).map_or(f64::INFINITY, |d| d.utilisation);
    let peak = [v_ext * 1e3, -v_ret * 1e3];
    let capacity = [cap(true) * 1e3, cap(false) * 1e3];
    let utilisation = [util(true), util(false)];
    warnings.extend(pressure_warnings(sc, cat));
    warnings.extend(relief_warnings(sc));
    warnings.extend(stale_warnings(&doc.sim, sc));
    AxisLimits {
        blocker: blocker(sc, peak, capacity, utilisation),
        peak_mm_s: peak,
        capacity_mm_s: capacity,
        utilisation,
        warnings,
    }
}

/// The blocker of a document, if it validates and the program is too fast.
pub fn blocker_of(
    doc: &(impl engine::Document + ?Sized),
    resolver: &dyn sim_core::ValveResolver,
) -> Option<Blocker> {
    let raw = doc.raw().ok()?;
    let sc = Scenario::from_raw(&raw, resolver).ok()?;
    check(&raw, &sc, valve_catalog::Catalog::builtin()).blocker
}

fn blocker(sc: &Scenario, peak: [f64; 2], cap: [f64; 2], util: [f64; 2]) -> Option<Blocker> {
    let worst = util[0].max(util[1]);
    if worst <= 1.0 {
        return None;
    }
    let parts: Vec<String> = ["extending", "retracting"]
        .iter()
        .enumerate()
        .filter(|(i, _)| util[*i] > 1.0)
        .map(|(i, dir)| {
            format!(
                "{dir} the program asks {} mm/s, the valve delivers at most {} mm/s with this load \
                 and supply ({} % of its capacity)",
                round(peak[i]),
                round(cap[i]),
                round(util[i] * 100.0)
            )
        })
        .collect();
    let factor = worst / MARGIN_SHARE;
    let rated_5bar = sc.plant.valve.k_va * 5e5_f64.sqrt() * 60_000.0;
    let way_out = if worst.is_finite() {
        format!(
            "Either a valve with {}× the flow gain (at least {} l/min at 5 bar per edge instead of {}), \
             or a slower program: every move {}× longer (peak speeds ≤ {} % of the capacity); \
             a higher supply pressure also helps",
            round(factor),
            round(rated_5bar * factor),
            round(rated_5bar),
            round(factor),
            round(MARGIN_SHARE * 100.0)
        )
    } else {
        "The valve and supply cannot move this load at all: raise the supply pressure or use a \
         larger cylinder area against the load"
            .to_string()
    };
    Some(Blocker {
        message: format!(
            "The program cannot be followed: {}. Tuning cannot fix this: the valve saturates.",
            parts.join("; ")
        ),
        way_out,
    })
}

/// Supply pressure above the valve's or the cylinder's rating.
fn pressure_warnings(sc: &Scenario, cat: &valve_catalog::Catalog) -> Vec<Warning> {
    let p_s = sc.plant.supply.nominal_pressure_pa();
    let mut out = Vec::new();
    let valve_rating = sc
        .facts
        .valve_catalog_id
        .as_deref()
        .and_then(|id| cat.get(id))
        .and_then(|v| v.entry.max_pressure_bar.as_ref().map(|p| p.value * 1e5));
    let cylinder_rating = sc.facts.cylinder_rated_pressure_pa;
    for (what, rating) in [("valve", valve_rating), ("cylinder", cylinder_rating)] {
        if let Some(r) = rating.filter(|r| p_s > *r) {
            out.push(Warning::new(format!("{what}_pressure_rating"), format!(
                    "The supply pressure {} bar exceeds the {what}'s {} bar rating: lower the supply \
                     (or its relief setting) or choose a {what} rated for it",
                    round(p_s / 1e5),
                    round(r / 1e5)
                )));
        }
    }
    out
}

/// Relief valves the program would open (issue #14): the chamber pressures
/// the program's worst force needs (flow balance, `program_pressure_demand`)
/// above a port relief's cracking pressure, and a supply relief that
/// cracks below a pump's set pressure (it would pass the pump's flow).
fn relief_warnings(sc: &Scenario) -> Vec<Warning> {
    use sim_core::params::SupplyParams;
    let p = &sc.plant;
    let r = &p.relief;
    let mut out = Vec::new();
    let p_t = p.supply.tank_pressure_pa();
    if r.port_a.is_some() || r.port_b.is_some() {
        let dt = sc.sim.control_period_s.max(1e-3);
        let d = sim_core::plant::relief::program_pressure_demand(p, &sc.reference, dt);
        for (port, valve, need, t) in [
            ("A", &r.port_a, d.chamber_a_pa, d.t_a_s),
            ("B", &r.port_b, d.chamber_b_pa, d.t_b_s),
        ] {
            let Some(v) = valve.filter(|v| need > p_t + v.cracking_pa) else {
                continue;
            };
            out.push(Warning::new("relief_opens", format!(
                    "The program needs about {} bar in chamber {port} at t = {} s, above the {port}-port \
                     relief's {} bar cracking pressure: the relief will open there and the axis lose \
                     force (it lags and dissipates energy). Raise the relief setting if the cylinder is \
                     rated for it, or make that move gentler",
                    round(need / 1e5),
                    round(t),
                    round((p_t + v.cracking_pa) / 1e5)
                )));
        }
    }
    if let (Some(v), SupplyParams::Pump { pump, .. }) = (&r.supply, &p.supply)
        && p_t + v.cracking_pa < pump.set_pressure_pa
    {
        out.push(Warning::new(
            "supply_relief_below_set_pressure",
            format!(
                "The supply relief cracks at {} bar, below the pump's {} bar set pressure: it \
                 passes the pump's surplus flow all the time; set it above the set pressure",
                round((p_t + v.cracking_pa) / 1e5),
                round(pump.set_pressure_pa / 1e5)
            ),
        ));
    }
    out
}

/// `sim.initial_position_m` / `sim.duration_s` that no longer fit the program
/// (switching programs used to keep the old ones, issue #11).
fn stale_warnings(given: &RawSim, sc: &Scenario) -> Vec<Warning> {
    let mut out = Vec::new();
    let off = (sc.sim.initial_position_m - sc.reference.start_m).abs();
    if given.initial_position_m.is_some() && off > 1e-3 {
        out.push(Warning::new(
            "initial_position_off_program",
            format!(
                "sim.initial_position_m starts the axis {} mm away from the program's start: every \
                 run begins with that error (remove it to start at the program's start)",
                round(off * 1e3)
            ),
        ));
    }
    let pass = sc.reference.duration_s();
    if given.duration_s.is_some() && sc.sim.duration_s + 1e-9 < pass {
        out.push(Warning::new(
            "duration_shorter_than_program",
            format!(
                "sim.duration_s = {} s ends the run before the program ({} s)",
                round(sc.sim.duration_s),
                round(pass)
            ),
        ));
    }
    out
}

/// The chattering a switching (relay) law u_v = ±1 would have on this valve
/// and PLC cycle (seed section 4.4.1): the slew limit alone gives an
/// oscillation of amplitude a_sr = ½·Ĝ/|ẋ_v|max (4.29) with Ĝ in m/s per
/// unit command (the seed's example has g = α = 1), the delay alone
/// a_ds = Ĝ·τ (4.30), with τ the valve delay plus one control period (a
/// sampled relay switches at the next sample at the earliest).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SwitchingChatter {
    /// Ĝ at full opening, the larger of the two directions, m/s.
    pub gain_m_s: f64,
    pub slew_per_s: f64,
    pub delay_s: f64,
    pub control_period_s: f64,
    /// (4.29): ½·Ĝ/|ẋ_v|max, m.
    pub slew_amplitude_m: f64,
    /// (4.30): Ĝ·(τ_vd + T_s), m.
    pub delay_amplitude_m: f64,
}

pub fn switching_chatter(sc: &Scenario, gain_m_s: f64) -> SwitchingChatter {
    let d = &sc.plant.valve.dynamics;
    let period = sc.sim.control_period_s;
    SwitchingChatter {
        gain_m_s,
        slew_per_s: d.slew_per_s,
        delay_s: d.delay_s,
        control_period_s: period,
        slew_amplitude_m: 0.5 * gain_m_s / d.slew_per_s,
        delay_amplitude_m: gain_m_s * (d.delay_s + period),
    }
}

/// Three significant digits, no float noise.
fn round(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::{Value, json};

    fn preset(name: &str) -> (Value, Scenario) {
        let doc = sim_core::presets::scenario_document(name).expect("preset");
        let sc = Scenario::from_value(doc.clone(), &sim_core::NoCatalog).expect("valid");
        (doc, sc)
    }

    fn raw(doc: &Value) -> RawScenario {
        RawScenario::from_value(doc).expect("a document")
    }

    /// (4.29)/(4.30) on the seed's 4WRTE (slew 15/s, τ_vd 21 ms, (4.27)):
    /// Ĝ = 0.3 m/s gives 10 mm from the slew limit, 6.6 mm from the delay.
    #[test]
    fn switching_chatter_follows_the_seeds_amplitudes() {
        let (_, sc) = preset("axis2_tc1");
        let c = switching_chatter(&sc, 0.3);
        assert!(
            (c.slew_amplitude_m - 0.5 * 0.3 / sc.plant.valve.dynamics.slew_per_s).abs() < 1e-12
        );
        assert!(
            (c.delay_amplitude_m - 0.3 * (sc.plant.valve.dynamics.delay_s + 0.001)).abs() < 1e-12
        );
        assert!(
            (sc.plant.valve.dynamics.slew_per_s - 15.0).abs() < 1e-9,
            "4WRTE slew (4.27)"
        );
    }

    fn with_port_reliefs(name: &str, cracking_pa: f64) -> Scenario {
        let mut doc = sim_core::presets::scenario_document(name).expect("preset");
        let r = json!({"cracking_pressure_pa": cracking_pa, "override_pa": 1e6,
                       "rated_flow_m3_s": 0.003});
        doc["axis"]["relief_valves"] = json!({"port_a": r, "port_b": r});
        Scenario::from_value(doc, &sim_core::NoCatalog).expect("valid")
    }

    /// A port relief set below what the program needs is reported, and the
    /// twin agrees that it opens (energy dissipated); one set well above
    /// the demand is not reported and stays shut.
    #[test]
    fn a_program_that_would_open_a_port_relief_is_warned_about() {
        let codes = |sc: &Scenario| {
            relief_warnings(sc)
                .iter()
                .map(|w| w.code.clone())
                .collect::<Vec<_>>()
        };
        let energy = |sc: &Scenario| {
            let opts = sim_core::sim::RunOptions {
                trace_every: 1,
                max_samples: 0,
            };
            sim_core::sim::run(sc, &opts)
                .expect("run")
                .metrics
                .relief_energy_j
        };
        let d = sim_core::plant::relief::program_pressure_demand(
            &with_port_reliefs("axis3_tc3", 3e7).plant,
            &with_port_reliefs("axis3_tc3", 3e7).reference,
            1e-3,
        );
        let need = d.chamber_a_pa.max(d.chamber_b_pa);
        let low = with_port_reliefs("axis3_tc3", 0.8 * need);
        assert!(codes(&low).contains(&"relief_opens".to_string()), "{need}");
        assert!(energy(&low) > 0.0);
        let high = with_port_reliefs("axis3_tc3", 1.5 * need);
        assert!(codes(&high).is_empty(), "{:?}", relief_warnings(&high));
        assert_eq!(energy(&high), 0.0);
        // A supply relief below a pump's set pressure passes its flow.
        let mut doc = sim_core::presets::scenario_document("axis3_tc3").expect("preset");
        doc["axis"]["supply"] = json!({"kind": "pump", "set_pressure_pa": 2e7});
        doc["axis"]["relief_valves"] = json!({"supply": {"cracking_pressure_pa": 1.6e7,
            "override_pa": 1e6, "rated_flow_m3_s": 0.005}});
        let sc = Scenario::from_value(doc, &sim_core::NoCatalog).expect("valid");
        assert_eq!(codes(&sc), ["supply_relief_below_set_pressure"]);
    }

    #[test]
    fn the_seed_programs_are_not_blocked() {
        for name in ["axis2_tc1", "axis3_tc3"] {
            let (doc, sc) = preset(name);
            let l = check(&raw(&doc), &sc, valve_catalog::Catalog::builtin());
            assert!(l.blocker.is_none(), "{name}: {:?}", l.blocker);
        }
    }

    /// Issue #11: an undersized valve (here: TC1 three times as fast) blocks,
    /// naming the direction in mm/s and the two ways out.
    #[test]
    fn a_program_beyond_the_valve_capacity_blocks_with_the_way_out() {
        let (mut doc, _) = preset("axis2_tc1");
        doc["reference"] = json!({"kind": "segments", "start_m": 0.1, "segments": [
            {"type": "quintic", "to_m": 0.5, "duration_s": 1.3},
            {"type": "dwell", "duration_s": 1.0},
            {"type": "quintic", "to_m": 0.1, "duration_s": 1.3}]});
        doc["sim"] = json!({});
        let sc = Scenario::from_value(doc.clone(), &sim_core::NoCatalog).expect("valid");
        let b = check(&raw(&doc), &sc, valve_catalog::Catalog::builtin())
            .blocker
            .expect("blocked");
        assert!(
            b.message.contains("retracting the program asks 577 mm/s"),
            "{}",
            b.message
        );
        assert!(
            b.way_out.contains("l/min at 5 bar per edge") && b.way_out.contains("longer"),
            "{}",
            b.way_out
        );
    }

    #[test]
    fn supply_above_the_cylinder_rating_and_a_stale_start_are_warned() {
        let (mut doc, _) = preset("axis3_tc3");
        doc["axis"]["cylinder"]["rated_pressure_pa"] = json!(100e5);
        doc["sim"]["initial_position_m"] = json!(0.1);
        let sc = Scenario::from_value(doc.clone(), &sim_core::NoCatalog).expect("valid");
        let codes: Vec<String> = check(&raw(&doc), &sc, valve_catalog::Catalog::builtin())
            .warnings
            .iter()
            .map(|w| w.code.clone())
            .collect();
        assert!(
            codes.contains(&"cylinder_pressure_rating".to_string()),
            "{codes:?}"
        );
        assert!(
            codes.contains(&"initial_position_off_program".to_string()),
            "{codes:?}"
        );
    }
}
