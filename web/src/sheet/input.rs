//! Building a [`SheetInput`] from what the server and the CLI have: the
//! validated scenario (sim-core), one run of the program with the tuned
//! controller (its metrics and trace), and optional context (catalogue
//! entries, the PI benchmark, the commissioning log).

use serde_json::Value;
use sim_core::Sample;
use sim_core::Scenario;
use sim_core::control::ControllerConfig;
use sim_core::params::SupplyParams;

use super::{
    Benchmark, Component, DEFAULT_G_MIN_FRACTION, DEFAULT_P_S_FLOOR_PA, Fact, LogEntry, MstaTuning,
    PlotTrace, Program, Provenance, SensorScaling, SheetDrive, SheetError, SheetInput,
    SheetMetrics, decimate, invalid, software_version,
};

/// Points kept of the final run for the printable plots.
pub const PLOT_POINTS: usize = 800;

/// Optional context of a sheet; every field may stay empty.
#[derive(Debug, Clone, Default)]
pub struct Context {
    pub axis_name: Option<String>,
    pub session_id: Option<String>,
    pub session_name: Option<String>,
    /// The valve's catalogue entry (with sources); else built from the scenario.
    pub valve: Option<Component>,
    pub cylinder: Option<Component>,
    pub benchmark: Option<Benchmark>,
    /// The robustness check of the exported parameters.
    pub robustness: Option<super::Robustness>,
    /// The sweeps' recommendations next to the exported values.
    pub choices: Vec<super::StepChoice>,
    pub log: Vec<LogEntry>,
    /// ISO 8601 UTC; defaults to now.
    pub date_utc: Option<String>,
}

/// The sheet input for a scenario whose controller is the tuned `msta`,
/// with the metrics and trace of one run of its program.
pub fn sheet_input(
    scenario: &Scenario,
    metrics: &sim_core::metrics::Metrics,
    trace: &[Sample],
    ctx: Context,
) -> Result<SheetInput, SheetError> {
    // The validated values, and the document written from them (SPEC §7):
    // what the sheet echoes is what was simulated.
    let doc = scenario.to_document();
    let tuning = tuning(&scenario.controller, scenario.sim.control_period_s)?;
    let model = drive_model(scenario);
    let t: Vec<f64> = trace.iter().map(|s| s.t_s).collect();
    let e: Vec<f64> = trace.iter().map(|s| s.e_m).collect();
    let u: Vec<f64> = trace.iter().map(|s| s.u).collect();
    let name = ctx
        .axis_name
        .clone()
        .or(ctx.session_name.clone())
        .unwrap_or_else(|| "axis".into());
    Ok(SheetInput {
        axis_name: name,
        valve: ctx
            .valve
            .unwrap_or_else(|| valve_component(scenario, &model)),
        cylinder: ctx
            .cylinder
            .unwrap_or_else(|| cylinder_component(scenario, &doc)),
        sensors: sensor_scaling(scenario, &model),
        model,
        tuning,
        metrics: metrics.into(),
        single_precision: single_precision_metrics(scenario),
        program: program(scenario),
        benchmark: ctx.benchmark,
        robustness: ctx.robustness,
        choices: ctx.choices,
        plot: if trace.is_empty() {
            PlotTrace::default()
        } else {
            decimate(&t, &e, &u, PLOT_POINTS)
        },
        log: ctx.log,
        provenance: Provenance {
            software: software_version(),
            date_utc: ctx.date_utc.unwrap_or_else(now_utc_iso),
            session_id: ctx.session_id,
            session_name: ctx.session_name,
            model_notes: model_notes(&doc),
        },
    })
}

fn tuning(c: &ControllerConfig, control_period_s: f64) -> Result<MstaTuning, SheetError> {
    let p = sim_core::tuning::MstaParams::from_config(c).ok_or_else(|| {
        invalid(
            "controller.kind",
            format!("the parameter sheet is for \"msta\", not \"{}\"", c.kind()),
        )
    })?;
    if p.compensator != sim_core::control::Compensator::Agc {
        return Err(invalid(
            "controller.compensator",
            "the exported function block implements \"agc\"",
        ));
    }
    Ok(MstaTuning {
        gamma_bar: p.gamma_bar,
        delta: p.delta,
        integral_window_m: p.integral_window_m,
        error_unit_m: p.error_unit_m,
        control_period_s,
        adaptation: p.adaptation,
    })
}

