//! CSV rendering of the parameter sheet: one `name,value,unit` row per
//! quantity, for spreadsheets and PLC import tools.

use super::Sheet;

/// Quote a CSV field when it contains a separator, quote or line break (RFC 4180).
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// OWASP CSV-injection rule: a text cell a spreadsheet would evaluate as a
/// formula (leading `=`, `+`, `-`, `@`, tab or carriage return) gets a
/// leading single quote, so `=HYPERLINK(…)` in a session name stays text.
/// Numbers are written by `Rows::num` from an `f64` and stay as they are
/// (`-0.5` is a number to a spreadsheet, not a formula).
fn neutralise(s: &str) -> String {
    if s.starts_with(['=', '+', '-', '@', '\t', '\r']) {
        format!("'{s}")
    } else {
        s.to_string()
    }
}

struct Rows(Vec<[String; 3]>);

impl Rows {
    fn num(&mut self, name: &str, v: f64, unit: &str) {
        self.0
            .push([neutralise(name), format!("{v}"), neutralise(unit)]);
    }
    fn text(&mut self, name: &str, v: &str, unit: &str) {
        self.0
            .push([neutralise(name), neutralise(v), neutralise(unit)]);
    }
}

/// The sheet as CSV with a `name,value,unit` header.
pub fn to_csv(s: &Sheet) -> String {
    let mut r = Rows(Vec::new());
    header_rows(&mut r, s);
    model_rows(&mut r, s);
    tuning_rows(&mut r, s);
    metric_rows(&mut r, "metrics", &s.metrics);
    if let Some(b) = &s.benchmark {
        r.text("benchmark.controller", &b.controller_json(), "");
        metric_rows(&mut r, "benchmark.metrics", &b.metrics);
    }
    for c in &s.choices {
        let p = format!("choice.{}", c.parameter);
        r.num(&format!("{p}.recommended"), c.recommended, "");
        r.num(&format!("{p}.exported"), c.exported, "");
        r.text(&format!("{p}.reason"), &c.reason, "");
    }
    if let Some(rob) = &s.robustness {
        robustness_rows(&mut r, rob);
    }
    calibration_rows(&mut r, s.calibration.as_ref());
    let mut out = String::from("name,value,unit\n");
    for [n, v, u] in r.0 {
        out.push_str(&format!("{},{},{}\n", field(&n), field(&v), field(&u)));
    }
    out
}

/// `calibration.*` rows: the traces (`calibration.measurement.N`) and the
/// estimates; one `calibration,none,…` row for a data-sheet twin.
fn calibration_rows(r: &mut Rows, c: Option<&super::Calibration>) {
    let Some(c) = c else {
        r.text("calibration", "none", super::calibration::UNCALIBRATED);
        return;
    };
    r.text("calibration.accepted_utc", &c.accepted_utc, "");
    r.num("calibration.log_seq", c.log_seq as f64, "");
    for (i, m) in c.measurements.iter().enumerate() {
        r.text(
            &format!("calibration.measurement.{}", i + 1),
            &m.line(),
            &m.map,
        );
    }
    for (i, m) in c.holdout.iter().enumerate() {
        r.text(&format!("calibration.holdout.{}", i + 1), &m.line(), &m.map);
    }
    for e in &c.estimates {
        let p = format!("calibration.estimate.{}", e.param);
        r.num(
            &p,
            e.value,
            if e.identifiable {
                ""
            } else {
                "data sheet (not identifiable)"
            },
        );
        if let Some(sd) = e.std {
            r.num(&format!("{p}.std"), sd, "");
        }
    }
    r.num("calibration.null_offset", c.null_offset, "");
}

/// `robustness.<label>.<figure>` rows, errors in m.
fn robustness_rows(r: &mut Rows, rob: &super::Robustness) {
    r.num("robustness.samples", rob.samples as f64, "");
    r.num("robustness.seed", rob.seed as f64, "");
    for c in &rob.controllers {
        let p = format!("robustness.{}", c.label);
        r.num(&format!("{p}.cases"), c.cases as f64, "");
        let figures = [
            ("nominal_max_error", c.nominal_max_error_m),
            ("worst_rms_error", c.worst_rms_error_m),
            ("worst_max_error", c.worst_max_error_m),
            ("monte_carlo_max_error_p50", c.monte_carlo_max_error_p50_m),
            ("monte_carlo_max_error_p90", c.monte_carlo_max_error_p90_m),
        ];
        for (name, v) in figures {
            if let Some(v) = v {
                r.num(&format!("{p}.{name}"), v, "m");
            }
        }
        r.text(
            &format!("{p}.worst_max_case"),
            c.worst_max_case.as_deref().unwrap_or(""),
            "",
        );
        r.text(
            &format!("{p}.unstable_cases"),
            &c.unstable_cases.join("; "),
            "",
        );
        r.text(
            &format!("{p}.not_acceptable"),
            &c.not_acceptable.join("; "),
            "",
        );
    }
    let t = &rob.thresholds;
    r.num(
        "robustness.thresholds.max_saturation_share",
        t.max_saturation_share,
        "",
    );
    r.num("robustness.thresholds.chatter_factor", t.chatter_factor, "");
    r.num(
        "robustness.thresholds.chatter_allowance_per_s",
        t.chatter_allowance_per_s,
        "1/s",
    );
    r.num(
        "robustness.thresholds.max_error_factor",
        t.max_error_factor,
        "",
    );
}

