//! Robustness check (issue #7): the final controller parameters against a
//! set of perturbed *true* plants — supply pressure, equivalent mass, bulk
//! modulus / air content, friction, valve flow gain (true K_vA against the
//! data-sheet K̂_vA the compensator keeps), sensor noise — as one-at-a-time
//! corners, two combined corners and a seeded Monte Carlo sample.
//!
//! Only the plant is perturbed: the evaluation closure must keep the drive
//! model (K̂_vA, σ, A_A, μ) of the nominal data sheet, which is exactly the
//! situation of a drive commissioned from data sheets.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::PointMetrics;
use super::metrics::Outcome;
use super::progress::{Cancelled, Progress};
use crate::control::ControllerConfig;
use crate::error::ScenarioError;
use crate::params::{LoadParams, PlantParams, SupplyParams};

/// Half-widths of the perturbations (relative unless stated).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerturbationRanges {
    /// Supply pressure ±(0.15 = 15 %).
    pub supply_pressure: f64,
    /// Equivalent mass (boom: inertia and mass) ±(0.5).
    pub mass: f64,
    /// Fluid bulk modulus β_F (and a constant β_e) ±(0.3).
    pub bulk_modulus: f64,
    /// Air content ε_Air0 multiplied or divided by this (2).
    pub air_factor: f64,
    /// Viscous, Coulomb and Stribeck friction ±(0.5).
    pub friction: f64,
    /// True K_vA against the data-sheet K̂_vA ±(0.15).
    pub valve_gain: f64,
    /// Position noise standard deviation when noise is on, m (5 µm).
    pub position_noise_m: f64,
    /// Pressure noise standard deviation when noise is on, Pa (0.5 bar).
    pub pressure_noise_pa: f64,
}

impl Default for PerturbationRanges {
    fn default() -> Self {
        Self {
            supply_pressure: 0.15,
            mass: 0.5,
            bulk_modulus: 0.3,
            air_factor: 2.0,
            friction: 0.5,
            valve_gain: 0.15,
            position_noise_m: 5e-6,
            pressure_noise_pa: 0.5e5,
        }
    }
}

impl PerturbationRanges {
    pub fn validate(&self, prefix: &str) -> Result<(), ScenarioError> {
        let rel = [
            ("supply_pressure", self.supply_pressure, 0.9),
            ("mass", self.mass, 0.9),
            ("bulk_modulus", self.bulk_modulus, 0.9),
            ("friction", self.friction, 1.0),
            ("valve_gain", self.valve_gain, 0.9),
        ];
        for (name, v, hi) in rel {
            check(prefix, name, v, 0.0, hi)?;
        }
        check(prefix, "air_factor", self.air_factor, 1.0, 100.0)?;
        check(prefix, "position_noise_m", self.position_noise_m, 0.0, 1e-2)?;
        check(
            prefix,
            "pressure_noise_pa",
            self.pressure_noise_pa,
            0.0,
            1e7,
        )
    }
}

fn check(prefix: &str, name: &str, v: f64, lo: f64, hi: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(ScenarioError::new(
            format!("{prefix}.{name}"),
            format!("must be in [{lo}, {hi}] (got {v})"),
        ))
    }
}

/// Multipliers of one perturbed plant (1 = nominal) and its noise setting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantCase {
    pub name: String,
    pub supply_pressure: f64,
    pub mass: f64,
    pub bulk_modulus: f64,
    pub air_fraction: f64,
    pub friction: f64,
    /// True K_vA / data-sheet K̂_vA.
    pub valve_gain: f64,
    /// Sensor noise switched on, with this seed.
    pub noise_seed: Option<u64>,
}

impl PlantCase {
    pub fn nominal() -> Self {
        Self {
            name: "nominal".into(),
            supply_pressure: 1.0,
            mass: 1.0,
            bulk_modulus: 1.0,
            air_fraction: 1.0,
            friction: 1.0,
            valve_gain: 1.0,
            noise_seed: None,
        }
    }

    fn named(name: &str) -> Self {
        Self {
            name: name.into(),
            ..Self::nominal()
        }
    }

