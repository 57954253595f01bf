//! The parameter sheet (issue #6, SPEC §8): what a commissioning run hands to
//! the PLC programmer — the tuned M-STA + AGC parameters (9.1)–(9.3), the
//! data-sheet model values they rest on, provenance, the metrics achieved and
//! the program they were achieved on — and its renderers (JSON, CSV, printable
//! HTML, IEC 61131-3 Structured Text).
//!
//! Plain data, no HTTP: the server's `/sheet` handler and the CLI's
//! `hydrotune tune` build a [`SheetInput`] and call [`Sheet::new`].

pub mod calibration;
mod csv;
mod evidence;
mod html;
pub mod input;
pub mod plcopen;
pub mod st;
mod svg;

use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use calibration::Calibration;
pub use csv::to_csv;
pub use evidence::{ControllerSummary, Robustness, StepChoice};
pub use html::to_html;
pub use input::{Context, component_from_catalog, now_utc_iso, sheet_input};
pub use plcopen::to_plcopen_xml;
pub use st::{ExportOptions, Precision, to_structured_text, to_structured_text_with};

/// Version tag of the JSON sheet; bump on incompatible changes.
pub const SCHEMA: &str = "hydrotune.sheet/1";

/// Lower bound of Ĝ as a fraction of the full-opening gain at the measured
/// supply pressure (SPEC §4.1 "Ĝ needs a positive lower bound"): the value
/// sim-core's compensator uses, so the exported code matches the twin.
pub const DEFAULT_G_MIN_FRACTION: f64 = sim_core::control::agc::G_MIN_FRACTION;
/// Supply-pressure floor inside the lower bound, Pa (sim-core's value).
pub const DEFAULT_P_S_FLOOR_PA: f64 = sim_core::control::agc::P_S_FLOOR_PA;

/// Rejected sheet input: names the field and the allowed range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field}: {message}")]
pub struct SheetError {
    pub field: String,
    pub message: String,
}

pub(crate) fn invalid(field: &str, message: impl Into<String>) -> SheetError {
    SheetError {
        field: field.into(),
        message: message.into(),
    }
}

/// One data-sheet fact with its unit and where it comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fact {
    pub name: String,
    pub value: String,
    #[serde(default)]
    pub unit: String,
    /// Source reference (data sheet, catalogue tag, "user input", "derived").
    #[serde(default)]
    pub source: String,
}

/// A catalogue (or user-entered) component with its facts and sources.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Component {
    /// Catalogue id, if the component came from the catalogue.
    #[serde(default)]
    pub catalog_id: Option<String>,
    /// Human-readable designation, e.g. "Rexroth 4WRTE 10 V1-100L".
    pub name: String,
    #[serde(default)]
    pub facts: Vec<Fact>,
    /// Bibliographic sources of the facts.
    #[serde(default)]
    pub sources: Vec<String>,
}

/// The data-sheet model the AGC (3.39) uses as the sheet prints it and the
/// PLC block gets it: estimated values, SI units (with supply pressure, flow
/// table and Ĝ floor; sim-core's `control::DriveModel` is the simulator's
/// compensator input).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SheetDrive {
    /// K̂_vA = Q_rated / sqrt(Δp_rated per edge), m³/s/√Pa.
    pub k_va_hat: f64,
    /// σ = K_vB / K_vA.
    pub sigma: f64,
    /// Piston area A_A, m².
    pub area_a_m2: f64,
    /// Annulus area A_B, m².
    pub area_b_m2: f64,
    /// Supply pressure P_S the program was tuned at, Pa (the PLC uses the measured one).
    pub supply_pressure_pa: f64,
    /// Tank pressure P_T, Pa.
    pub tank_pressure_pa: f64,
    /// Normalised flow characteristic f(u) on 0 ≤ u ≤ 1: (u, f) points from (0, 0) to (1, 1).
    pub flow_table: Vec<(f64, f64)>,
    /// Ĝ ≥ g_min_fraction · σK̂_vA/(A_A√(σ²+μ³)) · √(min(1, μ)·max(P_S, p_s_floor_pa)).
    pub g_min_fraction: f64,
    /// Supply-pressure floor of the lower bound, Pa.
    pub p_s_floor_pa: f64,
}

