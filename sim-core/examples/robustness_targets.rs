//! The targets of issue #15, measured (a benchmark, not a test): on axis 2 /
//! TC1 and axis 3 / TC3, with every recommendation of the tuning assist
//! accepted, the M-STA's nominal max error, its worst case over the corner
//! plants (as a multiple of nominal), the Monte Carlo median/p90 of the max
//! error next to the PI benchmark's, and the max error per cycle of a
//! three-cycle run with the true K_vA 15 % below/above the data sheet.
//! Every variant runs side by side in one invocation:
//!
//!     cargo run -p sim-core --release --example robustness_targets
//!     cargo run -p sim-core --release --example robustness_targets -- --samples 48 --seed 2
//!
//! Variants: nominal sweeps (the default before the `auto` corner judging),
//! the same with the adaptive AGC (`"adaptation": {}`, defaults), today's
//! default (`auto`: the corners judge a step whose nominal pick degrades
//! more than 5× on them) without and with adaptation, and the corner sweeps
//! (`--robust-sweeps`, safety factor 1) with adaptation.
//!
//! `--integrator rk4|exponential` sets the one-step method of every run
//! (default: the scenario's, the exponential step); `--tc3` runs axis 3
//! only.
//!
//! `--gamma-scan` prints instead, for the default path's final M-STA with
//! and without adaptation, γ̄ scaled by 0.25 … 4 with δ and δ_isw kept: the
//! nominal and the worst corner max error per γ̄ (is there a fixed γ̄ within
//! +20 % of the nominal optimum and ≤ 5× on the corners?), and the best γ̄
//! per corner plant (what a γ̄ scheduled on the plant could reach at most).

use sim_core::control::seed_tables::{TestCase, seed_scenario};
use sim_core::control::{AdaptationConfig, ControllerConfig, DriveModel};
use sim_core::plant::Integrator;
use sim_core::sim::run_with_drive;
use sim_core::tuning::{
    CommissionOptions, ControllerRobustness, Criteria, MstaParams, Progress, RobustnessOptions,
    ScenarioEval, SweepPlants, benchmark_for, commission_scenario, robustness_check,
};
use sim_core::{RunOptions, Scenario};

/// A variant of the commissioning path.
struct Variant {
    name: &'static str,
    plants: SweepPlants,
    safety_factor: f64,
    adaptation: bool,
}

const VARIANTS: [Variant; 5] = [
    Variant {
        name: "M-STA, nominal sweeps (the old default)",
        plants: SweepPlants::Nominal,
        safety_factor: 0.5,
        adaptation: false,
    },
    Variant {
        name: "M-STA nominal sweeps + adaptation",
        plants: SweepPlants::Nominal,
        safety_factor: 0.5,
        adaptation: true,
    },
    Variant {
        name: "M-STA default (auto corner judging)",
        plants: SweepPlants::Auto,
        safety_factor: 0.5,
        adaptation: false,
    },
    Variant {
        name: "M-STA default + adaptation",
        plants: SweepPlants::Auto,
        safety_factor: 0.5,
        adaptation: true,
    },
    Variant {
        name: "M-STA corner sweeps (safety 1) + adaptation",
        plants: SweepPlants::Corners,
        safety_factor: 1.0,
        adaptation: true,
    },
];

fn mm(m: f64) -> String {
    format!("{:.3}", m * 1e3)
}

/// `c` with γ̄ set to `gamma_bar` (λ and α follow from it, (9.1)–(9.3)).
fn with_gamma_bar(c: &ControllerConfig, gamma_bar: f64) -> ControllerConfig {
    let mut v = serde_json::to_value(c).expect("config");
    v["gamma_bar"] = gamma_bar.into();
    serde_json::from_value(v).expect("config with gamma_bar")
}

fn gamma_bar_of(c: &ControllerConfig) -> f64 {
    serde_json::to_value(c).expect("config")["gamma_bar"]
        .as_f64()
        .expect("an M-STA")
}

