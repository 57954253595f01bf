//! `hydrotune import`: the import report as JSON and exit 0; exit 2 with one
//! line naming row and column for a refused file.

use std::path::PathBuf;

#[allow(dead_code)] // `example` is not needed here
mod support;
use support::bin;

fn tmp(name: &str, content: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hydrotune-cli-import-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let p = dir.join(name);
    std::fs::write(&p, content).expect("write");
    p
}

#[test]
fn prints_the_report_of_a_plc_trend() {
    let f = tmp("ok.csv", b"Zeit;Ist\n0;1,5\n1;1,6\n2;1,6\n3;1,6\n7;1,7\n");
    let out = bin()
        .args(["import", "--map", "t=Zeit:ms,x=Ist:mm"])
        .arg(&f)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["samples"], 5);
    assert_eq!(r["issues"][0]["kind"], "gap");
    assert_eq!(r["issues"][0]["row"], 6);
}

#[test]
fn refused_file_exits_2_with_row_and_column() {
    let f = tmp("bad.csv", b"Zeit;Ist\n0;1,5\n1;zwei\n");
    let out = bin()
        .args(["import", "--map", "t=Zeit:ms,x=Ist:mm"])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("row 3, column 'Ist': 'zwei' is not a number"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
}
