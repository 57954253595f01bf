//! "Never a panic" (SPEC §7.1) for the output side of the real binary:
//! a reader that went away (`hydrotune simulate … | head`; the Rust runtime
//! ignores SIGPIPE, so the write fails with EPIPE), a full disk
//! (`>/dev/full`), closed stdout/stderr, and trace paths that cannot be
//! written are run-time failures with exit status 1 and one line on
//! stderr, never a panic (exit 101).

use std::fs::OpenOptions;
use std::process::{Output, Stdio};

mod support;
use support::{bin, example};

fn assert_failed_cleanly(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    assert!(!err.contains("panicked"), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "stderr: {err}");
    assert!(err.contains(needle), "stderr: {err}");
}

#[test]
fn stdout_whose_reader_has_gone_exits_1() {
    let mut child = bin()
        .arg("simulate")
        .arg(example("axis2_tc1_pi.json"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    // Close the only read end before the child has anything to write.
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait");
    assert_failed_cleanly(&out, "cannot write to stdout");
}

#[test]
fn full_stdout_exits_1_for_every_printing_command() {
    let full = || {
        OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full")
    };
    let scenario = example("axis2_tc1_pi.json");
    let commands: [&[&std::ffi::OsStr]; 4] = [
        &["simulate".as_ref(), scenario.as_os_str()],
        &["analyze".as_ref(), scenario.as_os_str()],
        &["catalog".as_ref(), "list".as_ref()],
        &[
            "catalog".as_ref(),
            "show".as_ref(),
            "rexroth-4wrte-10-v1-100l".as_ref(),
        ],
    ];
    for args in commands {
        let out = bin().args(args).stdout(full()).output().expect("run");
        assert_failed_cleanly(&out, "No space left on device");
    }
}

#[test]
fn closed_stdout_and_stderr_are_not_a_panic() {
    // `>&-` / `2>&-`: the runtime reopens closed standard descriptors on
    // /dev/null, so the output is lost but the exit status still tells.
    let sh = |script: &str| {
        std::process::Command::new("sh")
            .arg("-c")
            .arg(script)
            .arg(env!("CARGO_BIN_EXE_hydrotune"))
            .arg(example("axis2_tc1_pi.json"))
            .output()
            .expect("sh")
    };
    let out = sh(r#""$0" simulate "$1" >&-"#);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let out = sh(r#""$0" simulate "$1" --trace /nonexistent-dir/t.csv 2>&-"#);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
}

#[test]
fn unwritable_trace_paths_exit_1_naming_the_path() {
    let dir = tempfile::tempdir().expect("temp dir");
    let as_dir = dir.path().join("a-directory.csv");
    std::fs::create_dir(&as_dir).expect("dir");
    let missing = dir.path().join("missing").join("t.json");
    for path in [as_dir, missing] {
        let out = bin()
            .arg("simulate")
            .arg(example("axis2_tc1_pi.json"))
            .arg("--trace")
            .arg(&path)
            .output()
            .expect("run");
        assert_failed_cleanly(&out, &path.display().to_string());
        assert!(out.stdout.is_empty(), "no metrics after a failed trace");
    }
}
