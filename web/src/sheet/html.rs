//! Printable HTML rendering of the parameter sheet (askama template
//! `templates/sheet.html`), with the final error and valve-command plots as
//! inline SVG so the file is self-contained.

use askama::Template;

use super::svg::{Series, line_plot};
use super::{Robustness, Sheet, SheetMetrics};

/// One row of a name/value/unit table.
pub struct Row {
    pub name: String,
    pub symbol: String,
    pub value: String,
    pub unit: String,
    /// The PI benchmark's value of the same metric (metrics table only).
    pub bench: String,
}

fn row(name: &str, symbol: &str, value: String, unit: &str) -> Row {
    Row {
        name: name.into(),
        symbol: symbol.into(),
        value,
        unit: unit.into(),
        bench: String::new(),
    }
}

/// Four significant digits, without exponent for ordinary magnitudes.
pub fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if (-4..6).contains(&mag) {
        let decimals = (3 - mag).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

#[derive(Template)]
#[template(path = "sheet.html")]
struct SheetPage<'a> {
    s: &'a Sheet,
    model: Vec<Row>,
    tuning: Vec<Row>,
    metrics: Vec<Row>,
    has_benchmark: bool,
    /// Column titles and rows of the robustness table (empty: none run).
    robustness_columns: Vec<String>,
    robustness: Vec<ComparisonRow>,
    robustness_note: String,
    choices: Vec<ChoiceRow>,
    error_svg: String,
    command_svg: String,
    flow_table: String,
    /// What the twin was calibrated on (empty: data sheets only).
    calibration_traces: String,
    calibration_rows: Vec<[String; 5]>,
    uncalibrated: &'static str,
}

/// The sheet as a printable, self-contained HTML page.
pub fn to_html(s: &Sheet) -> String {
    let page = SheetPage {
        s,
        model: model_rows(s),
        tuning: tuning_rows(s),
        metrics: with_benchmark(s),
        has_benchmark: s.benchmark.is_some(),
        robustness_columns: s
            .robustness
            .iter()
            .flat_map(|r| r.controllers.iter().map(|c| c.title().to_string()))
            .collect(),
        robustness: s
            .robustness
            .as_ref()
            .map(robustness_rows)
            .unwrap_or_default(),
        choices: s.choices.iter().map(choice_row).collect(),
        robustness_note: s
            .robustness
            .as_ref()
            .map(robustness_note)
            .unwrap_or_default(),
        error_svg: plot(s, "Position error e", "mm", |e| e * 1e3, true),
        command_svg: plot(s, "Valve command u_v", "%", |u| u * 100.0, false),
        flow_table: s
            .model
            .flow_table
            .iter()
            .map(|(u, f)| format!("({}, {})", sig(*u), sig(*f)))
            .collect::<Vec<_>>()
            .join(", "),
        calibration_traces: s
            .calibration
            .as_ref()
            .map(|c| c.traces_line())
            .unwrap_or_default(),
        calibration_rows: s
            .calibration
            .as_ref()
            .map(|c| c.estimate_rows())
            .unwrap_or_default(),
        uncalibrated: super::calibration::UNCALIBRATED,
    };
    page.render()
        .unwrap_or_else(|e| format!("<p>sheet could not be rendered: {e}</p>"))
}

fn plot(s: &Sheet, title: &str, unit: &str, scale: fn(f64) -> f64, error: bool) -> String {
    if s.plot.t_s.is_empty() {
        return String::from("<p class=\"muted\">No trace recorded.</p>");
    }
    let src = if error { &s.plot.e_m } else { &s.plot.u };
    let y: Vec<f64> = src.iter().map(|v| scale(*v)).collect();
    line_plot(&Series {
        title,
        unit,
        x: &s.plot.t_s,
        y: &y,
    })
}

