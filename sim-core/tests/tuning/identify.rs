//! Grey-box identification against synthetic "measured" data (issue #12):
//! axis 3's twin with hidden parameters moved by 10–40 %, sensor noise and
//! quantisation, written as a PLC-like trace; the identification must
//! recover the identifiable parameters, flag the rest, and fit held-out data.

use sim_core::control::DriveModel;
use sim_core::identify::excite::{
    Piece, Program, SensorModel, short_step_program, standard_program, synthetic_measurement,
};
use sim_core::identify::params::{Param, plant_with};
use sim_core::identify::replay::{ReplayInputs, ReplayMode, replay};
use sim_core::identify::{Identification, IdentifyOptions, identify};
use sim_core::measured::MeasuredTrace;
use sim_core::{NoCatalog, Scenario, presets};
use sim_core::{PlantParams, Sample};

fn axis3() -> Scenario {
    Scenario::from_value(presets::scenario_document("axis3_tc3").unwrap(), &NoCatalog).unwrap()
}

/// Hidden truth: every identified parameter moved by 10–40 %.
fn truth(sc: &Scenario) -> Vec<(Param, f64)> {
    let p = &sc.plant;
    vec![
        (Param::KvaScale, 0.85),
        (Param::KvbScale, 1.15),
        (Param::NullOffset, 0.01),
        (Param::Deadband, 0.02),
        (Param::CoulombN, 1.3 * p.friction.coulomb_n),
        (Param::ViscousNsM, 0.75 * p.friction.viscous_ns_m),
        (Param::AirContent, 1.4 * Param::AirContent.nominal(p)),
        (Param::DelayS, 1.25 * p.valve.dynamics.delay_s),
        (Param::BandwidthScale, 0.8),
        (Param::MassScale, 1.2),
    ]
}

/// 1 µm position resolution with 2 µm noise, 0.2 bar pressure noise.
const SENSORS: SensorModel = SensorModel {
    position_resolution_m: 1e-6,
    position_noise_m: 2e-6,
    pressure_noise_pa: 0.2e5,
    seed: 11,
};

/// The "machine": the program played open loop on the hidden plant, with
/// the valve's null offset acting after the logged command.
fn machine_run(
    sc: &Scenario,
    program: &Program,
    plant: &PlantParams,
    null_offset: f64,
) -> Vec<Sample> {
    let table = program.step_table(sc.sim.control_period_s);
    let command = MeasuredTrace {
        t_s: table.iter().map(|c| c.0).collect(),
        x_m: vec![program.start_m; table.len()],
        u: Some(table.iter().map(|c| c.1).collect()),
        ..Default::default()
    };
    let drive = DriveModel::from_plant(&sc.plant);
    replay(
        sc,
        plant,
        &drive,
        &command,
        ReplayMode::OpenLoop,
        ReplayInputs { null_offset },
    )
    .unwrap()
}

fn run_identification() -> (Scenario, Vec<(Param, f64)>, Identification) {
    let sc = axis3();
    let hidden = truth(&sc);
    let plant = plant_with(&sc.plant, &hidden);
    let program = standard_program(&sc.plant);
    let samples = machine_run(&sc, &program, &plant, 0.01);
    let trace = synthetic_measurement(&samples, &SENSORS, false);
    eprintln!(
        "trace: {} samples, {:.1} s",
        trace.len(),
        trace.duration_s()
    );
    let id = identify(&sc, &[trace], &[], &IdentifyOptions::default()).unwrap();
    (sc, hidden, id)
}

/// Tolerance: 5 % of the true value for log-coordinate parameters, 0.002
/// (0.2 % command) for the null offset and deadband. The noise above gives
/// 1σ between 0.01 % and 1.3 % (bandwidth, the weakest); 5 % leaves room for
/// the quantisation, which the white-noise covariance does not describe.
fn tolerance(p: Param, truth: f64) -> f64 {
    if p.is_log() {
        0.05 * truth.abs()
    } else {
        0.002
    }
}