impl SheetDrive {
    /// μ = A_B / A_A.
    pub fn mu(&self) -> f64 {
        self.area_b_m2 / self.area_a_m2
    }

    /// σ·K̂_vA / (A_A·sqrt(σ² + μ³)), the constant factor of (3.39), m/s/√Pa.
    pub fn g_coefficient(&self) -> f64 {
        let mu = self.mu();
        self.sigma * self.k_va_hat
            / (self.area_a_m2 * (self.sigma * self.sigma + mu * mu * mu).sqrt())
    }

    /// The lower bound of Ĝ at the tuned supply pressure, m/s per unit input.
    pub fn g_hat_min(&self) -> f64 {
        let p_s = self.supply_pressure_pa.max(self.p_s_floor_pa);
        self.g_min_fraction * self.g_coefficient() * (self.mu().min(1.0) * p_s).sqrt()
    }
}

/// How the raw sensor signals map to SI (the scaling block
/// `FB_HYDROTUNE_SCALE`): position counts, 4–20 mA pressure transmitters,
/// ±10 V spool feedback.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorScaling {
    /// Position resolution, m per count (the scenario's
    /// `axis.sensors.position_resolution_m`; 1 µm if the twin's is ideal).
    pub position_m_per_count: f64,
    /// Position at 0 counts, m.
    pub position_offset_m: f64,
    /// Pressure at 20 mA, Pa gauge (the smallest standard transmitter range
    /// that covers the supply pressure).
    pub pressure_range_pa: f64,
    /// Spool feedback voltage at 100 % opening, V.
    pub spool_volt_full_scale: f64,
}

impl Default for SensorScaling {
    fn default() -> Self {
        Self {
            position_m_per_count: 1e-6,
            position_offset_m: 0.0,
            pressure_range_pa: 25e6,
            spool_volt_full_scale: 10.0,
        }
    }
}

/// The tuned M-STA (9.1)–(9.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MstaTuning {
    /// γ̄ (step 2 of the guide).
    pub gamma_bar: f64,
    /// δ (step 4), > 1.
    pub delta: f64,
    /// δ_isw, m (step 3): the integral acts only while |e| ≤ δ_isw.
    pub integral_window_m: f64,
    /// e_unit, m: the power laws act on e / e_unit (SPEC §2), default 1 mm.
    pub error_unit_m: f64,
    /// Control period the parameters were tuned at, s.
    pub control_period_s: f64,
    /// Online K̂_vA correction of the AGC (issue #15), exported in the
    /// function block; absent: the plain AGC.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptation: Option<sim_core::control::AdaptationConfig>,
}

impl MstaTuning {
    /// λ = 3.5·sqrt(γ̄) (7.45), (9.1).
    pub fn lambda(&self) -> f64 {
        3.5 * self.gamma_bar.sqrt()
    }
    /// α = 1.1·γ̄ (7.45), (9.1).
    pub fn alpha(&self) -> f64 {
        1.1 * self.gamma_bar
    }
    /// Exponent of the proportional term, δ/(δ+1).
    pub fn p_exponent(&self) -> f64 {
        self.delta / (self.delta + 1.0)
    }
    /// Exponent of the integral term, (δ−1)/(δ+1).
    pub fn i_exponent(&self) -> f64 {
        (self.delta - 1.0) / (self.delta + 1.0)
    }
}

/// The figures of merit a sheet records (SPEC §6): a subset of sim-core's
/// [`sim_core::metrics::Metrics`], made from it by the one `From` below.
/// The optional ones are optional only so that a sheet written without them
/// still reads back (`Sheet::from_json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct SheetMetrics {
    pub rms_error_m: f64,
    pub max_error_m: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steady_state_error_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms_u: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturation_share: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_cycle: Option<bool>,
}

