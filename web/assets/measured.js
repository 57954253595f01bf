// measured.js: the wizard's import card (issue #12). Upload a trace of the
// real axis, map its columns and units (the session remembers the last
// mapping), read the import's findings row by row, overlay twin and machine
// with the residual, identify the twin's uncertain parameters in the
// background and accept the calibrated twin as a new version of the axis
// (or revert it). Talks only to the REST endpoints of docs/api.md.
"use strict";

(function (HT) {
  const $ = (sel, root) => (root || document).querySelector(sel);
  const $$ = (sel, root) => Array.from((root || document).querySelectorAll(sel));
  const esc = (s) => String(s == null ? "" : s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));

  /** Mapping roles (docs/measurements.md): role, label, units, required. */
  const ROLES = [
    ["x", "Position", ["mm", "m", "um"], true],
    ["xr", "Reference", ["mm", "m", "um"], false],
    ["u", "Valve command", ["%", "1", "V", "mA", "mA420"], false],
    ["xv", "Spool position", ["%", "1", "V", "mA", "mA420"], false],
    ["pa", "Pressure A", ["bar", "Pa", "kPa", "MPa"], false],
    ["pb", "Pressure B", ["bar", "Pa", "kPa", "MPa"], false],
    ["ps", "Supply pressure", ["bar", "Pa", "kPa", "MPa"], false],
  ];
  const TIME_UNITS = ["ms", "s", "us"];
  const PARAMS = ["k_va_scale", "k_vb_scale", "null_offset", "deadband", "coulomb_n", "viscous_ns_m", "air_content", "delay_s", "bandwidth_scale", "mass_scale"];
  /** Display of each overlay signal: title, scale, unit. */
  const SIGNALS = { x_m: ["Position", 1e3, "mm"], p_a_pa: ["Pressure A", 1e-5, "bar"], p_b_pa: ["Pressure B", 1e-5, "bar"], p_s_pa: ["Supply pressure", 1e-5, "bar"], x_v: ["Spool", 100, "%"], u: ["Command", 100, "%"] };

  let sid = null;
  let header = [];
  let lastSeq = null;

  function status(msg, isError) {
    const el = $("#import-status");
    el.textContent = msg || "";
    el.classList.toggle("error", !!isError);
  }

  /** The separator the server detects: the most frequent of , ; tab in the header. */
  function splitHeader(line) {
    const counts = [",", ";", "\t"].map((d) => [d, line.split(d).length - 1]);
    counts.sort((a, b) => b[1] - a[1]);
    const sep = counts[0][1] > 0 ? counts[0][0] : ",";
    return line.replace(/^\uFEFF/, "").split(sep).map((c) => c.trim().replace(/^"|"$/g, ""));
  }

  async function readHeader(file) {
    const head = await file.slice(0, 65536).text();
    const first = head.split(/\r?\n/)[0] || "";
    if (first.trim().startsWith("{") || first.trim().startsWith("[")) return [];
    return splitHeader(first);
  }

  function columnOptions(selected) {
    const none = `<option value="">–</option>`;
    return none + header.map((h) => `<option${h === selected ? " selected" : ""}>${esc(h)}</option>`).join("");
  }

  function unitOptions(units, selected) {
    return units.map((u) => `<option${u === selected ? " selected" : ""}>${esc(u)}</option>`).join("");
  }

  /** Parse `t=Zeit:ms,x=Ist:mm,rate=1000` into {role: [column, unit]}. */
  function parseMap(map) {
    const out = {};
    (map || "").split(",").forEach((part) => {
      const eq = part.indexOf("=");
      if (eq < 0) return;
      const role = part.slice(0, eq).trim();
      const rest = part.slice(eq + 1);
      const colon = rest.lastIndexOf(":");
      out[role] = colon < 0 ? [rest, ""] : [rest.slice(0, colon), rest.slice(colon + 1)];
    });
    return out;
  }

  /** The mapping table, prefilled from `remembered` (the session's last mapping). */
  function renderMapping(remembered) {
    const m = parseMap(remembered);
    const t = m.t || [header[0] || "", "ms"];
    const rows = [`<tr><td>Time</td><td><select id="map-t">${columnOptions(t[0])}</select></td>
      <td><select id="unit-t">${unitOptions(TIME_UNITS, t[1])}</select></td>
      <td>or rate <input id="map-rate" type="number" min="1" step="any" size="6" value="${esc(m.rate ? m.rate[0] : "")}"> Hz</td></tr>`];
    for (const [role, label, units, req] of ROLES) {
      const r = m[role] || ["", units[0]];
      rows.push(`<tr><td>${esc(label)}${req ? " *" : ""}</td><td><select id="map-${role}">${columnOptions(r[0])}</select></td>
        <td><select id="unit-${role}">${unitOptions(units, r[1])}</select></td><td></td></tr>`);
    }
    $("#import-map tbody").innerHTML = rows.join("");
  }

  /** The mapping in the CLI's grammar. */
  function mapString() {
    const parts = [];
    const rate = $("#map-rate").value.trim();
    if (rate) parts.push(`rate=${rate}`);
    else if ($("#map-t").value) parts.push(`t=${$("#map-t").value}:${$("#unit-t").value}`);
    for (const [role] of ROLES) {
      const col = $(`#map-${role}`).value;
      if (col) parts.push(`${role}=${col}:${$(`#unit-${role}`).value}`);
    }
    return parts.join(",");
  }

  async function poll(jobId, bar) {
    for (;;) {
      const s = await HT.api.get(`/tuning/jobs/${jobId}`);
      const p = s.progress || {};
      bar.hidden = false;
      bar.value = p.fraction || 0;
      if (s.state === "done") { bar.hidden = true; return s.result; }
      if (s.state === "cancelled") { bar.hidden = true; throw new Error("cancelled"); }
      if (s.state === "failed") { bar.hidden = true; throw new Error(s.error || "the job failed"); }
      await new Promise((r) => setTimeout(r, 200));
    }
  }

  /** Upload as a background import (progress: bytes parsed). */
  async function upload() {
    const file = $("#import-file").files[0];
    if (!file) return status("Choose a file first.", true);
    const map = mapString();
    const name = $("#import-name").value.trim() || file.name;
    status(`Importing ${file.name}…`);
    const q = new URLSearchParams({ map, name });
    const res = await fetch(`/api/v1/sessions/${sid}/measurements/jobs?${q}`, {
      method: "POST", credentials: "same-origin", headers: { "Content-Type": "text/csv" }, body: file,
    });
    const job = await res.json();
    if (!res.ok) throw new HT.ApiError(res.status, job);
    const result = await poll(job.id, $("#import-progress"));
    showFindings(result.measurement);
    await listMeasurements(result.measurement.id);
    status(`Imported ${result.measurement.samples} samples as “${result.measurement.name}”.`);
  }

  function showFindings(m) {
    const r = m.report || {};
    const issues = r.issues || [];
    const rows = issues.map((i) => `<tr><td class="num">${esc(i.row)}</td><td>${esc(i.kind)}</td><td>${esc(i.column || "")}</td><td>${esc(i.message || "")}</td></tr>`);
    $("#import-findings").innerHTML = `<caption>${esc(m.name)}: ${esc(r.samples)} samples, ${HT.fmt(r.duration_s, 4)} s, period ${HT.fmt((r.median_period_s || 0) * 1e3, 3)} ms · signals ${esc((r.signals || []).join(", "))}${issues.length ? "" : " · no findings"}</caption>
      <thead><tr><th>Row</th><th>Finding</th><th>Column</th><th>Detail</th></tr></thead><tbody>${rows.join("")}</tbody>`;
    $("#import-findings").dataset.count = String(issues.length);
  }

  async function listMeasurements(select) {
    const list = await HT.api.get(`/sessions/${sid}/measurements`);
    $("#measurement-select").innerHTML = list.map((m) => `<option value="${m.id}"${m.id === select ? " selected" : ""}>${esc(m.name)} (#${m.id}, ${m.samples} samples)</option>`).join("");
    $("#measured-tools").hidden = list.length === 0;
    return list;
  }

  /** Overlay twin and machine, residual below (live-plot style, uPlot). */
  async function compare() {
    const mid = $("#measurement-select").value;
    status("Replaying the twin against the measurement…");
    const v = await HT.api.get(`/sessions/${sid}/measurements/${mid}/compare?max_points=3000`);
    const plots = $("#overlay-plots");
    plots.innerHTML = "";
    for (const s of v.signals) {
      const [title, k, unit] = SIGNALS[s.signal] || [s.signal, 1, ""];
      const scale = (a) => a.map((x) => (x == null ? null : x * k));
      const over = document.createElement("div");
      over.className = "plot";
      over.dataset.signal = s.signal;
      plots.appendChild(over);
      HT.staticPlot(over, `${title} [${unit}]: machine and twin`, v.t_s,
        [["machine", scale(s.measured), HT.COLORS.act], ["twin", scale(s.twin), HT.COLORS.err, true]], { sync: "overlay" });
      const res = document.createElement("div");
      res.className = "plot";
      plots.appendChild(res);
      HT.staticPlot(res, `Residual machine − twin [${unit}]`, v.t_s, [["residual", scale(s.residual), HT.COLORS.u]], { sync: "overlay", height: 130 });
    }
    const fits = v.comparison.fit.map((f) => `<tr data-signal="${esc(f.signal)}"><td>${esc(f.signal)}</td><td class="num">${HT.fmt(f.nrmse, 3)}</td><td class="num">${HT.fmt(f.vaf_percent, 4)}</td></tr>`);
    $("#compare-fit tbody").innerHTML = fits.join("");
    $("#compare-metrics").innerHTML = metricsLine(v.comparison);
    $("#compare-twin").textContent = v.calibration
      ? `Twin calibrated on ${v.calibration.measurements.map((m) => m.name).join(", ")} (log entry ${v.calibration.seq}).`
      : "Twin from data sheets (not calibrated).";
    $("#measured-card").dataset.compared = String(Number($("#measured-card").dataset.compared || 0) + 1);
    status(`Mode ${v.comparison.mode.replace("_", " ")}, sampled every ${HT.fmt(v.comparison.period_s * 1e3, 3)} ms.`);
  }

  function metricsLine(c) {
    if (!c.measured_metrics || !c.twin_metrics) return "SPEC §6 metrics need a reference (closed-loop data).";
    const mm = (m, k) => HT.fmt(m[k] * 1e3, 3);
    return `Max error: machine ${mm(c.measured_metrics, "max_error_m")} mm, twin ${mm(c.twin_metrics, "max_error_m")} mm · RMS error: machine ${mm(c.measured_metrics, "rms_error_m")} mm, twin ${mm(c.twin_metrics, "rms_error_m")} mm.`;
  }

  function selectedParams() {
    return $$("#identify-params input:checked").map((i) => i.value);
  }

  const control = { job: null };

  async function identify() {
    const params = selectedParams();
    if (!params.length) return status("Pick at least one parameter to identify.", true);
    const mid = Number($("#measurement-select").value);
    status(`Identifying ${params.join(", ")} (a twin run per step; this can take a while)…`);
    $("#identify-cancel").hidden = false;
    try {
      const job = await HT.api.post(`/sessions/${sid}/identifications`, { measurements: [mid], params });
      control.job = job.id;
      const r = await poll(job.id, $("#identify-progress"));
      showIdentification(r);
    } finally {
      $("#identify-cancel").hidden = true;
      control.job = null;
    }
  }

  function showIdentification(r) {
    const id = r.identification;
    lastSeq = id.converged ? r.log_seq : null;
    const rows = id.estimates.map((e) => `<tr data-param="${esc(e.param)}"><td>${esc(e.param)}</td><td class="num">${HT.fmt(e.nominal, 4)}</td>
      <td class="num">${HT.fmt(e.value, 4)}</td><td class="num">${e.std == null ? "–" : HT.fmt(e.std, 2)}</td><td>${e.identifiable ? "" : esc(e.reason || "not identifiable")}</td></tr>`);
    $("#identify-estimates tbody").innerHTML = rows.join("");
    const held = (id.holdout_after || []).map((f, i) => `${f.signal} ${HT.fmt((id.holdout_before[i] || {}).nrmse, 3)} → ${HT.fmt(f.nrmse, 3)}`);
    $("#identify-summary").textContent = id.converged
      ? `Converged (${id.termination}, ${id.twin_runs} twin runs). Held-out NRMSE data sheet → calibrated: ${held.join(", ") || "–"}.`
      : `Did not converge (${id.termination}): nothing changes.`;
    $("#calibration-accept").disabled = !id.converged;
    $("#measured-card").dataset.identified = id.converged ? "converged" : "not-converged";
    status("");
  }

  async function accept() {
    if (lastSeq == null) return;
    const v = await HT.api.post(`/sessions/${sid}/calibration`, { identification: lastSeq });
    await showCalibration(v.calibration);
    await compare();
  }

  async function revert() {
    const v = await HT.api.del(`/sessions/${sid}/calibration`);
    await showCalibration(v.calibration);
    await compare();
  }

  async function showCalibration(c) {
    if (c === undefined) c = (await HT.api.get(`/sessions/${sid}/calibration`)).calibration;
    $("#calibration-status").textContent = c
      ? `The axis is calibrated on ${c.measurements.map((m) => `“${m.name}”`).join(", ")} (log entry ${c.seq}); tuning, sweeps, robustness and the sheet use the calibrated twin.`
      : "The axis is the data sheets' (no calibration in force).";
    $("#calibration-revert").disabled = !c;
    $("#measured-card").dataset.calibrated = c ? "true" : "false";
  }

  function guard(fn) {
    return async (ev) => {
      if (ev) ev.preventDefault();
      try { await fn(); } catch (e) { status(e.message || String(e), true); }
    };
  }

  async function init() {
    const card = $("#measured-card");
    if (!card) return;
    sid = document.body.dataset.session;
    $("#identify-params").innerHTML = PARAMS.map((p) => `<label><input type="checkbox" value="${p}" checked> ${p}</label>`).join(" ");
    const list = await listMeasurements();
    const remembered = list.length ? list[list.length - 1].map : "";
    renderMapping(remembered);
    $("#import-file").addEventListener("change", guard(async () => {
      header = await readHeader($("#import-file").files[0]);
      renderMapping(remembered || mapString());
    }));
    $("#import-run").addEventListener("click", guard(upload));
    $("#compare-run").addEventListener("click", guard(compare));
    $("#identify-run").addEventListener("click", guard(identify));
    $("#identify-cancel").addEventListener("click", guard(async () => { if (control.job) await HT.api.del(`/tuning/jobs/${control.job}`); }));
    $("#calibration-accept").addEventListener("click", guard(accept));
    $("#calibration-revert").addEventListener("click", guard(revert));
    await showCalibration();
    card.dataset.ready = "true";
  }

  HT.measured = { init };
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", () => init().catch((e) => status(e.message, true)));
  else init().catch((e) => status(e.message, true));
})(window.HT);
