//! Validation of a [`ValveEntry`]: ranges, consistency (lap vs overlap,
//! characteristic vs knee/table), sources known, estimates explained.
//! Errors name the field path inside the entry (e.g. `sigma.value`).

use std::collections::HashSet;

use crate::error::{CatalogError, check_positive, check_range};
use crate::model::{Characteristic, Lap, Sourced, ValveEntry};

/// Source ids an entry may cite.
pub type KnownSources = HashSet<String>;

/// Validate one entry against the known source ids.
pub fn validate_entry(e: &ValveEntry, sources: &KnownSources) -> Result<(), CatalogError> {
    validate_id(&e.id)?;
    non_empty("manufacturer", &e.manufacturer)?;
    non_empty("family", &e.family)?;
    non_empty("description", &e.description)?;
    validate_numbers(e)?;
    validate_lap(e)?;
    validate_shape(e)?;
    validate_dynamics(e)?;
    validate_sources(e, sources)
}

/// Ids are lower-case ASCII letters, digits and dashes, 3–80 characters.
pub fn validate_id(id: &str) -> Result<(), CatalogError> {
    let ok_chars = id
        .chars()
        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
    if ok_chars && (3..=80).contains(&id.len()) && !id.starts_with('-') {
        Ok(())
    } else {
        Err(CatalogError::new(
            "id",
            format!("`{id}` must be 3–80 characters of a–z, 0–9 and '-'"),
        ))
    }
}

fn non_empty(field: &str, s: &str) -> Result<(), CatalogError> {
    if s.trim().is_empty() {
        Err(CatalogError::new(field, "must not be empty"))
    } else {
        Ok(())
    }
}

fn validate_numbers(e: &ValveEntry) -> Result<(), CatalogError> {
    // The floor is sim-core's MIN_RATED_FLOW_M3_S (1e-6 m³/s): a valve
    // rated at essentially zero flow was accepted (issue #17 item 11).
    check_range(
        "rated_flow_l_min.value",
        e.rated_flow_l_min.value,
        0.06,
        20_000.0,
        "l/min",
    )?;
    check_range(
        "rated_dp_bar.value",
        e.rated_dp_bar.value,
        0.1,
        350.0,
        "bar",
    )?;
    if let Some(q) = &e.max_flow_l_min {
        check_range(
            "max_flow_l_min.value",
            q.value,
            e.rated_flow_l_min.value,
            50_000.0,
            "l/min (at least the rated flow)",
        )?;
    }
    if let Some(p) = &e.max_pressure_bar {
        check_positive("max_pressure_bar.value", p.value, 700.0, "bar")?;
    }
    check_range("sigma.value", e.sigma.value, 0.1, 10.0, "(K_vB/K_vA)")?;
    check_range(
        "overlap_percent.value",
        e.overlap_percent.value,
        0.0,
        50.0,
        "%",
    )?;
    opt_range(
        "hysteresis_percent.value",
        &e.hysteresis_percent,
        0.0,
        20.0,
        "%",
    )?;
    opt_range(
        "threshold_percent.value",
        &e.threshold_percent,
        0.0,
        10.0,
        "%",
    )?;
    opt_range(
        "step_response_ms.value",
        &e.step_response_ms,
        0.1,
        5_000.0,
        "ms",
    )?;
    if let Some(fr) = &e.frequency_response {
        opt_range(
            "frequency_response.phase_90_hz.value",
            &fr.phase_90_hz,
            0.1,
            2_000.0,
            "Hz",
        )?;
        opt_range(
            "frequency_response.amplitude_3db_hz.value",
            &fr.amplitude_3db_hz,
            0.1,
            2_000.0,
            "Hz",
        )?;
        if let Some(s) = fr.signal_percent {
            check_range("frequency_response.signal_percent", s, 0.1, 100.0, "%")?;
        }
    }
    Ok(())
}