fn header_rows(r: &mut Rows, s: &Sheet) {
    r.text("schema", &s.schema, "");
    r.text("axis_name", &s.axis_name, "");
    r.text("controller_kind", &s.controller_kind, "");
    r.text("provenance.software", &s.provenance.software, "");
    r.text("provenance.date_utc", &s.provenance.date_utc, "");
    if let Some(id) = &s.provenance.session_id {
        r.text("provenance.session_id", id, "");
    }
    r.text("valve.name", &s.valve.name, "");
    r.text(
        "valve.catalog_id",
        s.valve.catalog_id.as_deref().unwrap_or(""),
        "",
    );
    r.text("valve.sources", &s.valve.sources.join("; "), "");
    r.text("cylinder.name", &s.cylinder.name, "");
    r.text("cylinder.sources", &s.cylinder.sources.join("; "), "");
    r.text("program.description", &s.program.description, "");
    r.num("program.duration_s", s.program.duration_s, "s");
}

fn model_rows(r: &mut Rows, s: &Sheet) {
    let m = &s.model;
    r.num("model.k_va_hat", m.k_va_hat, "m3/s/sqrt(Pa)");
    r.num("model.sigma", m.sigma, "1");
    r.num("model.area_a_m2", m.area_a_m2, "m2");
    r.num("model.area_b_m2", m.area_b_m2, "m2");
    r.num("model.mu", s.derived.mu, "1");
    r.num("model.supply_pressure_pa", m.supply_pressure_pa, "Pa");
    r.num("model.tank_pressure_pa", m.tank_pressure_pa, "Pa");
    r.num("model.g_min_fraction", m.g_min_fraction, "1");
    r.num("model.p_s_floor_pa", m.p_s_floor_pa, "Pa");
    r.num("model.g_hat_min", s.derived.g_hat_min_m_s, "m/s");
    r.num("model.g_hat_extend", s.derived.g_hat_extend_m_s, "m/s");
    r.num("model.g_hat_retract", s.derived.g_hat_retract_m_s, "m/s");
    for (i, (u, f)) in m.flow_table.iter().enumerate() {
        r.num(&format!("model.flow_table[{i}].u"), *u, "1");
        r.num(&format!("model.flow_table[{i}].f"), *f, "1");
    }
}

fn tuning_rows(r: &mut Rows, s: &Sheet) {
    let t = &s.tuning;
    r.num("tuning.gamma_bar", t.gamma_bar, "1/s^2");
    r.num("tuning.delta", t.delta, "1");
    r.num("tuning.integral_window_m", t.integral_window_m, "m");
    r.num("tuning.error_unit_m", t.error_unit_m, "m");
    r.num("tuning.control_period_s", t.control_period_s, "s");
    r.num("derived.lambda", s.derived.lambda, "1/s");
    r.num("derived.alpha", s.derived.alpha, "1/s^2");
    r.num("derived.p_exponent", s.derived.p_exponent, "1");
    r.num("derived.i_exponent", s.derived.i_exponent, "1");
}

fn metric_rows(r: &mut Rows, prefix: &str, m: &super::SheetMetrics) {
    r.num(&format!("{prefix}.rms_error_m"), m.rms_error_m, "m");
    r.num(&format!("{prefix}.max_error_m"), m.max_error_m, "m");
    if let Some(v) = m.steady_state_error_m {
        r.num(&format!("{prefix}.steady_state_error_m"), v, "m");
    }
    if let Some(v) = m.rms_u {
        r.num(&format!("{prefix}.rms_u"), v, "1");
    }
    if let Some(v) = m.saturation_share {
        r.num(&format!("{prefix}.saturation_share"), v, "1");
    }
    if let Some(v) = m.limit_cycle {
        r.text(
            &format!("{prefix}.limit_cycle"),
            if v { "true" } else { "false" },
            "",
        );
    }
}

#[cfg(test)]
mod tests {
    use super::neutralise;

    #[test]
    fn formula_cells_are_neutralised_and_plain_text_is_not() {
        for bad in ["=1+1", "+1", "-2+3", "@SUM(A1)", "\tx", "\rx"] {
            assert_eq!(neutralise(bad), format!("'{bad}"));
        }
        for ok in ["axis 2", "M-STA", "", "'quoted"] {
            assert_eq!(neutralise(ok), ok);
        }
    }
}