    /// The perturbed true plant. The air content is capped at 0.5.
    pub fn apply(&self, p: &PlantParams, r: &PerturbationRanges) -> PlantParams {
        let mut q = p.clone();
        match &mut q.supply {
            SupplyParams::Constant { pressure_pa, .. } => *pressure_pa *= self.supply_pressure,
            SupplyParams::Pump { pump, .. } => pump.set_pressure_pa *= self.supply_pressure,
        }
        match &mut q.load {
            LoadParams::Mass { mass_kg, .. } => *mass_kg *= self.mass,
            // A heavier payload on the link scales its inertia and its mass
            // (hence the gravity moment) alike.
            LoadParams::Boom(b) => {
                b.inertia_kg_m2 *= self.mass;
                b.mass_kg *= self.mass;
            }
        }
        q.fluid.beta_fluid_pa *= self.bulk_modulus;
        if let Some(b) = &mut q.fluid.constant_bulk_modulus_pa {
            *b *= self.bulk_modulus;
        }
        q.fluid.air_fraction = (q.fluid.air_fraction * self.air_fraction).min(0.5);
        q.friction.viscous_ns_m *= self.friction;
        q.friction.coulomb_n *= self.friction;
        q.friction.stribeck_n *= self.friction;
        q.valve.k_va *= self.valve_gain;
        if let Some(seed) = self.noise_seed {
            q.sensors.position_noise_m = q.sensors.position_noise_m.max(r.position_noise_m);
            q.sensors.pressure_noise_pa = q.sensors.pressure_noise_pa.max(r.pressure_noise_pa);
            q.sensors.seed = seed;
        }
        q
    }
}

fn pct(x: f64) -> String {
    format!("{:+.0} %", x * 100.0)
}

/// Nominal, each perturbation alone at both ends, sensor noise alone, and
/// two combined corners: "fast and soft" (high true gain, heavy, soft
/// fluid, low friction: least stability margin) and "slow and stiff"
/// (low gain, light, stiff fluid, high friction: largest errors).
pub fn corner_cases(r: &PerturbationRanges, seed: u64) -> Vec<PlantCase> {
    let mut v = vec![PlantCase::nominal()];
    for s in [-1.0, 1.0] {
        let mut c = PlantCase::named(&format!("supply pressure {}", pct(s * r.supply_pressure)));
        c.supply_pressure = 1.0 + s * r.supply_pressure;
        v.push(c);
        let mut c = PlantCase::named(&format!("mass {}", pct(s * r.mass)));
        c.mass = 1.0 + s * r.mass;
        v.push(c);
        let (air, what) = if s < 0.0 {
            (r.air_factor, "soft")
        } else {
            (1.0 / r.air_factor, "stiff")
        };
        let mut c = PlantCase::named(&format!(
            "{what} fluid: bulk modulus {}, air ×{air:.2}",
            pct(s * r.bulk_modulus)
        ));
        c.bulk_modulus = 1.0 + s * r.bulk_modulus;
        c.air_fraction = air;
        v.push(c);
        let mut c = PlantCase::named(&format!("friction {}", pct(s * r.friction)));
        c.friction = 1.0 + s * r.friction;
        v.push(c);
        let mut c = PlantCase::named(&format!("valve gain K_vA/K̂_vA {}", pct(s * r.valve_gain)));
        c.valve_gain = 1.0 + s * r.valve_gain;
        v.push(c);
    }
    let mut c = PlantCase::named("sensor noise");
    c.noise_seed = Some(seed);
    v.push(c);
    v.extend(combined_corners(r, seed));
    v
}

/// The two combined corners of [`corner_cases`]: "fast and soft" and
/// "slow and stiff" (with sensor noise).
pub fn combined_corners(r: &PerturbationRanges, seed: u64) -> [PlantCase; 2] {
    [
        PlantCase {
            name: "combined: fast and soft".into(),
            supply_pressure: 1.0 + r.supply_pressure,
            mass: 1.0 + r.mass,
            bulk_modulus: 1.0 - r.bulk_modulus,
            air_fraction: r.air_factor,
            friction: 1.0 - r.friction,
            valve_gain: 1.0 + r.valve_gain,
            noise_seed: Some(seed),
        },
        PlantCase {
            name: "combined: slow and stiff".into(),
            supply_pressure: 1.0 - r.supply_pressure,
            mass: 1.0 - r.mass,
            bulk_modulus: 1.0 + r.bulk_modulus,
            air_fraction: 1.0 / r.air_factor,
            friction: 1.0 + r.friction,
            valve_gain: 1.0 - r.valve_gain,
            noise_seed: Some(seed),
        },
    ]
}

/// Which plants a sweep judges each grid point on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SweepPlants {
    /// The nominal twin only (the seed's guide, on the data-sheet plant).
    #[default]
    Nominal,
    /// The worst of the nominal plant and the two combined corners of the
    /// default ranges (seed 1): a point is only as good as its worst plant,
    /// so the recommendation keeps its margin when the real axis differs.
    Corners,
}