#[test]
fn recovers_every_parameter_of_a_rich_open_loop_experiment() {
    let (sc, hidden, id) = run_identification();
    assert!(id.converged, "{}", id.termination);
    for (p, v) in &hidden {
        let e = id.estimates.iter().find(|e| e.param == *p).unwrap();
        eprintln!(
            "{:>16}: true {v:.5}  est {:.5}  nominal {:.5}  std {:?}",
            p.name(),
            e.value,
            e.nominal,
            e.std
        );
        assert!(e.identifiable, "{p:?}: {:?}", e.reason);
        assert!(
            (e.value - v).abs() <= tolerance(*p, *v),
            "{p:?}: {} vs true {v}",
            e.value
        );
        assert!(
            e.std
                .is_some_and(|s| s > 0.0 && s < 0.02 * v.abs().max(0.01)),
            "{p:?}: std {:?}",
            e.std
        );
    }
    // Held-out last 30 %: the calibrated twin fits, the data-sheet one does not.
    for (before, after) in id.holdout_before.iter().zip(&id.holdout_after) {
        eprintln!(
            "held-out {}: NRMSE {:.4} -> {:.4}",
            after.signal, before.nrmse, after.nrmse
        );
        assert!(after.nrmse < 0.05, "{after:?}");
        assert!(after.nrmse < 0.2 * before.nrmse, "{before:?} -> {after:?}");
    }
    assert!(id.cost_after < 1e-2 * id.cost_before);
    check_calibrated_document(&sc, &id);
}

#[test]
fn a_slow_ramp_cannot_identify_the_mass() {
    let sc = axis3();
    let plant = plant_with(
        &sc.plant,
        &[(Param::KvaScale, 0.8), (Param::MassScale, 1.3)],
    );
    let program = Program {
        pieces: vec![
            Piece::Hold {
                u: 0.0,
                duration_s: 0.5,
            },
            Piece::Ramp {
                u0: 0.0,
                u1: 0.08,
                duration_s: 2.0,
            },
            Piece::Ramp {
                u0: 0.08,
                u1: 0.0,
                duration_s: 2.0,
            },
        ],
        ..standard_program(&sc.plant)
    };
    let trace = synthetic_measurement(&machine_run(&sc, &program, &plant, 0.0), &SENSORS, false);
    // The server's and CLI's options for these parameters (patience 14):
    // the default 6 (18 evaluations) is on the edge for this ill-posed fit
    // and lost patience with either integrator for some noise seeds
    // (measured: RK4 at seed 12; the exponential step at seed 11).
    let options = IdentifyOptions::for_params(vec![Param::KvaScale, Param::MassScale]);
    let id = identify(&sc, &[trace], &[], &options).unwrap();
    let est = |p: Param| id.estimates.iter().find(|e| e.param == p).unwrap().clone();
    eprintln!("{:#?}", id.estimates);
    assert!(est(Param::KvaScale).identifiable);
    assert!((est(Param::KvaScale).value - 0.8).abs() < 0.04);
    let e = est(Param::MassScale);
    assert!(!e.identifiable && e.reason.is_some(), "{e:?}");
    assert_eq!(
        e.value, e.nominal,
        "an unidentifiable parameter keeps its data-sheet value"
    );
}

/// The calibrated document is a valid scenario carrying the estimates.
fn check_calibrated_document(sc: &Scenario, id: &Identification) {
    let doc = sim_core::identify::document::calibrated_document(
        &presets::scenario_document("axis3_tc3").unwrap(),
        id,
    );
    let cal = Scenario::from_value(doc, &NoCatalog).unwrap();
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(rel(cal.plant.valve.k_va, id.plant.valve.k_va) < 1e-12);
    assert!(rel(cal.plant.valve.k_vb(), id.plant.valve.k_vb()) < 1e-12);
    assert!(rel(cal.plant.friction.coulomb_n, id.plant.friction.coulomb_n) < 1e-12);
    assert!(
        rel(
            cal.plant.valve.dynamics.delay_s,
            id.plant.valve.dynamics.delay_s
        ) < 1e-12
    );
    assert_eq!(cal.plant.load, id.plant.load);
    assert_ne!(cal.plant.valve.k_va, sc.plant.valve.k_va);
}

