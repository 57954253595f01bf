//! Import speed (issue #12): a PLC-like 10⁶-row CSV (ms, mm, bar, %, decimal
//! comma, semicolons) parsed into a trace; criterion reports rows/s.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use trace_import::{ColumnMap, ImportOptions, import};

const ROWS: usize = 1_000_000;

fn plc_csv(rows: usize) -> Vec<u8> {
    let mut s = String::with_capacity(rows * 48);
    s.push_str("Zeit [ms];Ist [mm];Soll [mm];Ventil [%];pA [bar];pB [bar]\n");
    for k in 0..rows {
        let x = 100.0 + 50.0 * (k as f64 * 1e-3).sin();
        let line = format!(
            "{k};{x:.3};{:.3};{:.2};{:.2};{:.2}\n",
            x + 0.1,
            10.0 * (k as f64 * 7e-3).cos(),
            80.0 + (k % 13) as f64,
            60.0 - (k % 11) as f64
        );
        s.push_str(&line.replace('.', ","));
    }
    s.into_bytes()
}

fn bench_import(c: &mut Criterion) {
    let bytes = plc_csv(ROWS);
    let map = ColumnMap::parse(
        "t=Zeit [ms]:ms,x=Ist [mm]:mm,xr=Soll [mm]:mm,u=Ventil [%]:%,pa=pA [bar]:bar,pb=pB [bar]:bar",
    )
    .expect("mapping");
    let options = ImportOptions::new(map);
    let mut group = c.benchmark_group("import");
    group.sample_size(10);
    group.throughput(Throughput::Elements(ROWS as u64));
    group.bench_function("plc_csv_1e6_rows", |b| {
        b.iter(|| import(&bytes, &options, &mut |_| {}).expect("import"))
    });
    group.finish();
}

criterion_group!(benches, bench_import);
criterion_main!(benches);