impl SweepPlants {
    /// The true plants to run each grid point on, nominal first.
    pub fn plants(self, nominal: &PlantParams) -> Vec<PlantParams> {
        let mut v = vec![nominal.clone()];
        if self == Self::Corners {
            let r = PerturbationRanges::default();
            v.extend(combined_corners(&r, 1).iter().map(|c| c.apply(nominal, &r)));
        }
        v
    }
}

/// Evaluate a setting on every plant and keep the worst figures (a failed
/// run fails the setting). `eval` as for [`robustness_check`].
pub fn worst_over<F, E>(
    plants: &[PlantParams],
    c: &ControllerConfig,
    eval: &F,
) -> Result<PointMetrics, String>
where
    F: Fn(&PlantParams, &ControllerConfig) -> Result<PointMetrics, E>,
    E: std::fmt::Display,
{
    let runs = plants
        .iter()
        .map(|p| eval(p, c).map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    PointMetrics::worst_of(&runs).ok_or_else(|| "no plant to run".to_string())
}

/// SplitMix64 step: decorrelates the per-sample seeds derived from one seed.
fn mix(seed: u64, i: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(i + 1));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Monte Carlo sample `i`: every multiplier uniform in its range (the air
/// factor log-uniform), sensor noise on with its own seed. The sample
/// depends only on (seed, i), never on the thread that draws it.
pub fn monte_carlo_case(r: &PerturbationRanges, seed: u64, i: usize) -> PlantCase {
    let mut rng = ChaCha8Rng::seed_from_u64(mix(seed, i as u64));
    let mut u = |w: f64| {
        if w > 0.0 {
            1.0 + rng.random_range(-w..=w)
        } else {
            1.0
        }
    };
    let supply_pressure = u(r.supply_pressure);
    let mass = u(r.mass);
    let bulk_modulus = u(r.bulk_modulus);
    let friction = u(r.friction);
    let valve_gain = u(r.valve_gain);
    let la = r.air_factor.ln();
    let air_fraction = if la > 0.0 {
        rng.random_range(-la..=la).exp()
    } else {
        1.0
    };
    PlantCase {
        name: format!("monte carlo #{i}"),
        supply_pressure,
        mass,
        bulk_modulus,
        air_fraction,
        friction,
        valve_gain,
        noise_seed: Some(rng.random()),
    }
}

/// All cases: corners then `samples` Monte Carlo cases.
pub fn plant_cases(r: &PerturbationRanges, seed: u64, samples: usize) -> Vec<PlantCase> {
    let mut v = corner_cases(r, seed);
    v.extend((0..samples).map(|i| monte_carlo_case(r, seed, i)));
    v
}

/// Options of a robustness check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobustnessOptions {
    pub ranges: PerturbationRanges,
    /// Number of Monte Carlo samples (24).
    pub samples: usize,
    /// Seed of the Monte Carlo draws and the noise.
    pub seed: u64,
}

impl Default for RobustnessOptions {
    fn default() -> Self {
        Self {
            ranges: PerturbationRanges::default(),
            samples: 24,
            seed: 1,
        }
    }
}

/// Most Monte Carlo samples accepted.
pub const MAX_SAMPLES: usize = 2000;

impl RobustnessOptions {
    pub fn validate(&self, prefix: &str) -> Result<(), ScenarioError> {
        self.ranges.validate(&format!("{prefix}.ranges"))?;
        if self.samples > MAX_SAMPLES {
            return Err(ScenarioError::new(
                format!("{prefix}.samples"),
                format!("must be 0 … {MAX_SAMPLES} (got {})", self.samples),
            ));
        }
        Ok(())
    }

    /// Number of runs for `controllers` controllers.
    pub fn runs(&self, controllers: usize) -> usize {
        controllers * (corner_cases(&self.ranges, self.seed).len() + self.samples)
    }
}

/// One case and how the controller did on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    pub case: PlantCase,
    pub outcome: Outcome,
}

/// Summary statistics of one figure over the completed runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Distribution {
    pub count: usize,
    pub mean: f64,
    pub p50: f64,
    pub p90: f64,
    pub max: f64,
}

impl Distribution {
    /// Nearest-rank percentiles; `None` for an empty sample.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Some(Self {
            count: v.len(),
            mean: v.iter().sum::<f64>() / v.len() as f64,
            p50: rank(0.5),
            p90: rank(0.9),
            max: v[v.len() - 1],
        })
    }
}

/// The worst case of one figure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Worst {
    pub case: String,
    pub value_m: f64,
}