impl From<&sim_core::metrics::Metrics> for SheetMetrics {
    fn from(m: &sim_core::metrics::Metrics) -> Self {
        Self {
            rms_error_m: m.rms_error_m,
            max_error_m: m.max_error_m,
            steady_state_error_m: Some(m.steady_state_error_m),
            rms_u: Some(m.rms_u),
            saturation_share: Some(m.saturation_share),
            limit_cycle: Some(m.limit_cycle_detected),
        }
    }
}

/// The reference program the metrics were achieved on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Program {
    /// Short description, e.g. "preset tc1: 0.10 ↔ 0.50 m, 4.0 s per stroke".
    pub description: String,
    /// The scenario's `reference` object (SPEC §7), written from the
    /// validated program.
    pub reference: sim_core::scenario::raw::RawReference,
    /// Duration of one cycle, s.
    #[serde(default)]
    pub duration_s: f64,
}

impl Program {
    /// The reference as compact JSON (the printed sheet).
    pub fn reference_json(&self) -> String {
        serde_json::to_string(&self.reference).unwrap_or_default()
    }
}

/// The PI benchmark result shown beside the M-STA (verify step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Benchmark {
    /// The benchmark controller (a scenario `controller` object on the wire).
    pub controller: sim_core::control::ControllerConfig,
    pub metrics: SheetMetrics,
}

impl Benchmark {
    /// The controller as compact JSON (the printed sheet, the CSV).
    pub fn controller_json(&self) -> String {
        serde_json::to_string(&self.controller).unwrap_or_default()
    }
}

/// A decimated trace of the final run for the printable plots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct PlotTrace {
    pub t_s: Vec<f64>,
    pub e_m: Vec<f64>,
    pub u: Vec<f64>,
}

/// One line of the commissioning log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogEntry {
    /// ISO 8601 time stamp (UTC) or simulated time, as recorded.
    pub at: String,
    pub step: String,
    pub text: String,
}

/// Who made the sheet, when, from what.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// "hydrotune x.y.z".
    pub software: String,
    /// ISO 8601 date/time (UTC) the sheet was produced.
    pub date_utc: String,
    #[serde(default)]
    pub session_id: Option<String>,
    #[serde(default)]
    pub session_name: Option<String>,
    /// Free-form description of the load and other model parameters.
    #[serde(default)]
    pub model_notes: Vec<Fact>,
}

/// Everything the caller knows; [`Sheet::new`] validates and derives the rest.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetInput {
    pub axis_name: String,
    pub valve: Component,
    pub cylinder: Component,
    pub model: SheetDrive,
    pub tuning: MstaTuning,
    pub sensors: SensorScaling,
    pub metrics: SheetMetrics,
    /// The same program with the exported blocks in `REAL` (binary32
    /// arithmetic) in the twin; `None` if that run failed.
    pub single_precision: Option<SheetMetrics>,
    pub program: Program,
    pub benchmark: Option<Benchmark>,
    /// The robustness check of these very parameters, if one was run.
    pub robustness: Option<Robustness>,
    /// How steps 2–4 were decided (the latest sweep of each step).
    pub choices: Vec<StepChoice>,
    pub plot: PlotTrace,
    pub log: Vec<LogEntry>,
    pub provenance: Provenance,
}

/// Derived controller constants written on the sheet for the PLC programmer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Derived {
    pub mu: f64,
    pub lambda: f64,
    pub alpha: f64,
    pub p_exponent: f64,
    pub i_exponent: f64,
    /// Ĝ at x_v > 0, P_L = 0 and the tuned P_S, m/s per unit input.
    pub g_hat_extend_m_s: f64,
    /// Ĝ at x_v < 0, P_L = 0 and the tuned P_S, m/s per unit input.
    pub g_hat_retract_m_s: f64,
    /// Lower bound of Ĝ at the tuned P_S, m/s per unit input.
    pub g_hat_min_m_s: f64,
}