/// The γ̄ scan of `--gamma-scan` on one axis for one final M-STA.
fn gamma_scan(sc: &Scenario, name: &str, c: &ControllerConfig, o: &RobustnessOptions) {
    let g0 = gamma_bar_of(c);
    let factors = [0.25, 0.4, 0.63, 1.0, 1.6, 2.5, 4.0];
    let cases = sim_core::tuning::corner_cases(&o.ranges, o.seed);
    for passes in [0, 1] {
        let ev = ScenarioEval::new(sc).with_learning_passes(passes);
        // errors[f][case]: max error, NaN if the run failed.
        let errors: Vec<Vec<f64>> = factors
            .iter()
            .map(|f| {
                let cf = with_gamma_bar(c, g0 * f);
                cases
                    .iter()
                    .map(|k| {
                        ev.run(&k.apply(&sc.plant, &o.ranges), &cf)
                            .ok()
                            .filter(|m| m.is_finite())
                            .map_or(f64::NAN, |m| m.max_error_m)
                    })
                    .collect()
            })
            .collect();
        println!(
            "\n{name}, γ̄ scan ({passes} learning passes; δ, δ_isw as recommended; max errors in mm):\n"
        );
        println!(
            "| γ̄ | nominal | worst corner (case) | worst / nominal | K_vA −15 % | fast and soft | slow and stiff |"
        );
        println!("|---|---|---|---|---|---|---|");
        let col = |needle: &str| cases.iter().position(|k| k.name.contains(needle));
        let kva = col("valve gain K_vA/K̂_vA -15");
        let fs = col("fast and soft");
        let ss = col("slow and stiff");
        let cell = |e: &[f64], i: Option<usize>| i.map_or("-".into(), |i| mm(e[i]));
        for (f, e) in factors.iter().zip(&errors) {
            // A failed run (NaN) counts as the worst.
            let (wi, w) = e
                .iter()
                .map(|x| if x.is_nan() { f64::INFINITY } else { *x })
                .enumerate()
                .skip(1)
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, f64::NAN));
            println!(
                "| {:.3} | {} | {} ({}) | {:.1}× | {} | {} | {} |",
                g0 * f,
                mm(e[0]),
                mm(w),
                cases[wi].name,
                w / e[0],
                cell(e, kva),
                cell(e, fs),
                cell(e, ss)
            );
        }
        // The best γ̄ of the grid on each plant: a schedule's best case.
        let best: Vec<(f64, f64)> = (0..cases.len())
            .map(|i| {
                factors
                    .iter()
                    .zip(&errors)
                    .filter(|(_, e)| e[i].is_finite())
                    .map(|(f, e)| (g0 * f, e[i]))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap_or((f64::NAN, f64::NAN))
            })
            .collect();
        let (wi, w) = best
            .iter()
            .enumerate()
            .skip(1)
            .max_by(|a, b| a.1.1.total_cmp(&b.1.1))
            .map(|(i, b)| (i, b.1))
            .unwrap_or((0, f64::NAN));
        println!(
            "\nγ̄ chosen per plant (best of the grid): nominal {} mm at γ̄ {:.3}; worst corner {} mm ({} at γ̄ {:.3}), {:.1}× the nominal",
            mm(best[0].1),
            best[0].0,
            mm(w),
            cases[wi].name,
            best[wi].0,
            w / best[0].1
        );
        for (k, b) in cases.iter().zip(&best).skip(1) {
            println!("  - {}: {} mm at γ̄ {:.3}", k.name, mm(b.1), b.0);
        }
    }
}

fn parse_args() -> RobustnessOptions {
    let mut o = RobustnessOptions::default();
    let args: Vec<String> = std::env::args().skip(1).collect();
    for w in args.windows(2) {
        match w[0].as_str() {
            "--samples" => o.samples = w[1].parse().expect("--samples N"),
            "--seed" => o.seed = w[1].parse().expect("--seed S"),
            _ => {}
        }
    }
    o
}