/// Issue #12's robustness story: axis 3 / TC3 under the M-STA (seed TC3
/// values γ̄ = 3, δ = 8) whose real valve has K_vA 15 % below the data
/// sheet. The AGC built from the data sheet mis-compensates; after the
/// identification from the standard open-loop experiment the AGC uses the
/// calibrated K̂_vA (and σ), and the maximum error returns to that of a
/// correctly compensated drive.
#[test]
fn calibration_restores_the_msta_on_axis3_tc3_with_kva_15_percent_off() {
    let sc = axis3();
    let truth = plant_with(&sc.plant, &[(Param::KvaScale, 0.85)]);
    let program = standard_program(&sc.plant);
    let trace = synthetic_measurement(&machine_run(&sc, &program, &truth, 0.0), &SENSORS, false);
    // The gain-related parameters only (the full set gives the same result
    // here but takes four times as long).
    let params = vec![
        Param::KvaScale,
        Param::KvbScale,
        Param::NullOffset,
        Param::CoulombN,
        Param::ViscousNsM,
    ];
    let id = identify(
        &sc,
        &[trace],
        &[],
        &IdentifyOptions {
            params,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(id.converged, "{}", id.termination);
    let mut msta = sc.clone();
    msta.controller = serde_json::from_value(serde_json::json!(
        {"kind": "msta", "gamma_bar": 3.0, "delta": 8.0, "integral_window_m": 0.0002}
    ))
    .unwrap();
    msta.plant = truth.clone();
    let max_error = |drive: DriveModel| {
        sim_core::sim::run_with_drive(
            &msta,
            drive,
            &sim_core::RunOptions {
                trace_every: 1,
                max_samples: 0,
            },
        )
        .unwrap()
        .metrics
        .max_error_m
    };
    let before = max_error(DriveModel::from_plant(&sc.plant));
    let after = max_error(DriveModel::from_plant(&id.plant));
    let ideal = max_error(DriveModel::from_plant(&truth));
    eprintln!(
        "M-STA TC3 max error: data sheet {:.3} mm, calibrated {:.3} mm, true K_vA {:.3} mm",
        before * 1e3,
        after * 1e3,
        ideal * 1e3
    );
    let k = id
        .estimates
        .iter()
        .find(|e| e.param == Param::KvaScale)
        .unwrap();
    assert!((k.value - 0.85).abs() < 0.02, "{k:?}");
    assert!(after < before, "calibration must help: {after} vs {before}");
    assert!(
        (after - ideal).abs() < 0.1 * ideal,
        "calibrated {after} vs ideal {ideal}"
    );
}

/// A short open-loop trace (2.5 s: ±30 % steps with holds) from a plant
/// with K_vA 15 % low: small enough for tests of the procedure.
fn short_trace(sc: &Scenario) -> MeasuredTrace {
    let truth = plant_with(&sc.plant, &[(Param::KvaScale, 0.85)]);
    let program = short_step_program(&sc.plant);
    let samples = machine_run(sc, &program, &truth, 0.0);
    synthetic_measurement(&samples, &SENSORS, false)
}

/// Issue #12, bad input: "a fit that does not converge says so and changes
/// nothing". One residual evaluation of patience is too little for LM to
/// finish; the result must say so and keep every data-sheet value.
#[test]
fn a_fit_that_does_not_converge_changes_nothing_and_says_so() {
    let sc = axis3();
    let options = IdentifyOptions {
        params: vec![Param::KvaScale, Param::CoulombN],
        patience: 1,
    };
    let id = identify(&sc, &[short_trace(&sc)], &[], &options).unwrap();
    assert!(!id.converged, "{}", id.termination);
    assert_eq!(
        id.plant, sc.plant,
        "the calibrated plant is the data sheet's"
    );
    assert_eq!(id.cost_after, id.cost_before);
    for e in &id.estimates {
        assert_eq!(e.value, e.nominal, "{e:?}");
        assert!(!e.identifiable && e.std.is_none(), "{e:?}");
        assert_eq!(e.reason.as_deref(), Some("the fit did not converge"));
    }
    let doc = presets::scenario_document("axis3_tc3").unwrap();
    assert_eq!(
        sim_core::identify::document::calibrated_document(&doc, &id),
        doc
    );
}

/// The REST job's hooks: every replay ticks the progress, and a cancelled
/// identification stops with `Cancelled` (not a replay failure).
#[test]
fn identification_reports_progress_and_stops_when_cancelled() {
    use sim_core::identify::identify_with_progress;
    use sim_core::tuning::Progress;
    let sc = axis3();
    let trace = short_trace(&sc);
    // Regression: with the plain default patience (6 · (1 + 1) evaluations)
    // this one-parameter fit stopped with LostPatience.
    let options = IdentifyOptions::for_params(vec![Param::KvaScale]);
    let progress = Progress::new();
    let id = identify_with_progress(&sc, std::slice::from_ref(&trace), &[], &options, &progress)
        .unwrap();
    let snap = progress.snapshot();
    eprintln!(
        "progress {}/{} replays, twin_runs {}",
        snap.done, snap.total, id.twin_runs
    );
    assert!(id.converged, "{}", id.termination);
    let k = id.estimates[0].value;
    assert!((k - 0.85).abs() < 0.01, "K_vA scale {k} for a true 0.85");
    assert!(snap.done >= 3 && snap.total >= snap.done / 2, "{snap:?}");
    let cancelled = Progress::new();
    cancelled.cancel();
    let out = identify_with_progress(&sc, &[trace], &[], &options, &cancelled);
    assert!(
        matches!(out, Err(sim_core::SimError::Cancelled { .. })),
        "{:?}",
        out.map(|i| i.termination)
    );
    assert_eq!(cancelled.snapshot().done, 0, "no replay after cancel");
}