/// The parameter sheet (JSON schema [`SCHEMA`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sheet {
    pub schema: String,
    pub axis_name: String,
    pub controller_kind: String,
    pub valve: Component,
    pub cylinder: Component,
    pub model: SheetDrive,
    pub tuning: MstaTuning,
    pub derived: Derived,
    /// Raw-signal scaling of the sensors (absent in older sheets: defaults).
    #[serde(default)]
    pub sensors: SensorScaling,
    pub metrics: SheetMetrics,
    /// The metrics of the same program with the controller computed in
    /// binary32, as the `REAL` export does on a 32-bit PLC (absent in older
    /// sheets).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub single_precision: Option<SheetMetrics>,
    pub program: Program,
    #[serde(default)]
    pub benchmark: Option<Benchmark>,
    /// Perturbed-plant check of the exported parameters and the benchmark
    /// (`null` when none was run for exactly these parameters).
    #[serde(default)]
    pub robustness: Option<Robustness>,
    /// The tuning assist's recommendation per swept step next to the
    /// exported value (empty when no sweep was run).
    #[serde(default)]
    pub choices: Vec<StepChoice>,
    #[serde(default)]
    pub plot: PlotTrace,
    #[serde(default)]
    pub log: Vec<LogEntry>,
    pub provenance: Provenance,
    /// The measurements the twin was calibrated on (issue #12); `null`: the
    /// twin rests on data sheets only (absent in older sheets).
    #[serde(default)]
    pub calibration: Option<Calibration>,
}

/// Software name and version for the provenance block.
pub fn software_version() -> String {
    format!("hydrotune {}", env!("CARGO_PKG_VERSION"))
}

impl Sheet {
    /// Validate the input and derive λ, α, exponents, μ and the Ĝ range.
    pub fn new(input: SheetInput) -> Result<Self, SheetError> {
        validate_model(&input.model)?;
        validate_tuning(&input.tuning)?;
        validate_sensors(&input.sensors)?;
        validate_plot(&input.plot)?;
        let derived = derive(&input.model, &input.tuning);
        Ok(Self {
            schema: SCHEMA.into(),
            axis_name: input.axis_name,
            controller_kind: "msta".into(),
            valve: input.valve,
            cylinder: input.cylinder,
            model: input.model,
            tuning: input.tuning,
            derived,
            sensors: input.sensors,
            metrics: input.metrics,
            single_precision: input.single_precision,
            program: input.program,
            benchmark: input.benchmark,
            robustness: input.robustness,
            choices: input.choices,
            plot: input.plot,
            log: input.log,
            provenance: input.provenance,
            calibration: None,
        })
    }

    /// The sheet of a twin calibrated as `calibration` (the model values
    /// above already are the calibrated ones; this states their origin).
    pub fn with_calibration(mut self, calibration: Option<Calibration>) -> Self {
        self.calibration = calibration;
        self
    }

