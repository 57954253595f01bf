//! `hydrotune catalog list | show ID | cylinders` (SPEC §7.1): the valve
//! catalogue as a readable table or as JSON (`--json`).

use std::fmt::Write as _;

use clap::{Args, Subcommand, ValueEnum};
use valve_catalog::catalog::ValveDetail;
use valve_catalog::derive::{BAR, Derivation};
use valve_catalog::model::{Characteristic, ValveClass};
use valve_catalog::{Catalog, Sourced, ValveFilter, ValveSummary, cylinder};

use super::CliError;

#[derive(Debug, Subcommand)]
pub enum CatalogCommand {
    /// List catalogue valves (optionally filtered).
    List(ListArgs),
    /// Show one valve with its data-sheet facts, sources and derived model.
    Show {
        /// Catalogue id, e.g. rexroth-4wrte-10-v1-100l.
        id: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Add valves from a data-sheet file to the user catalogue of the data
    /// directory ($HYDROTUNE_DATA_DIR): JSON (object or array) or CSV (by
    /// the `.csv` extension); see docs/catalog.md.
    Import { file: std::path::PathBuf },
    /// Remove a valve from the user catalogue.
    Remove { id: String },
    /// Print the user catalogue as JSON (re-importable).
    Export,
    /// List the cylinder series and their ISO bore/rod pairs.
    Cylinders {
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// Filters of `catalog list`.
#[derive(Debug, Args)]
pub struct ListArgs {
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Manufacturer (case-insensitive substring).
    #[arg(long)]
    manufacturer: Option<String>,
    /// Nominal size, e.g. 10 or NG10.
    #[arg(long)]
    size: Option<String>,
    /// Minimum rated flow, l/min.
    #[arg(long)]
    min_flow: Option<f64>,
    /// Maximum rated flow, l/min.
    #[arg(long)]
    max_flow: Option<f64>,
    /// Only symmetric (σ = 1) or only asymmetric valves.
    #[arg(long, value_enum)]
    symmetry: Option<Symmetry>,
    /// Flow characteristic.
    #[arg(long, value_enum)]
    characteristic: Option<CharArg>,
    /// Text in id, family, type code or description.
    #[arg(long)]
    text: Option<String>,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Symmetry {
    Symmetric,
    Asymmetric,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum CharArg {
    Linear,
    Inflected,
    Progressive,
}

pub fn run(cmd: CatalogCommand) -> Result<(), CliError> {
    let users = super::user_catalog()?;
    let cat = users.catalog();
    let out = match cmd {
        CatalogCommand::List(args) => list(&cat, &args)?,
        CatalogCommand::Show { id, json } => show(&cat, &id, json)?,
        CatalogCommand::Cylinders { json } => cylinders(json)?,
        CatalogCommand::Import { file } => import(&users, &file)?,
        CatalogCommand::Remove { id } => match users.remove(&id) {
            Ok(true) => format!("removed {id}\n"),
            Ok(false) => return Err(CliError::Invalid(format!("no user valve `{id}`"))),
            Err(e) => return Err(CliError::Failed(e.to_string())),
        },
        CatalogCommand::Export => to_json(&users.export_json())?,
    };
    super::print_stdout(&out)
}

fn import(
    users: &crate::user_catalog::UserCatalog,
    file: &std::path::Path,
) -> Result<String, CliError> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| CliError::Invalid(format!("{}: cannot read: {e}", file.display())))?;
    let csv = file
        .extension()
        .is_some_and(|x| x.eq_ignore_ascii_case("csv"));
    let ids = users
        .import(&text, csv)
        .map_err(|e| CliError::Invalid(e.to_string()))?;
    Ok(format!("added {} (user catalogue)\n", ids.join(", ")))
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<String, CliError> {
    serde_json::to_string_pretty(v)
        .map(|s| s + "\n")
        .map_err(|e| CliError::Failed(format!("cannot serialise: {e}")))
}

fn filter_of(a: &ListArgs) -> Result<ValveFilter, CliError> {
    for (name, v) in [("--min-flow", a.min_flow), ("--max-flow", a.max_flow)] {
        if v.is_some_and(|q| !q.is_finite() || q < 0.0) {
            return Err(CliError::Invalid(format!(
                "{name}: must be a flow ≥ 0 l/min"
            )));
        }
    }
    Ok(ValveFilter {
        manufacturer: a.manufacturer.clone(),
        size: a.size.clone(),
        min_rated_flow_l_min: a.min_flow,
        max_rated_flow_l_min: a.max_flow,
        symmetric: a.symmetry.map(|s| matches!(s, Symmetry::Symmetric)),
        characteristic: a.characteristic.map(|c| match c {
            CharArg::Linear => Characteristic::Linear,
            CharArg::Inflected => Characteristic::Inflected,
            CharArg::Progressive => Characteristic::Progressive,
        }),
        class: None,
        text: a.text.clone(),
    })
}

fn list(cat: &Catalog, a: &ListArgs) -> Result<String, CliError> {
    let rows = cat.search(&filter_of(a)?);
    if a.json {
        return to_json(&rows);
    }
    let mut s = format!(
        "{:<28} {:<14} {:<6} {:>8} {:>9} {:>5} {:<11} {:>5}  est\n",
        "id", "family", "size", "Q l/min", "dp/edge", "sigma", "curve", "lap%"
    );
    for r in &rows {
        s += &summary_line(r);
    }
    let _ = writeln!(
        s,
        "{} valve(s); 'est' = some model parameter is estimated (see `catalog show ID`); [user] = your own entry",
        rows.len()
    );
    Ok(s)
}

fn summary_line(r: &ValveSummary) -> String {
    format!(
        "{:<28} {:<14} {:<6} {:>8.1} {:>7.1} b {:>5.2} {:<11} {:>5.1}  {}{}\n",
        r.id,
        r.family,
        r.size,
        r.rated_flow_l_min,
        r.rated_dp_per_edge_bar,
        r.sigma,
        format!("{:?}", r.characteristic).to_lowercase(),
        r.overlap_percent,
        if r.has_estimates { "yes" } else { "no" },
        if r.user_defined { "  [user]" } else { "" }
    )
}

fn show(cat: &Catalog, id: &str, json: bool) -> Result<String, CliError> {
    let d = cat.detail(id).ok_or_else(|| {
        CliError::Invalid(format!(
            "id: `{id}` is not in the catalogue (see `hydrotune catalog list`)"
        ))
    })?;
    if json { to_json(&d) } else { Ok(show_text(&d)) }
}

fn fact<T: std::fmt::Debug>(label: &str, s: &Sourced<T>, unit: &str) -> String {
    let mut line = format!("  {label:<22} {:?}{unit}  [{}", s.value, s.source);
    if let Some(at) = &s.at {
        let _ = write!(line, ", {at}");
    }
    line.push(']');
    if s.estimated {
        line += "  ESTIMATED";
    }
    if let Some(n) = &s.note {
        let _ = write!(line, "\n  {:<22} note: {n}", "");
    }
    line + "\n"
}

fn derived_line(label: &str, d: &Derivation) -> String {
    let est = if d.estimated { "  ESTIMATED" } else { "" };
    format!(
        "  {label:<14} {:.6e} {}{est}\n  {:<14} {} [{}]\n",
        d.value,
        d.unit,
        "",
        d.method,
        d.sources.join(", ")
    )
}

fn show_text(d: &ValveDetail<'_>) -> String {
    let e = &d.valve.entry;
    let m = &d.valve.derived;
    let mut s = format!(
        "{} — {} {}\n{}\nclass: {}\n\nData-sheet facts:\n",
        e.id,
        e.manufacturer,
        e.family,
        e.description,
        class_name(e.class)
    );
    s += &fact("type code", &e.type_code, "");
    s += &fact("size", &e.size, "");
    s += &fact("rated flow", &e.rated_flow_l_min, " l/min");
    s += &fact("rated dp", &e.rated_dp_bar, " bar");
    s += &fact("rated dp basis", &e.rated_dp_basis, "");
    for (label, v, unit) in [
        ("max flow", &e.max_flow_l_min, " l/min"),
        ("max pressure", &e.max_pressure_bar, " bar"),
        ("step 0-100 %", &e.step_response_ms, " ms"),
        ("hysteresis", &e.hysteresis_percent, " %"),
        ("threshold", &e.threshold_percent, " %"),
    ] {
        if let Some(v) = v {
            s += &fact(label, v, unit);
        }
    }
    s += &fact("spool", &e.spool_symbol, "");
    s += &fact("sigma", &e.sigma, "");
    s += &fact("overlap", &e.overlap_percent, " %");
    s += &fact("characteristic", &e.characteristic, "");
    if let Some(fr) = e
        .frequency_response
        .as_ref()
        .and_then(|f| f.phase_90_hz.as_ref())
    {
        s += &fact("-90 deg phase", fr, " Hz");
    }
    s += &fact("pilot", &e.pilot, "");
    s += "\nDerived model (sim-core ValveParams):\n";
    for (label, v) in [
        ("K_vA", &m.k_va),
        ("sigma", &m.sigma),
        ("deadband", &m.deadband),
        ("omega1", &m.omega1_rad_s),
        ("omega2", &m.omega2_rad_s),
        ("zeta", &m.zeta),
        ("slew", &m.slew_per_s),
        ("delay", &m.delay_s),
    ] {
        s += &derived_line(label, v);
    }
    let pts: Vec<String> = m
        .params
        .flow_curve
        .points
        .iter()
        .map(|(u, f)| format!("({u:.3}, {f:.3})"))
        .collect();
    let _ = writeln!(
        s,
        "  flow curve     {}\n  {:<14} {}",
        pts.join(" "),
        "",
        m.flow_curve.method
    );
    let _ = writeln!(
        s,
        "  model -90 deg phase at {:.1} Hz, -3 dB at {:.1} Hz; rated dp per edge {:.1} bar",
        m.model_phase_90_hz,
        m.model_amplitude_3db_hz,
        m.rated_dp_per_edge_pa.value / BAR
    );
    s += "\nSources:\n";
    for src in &d.sources {
        let _ = writeln!(
            s,
            "  [{}] {}{}",
            src.id,
            src.title,
            src.url
                .as_deref()
                .map(|u| format!(" <{u}>"))
                .unwrap_or_default()
        );
    }
    s
}

fn class_name(c: ValveClass) -> &'static str {
    match c {
        ValveClass::DirectProportional => "direct-operated proportional valve with spool feedback",
        ValveClass::PilotProportional => {
            "pilot-operated proportional valve with main-stage feedback"
        }
        ValveClass::DirectServoProportional => "direct-operated servo-proportional valve",
        ValveClass::TwoStageServo => "two-stage servo valve",
    }
}

fn cylinders(json: bool) -> Result<String, CliError> {
    let series = cylinder::series();
    if json {
        return to_json(&series);
    }
    let mut s = String::new();
    for c in series {
        let stroke = c
            .max_stroke_mm
            .map_or("n/f".to_string(), |m| format!("{m} mm"));
        let _ = writeln!(
            s,
            "{}: {} [{}]\n  {}, {} bar, bore {}–{} mm, rod {}–{} mm, max stroke {stroke}",
            c.id,
            c.name,
            c.source,
            c.standard,
            c.nominal_pressure_bar,
            c.bore_range_mm[0],
            c.bore_range_mm[1],
            c.rod_range_mm[0],
            c.rod_range_mm[1]
        );
        for p in cylinder::pairs(c) {
            let _ = writeln!(
                s,
                "    D {:>5.0} mm  d {:>5.0} mm  A_A {:>8.2} cm²  A_B {:>8.2} cm²  phi {:.2}",
                p.bore_m * 1000.0,
                p.rod_m * 1000.0,
                p.area_a_m2 * 1e4,
                p.area_b_m2 * 1e4,
                p.phi
            );
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args() -> ListArgs {
        ListArgs {
            json: true,
            manufacturer: None,
            size: None,
            min_flow: None,
            max_flow: None,
            symmetry: None,
            characteristic: None,
            text: None,
        }
    }

    #[test]
    fn list_json_is_an_array_of_summaries_filtered() {
        let a = ListArgs {
            symmetry: Some(Symmetry::Asymmetric),
            ..args()
        };
        let v: serde_json::Value =
            serde_json::from_str(&list(Catalog::builtin(), &a).unwrap()).unwrap();
        let rows = v.as_array().unwrap();
        assert!(!rows.is_empty());
        assert!(rows.iter().all(|r| r["symmetric"] == false));
    }

    #[test]
    fn negative_flow_filter_is_invalid_input() {
        let a = ListArgs {
            min_flow: Some(-1.0),
            ..args()
        };
        assert!(
            matches!(list(Catalog::builtin(), &a), Err(CliError::Invalid(m)) if m.starts_with("--min-flow"))
        );
    }

    #[test]
    fn show_unknown_id_is_invalid_input_naming_id() {
        let r = show(Catalog::builtin(), "no-such-valve", false);
        assert!(matches!(r, Err(CliError::Invalid(m)) if m.starts_with("id:")));
    }

    #[test]
    fn show_text_lists_facts_derivations_and_sources() {
        let t = show(Catalog::builtin(), "rexroth-4wrte-10-v1-100l", false).unwrap();
        assert!(
            t.contains("K_vA") && t.contains("[S4]") && t.contains("Table A.5"),
            "{t}"
        );
        let j: serde_json::Value = serde_json::from_str(
            &show(Catalog::builtin(), "rexroth-4wrte-10-v1-100l", true).unwrap(),
        )
        .unwrap();
        assert_eq!(j["derived"]["params"]["sigma"], 0.5);
    }
}
