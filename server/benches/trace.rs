//! Trace writing (issue #14): the CSV and JSON writers of `hydrotune
//! simulate --trace` against the earlier ones (`to_string` + `join` per
//! row, `serde_json::to_writer`) on the 11 000 samples of TC1, into memory.
//! Throughput is samples per second; the ratio old/new is the speed-up.
//! Group `tc1_run`: the whole TC1 run without a trace, with its trace
//! written after the run (as before issue #14's pipelining) and written
//! while the run goes on on a second thread (`simulate --trace` now), into
//! memory: what the overlap saves when a second core is free.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use server::trace_out::{Format, run_writing, write, write_csv, write_json};
use sim_core::{NoCatalog, RunOptions, Sample, Scenario, presets, run};
use std::io::Write;

fn tc1() -> Scenario {
    let doc = presets::scenario_document("axis2_tc1").expect("preset");
    Scenario::from_value(doc, &NoCatalog).expect("valid")
}

const WHOLE_TRACE: RunOptions = RunOptions {
    trace_every: 1,
    max_samples: usize::MAX,
};

fn tc1_trace() -> Vec<Sample> {
    run(&tc1(), &WHOLE_TRACE).expect("run").trace
}

/// The CSV writer before issue #14.
fn old_csv(w: &mut impl Write, trace: &[Sample]) -> std::io::Result<()> {
    writeln!(w, "{}", Sample::COLUMNS.join(","))?;
    for s in trace {
        let row: Vec<String> = s.values().iter().map(|v| v.to_string()).collect();
        writeln!(w, "{}", row.join(","))?;
    }
    Ok(())
}

type Writer = fn(&mut Vec<u8>, &[Sample]) -> std::io::Result<()>;

fn bench(c: &mut Criterion) {
    let trace = tc1_trace();
    let mut g = c.benchmark_group("trace");
    g.sample_size(20);
    g.throughput(Throughput::Elements(trace.len() as u64));
    let writers: [(&str, Writer); 4] = [
        ("csv_old", |w, t| old_csv(w, t)),
        ("csv", |w, t| write_csv(w, t)),
        ("json_old", |w, t| {
            serde_json::to_writer(w, t).map_err(std::io::Error::other)
        }),
        ("json", |w, t| write_json(w, t)),
    ];
    for (name, write) in writers {
        let mut buf = Vec::with_capacity(4 << 20);
        g.bench_function(name, |b| {
            b.iter(|| {
                buf.clear();
                write(&mut buf, &trace).expect("write");
                buf.len()
            })
        });
    }
    g.finish();
}

fn bench_run(c: &mut Criterion) {
    let s = tc1();
    let mut g = c.benchmark_group("tc1_run");
    g.sample_size(20);
    let mut buf = Vec::with_capacity(4 << 20);
    g.bench_function("no_trace", |b| {
        let none = RunOptions {
            trace_every: 1,
            max_samples: 0,
        };
        b.iter(|| run(&s, &none).expect("run").metrics.rms_error_m)
    });
    for (name, format) in [("csv", Format::Csv), ("json", Format::Json)] {
        g.bench_function(format!("{name}_after"), |b| {
            b.iter(|| {
                buf.clear();
                let r = run(&s, &WHOLE_TRACE).expect("run");
                write(&mut buf, format, &r.trace).expect("write");
                buf.len()
            })
        });
        g.bench_function(format!("{name}_while"), |b| {
            b.iter(|| {
                buf.clear();
                let (_, w) = run_writing(&s, format, &mut buf, |_| Ok(())).expect("run");
                w.len()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench, bench_run);
criterion_main!(benches);