    /// Pretty JSON text of the sheet.
    pub fn to_json(&self) -> String {
        // Serialising plain data with finite floats cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }

    /// Parse a JSON sheet, checking the schema tag and re-validating.
    pub fn from_json(text: &str) -> Result<Self, SheetError> {
        let sheet: Sheet =
            serde_json::from_str(text).map_err(|e| invalid("sheet", e.to_string()))?;
        if sheet.schema != SCHEMA {
            return Err(invalid("schema", format!("expected \"{SCHEMA}\"")));
        }
        validate_model(&sheet.model)?;
        validate_tuning(&sheet.tuning)?;
        validate_sensors(&sheet.sensors)?;
        Ok(sheet)
    }

    /// The export formats by their `format=` name (controller code in `LREAL`).
    pub fn render(&self, format: Format) -> String {
        self.render_with(format, ExportOptions::default())
    }

    /// Why this sheet cannot be exported with `options`, if it cannot: the
    /// gain adaptation is exported in `LREAL` only (its 1 Hz filters at a
    /// millisecond cycle need binary64; no binary32 model of it is tested).
    pub fn export_error(&self, format: Format, options: ExportOptions) -> Option<SheetError> {
        let code = matches!(format, Format::St | Format::Plcopen);
        (code && options.precision == Precision::Real && self.tuning.adaptation.is_some()).then(
            || {
                invalid(
                    "precision",
                    "the gain adaptation is exported in LREAL only; use precision lreal, or \
                     export the M-STA without \"adaptation\"",
                )
            },
        )
    }

    /// [`Sheet::render`] with the controller-code options (`REAL` or `LREAL`).
    pub fn render_with(&self, format: Format, options: ExportOptions) -> String {
        match format {
            Format::Json => self.to_json(),
            Format::Csv => to_csv(self),
            Format::Html => to_html(self),
            Format::St => to_structured_text_with(self, options),
            Format::Plcopen => to_plcopen_xml(self, options),
        }
    }
}

/// The export formats of `GET /api/v1/sessions/{id}/sheet?format=…`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Json,
    Csv,
    Html,
    St,
    /// PLCopen TC6 XML 2.01 of the same function blocks.
    Plcopen,
}

impl Format {
    /// Parse the `format` query value.
    pub fn parse(s: &str) -> Result<Self, SheetError> {
        match s {
            "json" => Ok(Self::Json),
            "csv" => Ok(Self::Csv),
            "html" => Ok(Self::Html),
            "st" => Ok(Self::St),
            "plcopen" => Ok(Self::Plcopen),
            _ => Err(invalid(
                "format",
                "must be one of json, csv, html, st, plcopen",
            )),
        }
    }
    /// MIME type of the rendered text.
    pub fn mime(self) -> &'static str {
        match self {
            Self::Json => "application/json",
            Self::Csv => "text/csv; charset=utf-8",
            Self::Html => "text/html; charset=utf-8",
            Self::St => "text/plain; charset=utf-8",
            Self::Plcopen => "application/xml",
        }
    }
    /// File extension for downloads.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Json => "json",
            Self::Csv => "csv",
            Self::Html => "html",
            Self::St => "st",
            Self::Plcopen => "xml",
        }
    }
}

fn check(field: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<(), SheetError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be {what} ({lo:e} … {hi:e}), got {v}"),
        ))
    }
}

fn validate_model(m: &SheetDrive) -> Result<(), SheetError> {
    check(
        "model.k_va_hat",
        m.k_va_hat,
        1e-9,
        1e-2,
        "a flow gain in m³/s/√Pa",
    )?;
    check("model.sigma", m.sigma, 0.05, 20.0, "K_vB/K_vA")?;
    check("model.area_a_m2", m.area_a_m2, 1e-6, 10.0, "an area in m²")?;
    check(
        "model.area_b_m2",
        m.area_b_m2,
        1e-6,
        m.area_a_m2.max(1e-6),
        "an area in m², ≤ A_A",
    )?;
    check(
        "model.supply_pressure_pa",
        m.supply_pressure_pa,
        1e5,
        1e8,
        "a pressure in Pa",
    )?;
    check(
        "model.tank_pressure_pa",
        m.tank_pressure_pa,
        0.0,
        m.supply_pressure_pa,
        "≥ 0 and < P_S",
    )?;
    check(
        "model.g_min_fraction",
        m.g_min_fraction,
        1e-6,
        1.0,
        "a fraction",
    )?;
    check(
        "model.p_s_floor_pa",
        m.p_s_floor_pa,
        1.0,
        1e8,
        "a pressure in Pa",
    )?;
    validate_table(&m.flow_table)
}