fn drive_model(s: &Scenario) -> SheetDrive {
    let p = &s.plant;
    let (supply, tank) = match p.supply {
        SupplyParams::Constant {
            pressure_pa,
            tank_pressure_pa,
        } => (pressure_pa, tank_pressure_pa),
        SupplyParams::Pump {
            pump,
            tank_pressure_pa,
        } => (pump.set_pressure_pa, tank_pressure_pa),
    };
    SheetDrive {
        k_va_hat: p.valve.k_va,
        sigma: p.valve.sigma,
        area_a_m2: p.cylinder.area_a_m2,
        area_b_m2: p.cylinder.area_b_m2,
        supply_pressure_pa: supply,
        tank_pressure_pa: tank,
        flow_table: p.valve.flow_curve.points.clone(),
        g_min_fraction: DEFAULT_G_MIN_FRACTION,
        p_s_floor_pa: DEFAULT_P_S_FLOOR_PA,
    }
}

/// The program run again with the M-STA in binary32 (sim-core's model of
/// the `REAL` export, `control::single`): what a 32-bit PLC would achieve.
pub fn single_precision_metrics(s: &Scenario) -> Option<SheetMetrics> {
    let drive = sim_core::control::DriveModel::from_plant(&s.plant);
    let ctrl =
        sim_core::control::single::build(&s.controller, &drive, s.sim.control_period_s).ok()??;
    let options = sim_core::RunOptions {
        trace_every: 1,
        max_samples: 0,
    };
    let run = sim_core::run_with_controller(s, ctrl, &options).ok()?;
    Some((&run.metrics).into())
}

/// Standard ranges of industrial pressure transmitters, Pa (100 … 600 bar).
const PRESSURE_RANGES_PA: [f64; 5] = [100e5, 160e5, 250e5, 400e5, 600e5];

/// The scaling block's data: the twin's position resolution (1 µm when the
/// twin's sensor is ideal) and the smallest standard transmitter range that
/// covers the supply pressure.
fn sensor_scaling(s: &Scenario, m: &SheetDrive) -> SensorScaling {
    let q = s.plant.sensors.position_resolution_m;
    let default = SensorScaling::default();
    SensorScaling {
        position_m_per_count: if q > 0.0 {
            q
        } else {
            default.position_m_per_count
        },
        pressure_range_pa: PRESSURE_RANGES_PA
            .into_iter()
            .find(|r| *r >= m.supply_pressure_pa)
            .unwrap_or(m.supply_pressure_pa),
        ..default
    }
}

fn program(s: &Scenario) -> Program {
    let r = &s.reference;
    let pass = match sim_core::scenario::preset_name(r) {
        Some(name) => format!("preset {name}"),
        None => format!("{} segments from {} m", r.segments.len(), r.start_m),
    };
    let description = if r.repeat > 1 {
        format!("{pass}, {}×", r.repeat)
    } else {
        pass
    };
    Program {
        description,
        reference: s.to_raw().reference,
        duration_s: s.sim.duration_s,
    }
}

fn fact(name: &str, value: impl ToString, unit: &str, source: &str) -> Fact {
    Fact {
        name: name.into(),
        value: value.to_string(),
        unit: unit.into(),
        source: source.into(),
    }
}

fn valve_component(s: &Scenario, m: &SheetDrive) -> Component {
    let id = s.facts.valve_catalog_id.clone();
    let src = match &id {
        Some(id) => format!("catalogue entry {id}"),
        None => "scenario (inline valve)".into(),
    };
    Component {
        name: id.clone().unwrap_or_else(|| "inline valve".into()),
        catalog_id: id,
        facts: vec![
            fact("K_vA (per edge)", m.k_va_hat, "m³/s/√Pa", &src),
            fact("σ", m.sigma, "", &src),
            fact("flow table points", m.flow_table.len(), "", &src),
        ],
        sources: vec![],
    }
}

/// The cylinder's facts are its section of the exported document; its name
/// is built from the validated areas and stroke.
fn cylinder_component(s: &Scenario, doc: &Value) -> Component {
    let facts: Vec<Fact> = doc["axis"]["cylinder"]
        .as_object()
        .map(|o| {
            o.iter()
                .map(|(k, v)| unit_fact(k, plain(v), "scenario"))
                .collect()
        })
        .unwrap_or_default();
    let c = &s.plant.cylinder;
    let sig = super::html::sig;
    Component {
        catalog_id: None,
        name: format!(
            "cylinder A_A {} cm², A_B {} cm², stroke {} mm",
            sig(c.area_a_m2 * 1e4),
            sig(c.area_b_m2 * 1e4),
            sig(c.stroke_m * 1e3)
        ),
        facts,
        sources: vec![],
    }
}