fn model_rows(s: &Sheet) -> Vec<Row> {
    let m = &s.model;
    vec![
        row(
            "Valve flow gain (per edge)",
            "K̂_vA",
            sig(m.k_va_hat),
            "m³/s/√Pa",
        ),
        row("Flow ratio", "σ", sig(m.sigma), "–"),
        row("Piston area", "A_A", sig(m.area_a_m2), "m²"),
        row("Annulus area", "A_B", sig(m.area_b_m2), "m²"),
        row("Area ratio", "μ", sig(s.derived.mu), "–"),
        row(
            "Supply pressure (tuned at)",
            "P_S",
            sig(m.supply_pressure_pa / 1e5),
            "bar",
        ),
        row(
            "Gain estimate, extending, P_L = 0",
            "Ĝ+",
            sig(s.derived.g_hat_extend_m_s),
            "m/s",
        ),
        row(
            "Gain estimate, retracting, P_L = 0",
            "Ĝ−",
            sig(s.derived.g_hat_retract_m_s),
            "m/s",
        ),
        row(
            "Lower bound of the gain estimate",
            "Ĝ_min",
            sig(s.derived.g_hat_min_m_s),
            "m/s",
        ),
    ]
}

fn tuning_rows(s: &Sheet) -> Vec<Row> {
    let t = &s.tuning;
    vec![
        row("Gain knob", "γ̄", sig(t.gamma_bar), "1/s²"),
        row("Homogeneity degree", "δ", sig(t.delta), "–"),
        row(
            "Integral window",
            "δ_isw",
            sig(t.integral_window_m * 1e3),
            "mm",
        ),
        row("Error unit", "e_unit", sig(t.error_unit_m * 1e3), "mm"),
        row(
            "Proportional gain 3.5·√γ̄",
            "λ",
            sig(s.derived.lambda),
            "1/s",
        ),
        row("Integral gain 1.1·γ̄", "α", sig(s.derived.alpha), "1/s²"),
        row(
            "Proportional exponent δ/(δ+1)",
            "",
            sig(s.derived.p_exponent),
            "–",
        ),
        row(
            "Integral exponent (δ−1)/(δ+1)",
            "",
            sig(s.derived.i_exponent),
            "–",
        ),
        row("Cycle time", "T_s", sig(t.control_period_s * 1e3), "ms"),
    ]
}

/// One swept step: recommendation, exported value and reason.
pub struct ChoiceRow {
    pub step: u8,
    pub symbol: &'static str,
    pub recommended: String,
    pub exported: String,
    pub unit: &'static str,
    pub verdict: &'static str,
    pub reason: String,
}

fn choice_row(c: &super::StepChoice) -> ChoiceRow {
    let (symbol, unit, scale) = match c.parameter.as_str() {
        "gamma_bar" => ("γ̄", "1/s²", 1.0),
        "integral_window_m" => ("δ_isw", "mm", 1e3),
        _ => ("δ", "–", 1.0),
    };
    ChoiceRow {
        step: c.step,
        symbol,
        recommended: sig(c.recommended * scale),
        exported: sig(c.exported * scale),
        unit,
        verdict: if c.accepted { "accepted" } else { "overridden" },
        reason: c.reason.clone(),
    }
}

/// One quantity compared across several controllers.
pub struct ComparisonRow {
    pub name: String,
    pub values: Vec<String>,
    pub unit: String,
}

