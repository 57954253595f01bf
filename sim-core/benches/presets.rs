//! Real-time factor of the full plant on every preset (issue #14): one
//! bench per preset and integrator, a full run of its program per
//! iteration (TC1 11 s, TC2 23 s, TC3 16 s simulated, no trace kept; every
//! name of `presets::names()`, so a new preset gets its bench), first with
//! the scenario's default integrator (`preset/NAME`, the exponential step),
//! then with the reference `sim.integrator = "rk4"` (`preset_rk4/NAME`). The
//! reported throughput is control periods per second; divided by 1000 it
//! is the real-time factor (simulated seconds per wall second) at T = 1 ms.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sim_core::{NoCatalog, RunOptions, Scenario, presets, run};

fn scenario(name: &str, integrator: Option<&str>) -> Scenario {
    let mut doc = presets::scenario_document(name).expect("preset");
    if let Some(i) = integrator {
        doc["sim"]["integrator"] = serde_json::json!(i);
    }
    Scenario::from_value(doc, &NoCatalog).expect("valid preset")
}

fn bench(c: &mut Criterion) {
    let opts = RunOptions {
        trace_every: 1,
        max_samples: 0,
    };
    for (group, integrator) in [("preset", None), ("preset_rk4", Some("rk4"))] {
        let mut g = c.benchmark_group(group);
        g.sample_size(10);
        for &name in presets::names() {
            let s = scenario(name, integrator);
            g.throughput(Throughput::Elements(s.sim.steps() as u64));
            g.bench_function(name, |b| {
                b.iter(|| run(&s, &opts).expect("run").metrics.rms_error_m)
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