/// A fact whose unit is read off the field name's suffix (`_m2` → m², …).
fn unit_fact(name: &str, value: String, source: &str) -> Fact {
    // Longer suffixes first: `_rad_s` before `_s`, `_m3_s_pa` before `_pa`.
    const UNITS: [(&str, &str); 21] = [
        ("_m3_s_pa", "m³/(s·Pa)"),
        ("_kg_m2", "kg·m²"),
        ("_rad_s", "rad/s"),
        ("_l_min", "l/min"),
        ("_per_s", "1/s"),
        ("_m_s", "m/s"),
        ("_ns_m", "N·s/m"),
        ("_s_m", "s/m"),
        ("_percent", "%"),
        ("_bar", "bar"),
        ("_hz", "Hz"),
        ("_ms", "ms"),
        ("_m2", "m²"),
        ("_m3", "m³"),
        ("_rad", "rad"),
        ("_pa", "Pa"),
        ("_kg", "kg"),
        ("_mm", "mm"),
        ("_n", "N"),
        ("_m", "m"),
        ("_s", "s"),
    ];
    let (base, unit) = UNITS
        .iter()
        .find_map(|(suf, u)| name.strip_suffix(suf).map(|b| (b, *u)))
        .unwrap_or((name, ""));
    fact(base, value, unit, source)
}

/// The twin's further parameters (load, friction, fluid, …) as facts.
fn model_notes(doc: &Value) -> Vec<Fact> {
    let mut out = Vec::new();
    for section in ["load", "friction", "fluid", "leakage", "supply", "sensors"] {
        let Some(obj) = doc
            .pointer(&format!("/axis/{section}"))
            .and_then(Value::as_object)
        else {
            continue;
        };
        for (k, v) in obj {
            out.push(unit_fact(&format!("{section}.{k}"), plain(v), "scenario"));
        }
    }
    out
}

/// Display text of a JSON value; numbers rounded to 7 significant digits
/// (drops binary noise like 0.004500000000000005) without padding zeros.
/// A number to 6 significant digits, shortest form (`0.021`, `100`).
fn six_digits(x: f64) -> String {
    format!("{x:.6e}")
        .parse::<f64>()
        .map_or_else(|_| x.to_string(), |r| r.to_string())
}

fn plain(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Number(n) => n.as_f64().map_or_else(|| n.to_string(), six_digits),
        other => other.to_string(),
    }
}

/// A catalogue valve as a sheet component: every sourced data-sheet value
/// as a fact (field path order, unit off its name, `source, at` and
/// "(estimate)"), and the catalogue's `sources` the facts cite.
pub fn component_from_catalog(
    entry: &valve_catalog::ValveEntry,
    sources: &[&valve_catalog::model::Source],
) -> Component {
    use valve_catalog::validate::{CitedText, cited_values};
    let mut cited = cited_values(entry);
    cited.sort_by_key(|c| c.field);
    let facts: Vec<Fact> = cited
        .iter()
        .map(|c| {
            let at = c.at.map(|a| format!(", {a}")).unwrap_or_default();
            let est = if c.estimated { " (estimate)" } else { "" };
            let value = match &c.value {
                CitedText::Number(x) => six_digits(*x),
                CitedText::Text(t) => t.clone(),
            };
            unit_fact(c.field, value, &format!("{}{at}{est}", c.source))
        })
        .collect();
    let sources = sources
        .iter()
        .filter(|s| cited.iter().any(|c| c.source == s.id))
        .map(|s| format!("[{}] {}", s.id, s.title))
        .collect();
    let name = [entry.manufacturer.as_str(), entry.type_code.value.as_str()].join(" ");
    Component {
        catalog_id: Some(entry.id.clone()),
        name,
        facts,
        sources,
    }
}

/// Current time as ISO 8601 UTC (`2026-12-14T09:30:00Z`).
pub fn now_utc_iso() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    iso_from_unix(secs)
}