fn validate_table(t: &[(f64, f64)]) -> Result<(), SheetError> {
    let field = "model.flow_table";
    if t.len() < 2 || t.len() > 64 {
        return Err(invalid(field, "needs 2 … 64 points"));
    }
    let ok_ends = t[0] == (0.0, 0.0) && t[t.len() - 1] == (1.0, 1.0);
    let monotone = t.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 >= w[0].1);
    if !ok_ends || !monotone {
        return Err(invalid(
            field,
            "must run from (0, 0) to (1, 1), strictly increasing in u, non-decreasing in f",
        ));
    }
    Ok(())
}

fn validate_tuning(t: &MstaTuning) -> Result<(), SheetError> {
    check("tuning.gamma_bar", t.gamma_bar, 1e-6, 1e6, "positive")?;
    check("tuning.delta", t.delta, 1.0 + 1e-9, 1e6, "greater than 1")?;
    check(
        "tuning.integral_window_m",
        t.integral_window_m,
        0.0,
        1.0,
        "a length in m",
    )?;
    check(
        "tuning.error_unit_m",
        t.error_unit_m,
        1e-9,
        1.0,
        "a length in m",
    )?;
    check(
        "tuning.control_period_s",
        t.control_period_s,
        1e-5,
        0.1,
        "a period in s",
    )?;
    if let Some(a) = &t.adaptation {
        a.validate("tuning.adaptation")
            .map_err(|e| invalid(&e.field, e.message))?;
        st::lowpass::coefficients(a, t.control_period_s)?;
    }
    Ok(())
}

fn validate_sensors(c: &SensorScaling) -> Result<(), SheetError> {
    check(
        "sensors.position_m_per_count",
        c.position_m_per_count,
        1e-9,
        1e-2,
        "a resolution in m per count",
    )?;
    check(
        "sensors.position_offset_m",
        c.position_offset_m,
        -100.0,
        100.0,
        "a position in m",
    )?;
    check(
        "sensors.pressure_range_pa",
        c.pressure_range_pa,
        1e5,
        1e9,
        "a pressure in Pa",
    )?;
    check(
        "sensors.spool_volt_full_scale",
        c.spool_volt_full_scale,
        0.1,
        100.0,
        "a voltage in V",
    )
}

fn validate_plot(p: &PlotTrace) -> Result<(), SheetError> {
    if p.t_s.len() != p.e_m.len() || p.t_s.len() != p.u.len() {
        return Err(invalid("plot", "t_s, e_m and u must have the same length"));
    }
    if p.t_s
        .iter()
        .chain(&p.e_m)
        .chain(&p.u)
        .any(|v| !v.is_finite())
    {
        return Err(invalid("plot", "values must be finite"));
    }
    Ok(())
}

fn derive(m: &SheetDrive, t: &MstaTuning) -> Derived {
    let mu = m.mu();
    let base = m.g_coefficient();
    // P_L = 0: the centre of the Ĝ range; (3.39) with x_v > 0 and x_v < 0.
    let dp_ext = m.supply_pressure_pa;
    let dp_ret = mu * m.supply_pressure_pa;
    Derived {
        mu,
        lambda: t.lambda(),
        alpha: t.alpha(),
        p_exponent: t.p_exponent(),
        i_exponent: t.i_exponent(),
        g_hat_extend_m_s: base * dp_ext.sqrt(),
        g_hat_retract_m_s: base * dp_ret.sqrt(),
        g_hat_min_m_s: m.g_hat_min(),
    }
}

/// Keep at most `max_points` samples of a trace (every n-th), for plots.
pub fn decimate(t_s: &[f64], e_m: &[f64], u: &[f64], max_points: usize) -> PlotTrace {
    let n = t_s.len().min(e_m.len()).min(u.len());
    let stride = n.div_ceil(max_points.max(1)).max(1);
    let pick = |v: &[f64]| v[..n].iter().step_by(stride).copied().collect::<Vec<_>>();
    PlotTrace {
        t_s: pick(t_s),
        e_m: pick(e_m),
        u: pick(u),
    }
}

#[cfg(test)]
pub(crate) mod tests;