/// The robustness table: one column per controller.
fn robustness_rows(r: &Robustness) -> Vec<ComparisonRow> {
    let mm = |v: Option<f64>| v.map_or("–".to_string(), |v| sig(v * 1e3));
    let with_case = |v: Option<f64>, case: &Option<String>| match case {
        Some(c) => format!("{} ({c})", mm(v)),
        None => mm(v),
    };
    let line =
        |name: &str, unit: &str, f: &dyn Fn(&super::ControllerSummary) -> String| ComparisonRow {
            name: name.into(),
            values: r.controllers.iter().map(f).collect(),
            unit: unit.into(),
        };
    vec![
        line("Perturbed plants run", "", &|c| c.cases.to_string()),
        line("Max error, nominal plant", "mm", &|c| {
            mm(c.nominal_max_error_m)
        }),
        line("Worst max error (case)", "mm", &|c| {
            with_case(c.worst_max_error_m, &c.worst_max_case)
        }),
        line("Worst RMS error (case)", "mm", &|c| {
            with_case(c.worst_rms_error_m, &c.worst_rms_case)
        }),
        line("Monte Carlo max error, median / 90 %", "mm", &|c| {
            format!(
                "{} / {}",
                mm(c.monte_carlo_max_error_p50_m),
                mm(c.monte_carlo_max_error_p90_m)
            )
        }),
        line("Unstable or limit-cycling", "", &|c| {
            if c.unstable_cases.is_empty() {
                "none".into()
            } else {
                c.unstable_cases.join(", ")
            }
        }),
        line("Not acceptable (thresholds below)", "", &|c| {
            if c.not_acceptable.is_empty() {
                "none".into()
            } else {
                c.not_acceptable.join(", ")
            }
        }),
    ]
}

fn robustness_note(r: &Robustness) -> String {
    let g = &r.ranges;
    format!(
        "Corners and {} seeded Monte Carlo draws (seed {}): supply pressure ±{} %, mass ±{} %, \
         bulk modulus ±{} %, air content ×/÷{}, friction ±{} %, true K_vA vs. data sheet ±{} %, \
         sensor noise {} µm / {} bar RMS. A case is not acceptable when it fails, limit-cycles, \
         saturates more than {} % of the time, chatters beyond {}× (or +{}/s over) the nominal \
         plant's index, or its max error exceeds {}× the nominal plant's.",
        r.samples,
        r.seed,
        sig(g.supply_pressure * 100.0),
        sig(g.mass * 100.0),
        sig(g.bulk_modulus * 100.0),
        sig(g.air_factor),
        sig(g.friction * 100.0),
        sig(g.valve_gain * 100.0),
        sig(g.position_noise_m * 1e6),
        sig(g.pressure_noise_pa / 1e5),
        sig(r.thresholds.max_saturation_share * 100.0),
        sig(r.thresholds.chatter_factor),
        sig(r.thresholds.chatter_allowance_per_s),
        sig(r.thresholds.max_error_factor),
    )
}

/// The M-STA metric rows with the benchmark's values beside them.
fn with_benchmark(s: &Sheet) -> Vec<Row> {
    let mut rows = metric_rows(&s.metrics);
    if let Some(b) = &s.benchmark {
        let bench = metric_rows(&b.metrics);
        for r in &mut rows {
            if let Some(x) = bench.iter().find(|x| x.name == r.name) {
                r.bench = x.value.clone();
            }
        }
    }
    if let Some(m) = &s.single_precision {
        rows.push(row(
            "RMS position error, M-STA in REAL (32-bit PLC)",
            "",
            sig(m.rms_error_m * 1e3),
            "mm",
        ));
        rows.push(row(
            "Maximum position error, M-STA in REAL (32-bit PLC)",
            "",
            sig(m.max_error_m * 1e3),
            "mm",
        ));
    }
    rows
}

fn metric_rows(m: &SheetMetrics) -> Vec<Row> {
    let mut rows = vec![
        row("RMS position error", "", sig(m.rms_error_m * 1e3), "mm"),
        row("Maximum position error", "", sig(m.max_error_m * 1e3), "mm"),
    ];
    if let Some(v) = m.steady_state_error_m {
        rows.push(row(
            "Steady-state error at the dwell",
            "",
            sig(v * 1e3),
            "mm",
        ));
    }
    if let Some(v) = m.rms_u {
        rows.push(row("RMS valve command", "", sig(v * 100.0), "%"));
    }
    if let Some(v) = m.saturation_share {
        rows.push(row("Time in saturation", "", sig(v * 100.0), "%"));
    }
    if let Some(v) = m.limit_cycle {
        rows.push(row(
            "Limit cycle at the dwell",
            "",
            if v { "yes" } else { "no" }.into(),
            "",
        ));
    }
    rows
}
