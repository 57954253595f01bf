//! The seed's controller parameters per test case (Tables A.6–A.15, "input
//! normalised to 100 %", converted per SPEC §7: K_f in m/s per unit input,
//! errors and boundary layers in m, ū in m/s), with the number of tuning
//! parameters for the figure-9.1 comparison. Where a table is garbled or
//! silent the entry says what was chosen instead.

use super::{Compensator, ControllerConfig};
use crate::error::{ScenarioError, SimError};
use crate::linear::LinearError;
use crate::linear::loops::{LoopOptions, pi_tf, plant_path};
use crate::linear::margins::margins;
use crate::linear::model::{DEFAULT_OPENING, Direction, FlowGainBasis, linearize};
use crate::linear::scan::critical_position;
use crate::metrics::{Metrics, MetricsAccumulator};
use crate::params::PlantParams;
use crate::scenario::{NoCatalog, Scenario};
use crate::sim::{RunOptions, run};

/// The seed's three test cases (SPEC §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TestCase {
    Tc1,
    Tc2,
    Tc3,
}

impl TestCase {
    pub const ALL: [TestCase; 3] = [TestCase::Tc1, TestCase::Tc2, TestCase::Tc3];

    fn pick<T: Copy>(self, v: [T; 3]) -> T {
        v[self as usize]
    }

    /// Preset name of the reference program.
    pub fn name(self) -> &'static str {
        self.pick(["tc1", "tc2", "tc3"])
    }
}

/// One controller of the comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedTuning {
    /// Name as in the seed.
    pub label: &'static str,
    pub config: ControllerConfig,
    /// Number of tuning parameters the engineer sets.
    pub tuning_parameters: u32,
    /// Where the numbers come from.
    pub source: &'static str,
}

/// Switching-integrator window of the benchmark PI and the PI-AGC (SPEC §5).
pub const PI_WINDOW_M: f64 = 0.001;
/// δ_isw of the final M-STA (SPEC §5).
pub const MSTA_WINDOW_M: f64 = 0.0002;
/// A window larger than any error: the always-integrating chapter-7 M-STA.
pub const ALWAYS_M: f64 = 1.0;
/// Exponent of the M-P (Table A.13 is garbled; value chosen, see docs/figure-9-1.md).
pub const MP_GAMMA: f64 = 0.7;
/// Target gain margin of the M-P's α (section 7.6.1: "GM ≈ 8 dB").
pub const MP_GAIN_MARGIN_DB: f64 = 8.0;

const AGC: Compensator = Compensator::Agc;

/// Every controller of figure 9.1 for one test case. `mp_alpha` is the
/// M-P gain (see [`mp_alpha_for_gain_margin`]).
pub fn seed_tunings(tc: TestCase, mp_alpha: f64) -> Vec<SeedTuning> {
    let kp = tc.pick([4.0, 4.0, 11.62]);
    let ki = tc.pick([4.0, 4.0, 8.30]);
    let phi = tc.pick([0.009, 0.004, 0.010]);
    let reach_gain = tc.pick([4.0, 4.0, 11.62]);
    let c_bar = tc.pick([0.03, 0.02, 0.05]);
    vec![
        SeedTuning {
            label: "PI (benchmark)",
            config: ControllerConfig::Pi {
                kp,
                ki,
                kf_pos: tc.pick([0.45, 0.45, 0.34]),
                kf_neg: tc.pick([0.29, 0.29, 0.27]),
                integral_window_m: PI_WINDOW_M,
            },
            tuning_parameters: 5,
            source: "Table A.6; δ_isw = 1 mm (SPEC §5)",
        },
        SeedTuning {
            label: "PI-AGC",
            config: ControllerConfig::PiAgc {
                kp,
                ki,
                integral_window_m: PI_WINDOW_M,
                compensator: AGC,
                adaptation: None,
            },
            tuning_parameters: 3,
            source: "K_p, K_i, δ_isw of Table A.6 (section 3.2)",
        },
        SeedTuning {
            label: "1SMC-e",
            config: ControllerConfig::Smc1E {
                alpha: tc.pick([0.025, 0.025, 0.055]),
                reaching_gain: reach_gain,
                reaching_exponent: 0.875,
                boundary_layer_m: phi,
                compensator: AGC,
            },
            tuning_parameters: 4,
            source: "Table A.7",
        },
        SeedTuning {
            label: "1SMC-S",
            config: ControllerConfig::Smc1S {
                alpha: 0.025,
                lambda: std::f64::consts::PI,
                reaching_gain: reach_gain,
                reaching_exponent: 0.875,
                boundary_layer_m: phi,
                compensator: AGC,
            },
            tuning_parameters: 5,
            source: "Table A.8 (λ printed as π)",
        },
        SeedTuning {
            label: "PCA",
            config: ControllerConfig::Pca {
                alpha: tc.pick([0.025, 0.025, 0.030]),
                lambda: tc.pick([1.0, 1.0, 0.7]),
                gamma: 0.875,
                reaching_gain: reach_gain,
                reaching_exponent: 0.875,
                boundary_layer_m: phi,
                compensator: AGC,
            },
            tuning_parameters: 5,
            source: "Table A.9; one γ = 0.875 for surface and reaching law (6.3.1)",
        },
        SeedTuning {
            label: "TA",
            config: ControllerConfig::Ta {
                alpha1: tc.pick([0.042, 0.042, 0.053]),
                alpha2: tc.pick([0.020, 0.020, 0.025]),
                reaching_gain: 4.0,
                reaching_exponent: 0.875,
                boundary_layer_m: tc.pick([0.004, 0.003, 0.004]),
                compensator: AGC,
            },
            tuning_parameters: 5,
            source: "Table A.10",
        },
        SeedTuning {
            label: "STA",
            config: ControllerConfig::Sta {
                c_bar,
                compensator: AGC,
            },
            tuning_parameters: 1,
            source: "Table A.11, (6.26)",
        },
        SeedTuning {
            label: "STA-B",
            config: ControllerConfig::StaB {
                c_bar,
                boundary_layer_m: 0.0005,
                compensator: AGC,
            },
            tuning_parameters: 2,
            source: "Table A.12",
        },
        SeedTuning {
            label: "M-P",
            config: ControllerConfig::Mp {
                alpha: mp_alpha,
                gamma: MP_GAMMA,
                error_unit_m: 0.001,
                compensator: AGC,
            },
            tuning_parameters: 2,
            source: "α for GM ≈ 8 dB on the compensated drive (7.6.1); γ chosen (Table A.13 garbled)",
        },
        SeedTuning {
            label: "M-TA",
            config: ControllerConfig::Mta {
                alpha1: ki,
                alpha2: kp,
                delta: tc.pick([7.0, 8.0, 13.0]),
                error_unit_m: 0.001,
                compensator: AGC,
            },
            tuning_parameters: 3,
            source: "Table A.14: α_1 = K_i (on ∫e), α_2 = K_p (on e)",
        },
        SeedTuning {
            label: "M-STA",
            config: ControllerConfig::Msta {
                gamma_bar: tc.pick([4.0, 2.0, 3.0]),
                delta: 8.0,
                integral_window_m: ALWAYS_M,
                error_unit_m: 0.001,
                compensator: AGC,
                adaptation: None,
            },
            tuning_parameters: 2,
            source: "Table A.15, (7.26) with (7.45), integral always on",
        },
        SeedTuning {
            label: "M-STA (9.1), δ_isw 0.2 mm",
            config: ControllerConfig::Msta {
                gamma_bar: tc.pick([4.0, 2.0, 3.0]),
                delta: 8.0,
                integral_window_m: MSTA_WINDOW_M,
                error_unit_m: 0.001,
                compensator: AGC,
                adaptation: None,
            },
            tuning_parameters: 3,
            source: "Table A.15 + δ_isw = 0.2 mm (SPEC §5), final form (9.1)–(9.3)",
        },
        SeedTuning {
            label: "3TA",
            config: ControllerConfig::Ta3 {
                alpha: 0.05,
                lambda: 0.5,
                reaching_gain: 0.0,
                reaching_exponent: 0.875,
                boundary_layer_m: tc.pick([0.004, 0.004, 0.004]),
                filter_time_constant_s: 0.05,
                compensator: AGC,
            },
            tuning_parameters: 6,
            source: "not tabulated (TC2 simulation only, φ_b = 4 mm): α = 0.05 from a sweep on TC2, λ = 0.5, τ_f = 50 ms chosen",
        },
    ]
}