/// The final parameters the commissioning recommends for `v` (adaptation
/// on in the sweeps too, when the variant has it).
fn commissioned(sc: &Scenario, v: &Variant) -> ControllerConfig {
    let opts = CommissionOptions {
        sweep_plants: v.plants,
        criteria: Criteria {
            safety_factor: v.safety_factor,
            ..Criteria::default()
        },
        adaptation: v.adaptation.then(AdaptationConfig::default),
        robustness: None,
        ..CommissionOptions::default()
    };
    let r = commission_scenario(sc, None, &opts, &Progress::new()).expect("commissioning");
    for st in &r.steps {
        if let Some(c) = &st.corner_check {
            println!(
                "  {} step {}: judged on {:?}; nominal pick {:.4} degrades {} on {}",
                v.name,
                st.number,
                st.judged_on,
                c.nominal_pick,
                c.degradation
                    .map_or("(failed)".into(), |d| format!("{d:.1}×")),
                c.worst_case
            );
        }
        if let Some(n) = &st.nominal_pass {
            let nominal_at = |v: f64| {
                n.sweep
                    .points
                    .iter()
                    .find(|p| p.value == v)
                    .and_then(|p| p.outcome.metrics())
                    .map_or("-".into(), |m| mm(m.max_error_m))
            };
            let best = n
                .sweep
                .points
                .iter()
                .filter_map(|p| p.outcome.metrics().map(|m| (p.value, m.max_error_m)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            println!(
                "    nominal twin: max e {} mm at the nominal pick, {} mm at the corner pick {:.4}; best on the grid {}",
                nominal_at(n.recommendation.value),
                nominal_at(st.recommendation.value),
                st.recommendation.value,
                best.map_or("-".into(), |(v, e)| format!("{} mm at {v:.4}", mm(e)))
            );
        }
    }
    r.final_params.to_config()
}

/// Max error per cycle of `repeat` cycles with true K_vA = factor × K̂_vA.
fn per_cycle_max(sc: &Scenario, c: &ControllerConfig, factor: f64, repeat: u32) -> Vec<f64> {
    let mut s = sc.clone();
    s.controller = c.clone();
    let drive = DriveModel::from_plant(&s.plant);
    s.plant.valve.k_va *= factor;
    s.reference.repeat = repeat;
    s.sim.duration_s = s.reference.pass_s() * f64::from(repeat);
    let r = run_with_drive(
        &s,
        drive,
        &RunOptions {
            trace_every: 1,
            max_samples: 0,
        },
    )
    .expect("run");
    r.cycles.iter().map(|m| m.max_error_m).collect()
}

fn row(r: &ControllerRobustness) -> String {
    let nominal = r.corners[0]
        .outcome
        .metrics()
        .map_or(f64::NAN, |m| m.max_error_m);
    let worst = r
        .corners
        .iter()
        .filter_map(|c| c.outcome.metrics().map(|m| (m.max_error_m, &c.case.name)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let (w, case) = worst.map_or((f64::NAN, "-".to_string()), |(w, n)| (w, n.clone()));
    let kva = |name: &str| {
        r.corners
            .iter()
            .find(|c| c.case.name.contains("valve gain") && c.case.name.contains(name))
            .and_then(|c| c.outcome.metrics())
            .map_or("-".into(), |m| mm(m.max_error_m))
    };
    let mc = r
        .max_error_m
        .map_or("-".into(), |d| format!("{} / {}", mm(d.p50), mm(d.p90)));
    let failing: Vec<&str> = r
        .corners
        .iter()
        .chain(&r.monte_carlo)
        .filter(|c| !c.outcome.is_stable())
        .map(|c| c.case.name.as_str())
        .collect();
    format!(
        "| {} | {} | {} ({case}) | {:.1}× | {mc} | {} / {} | {} |",
        r.label,
        mm(nominal),
        mm(w),
        w / nominal,
        kva("-15"),
        kva("+15"),
        if failing.is_empty() {
            "none".into()
        } else {
            failing.join(", ")
        }
    )
}

/// The preset scenario of `tc` with the `--integrator` of the command line.
fn preset(tc: TestCase, placeholder: &ControllerConfig) -> Scenario {
    let mut sc = seed_scenario(tc, placeholder).expect("preset scenario");
    let args: Vec<String> = std::env::args().collect();
    if let Some(w) = args.windows(2).find(|w| w[0] == "--integrator") {
        sc.sim.numerics.integrator = match w[1].as_str() {
            "rk4" => Integrator::Rk4,
            "exponential" => Integrator::Exponential,
            other => panic!("--integrator rk4|exponential, not {other}"),
        };
    }
    sc
}

fn main() {
    let ropts = parse_args();
    let only_tc3 = std::env::args().any(|a| a == "--tc3");
    if std::env::args().any(|a| a == "--gamma-scan") {
        for tc in [TestCase::Tc1, TestCase::Tc3] {
            let placeholder = MstaParams::step2_start(1.0, 1e-3, Default::default()).to_config();
            let sc = preset(tc, &placeholder);
            for v in &VARIANTS[2..4] {
                let c = commissioned(&sc, v);
                println!(
                    "\n### {tc:?}, {}: {}",
                    v.name,
                    serde_json::to_string(&c).unwrap_or_default()
                );
                gamma_scan(&sc, v.name, &c, &ropts);
            }
        }
        return;
    }
    println!(
        "Robustness check: 14 corners + {} Monte Carlo plants, seed {}; max errors in mm.\n",
        ropts.samples, ropts.seed
    );
    for (tc, axis) in [
        (TestCase::Tc1, "axis 2 / TC1"),
        (TestCase::Tc3, "axis 3 / TC3"),
    ] {
        if only_tc3 && tc != TestCase::Tc3 {
            continue;
        }
        let placeholder = MstaParams::step2_start(1.0, 1e-3, Default::default()).to_config();
        let sc = preset(tc, &placeholder);
        let bench = benchmark_for(&sc).expect("PI benchmark design");
        let mut list: Vec<(String, ControllerConfig)> = VARIANTS
            .iter()
            .map(|v| (v.name.to_string(), commissioned(&sc, v)))
            .collect();
        list.push(("PI benchmark".into(), bench.controller.clone()));
        let ev = ScenarioEval::new(&sc);
        let eval = |p: &sim_core::params::PlantParams, c: &ControllerConfig| ev.run(p, c);
        let report =
            robustness_check(&sc.plant, &list, &ropts, &eval, &Progress::new()).expect("check");
        println!("### {axis}\n");
        println!(
            "| controller | nominal max e | worst corner (case) | worst/nominal | MC median / p90 | K_vA −15 % / +15 % | unstable |"
        );
        println!("|---|---|---|---|---|---|---|");
        for r in &report.controllers {
            println!("{}", row(r));
        }
        let warm_opts = RobustnessOptions {
            learning_passes: 1,
            ..ropts
        };
        let warm_ev = ScenarioEval::new(&sc).with_learning_passes(1);
        let warm_eval = |p: &sim_core::params::PlantParams, c: &ControllerConfig| warm_ev.run(p, c);
        let warm = robustness_check(&sc.plant, &list, &warm_opts, &warm_eval, &Progress::new())
            .expect("check");
        println!(
            "\nThe same check judged on the pass after one learning pass (adaptation warmed up):\n"
        );
        println!(
            "| controller | nominal max e | worst corner (case) | worst/nominal | MC median / p90 | K_vA −15 % / +15 % | unstable |"
        );
        println!("|---|---|---|---|---|---|---|");
        for r in &warm.controllers {
            println!("{}", row(r));
        }
        println!("\nParameters:");
        for (name, c) in &list {
            println!("- {name}: {}", serde_json::to_string(c).unwrap_or_default());
        }
        println!("\nMax error per cycle (3 cycles), true K_vA −15 % / nominal / +15 %:\n");
        println!("| controller | −15 % | nominal | +15 % |");
        println!("|---|---|---|---|");
        for (name, c) in &list {
            let cells: Vec<String> = [0.85, 1.0, 1.15]
                .iter()
                .map(|&f| {
                    per_cycle_max(&sc, c, f, 3)
                        .iter()
                        .map(|&m| mm(m))
                        .collect::<Vec<_>>()
                        .join(" → ")
                })
                .collect();
            println!("| {name} | {} |", cells.join(" | "));
        }
        println!();
    }
}