/// Unix seconds → ISO 8601 UTC (proleptic Gregorian; days-to-civil algorithm).
pub fn iso_from_unix(secs: i64) -> String {
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_dates_are_correct() {
        assert_eq!(iso_from_unix(0), "1970-01-01T00:00:00Z");
        assert_eq!(iso_from_unix(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(iso_from_unix(1_765_702_800), "2025-12-14T09:00:00Z");
    }

    /// The component as the sheet built it from the entry's JSON before
    /// issue #16 (the oracle): every `{value, source}` object, walked in
    /// key order, and the sources the facts' first source part names.
    fn component_from_json(entry: &Value, sources: &[Value]) -> Component {
        fn flatten(v: &Value, prefix: &str, out: &mut Vec<Fact>) {
            let Some(obj) = v.as_object() else { return };
            for (k, x) in obj {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match (x.get("value"), x.get("source").and_then(Value::as_str)) {
                    (Some(val), Some(src)) => {
                        let at = x
                            .get("at")
                            .and_then(Value::as_str)
                            .map(|a| format!(", {a}"))
                            .unwrap_or_default();
                        let est = if x.get("estimated").and_then(Value::as_bool) == Some(true) {
                            " (estimate)"
                        } else {
                            ""
                        };
                        out.push(unit_fact(&name, plain(val), &format!("{src}{at}{est}")));
                    }
                    _ if x.is_object() => flatten(x, &name, out),
                    _ => {}
                }
            }
        }
        let mut facts = Vec::new();
        flatten(entry, "", &mut facts);
        let used: Vec<String> = facts
            .iter()
            .map(|f| f.source.split(',').next().unwrap_or("").to_string())
            .collect();
        let sources = sources
            .iter()
            .filter(|s| {
                s.get("id")
                    .and_then(Value::as_str)
                    .is_some_and(|id| used.iter().any(|u| u == id))
            })
            .map(|s| {
                format!(
                    "[{}] {}",
                    s["id"].as_str().unwrap(),
                    s["title"].as_str().unwrap()
                )
            })
            .collect();
        let str_at = |k: &str| {
            entry
                .get(k)
                .and_then(|v| v.get("value").and_then(Value::as_str).or(v.as_str()))
                .map(str::to_string)
        };
        let name = [str_at("manufacturer"), str_at("type_code")]
            .into_iter()
            .flatten()
            .collect::<Vec<_>>()
            .join(" ");
        Component {
            catalog_id: entry.get("id").and_then(Value::as_str).map(str::to_string),
            name,
            facts,
            sources,
        }
    }

    /// Issue #16: the sheet reads the typed entry; for every built-in
    /// valve the component is the one the JSON walk made, fact for fact,
    /// and lists every source a fact cites (the walk missed some).
    #[test]
    fn catalogue_components_are_the_ones_the_json_walk_made() {
        let cat = valve_catalog::Catalog::builtin();
        let (mut valves, mut estimates, mut cited_at, mut dropped) = (0, 0, 0, 0);
        for v in cat.valves() {
            let d = cat.detail(&v.entry.id).expect("detail");
            let typed = component_from_catalog(&v.entry, &d.sources);
            let json = serde_json::to_value(&d).unwrap();
            let sources = json["sources"].as_array().unwrap().clone();
            let old = component_from_json(&json["entry"], &sources);
            let id = &v.entry.id;
            assert_eq!(
                (&typed.catalog_id, &typed.name, &typed.facts),
                (&old.catalog_id, &old.name, &old.facts),
                "{id}"
            );
            // The one change: the walk took "S15 (estimate)" for the source
            // id, so a source only estimates cited was left off the list.
            let listed = |src: &str| {
                let sid = src.split([',', ' ']).next().unwrap_or("");
                typed
                    .sources
                    .iter()
                    .any(|s| s.starts_with(&format!("[{sid}] ")))
            };
            assert!(typed.facts.iter().all(|f| listed(&f.source)), "{id}");
            assert!(
                old.sources.iter().all(|s| typed.sources.contains(s)),
                "{id}"
            );
            dropped += typed.sources.len() - old.sources.len();
            assert!(!typed.facts.is_empty() && !typed.sources.is_empty());
            valves += 1;
            estimates += typed
                .facts
                .iter()
                .filter(|f| f.source.ends_with("(estimate)"))
                .count();
            cited_at += typed
                .facts
                .iter()
                .filter(|f| f.source.contains(", "))
                .count();
        }
        assert!(
            valves > 3 && estimates > 0 && cited_at > 0,
            "{valves} {estimates} {cited_at}"
        );
        assert!(dropped > 0, "the walk's omission is what changed");
        println!("{valves} valves, {dropped} sources the JSON walk left off");
    }

    /// Regression (#16): the sheet read its program duration off the raw
    /// document with a fallback of 0 s, so a scenario that leaves
    /// `sim.duration_s` to its default printed "0 s"; it now prints the
    /// validated values, the ones the run used.
    #[test]
    fn the_sheet_prints_the_validated_program_and_period() {
        let mut doc = sim_core::presets::scenario_document("axis2_tc1_msta").unwrap();
        doc["sim"] = serde_json::json!({"control_period_s": 5e-4});
        let s = Scenario::from_value(doc, &sim_core::NoCatalog).unwrap();
        let run = sim_core::run(&s, &sim_core::RunOptions::default()).unwrap();
        let input = sheet_input(&s, &run.metrics, &[], Context::default()).unwrap();
        assert_eq!(input.metrics.max_error_m, run.metrics.max_error_m);
        assert_eq!(input.tuning.control_period_s, 5e-4);
        assert_eq!(input.program.duration_s, s.reference.duration_s());
        assert!(input.program.duration_s > 0.0);
        assert_eq!(input.program.description, "preset tc1");
        assert_eq!(
            input.program.reference_json(),
            r#"{"kind":"preset","name":"tc1"}"#
        );
        // Defaults the document left out are facts on the sheet too.
        assert!(
            input
                .provenance
                .model_notes
                .iter()
                .any(|f| f.name == "friction.tanh_gain" && f.unit == "s/m")
        );
    }
}