/// One controller's robustness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerRobustness {
    pub label: String,
    pub controller: ControllerConfig,
    /// Corner cases, nominal first.
    pub corners: Vec<CaseResult>,
    pub monte_carlo: Vec<CaseResult>,
    /// Worst RMS and max error over all completed cases.
    pub worst_rms_error: Option<Worst>,
    pub worst_max_error: Option<Worst>,
    /// Names of cases that diverged or limit-cycled.
    pub unstable_cases: Vec<String>,
    /// Distributions over the Monte Carlo cases that completed.
    pub rms_error_m: Option<Distribution>,
    pub max_error_m: Option<Distribution>,
}

/// The whole check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobustnessReport {
    pub options: RobustnessOptions,
    pub controllers: Vec<ControllerRobustness>,
}

fn worst(cases: &[&CaseResult], f: impl Fn(&PointMetrics) -> f64) -> Option<Worst> {
    cases
        .iter()
        .filter_map(|c| c.outcome.metrics().map(|m| (c, f(m))))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(c, v)| Worst {
            case: c.case.name.clone(),
            value_m: v,
        })
}

fn summarise(
    label: &str,
    controller: &ControllerConfig,
    results: Vec<CaseResult>,
    n_corners: usize,
) -> ControllerRobustness {
    let mut corners = results;
    let monte_carlo = corners.split_off(n_corners.min(corners.len()));
    let all: Vec<&CaseResult> = corners.iter().chain(monte_carlo.iter()).collect();
    let mc_metric = |f: fn(&PointMetrics) -> f64| {
        let v: Vec<f64> = monte_carlo
            .iter()
            .filter_map(|c| c.outcome.metrics().map(f))
            .collect();
        Distribution::of(&v)
    };
    ControllerRobustness {
        label: label.into(),
        controller: controller.clone(),
        worst_rms_error: worst(&all, |m| m.rms_error_m),
        worst_max_error: worst(&all, |m| m.max_error_m),
        unstable_cases: all
            .iter()
            .filter(|c| !c.outcome.is_stable())
            .map(|c| c.case.name.clone())
            .collect(),
        rms_error_m: mc_metric(|m| m.rms_error_m),
        max_error_m: mc_metric(|m| m.max_error_m),
        corners,
        monte_carlo,
    }
}

/// Run every labelled controller on every case in parallel. `eval` gets the
/// perturbed true plant and the controller and must keep the nominal drive
/// model for the compensator. Announces its runs on `progress`.
pub fn robustness_check<F, E>(
    nominal: &PlantParams,
    controllers: &[(String, ControllerConfig)],
    opts: &RobustnessOptions,
    eval: &F,
    progress: &Progress,
) -> Result<RobustnessReport, super::sweep::SweepError>
where
    F: Fn(&PlantParams, &ControllerConfig) -> Result<PointMetrics, E> + Sync,
    E: std::fmt::Display,
{
    // The inner check validates the options before it runs anything.
    progress.add_total(opts.runs(controllers.len()));
    robustness_check_inner(nominal, controllers, opts, eval, progress)
}

/// [`robustness_check`] without announcing the runs.
pub(super) fn robustness_check_inner<F, E>(
    nominal: &PlantParams,
    controllers: &[(String, ControllerConfig)],
    opts: &RobustnessOptions,
    eval: &F,
    progress: &Progress,
) -> Result<RobustnessReport, super::sweep::SweepError>
where
    F: Fn(&PlantParams, &ControllerConfig) -> Result<PointMetrics, E> + Sync,
    E: std::fmt::Display,
{
    opts.validate("robustness")?;
    let cases = plant_cases(&opts.ranges, opts.seed, opts.samples);
    let n_corners = cases.len() - opts.samples;
    let jobs: Vec<(usize, &PlantCase)> = (0..controllers.len())
        .flat_map(|k| cases.iter().map(move |c| (k, c)))
        .collect();
    let results: Vec<Option<CaseResult>> = jobs
        .par_iter()
        .map(|&(k, case)| {
            if progress.is_cancelled() {
                return None;
            }
            let plant = case.apply(nominal, &opts.ranges);
            let outcome = Outcome::from_result(eval(&plant, &controllers[k].1));
            progress.tick();
            Some(CaseResult {
                case: case.clone(),
                outcome,
            })
        })
        .collect();
    let results: Vec<CaseResult> = results
        .into_iter()
        .collect::<Option<_>>()
        .ok_or(Cancelled)?;
    let mut chunks = results.chunks(cases.len().max(1));
    let controllers = controllers
        .iter()
        .map(|(label, cfg)| {
            let chunk = chunks
                .next()
                .map(<[CaseResult]>::to_vec)
                .unwrap_or_default();
            summarise(label, cfg, chunk, n_corners)
        })
        .collect();
    Ok(RobustnessReport {
        options: *opts,
        controllers,
    })
}