fn opt_range(
    field: &str,
    v: &Option<Sourced<f64>>,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<(), CatalogError> {
    match v {
        Some(s) => check_range(field, s.value, lo, hi, unit),
        None => Ok(()),
    }
}

fn validate_lap(e: &ValveEntry) -> Result<(), CatalogError> {
    let d = e.overlap_percent.value;
    match e.lap.value {
        Lap::Zero if d > 0.0 => Err(CatalogError::new(
            "overlap_percent.value",
            format!("{d} % overlap contradicts lap = zero"),
        )),
        Lap::Overlap if d <= 0.0 => Err(CatalogError::new(
            "overlap_percent.value",
            "an overlapped spool needs its overlap (> 0 %); estimate it if the sheet gives none",
        )),
        _ => Ok(()),
    }
}

fn validate_shape(e: &ValveEntry) -> Result<(), CatalogError> {
    let d = e.overlap_percent.value / 100.0;
    if let Some(t) = &e.flow_table {
        validate_table("flow_table.value", &t.value, d)?;
    }
    match (e.characteristic.value, &e.knee) {
        (Characteristic::Inflected, None) if e.flow_table.is_none() => Err(CatalogError::new(
            "knee",
            "an inflected characteristic needs its knee [command, flow fraction] or a flow_table",
        )),
        (_, Some(k)) => validate_knee(k.value, d),
        _ => Ok(()),
    }
}

fn validate_knee(k: [f64; 2], d: f64) -> Result<(), CatalogError> {
    let [u, f] = k;
    if !(u.is_finite() && f.is_finite() && u > d && u < 1.0 && f > 0.0 && f < 1.0) {
        return Err(CatalogError::new(
            "knee.value",
            format!("[{u}, {f}] must lie inside (deadband {d} … 1) × (0 … 1)"),
        ));
    }
    Ok(())
}

/// A flow table as on the data sheet: from (0, 0) to (1, 1), command
/// strictly increasing, flow non-decreasing; its zero-flow lead-in must
/// match the stated overlap `d` within 0.5 % of the command range.
pub fn validate_table(field: &str, pts: &[[f64; 2]], d: f64) -> Result<(), CatalogError> {
    if pts.len() < 2 || pts.len() > 1000 {
        return Err(CatalogError::new(
            field,
            "needs 2 to 1000 points, from [0, 0] to [1, 1]",
        ));
    }
    for (i, p) in pts.iter().enumerate() {
        check_range(
            &format!("{field}[{i}][0]"),
            p[0],
            0.0,
            1.0,
            "(command fraction)",
        )?;
        check_range(
            &format!("{field}[{i}][1]"),
            p[1],
            0.0,
            1.0,
            "(flow fraction)",
        )?;
    }
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    if first != [0.0, 0.0] || last != [1.0, 1.0] {
        return Err(CatalogError::new(
            field,
            "must start at [0, 0] and end at [1, 1]",
        ));
    }
    for (i, w) in pts.windows(2).enumerate() {
        if w[1][0] <= w[0][0] || w[1][1] < w[0][1] {
            return Err(CatalogError::new(
                format!("{field}[{}]", i + 1),
                "command must increase strictly and flow must not decrease",
            ));
        }
    }
    let lead_in = pts
        .iter()
        .filter(|p| p[1] == 0.0)
        .map(|p| p[0])
        .fold(0.0, f64::max);
    if (lead_in - d).abs() > 0.005 {
        return Err(CatalogError::new(
            field,
            format!(
                "zero-flow lead-in up to {lead_in} disagrees with overlap_percent ({} %)",
                d * 100.0
            ),
        ));
    }
    Ok(())
}

fn validate_dynamics(e: &ValveEntry) -> Result<(), CatalogError> {
    let Some(m) = &e.model_dynamics else {
        return Ok(());
    };
    let f = "model_dynamics";
    opt_pos(
        &format!("{f}.omega1_rad_s.value"),
        &m.omega1_rad_s,
        1e5,
        "rad/s",
    )?;
    opt_pos(
        &format!("{f}.omega2_rad_s.value"),
        &m.omega2_rad_s,
        1e5,
        "rad/s",
    )?;
    opt_pos(&format!("{f}.zeta.value"), &m.zeta, 5.0, "")?;
    opt_pos(&format!("{f}.slew_per_s.value"), &m.slew_per_s, 1e4, "1/s")?;
    opt_range(&format!("{f}.delay_s.value"), &m.delay_s, 0.0, 0.5, "s")
}

fn opt_pos(field: &str, v: &Option<Sourced<f64>>, hi: f64, unit: &str) -> Result<(), CatalogError> {
    match v {
        Some(s) => check_positive(field, s.value, hi, unit),
        None => Ok(()),
    }
}

/// Every sourced value cites a known source; estimates carry a note.
fn validate_sources(e: &ValveEntry, known: &KnownSources) -> Result<(), CatalogError> {
    for (name, source, estimated, note) in sourced_fields(e) {
        if !known.contains(&source) {
            return Err(CatalogError::new(
                format!("{name}.source"),
                format!("unknown source `{source}` (not in data/sources.json)"),
            ));
        }
        if estimated && note.as_deref().is_none_or(|n| n.trim().is_empty()) {
            return Err(CatalogError::new(
                format!("{name}.note"),
                "an estimated value must explain how it was estimated",
            ));
        }
    }
    Ok(())
}

/// (field name, source, estimated, note) of every sourced value.
pub fn sourced_fields(e: &ValveEntry) -> Vec<(String, String, bool, Option<String>)> {
    cited_values(e)
        .into_iter()
        .map(|c| {
            (
                c.field.to_string(),
                c.source.to_string(),
                c.estimated,
                c.note.cloned(),
            )
        })
        .collect()
}

/// One sourced value of an entry with its citation: what a parameter sheet
/// prints of a catalogue valve (issue #16: read from the type, not from the
/// entry's JSON by key name).
#[derive(Debug, Clone, PartialEq)]
pub struct CitedValue<'a> {
    /// Path of the field, unit suffix included (`model_dynamics.delay_s`).
    pub field: &'static str,
    pub value: CitedText,
    /// Source id (`S4`, `seed`, `class`, `user`, …).
    pub source: &'a str,
    /// Table, page or ordering-code field within the source.
    pub at: Option<&'a str>,
    pub estimated: bool,
    pub note: Option<&'a String>,
}

