//! Browser end-to-end test of the wizard (issue #6): starts the real
//! `hydrotune serve` on 127.0.0.1:0 with a fresh data directory, then runs
//! `tests/browser/wizard.mjs` (playwright-core driving Debian's headless
//! chromium) against it. Screenshots of every step land in `tests/artifacts/`.
//!
//! Without chromium or node the test is skipped with a printed reason, except
//! under `CI=true`, where it fails loudly (`.ci/run` installs both).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Walks, each in a fresh session: the seed's axis 2 (boom, TC1) and
/// axis 3 (horizontal, TC3), and (issue #11) "press": an own axis entered
/// entirely in the form (user valve, catalogue cylinder, own program,
/// vertical load), including the too-fast-program warning and its fix.
const PRESETS: [&str; 3] = ["axis2", "axis3", "press"];

/// The whole walk through the wizard must finish within this.
const TIMEOUT: Duration = Duration::from_secs(420);

fn repo_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// Skip (locally) or fail (CI) when a prerequisite is missing.
fn missing(what: &str) {
    let msg = format!(
        "browser test needs {what}; install with `apt-get install -y chromium nodejs npm` \
         (the test runs `npm ci` in tests/browser itself)"
    );
    assert!(!in_ci(), "{msg}");
    println!("SKIPPED browser test: {msg}");
    eprintln!("SKIPPED browser test: {msg}");
}

fn chromium() -> Option<PathBuf> {
    let env = std::env::var_os("HYDROTUNE_CHROMIUM").map(PathBuf::from);
    env.into_iter()
        .chain(["/usr/bin/chromium", "/usr/bin/chromium-browser"].map(PathBuf::from))
        .find(|p| p.is_file())
}

fn has_node() -> bool {
    Command::new("node")
        .arg("--version")
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// `npm ci` in tests/browser unless playwright-core is already installed.
fn install_playwright(dir: &Path) {
    if dir
        .join("node_modules/playwright-core/package.json")
        .is_file()
    {
        return;
    }
    let status = Command::new("npm")
        .args(["ci", "--ignore-scripts", "--no-audit", "--no-fund"])
        .current_dir(dir)
        .status()
        .expect("run npm ci in tests/browser");
    assert!(status.success(), "npm ci in tests/browser failed: {status}");
}

/// Run the browser script for one preset; returns (success, stdout, stderr).
fn walk(
    script: &Path,
    base: &str,
    artifacts: &Path,
    chrome: &Path,
    preset: &str,
) -> (bool, String, String) {
    let mut child = Command::new("node")
        .arg(script)
        .arg(base)
        .arg(artifacts)
        .arg(preset)
        .env("HYDROTUNE_CHROMIUM", chrome)
        .current_dir(script.parent().unwrap_or(Path::new(".")))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start node");
    let started = Instant::now();
    let finished = loop {
        if child.try_wait().expect("wait for node").is_some() {
            break true;
        }
        if started.elapsed() > TIMEOUT {
            let _ = child.kill();
            break false;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let out = child.wait_with_output().expect("collect node output");
    let mut stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    if !finished {
        stdout.push_str(&format!("\ntimed out after {TIMEOUT:?}"));
    }
    (
        finished && out.status.success(),
        stdout,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn wizard_end_to_end_in_headless_chromium() {
    let Some(chrome) = chromium() else {
        return missing("chromium (/usr/bin/chromium)");
    };
    if !has_node() {
        return missing("node");
    }
    let root = repo_dir();
    let scripts = root.join("browser");
    install_playwright(&scripts);
    let server = tests::Server::start(&[]);
    for preset in PRESETS {
        let artifacts = root.join("artifacts").join(preset);
        let (ok, stdout, stderr) = walk(
            &scripts.join("wizard.mjs"),
            &server.base,
            &artifacts,
            &chrome,
            preset,
        );
        println!("--- {preset} ---\n{stdout}");
        eprintln!("{stderr}");
        assert!(
            ok,
            "browser test on {preset} failed; screenshots in {}\n{stdout}\n{stderr}",
            artifacts.display()
        );
    }
}
