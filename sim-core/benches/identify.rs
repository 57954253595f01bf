//! Identification time (issue #12) on a 20 s open-loop trace at 1 kHz:
//! axis 3's twin with perturbed hidden parameters plays the standard
//! excitation program; the identification of the default parameter set
//! runs once per iteration.

use criterion::{Criterion, criterion_group, criterion_main};
use sim_core::identify::excite::{SensorModel, standard_program, synthetic_measurement, twin_run};
use sim_core::identify::params::{Param, plant_with};
use sim_core::identify::{IdentifyOptions, identify};
use sim_core::{NoCatalog, Scenario, presets};

fn bench(c: &mut Criterion) {
    let sc = Scenario::from_value(
        presets::scenario_document("axis3_tc3").expect("preset"),
        &NoCatalog,
    )
    .expect("valid preset");
    let truth = plant_with(
        &sc.plant,
        &[
            (Param::KvaScale, 0.85),
            (Param::CoulombN, 1.3 * sc.plant.friction.coulomb_n),
        ],
    );
    let program = standard_program(&sc.plant);
    let samples = twin_run(&program, &sc, &truth).expect("twin run");
    let sensors = SensorModel {
        position_resolution_m: 1e-6,
        position_noise_m: 2e-6,
        pressure_noise_pa: 0.2e5,
        seed: 7,
    };
    let trace = synthetic_measurement(&samples, &sensors, false).slice(0, 20_000);
    assert_eq!(trace.len(), 20_000, "the program is shorter than 20 s");
    let options = IdentifyOptions::default();
    let mut g = c.benchmark_group("identify");
    g.sample_size(10);
    g.bench_function("axis3_open_loop_20s_1khz", |b| {
        b.iter(|| {
            identify(&sc, std::slice::from_ref(&trace), &[], &options)
                .expect("identify")
                .cost_after
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
