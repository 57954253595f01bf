//! "Never a panic" (SPEC §7.1) for the output side of the real binary:
//! a reader that went away (`hydrotune simulate … | head`; the Rust runtime
//! ignores SIGPIPE, so the write fails with EPIPE), a full disk
//! (`>/dev/full`), closed stdout/stderr, and trace paths that cannot be
//! written are run-time failures with exit status 1 and one line on
//! stderr, never a panic (exit 101). The trace is written while the run
//! goes on (issue #14), by a second thread: a trace write that fails stops
//! the run, which neither hangs nor prints its metrics.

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

/// `hydrotune simulate S --trace PATH` run to its end, failed if it takes
/// over a minute (a run that waits forever for a dead trace writer).
fn simulate_with_trace(path: &std::path::Path) -> Output {
    let mut child = bin()
        .arg("simulate")
        .arg(example("axis2_tc1_pi.json"))
        .arg("--trace")
        .arg(path)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let start = std::time::Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > std::time::Duration::from_secs(60) {
            let _ = child.kill();
            panic!("simulate --trace {} hangs", path.display());
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().expect("wait")
}

/// A trace on a full disk (a `.csv` name for /dev/full): the first write
/// fails, the run stops, exit 1 naming the path.
#[test]
fn a_trace_on_a_full_disk_exits_1() {
    let dir = tempfile::tempdir().expect("temp dir");
    for name in ["full.csv", "full.json"] {
        let path = dir.path().join(name);
        std::os::unix::fs::symlink("/dev/full", &path).expect("symlink");
        let out = simulate_with_trace(&path);
        assert_failed_cleanly(&out, "No space left on device");
        assert_failed_cleanly(&out, &path.display().to_string());
        assert!(out.stdout.is_empty(), "no metrics after a failed trace");
    }
}

/// A trace into a pipe whose reader goes away after a few bytes (EPIPE).
#[test]
fn a_trace_whose_reader_has_gone_exits_1() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("fifo.csv");
    let made = std::process::Command::new("mkfifo")
        .arg(&path)
        .status()
        .expect("mkfifo");
    assert!(made.success());
    let reader_path = path.clone();
    // Opening a FIFO blocks until both ends are open.
    let reader = std::thread::spawn(move || {
        use std::io::Read;
        let mut f = std::fs::File::open(&reader_path).expect("open fifo");
        let mut head = [0u8; 10];
        f.read_exact(&mut head).expect("read");
        head
    });
    let out = simulate_with_trace(&path);
    assert_eq!(&reader.join().expect("reader"), b"t_s,x_ref_");
    assert_failed_cleanly(&out, "Broken pipe");
    assert_failed_cleanly(&out, &path.display().to_string());
    assert!(out.stdout.is_empty(), "no metrics after a failed trace");
}
