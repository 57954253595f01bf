//! Test harness for exported PLC code (issue #13): compile Structured Text
//! with matiec's `iec2c`, build the generated C with gcc together with a
//! generated driver that reads one line of inputs per cycle from a file,
//! calls the function block and writes its outputs, and run it.
//!
//! To test a new block, add one `BlockSpec` function (its name, inputs and
//! outputs in file-column order) next to [`msta_spec`] and feed
//! [`Driver::run`] rows in that order.
//!
//! The tools come from `HYDROTUNE_IEC2C` / `HYDROTUNE_MATIEC_LIB` (set by
//! `.ci/run` after `scripts/build-matiec.sh`), else from the default cache
//! `$HOME/.cache/hydrotune-tools/matiec-6bb2c33/matiec`. A missing tool fails
//! the test under `CI=true` and skips it (with a message) elsewhere.

#![allow(dead_code)] // each test file uses a different part of the harness

pub mod keywords;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

/// How a block variable is read from / written to the driver's files.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Io {
    /// `LREAL` or `REAL` (by the build's precision): decimal in, `%.17g` out.
    Float,
    /// `BOOL`: 0 or 1.
    Bool,
    /// `DINT`: an integer.
    Dint,
}

/// The interface of one function block as the driver sees it.
#[derive(Debug, Clone)]
pub struct BlockSpec {
    pub name: &'static str,
    pub inputs: Vec<(&'static str, Io)>,
    pub outputs: Vec<(&'static str, Io)>,
}

/// `FB_HYDROTUNE_MSTA`.
pub fn msta_spec() -> BlockSpec {
    use Io::*;
    BlockSpec {
        name: "FB_HYDROTUNE_MSTA",
        inputs: vec![
            ("X_REF", Float),
            ("V_REF", Float),
            ("X_ACT", Float),
            ("P_A", Float),
            ("P_B", Float),
            ("P_S", Float),
            ("XV_ACT", Float),
            ("RESET", Bool),
        ],
        outputs: vec![
            ("U_V", Float),
            ("E", Float),
            ("U_BAR", Float),
            ("G_HAT", Float),
            ("SATURATED", Bool),
        ],
    }
}

/// `FB_HYDROTUNE_PI`.
pub fn pi_spec() -> BlockSpec {
    use Io::*;
    BlockSpec {
        name: "FB_HYDROTUNE_PI",
        inputs: vec![
            ("X_REF", Float),
            ("V_REF", Float),
            ("X_ACT", Float),
            ("RESET", Bool),
        ],
        outputs: vec![
            ("U_V", Float),
            ("E", Float),
            ("U_BAR", Float),
            ("SATURATED", Bool),
        ],
    }
}

/// `FB_HYDROTUNE_SCALE`.
pub fn scale_spec() -> BlockSpec {
    use Io::*;
    BlockSpec {
        name: "FB_HYDROTUNE_SCALE",
        inputs: vec![
            ("X_COUNTS", Dint),
            ("P_A_CURRENT", Float),
            ("P_B_CURRENT", Float),
            ("P_S_CURRENT", Float),
            ("XV_VOLT", Float),
        ],
        outputs: vec![
            ("X_ACT", Float),
            ("P_A", Float),
            ("P_B", Float),
            ("P_S", Float),
            ("XV_ACT", Float),
            ("SIGNAL_FAULT", Bool),
        ],
    }
}

/// Paths of matiec's compiler and standard library.
#[derive(Debug, Clone)]
pub struct Matiec {
    pub iec2c: PathBuf,
    pub lib: PathBuf,
}

/// True when running in CI (tools must be present there).
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// A required external tool is missing: fail in CI, skip (None) elsewhere.
pub fn missing<T>(what: &str) -> Option<T> {
    assert!(
        !in_ci(),
        "{what} is required under CI=true (.ci/run installs it)"
    );
    eprintln!("SKIPPED: {what} not found (run scripts/build-matiec.sh; CI fails here)");
    None
}

impl Matiec {
    /// The installed matiec, or `None` (skip) outside CI.
    pub fn find() -> Option<Self> {
        let default = std::env::var_os("HOME")
            .map(|h| PathBuf::from(h).join(".cache/hydrotune-tools/matiec-6bb2c33/matiec"));
        let pick = |var: &str, tail: &str| {
            std::env::var_os(var)
                .map(PathBuf::from)
                .or_else(|| default.as_ref().map(|d| d.join(tail)))
        };
        let (iec2c, lib) = (
            pick("HYDROTUNE_IEC2C", "iec2c"),
            pick("HYDROTUNE_MATIEC_LIB", "lib"),
        );
        match (iec2c, lib) {
            (Some(iec2c), Some(lib))
                if iec2c.is_file() && lib.join("C/iec_std_lib.h").is_file() =>
            {
                Some(Self { iec2c, lib })
            }
            _ => missing("matiec iec2c (HYDROTUNE_IEC2C, HYDROTUNE_MATIEC_LIB)"),
        }
    }

    /// The compiler's version line (`iec2c -v`).
    pub fn version(&self) -> String {
        Command::new(&self.iec2c)
            .arg("-v")
            .output()
            .map(|o| {
                String::from_utf8_lossy(&o.stdout)
                    .lines()
                    .next()
                    .unwrap_or("")
                    .to_string()
            })
            .unwrap_or_default()
    }

    /// Compile `st` into a fresh directory; `Err` carries iec2c's messages
    /// when it rejects the text (non-zero exit or any "error" line).
    pub fn compile(&self, st: &str) -> Result<PathBuf, String> {
        let dir = fresh_dir("iec2c");
        let src = dir.join("block.st");
        std::fs::write(&src, st).map_err(|e| e.to_string())?;
        let out = Command::new(&self.iec2c)
            .arg("-f")
            .arg("-I")
            .arg(&self.lib)
            .arg("-T")
            .arg(&dir)
            .arg(&src)
            .output()
            .map_err(|e| format!("cannot run iec2c: {e}"))?;
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        let has_error = text
            .lines()
            .any(|l| l.to_ascii_lowercase().contains("error"));
        if !out.status.success() || has_error || !dir.join("POUS.c").is_file() {
            return Err(format!("iec2c rejected the text ({}):\n{text}", out.status));
        }
        Ok(dir)
    }

    /// Compile `st` and build a driver for the block `spec` in the given
    /// precision (`real`: the block's floats are `REAL`).
    pub fn driver(&self, st: &str, spec: &BlockSpec, real: bool) -> Result<Driver, String> {
        let dir = self.compile(st)?;
        let c = dir.join("driver.c");
        std::fs::write(&c, driver_source(spec, real)).map_err(|e| e.to_string())?;
        let exe = dir.join("driver");
        let out = Command::new("gcc")
            .args([
                "-std=gnu11",
                "-O2",
                "-ffp-contract=off",
                "-Wall",
                "-Werror=implicit-function-declaration",
            ])
            .arg("-I")
            .arg(self.lib.join("C"))
            .arg("-I")
            .arg(&dir)
            .arg(&c)
            .arg("-o")
            .arg(&exe)
            .arg("-lm")
            .output()
            .map_err(|e| format!("cannot run gcc: {e}"))?;
        if !out.status.success() {
            return Err(format!(
                "gcc failed:\n{}",
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        Ok(Driver {
            exe,
            dir,
            n_out: spec.outputs.len(),
        })
    }
}

/// A built driver: one function block instance, zero-initialised then
/// `*_init__`, called once per input row.
#[derive(Debug)]
pub struct Driver {
    pub exe: PathBuf,
    pub dir: PathBuf,
    n_out: usize,
}

impl Driver {
    /// Run the rows (inputs in the spec's order) through the block; one row
    /// of outputs per call, in the spec's order (BOOL as 0/1).
    pub fn run(&self, rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let input = self.dir.join("inputs.txt");
        let output = self.dir.join("outputs.txt");
        let mut text = String::with_capacity(rows.len() * 120);
        for r in rows {
            for (i, v) in r.iter().enumerate() {
                // `{:?}` is the shortest text that reads back as the same f64.
                let _ = write!(text, "{}{v:?}", if i == 0 { "" } else { " " });
            }
            text.push('\n');
        }
        std::fs::write(&input, text).expect("write inputs");
        let status = Command::new(&self.exe)
            .arg(&input)
            .arg(&output)
            .status()
            .expect("run driver");
        assert!(status.success(), "driver failed: {status}");
        let out = std::fs::read_to_string(&output).expect("read outputs");
        let rows_out: Vec<Vec<f64>> = out
            .lines()
            .map(|l| {
                l.split_whitespace()
                    .map(|v| v.parse::<f64>().expect("number"))
                    .collect()
            })
            .collect();
        assert_eq!(rows_out.len(), rows.len(), "one output row per call");
        assert!(rows_out.iter().all(|r| r.len() == self.n_out));
        rows_out
    }
}

/// The C driver for a block: reads whitespace-separated rows (inputs in
/// spec order) from argv[1], writes outputs to argv[2].
pub fn driver_source(spec: &BlockSpec, real: bool) -> String {
    let float = if real { "REAL" } else { "LREAL" };
    let n_in = spec.inputs.len();
    let mut set = String::new();
    for (i, (name, io)) in spec.inputs.iter().enumerate() {
        let cast = match io {
            Io::Float => float,
            Io::Bool => "BOOL",
            Io::Dint => "DINT",
        };
        let _ = writeln!(set, "        inst.{name}.value = ({cast})v[{i}];");
    }
    let mut fmt = String::new();
    let mut args = String::new();
    for (name, io) in &spec.outputs {
        fmt.push_str(if fmt.is_empty() { "" } else { " " });
        match io {
            Io::Float => {
                fmt.push_str("%.17g");
                let _ = write!(args, ", (double)inst.{name}.value");
            }
            Io::Bool | Io::Dint => {
                fmt.push_str("%ld");
                let _ = write!(args, ", (long)inst.{name}.value");
            }
        }
    }
    format!(
        r#"/* generated test driver for {name} */
#include <stdio.h>
#include <string.h>
#include "POUS.h"
#include "POUS.c"

TIME __CURRENT_TIME;
BOOL __DEBUG;

int main(int argc, char **argv) {{
    static {name} inst;
    double v[{n_in}];
    FILE *in, *out;
    if (argc != 3) return 2;
    in = fopen(argv[1], "r");
    out = fopen(argv[2], "w");
    if (!in || !out) return 3;
    memset(&inst, 0, sizeof inst);
    {name}_init__(&inst, 0);
    for (;;) {{
        int i;
        for (i = 0; i < {n_in}; i++)
            if (fscanf(in, "%lf", &v[i]) != 1) break;
        if (i == 0) break;
        if (i != {n_in}) return 4;
{set}        {name}_body__(&inst);
        fprintf(out, "{fmt}\n"{args});
    }}
    fclose(in);
    return fclose(out) == 0 ? 0 : 5;
}}
"#,
        name = spec.name
    )
}

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A new empty directory under the target's test scratch space.
pub fn fresh_dir(tag: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("plc-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// The largest |a − b| over paired values, and where.
pub fn worst_difference(a: &[f64], b: &[f64]) -> (f64, usize) {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(i, (x, y))| ((x - y).abs(), i))
        .fold((0.0, 0), |acc, d| if d.0 > acc.0 { d } else { acc })
}

/// Structured Text rebuilt from a PLCopen TC6 XML project, as an IDE's
/// import does: per `pou` a FUNCTION_BLOCK with its variable lists
/// (`constant="true"` → `VAR CONSTANT`), types, initial values and the ST
/// body. Documentation elements are left out (the compiler judges code).
pub fn st_from_plcopen(xml: &str) -> Result<String, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| e.to_string())?;
    let mut out = String::new();
    for pou in doc.descendants().filter(|n| n.has_tag_name("pou")) {
        let name = pou.attribute("name").ok_or("pou without name")?;
        if pou.attribute("pouType") != Some("functionBlock") {
            return Err(format!("{name}: not a function block"));
        }
        let _ = writeln!(out, "FUNCTION_BLOCK {name}");
        let interface = child(pou, "interface").ok_or("pou without interface")?;
        for list in interface.children().filter(|n| n.is_element()) {
            let keyword = match (list.tag_name().name(), list.attribute("constant")) {
                ("inputVars", _) => "VAR_INPUT",
                ("outputVars", _) => "VAR_OUTPUT",
                ("tempVars", _) => "VAR_TEMP",
                ("localVars", Some("true")) => "VAR CONSTANT",
                ("localVars", _) => "VAR",
                (other, _) => return Err(format!("{name}: unexpected {other}")),
            };
            let _ = writeln!(out, "{keyword}");
            for v in list.children().filter(|n| n.has_tag_name("variable")) {
                let vname = v.attribute("name").ok_or("variable without name")?;
                let ty = type_text(child(v, "type").ok_or("variable without type")?)?;
                match child(v, "initialValue") {
                    Some(init) => {
                        let _ = writeln!(out, "    {vname} : {ty} := {};", value_text(init)?);
                    }
                    None => {
                        let _ = writeln!(out, "    {vname} : {ty};");
                    }
                }
            }
            out.push_str("END_VAR\n");
        }
        let body = child(pou, "body")
            .and_then(|b| child(b, "ST"))
            .ok_or(format!("{name}: no ST body"))?;
        let text: String = body
            .descendants()
            .filter(|n| n.is_text())
            .filter_map(|n| n.text())
            .collect();
        out.push_str(&text);
        out.push_str("\nEND_FUNCTION_BLOCK\n\n");
    }
    Ok(out)
}

fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

fn type_text(t: roxmltree::Node) -> Result<String, String> {
    let inner = t.children().find(|n| n.is_element()).ok_or("empty type")?;
    match inner.tag_name().name() {
        "array" => {
            let d = child(inner, "dimension").ok_or("array without dimension")?;
            let base = type_text(child(inner, "baseType").ok_or("array without base type")?)?;
            Ok(format!(
                "ARRAY[{}..{}] OF {base}",
                d.attribute("lower").unwrap_or("?"),
                d.attribute("upper").unwrap_or("?")
            ))
        }
        // A function block instance (`<derived name="FB_…"/>`).
        "derived" => inner
            .attribute("name")
            .map(str::to_string)
            .ok_or_else(|| "derived type without name".to_string()),
        elementary => Ok(elementary.to_string()),
    }
}

fn value_text(init: roxmltree::Node) -> Result<String, String> {
    let v = init
        .children()
        .find(|n| n.is_element())
        .ok_or("empty value")?;
    match v.tag_name().name() {
        "simpleValue" => Ok(v
            .attribute("value")
            .ok_or("simpleValue without value")?
            .to_string()),
        "arrayValue" => {
            let items: Result<Vec<String>, String> = v
                .children()
                .filter(|n| n.has_tag_name("value"))
                .map(value_text)
                .collect();
            Ok(format!("[{}]", items?.join(", ")))
        }
        other => Err(format!("unsupported value {other}")),
    }
}