/// A cited value: a number, or the data sheet's text (a code, a name, the
/// `serde` name of a choice, a table as JSON).
#[derive(Debug, Clone, PartialEq)]
pub enum CitedText {
    Number(f64),
    Text(String),
}

fn cite<'a, T: serde::Serialize>(field: &'static str, s: &'a Sourced<T>) -> CitedValue<'a> {
    use serde_json::Value;
    let value = match serde_json::to_value(&s.value) {
        Ok(Value::Number(n)) => n
            .as_f64()
            .map_or_else(|| CitedText::Text(n.to_string()), CitedText::Number),
        Ok(Value::String(t)) => CitedText::Text(t),
        Ok(other) => CitedText::Text(other.to_string()),
        // Plain data (numbers, strings, unit enums, arrays) always serialises.
        Err(e) => CitedText::Text(e.to_string()),
    };
    CitedValue {
        field,
        value,
        source: &s.source,
        at: s.at.as_deref(),
        estimated: s.estimated,
        note: s.note.as_ref(),
    }
}

/// Every sourced value of `e`: the required ones, then the optional ones
/// the entry has.
pub fn cited_values(e: &ValveEntry) -> Vec<CitedValue<'_>> {
    let fr = e.frequency_response.as_ref();
    let md = e.model_dynamics.as_ref();
    let optional = [
        e.mounting.as_ref().map(|s| cite("mounting", s)),
        e.series.as_ref().map(|s| cite("series", s)),
        e.max_flow_l_min.as_ref().map(|s| cite("max_flow_l_min", s)),
        e.max_pressure_bar
            .as_ref()
            .map(|s| cite("max_pressure_bar", s)),
        e.knee.as_ref().map(|s| cite("knee", s)),
        e.flow_table.as_ref().map(|s| cite("flow_table", s)),
        e.step_response_ms
            .as_ref()
            .map(|s| cite("step_response_ms", s)),
        e.hysteresis_percent
            .as_ref()
            .map(|s| cite("hysteresis_percent", s)),
        e.threshold_percent
            .as_ref()
            .map(|s| cite("threshold_percent", s)),
        e.command_interface
            .as_ref()
            .map(|s| cite("command_interface", s)),
        fr.and_then(|f| f.phase_90_hz.as_ref())
            .map(|s| cite("frequency_response.phase_90_hz", s)),
        fr.and_then(|f| f.amplitude_3db_hz.as_ref())
            .map(|s| cite("frequency_response.amplitude_3db_hz", s)),
        md.and_then(|m| m.omega1_rad_s.as_ref())
            .map(|s| cite("model_dynamics.omega1_rad_s", s)),
        md.and_then(|m| m.omega2_rad_s.as_ref())
            .map(|s| cite("model_dynamics.omega2_rad_s", s)),
        md.and_then(|m| m.zeta.as_ref())
            .map(|s| cite("model_dynamics.zeta", s)),
        md.and_then(|m| m.slew_per_s.as_ref())
            .map(|s| cite("model_dynamics.slew_per_s", s)),
        md.and_then(|m| m.delay_s.as_ref())
            .map(|s| cite("model_dynamics.delay_s", s)),
    ];
    let mut v = vec![
        cite("type_code", &e.type_code),
        cite("size", &e.size),
        cite("rated_flow_l_min", &e.rated_flow_l_min),
        cite("rated_dp_bar", &e.rated_dp_bar),
        cite("rated_dp_basis", &e.rated_dp_basis),
        cite("spool_symbol", &e.spool_symbol),
        cite("sigma", &e.sigma),
        cite("lap", &e.lap),
        cite("overlap_percent", &e.overlap_percent),
        cite("characteristic", &e.characteristic),
        cite("pilot", &e.pilot),
        cite("spool_feedback", &e.spool_feedback),
    ];
    v.extend(optional.into_iter().flatten());
    v
}