/// The M-P gain α that gives the P loop α·(compensated drive) the gain
/// margin `gm_db` at the critical position (section 7.6.1), taking the
/// smaller α of the two directions. Loop model: the twin's linear parts.
pub fn mp_alpha_for_gain_margin(
    p: &PlantParams,
    gm_db: f64,
    control_period_s: f64,
) -> Result<f64, LinearError> {
    let x = critical_position(p)?.x_m;
    let opts = LoopOptions::twin(control_period_s);
    let mut alpha = f64::INFINITY;
    for d in Direction::BOTH {
        let m = linearize(p, x, d, DEFAULT_OPENING, FlowGainBasis::Local)?.compensated();
        let l = pi_tf(1.0, 0.0, 1.0).series(&plant_path(&m.h1(), &p.valve.dynamics, &opts));
        let gm_unit = margins(&l)?
            .gain_margin_db
            .ok_or_else(|| LinearError::Failed("no phase crossover".into()))?;
        alpha = alpha.min(10f64.powf((gm_unit - gm_db) / 20.0));
    }
    Ok(alpha)
}

/// Preset scenario of a test case (axis 2 for TC1/TC2, axis 3 for TC3).
pub fn preset_name(tc: TestCase) -> &'static str {
    tc.pick(["axis2_tc1", "axis2_tc2", "axis3_tc3"])
}

/// The preset scenario document (SPEC §7 JSON) of `tc` with `config`.
pub fn seed_document(
    tc: TestCase,
    config: &ControllerConfig,
) -> Result<serde_json::Value, ScenarioError> {
    let mut doc = crate::presets::scenario_document(preset_name(tc))
        .ok_or_else(|| ScenarioError::new("reference.name", "preset missing"))?;
    doc["controller"] = serde_json::to_value(config)
        .map_err(|e| ScenarioError::new("controller", e.to_string()))?;
    Ok(doc)
}

/// The preset scenario of `tc` with `config` as its controller.
pub fn seed_scenario(tc: TestCase, config: &ControllerConfig) -> Result<Scenario, ScenarioError> {
    Scenario::from_value(seed_document(tc, config)?, &NoCatalog)
}

/// Run `config` on the preset of `tc`; metrics with settling measured
/// against `settling_band_m` (the run's default band is 0.5 mm, too wide to
/// separate the better controllers).
pub fn evaluate(
    tc: TestCase,
    config: &ControllerConfig,
    settling_band_m: f64,
) -> Result<Metrics, SimError> {
    let scenario = seed_scenario(tc, config)?;
    let opts = RunOptions {
        trace_every: 1,
        max_samples: usize::MAX,
    };
    let result = run(&scenario, &opts)?;
    let period = scenario.sim.control_period_s;
    let mut acc = MetricsAccumulator::with_band(&scenario.reference, 0.0, period, settling_band_m);
    for s in &result.trace {
        acc.push(s);
    }
    Ok(acc.finish())
}
