//! End-to-end tests of the importer: PLC-like files in, SI trace and row-by-row
//! report out; every kind of bad input refused with its row and column.

use trace_import::{ColumnMap, ImportError, ImportOptions, IssueKind, import};

fn opts(map: &str) -> ImportOptions {
    ImportOptions::new(ColumnMap::parse(map).unwrap())
}

fn run(bytes: &[u8], map: &str) -> Result<trace_import::Imported, ImportError> {
    import(bytes, &opts(map), &mut |_| {})
}

const PLC: &str = "Zeit [ms];Position [mm];Sollwert [mm];Ventil [%];pA [bar]\n\
    0;100,0;100,0;0,0;50,5\n\
    1;100,5;100,2;10,0;51,0\n\
    2;101,0;100,4;-12,5;52,0\n";

#[test]
fn semicolon_decimal_comma_plc_trend_converts_to_si() {
    let map =
        "t=Zeit [ms]:ms,x=Position [mm]:mm,xr=Sollwert [mm]:mm,u=Ventil [%]:%,pa=pA [bar]:bar";
    let got = run(PLC.as_bytes(), map).unwrap();
    let t = &got.trace;
    assert_eq!(t.len(), 3);
    assert!((t.t_s[2] - 0.002).abs() < 1e-15);
    assert!((t.x_m[1] - 0.1005).abs() < 1e-12);
    assert!((t.u.as_ref().unwrap()[2] + 0.125).abs() < 1e-12);
    assert!((t.p_a_pa.as_ref().unwrap()[0] - 50.5e5).abs() < 1e-6);
    assert!(t.p_b_pa.is_none());
    assert!(got.report.issues.is_empty(), "{:?}", got.report.issues);
    assert_eq!(got.report.signals, ["x_m", "x_ref_m", "u", "p_a_pa"]);
}

#[test]
fn columns_by_position_and_fixed_rate() {
    let csv = "a,b\n1.0,0.5\n2.0,0.25\n3.0,0\n";
    let got = run(csv.as_bytes(), "rate=500,x=#1:m,u=#2:1").unwrap();
    assert!((got.trace.t_s[2] - 0.004).abs() < 1e-15);
    assert_eq!(got.trace.u.as_ref().unwrap()[1], 0.25);
}

#[test]
fn duplicates_and_backwards_rows_are_dropped_and_reported_gaps_kept() {
    let csv = "t,x\n0,1\n1,1\n1,1\n2,1\n1.5,1\n3,1\n7,1\n8,1\n";
    let got = run(csv.as_bytes(), "t=t:ms,x=x:mm").unwrap();
    assert_eq!(got.trace.len(), 6);
    let kinds: Vec<(IssueKind, usize)> =
        got.report.issues.iter().map(|i| (i.kind, i.row)).collect();
    assert_eq!(
        kinds,
        [
            (IssueKind::Duplicate, 4),
            (IssueKind::NonMonotonic, 6),
            (IssueKind::Gap, 8)
        ]
    );
    assert_eq!(got.report.counts.gap, 1);
}

#[test]
fn a_flat_top_at_the_maximum_is_reported_as_clipped() {
    let mut csv = String::from("t,p\n");
    for k in 0..100 {
        let p = if (40..70).contains(&k) {
            250.0
        } else {
            100.0 + k as f64
        };
        csv.push_str(&format!("{k},{p}\n"));
    }
    let map = "t=t:ms,x=p:mm,pa=p:bar";
    let got = run(csv.as_bytes(), map).unwrap();
    let clip: Vec<_> = got
        .report
        .issues
        .iter()
        .filter(|i| i.kind == IssueKind::Clipped)
        .collect();
    assert_eq!(clip.len(), 2, "{clip:?}");
    assert_eq!((clip[0].row, clip[0].row_end), (42, Some(71)));
}

#[test]
fn json_object_of_arrays_and_array_of_rows() {
    let a = br#"{"columns": {"t": [0, 0.001, 0.002], "x": [1, 2, 3]}}"#;
    let got = run(a, "t=t:s,x=x:mm").unwrap();
    assert_eq!(got.trace.x_m, [0.001, 0.002, 0.003]);
    let b = br#"[{"t": 0, "x": "1,5"}, {"t": 1, "x": 2}]"#;
    let got = run(b, "t=t:s,x=x:m").unwrap();
    assert_eq!(got.trace.x_m, [1.5, 2.0]);
    let err = run(br#"[{"t": 0, "x": 1}, {"t": 1, "x": true}]"#, "t=t:s,x=x:m").unwrap_err();
    assert_eq!(
        err.to_string(),
        "row 2, column 'x': expected a number, got a boolean"
    );
}

#[test]
fn bad_input_is_refused_naming_row_and_column() {
    let cases: [(&[u8], &str); 7] = [
        (
            b"t,x\n0,1\n1,abc\n",
            "row 3, column 'x': 'abc' is not a number",
        ),
        (
            b"t,x\n0,1\n1\n",
            "row 3, column 'x': the row has 1 fields, column 2 is missing",
        ),
        (
            b"t,pos\n0,1\n",
            "row 1, column 'x': mapped column for role x not found in the header (columns: t, pos)",
        ),
        (
            b"t,x\n0,1\n1,inf\n",
            "row 3, column 'x': 'inf' is not a finite number",
        ),
        (b"  \n\n", "the input is empty"),
        (
            b"t,x\n\0\x01\x02",
            "the input looks binary (NUL byte at offset 4); expected CSV or JSON text",
        ),
        (b"t,x\n", "no data rows"),
    ];
    for (bytes, want) in cases {
        let err = run(bytes, "t=t:s,x=x:m").unwrap_err();
        assert_eq!(err.to_string(), want);
    }
}

#[test]
fn size_and_row_caps_refuse_before_importing() {
    let mut o = opts("t=t:s,x=x:m");
    o.max_bytes = 10;
    let err = import(b"t,x\n0,1\n1,2\n", &o, &mut |_| {}).unwrap_err();
    assert!(
        matches!(err, ImportError::TooLarge { bytes: 12, max: 10 }),
        "{err}"
    );
    let mut o = opts("t=t:s,x=x:m");
    o.max_rows = 1;
    let err = import(b"t,x\n0,1\n1,2\n", &o, &mut |_| {}).unwrap_err();
    assert_eq!(err, ImportError::TooManyRows { max: 1 });
}

#[test]
fn invalid_utf8_in_a_number_names_the_row() {
    let err = run(b"t,x\n0,1\n1,\xff\xfe\n", "t=t:s,x=x:m").unwrap_err();
    assert!(err.to_string().starts_with("row 3"), "{err}");
}

#[test]
fn progress_is_reported_for_big_files() {
    let mut csv = String::from("t,x\n");
    for k in 0..200_000 {
        csv.push_str(&format!("{k},{}\n", k % 7));
    }
    let mut calls = Vec::new();
    let got = import(csv.as_bytes(), &opts("t=t:ms,x=x:mm"), &mut |p| {
        calls.push(p.rows)
    })
    .unwrap();
    assert_eq!(got.trace.len(), 200_000);
    assert_eq!(calls, [65_536, 131_072, 196_608]);
}
