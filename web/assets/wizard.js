// wizard.js: behaviour of the hydrotune wizard pages (index, resume, the
// seven steps). Talks only to the REST API and the session stream described
// in docs/api.md; the pages themselves are rendered by the web crate.
"use strict";

(function (HT) {
  const $ = (sel, root) => (root || document).querySelector(sel);
  const $$ = (sel, root) => Array.from((root || document).querySelectorAll(sel));
  const body = document.body;
  const page = body.dataset.page;
  const sid = body.dataset.session;
  const step = body.dataset.step;
  const STEPS = ["setup", "step1", "step2", "step3", "step4", "verify", "export"];
  const esc = (s) => String(s == null ? "" : s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));

  // ---------- errors ----------
  function showError(msg) {
    const el = $("#page-error") || $("#new-error");
    if (!el) return;
    el.textContent = msg || "";
    el.hidden = !msg;
  }

  function clearFieldErrors() {
    $$("[data-error-for]").forEach((e) => { e.textContent = ""; });
    $$(".invalid").forEach((e) => e.classList.remove("invalid"));
    const list = $("#setup-errors");
    if (list) { list.innerHTML = ""; list.hidden = true; }
  }

  /** Put an API error next to its field (matching the longest path suffix). */
  function showApiError(err) {
    const field = (err.field || "").replace(/^scenario\./, "");
    let shown = false;
    if (field) {
      const targets = $$("[data-error-for]").filter((e) => field === e.dataset.errorFor || field.startsWith(e.dataset.errorFor + "."));
      targets.forEach((t) => { t.textContent = err.message; shown = true; });
      $$(`[data-path="${field}"]`).forEach((i) => i.classList.add("invalid"));
    }
    const list = $("#setup-errors");
    if (list) {
      list.innerHTML = `<li><code>${esc(err.field || err.code || "")}</code> ${esc(err.message)}</li>`;
      list.hidden = false;
      shown = true;
    }
    if (!shown) showError((err.field ? err.field + ": " : "") + err.message);
  }

  // ---------- session / navigation ----------
  let session = null;

  async function loadSession() {
    session = await HT.api.session(sid);
    const name = $("#session-name");
    if (name) name.textContent = session.name;
    markNav();
    return session;
  }

  function markNav() {
    const reached = STEPS.indexOf(session.wizard_step);
    $$("nav.steps a").forEach((a) => {
      const i = STEPS.indexOf(a.dataset.step);
      a.classList.toggle("done", i < reached);
      a.classList.toggle("locked", i > reached);
      if (i > reached) a.setAttribute("aria-disabled", "true");
      else a.removeAttribute("aria-disabled");
    });
  }

  function bindNav() {
    $$("nav.steps a").forEach((a) => a.addEventListener("click", (ev) => {
      if (a.classList.contains("locked")) {
        ev.preventDefault();
        showError("Finish the current step first (use Next → to check it).");
      }
    }));
    const next = $("#next-step");
    if (next) next.addEventListener("click", (ev) => { ev.preventDefault(); goNext(); });
    const prev = $("#prev-step");
    if (prev) prev.addEventListener("click", (ev) => { ev.preventDefault(); goBack(prev.href); });
  }

  async function goNext() {
    showError("");
    try {
      if (beforeNext) await beforeNext();
      const here = STEPS.indexOf(step);
      let target = STEPS[here + 1];
      if (STEPS.indexOf(session.wizard_step) <= here) {
        const view = await HT.api.post(`/sessions/${sid}/wizard/next`);
        target = view.wizard_step;
      }
      location.href = `/wizard/${sid}/${target}`;
    } catch (e) {
      if (e instanceof HT.ApiError) showApiError(e); else showError(String(e));
    }
  }

  async function goBack(href) {
    try {
      if (session && session.wizard_step === step) await HT.api.post(`/sessions/${sid}/wizard/back`);
    } catch (e) { /* going back is always allowed locally */ }
    location.href = href;
  }

  /** Optional per-page hook run before "Next" (e.g. saving the form). */
  let beforeNext = null;

  // ---------- controller helpers ----------
  function controller() {
    return (session && (session.controller || (session.scenario && session.scenario.controller))) || {};
  }

  async function setController(patch) {
    const c = Object.assign({}, controller(), patch);
    clearFieldErrors();
    try {
      session = await HT.api.patchSession(sid, { controller: c });
      showError("");
      return true;
    } catch (e) {
      if (e instanceof HT.ApiError) showApiError(e); else showError(String(e));
      return false;
    }
  }

  function describeController(c) {
    if (!c || !c.kind) return "–";
    if (c.kind === "msta") {
      return `γ̄ ${HT.fmt(c.gamma_bar, 3)}, δ ${HT.fmt(c.delta, 3)}, δ_isw ${HT.fmt((c.integral_window_m || 0) * 1e3, 3)} mm`;
    }
    if (c.kind === "pi") return `PI Kp ${HT.fmt(c.kp, 3)} 1/s, Ki ${HT.fmt(c.ki, 3)} 1/s², Kf± ${HT.fmt(c.kf_pos, 3)}/${HT.fmt(c.kf_neg, 3)} m/s, δ_isw ${HT.fmt((c.integral_window_m || 0) * 1e3, 3)} mm`;
    return c.kind;
  }

  // ---------- metrics ----------
  const mm = (v) => (v == null ? null : v * 1e3);
  function metric(m, ...keys) {
    for (const k of keys) if (m && m[k] != null && isFinite(m[k])) return m[k];
    return null;
  }
  function steadyError(m) {
    return metric(m, "steady_state_error_m", "dwell_error_m", "steady_state_max_error_m");
  }
  function limitCycle(m) {
    if (!m) return false;
    if (typeof m.limit_cycle === "boolean") return m.limit_cycle;
    if (m.limit_cycle && typeof m.limit_cycle === "object") return !!m.limit_cycle.detected;
    return !!m.limit_cycle_detected;
  }

  /** Per-parameter-set history: controller and the metrics of its cycles. */
  class History {
    constructor() { this.sets = new Map(); }
    entry(ps) {
      if (!this.sets.has(ps)) this.sets.set(ps, { controller: null, cycles: 0, last: null });
      return this.sets.get(ps);
    }
    controller(ps, c) { this.entry(ps).controller = c; }
    cycle(ps, m) { const e = this.entry(ps); e.cycles += 1; e.last = m; }
    async load() {
      const log = await HT.api.get(`/sessions/${sid}/log?limit=1000`);
      for (const e of log) {
        if (e.kind === "controller" || e.kind === "created") this.controller(e.param_set, e.data.controller);
        if (e.kind === "cycle_metrics" || e.kind === "evaluation") this.cycle(e.param_set, e.data.metrics);
      }
    }
    render() {
      const tb = $("#history tbody");
      if (!tb) return;
      const rows = Array.from(this.sets.entries()).filter(([, e]) => e.controller && e.controller.kind === "msta").reverse();
      tb.innerHTML = rows.map(([ps, e]) => `<tr data-param-set="${ps}"${session && ps === session.param_set ? ' class="current"' : ""}>
        <td>${ps}</td><td>${esc(describeController(e.controller))}</td>
        <td class="num">${HT.fmt(mm(metric(e.last, "rms_error_m")), 3)}</td>
        <td class="num">${HT.fmt(mm(metric(e.last, "max_error_m")), 3)}</td>
        <td class="num">${e.cycles}</td>
        <td><button type="button" class="small" data-restore="${ps}">use</button></td></tr>`).join("");
      $$("[data-restore]", tb).forEach((b) => b.addEventListener("click", () => {
        const e = this.sets.get(Number(b.dataset.restore));
        if (e && e.controller) setController(e.controller).then(() => syncKnobs && syncKnobs());
      }));
    }
  }

  function showCycle(msg) {
    const m = msg.metrics || {};
    $("#m-rms") && ($("#m-rms").textContent = HT.fmt(mm(metric(m, "rms_error_m")), 3));
    $("#m-max") && ($("#m-max").textContent = HT.fmt(mm(metric(m, "max_error_m")), 3));
    $("#m-ss") && ($("#m-ss").textContent = HT.fmt(mm(steadyError(m)), 3));
    const sat = metric(m, "saturation_share", "saturation_fraction", "time_in_saturation_share");
    $("#m-sat") && ($("#m-sat").textContent = HT.fmt(sat == null ? null : sat * 100, 3));
    $("#m-cycle") && ($("#m-cycle").textContent = `${msg.cycle} / ${msg.param_set}`);
    const w = $("#limit-cycle-warning");
    if (w) w.hidden = !limitCycle(m);
  }

  // ---------- live steps (2, 3, 4) ----------
  let syncKnobs = null;

  function liveStatus(text, cls) {
    const el = $("#live-status");
    if (!el) return;
    el.textContent = text;
    el.className = "live " + (cls || "");
  }

  async function startLive(onCycle) {
    const history = new History();
    try { await history.load(); } catch (e) { /* log is optional for the plots */ }
    history.render();
    const plots = new HT.LivePlots({
      windowS: Number(($("#plot-window") || {}).value || 20),
      onPause: (p) => { const b = $("#pause"); if (b) { b.textContent = p ? "Resume" : "Pause"; b.classList.toggle("active", p); } },
    });
    HT.live = { plots, history };
    $("#pause") && $("#pause").addEventListener("click", () => plots.setPaused(!plots.paused));
    $("#plot-window") && $("#plot-window").addEventListener("change", (e) => plots.setWindow(Number(e.target.value)));
    const speed = $("#speed");
    if (speed) {
      const cur = String(session.speed || 1);
      if (!Array.from(speed.options).some((o) => o.value === cur)) speed.add(new Option("× " + cur, cur));
      speed.value = cur;
      speed.addEventListener("change", async () => {
        try { session = await HT.api.patchSession(sid, { speed: Number(speed.value) }); }
        catch (e) { showApiError(e); }
      });
    }
    const stream = new HT.Stream(sid, {
      hello: (m) => { plots.rateHz = m.sample_rate_hz || 200; history.controller(m.param_set, m.controller); history.render(); },
      frame: (m) => {
        plots.push(m.samples);
        const c = $("#sample-count");
        if (c) c.textContent = `${plots.received} samples received, ${plots.bufferedPoints()} shown`;
        body.dataset.samples = String(plots.received);
      },
      cycle: (m) => {
        history.cycle(m.param_set, m.metrics);
        history.render();
        if (m.param_set === (session && session.param_set)) showCycle(m);
        body.dataset.cycles = String(Number(body.dataset.cycles || 0) + 1);
        if (onCycle) onCycle(m);
      },
      controller: (m) => {
        history.controller(m.param_set, m.controller);
        if (session) { session.param_set = m.param_set; session.controller = m.controller; }
        history.render();
        if (syncKnobs) syncKnobs();
      },
      status: (m) => {
        const t = `${m.state === "running" ? "●" : "○"} ${m.state} · ${HT.fmt(m.sim_time_s, 4)} s · ×${HT.fmt(m.realtime_factor, 2)}`;
        liveStatus(t, m.state);
        if (m.state === "failed") showError("Live simulation failed: " + (m.message || "unknown reason"));
      },
      gap: () => {},
      error: (m) => showApiError(m),
      close: () => liveStatus("○ reconnecting…", "stopped"),
    });
    window.addEventListener("beforeunload", () => stream.close());
    HT.live.stream = stream;
    return HT.live;
  }

  /** A log-scale slider bound to a number input. */
  function logKnob(sliderSel, inputSel, onApply, applySel) {
    const s = $(sliderSel), n = $(inputSel);
    s.addEventListener("input", () => { n.value = HT.fmt(Math.pow(10, Number(s.value)), 3); });
    n.addEventListener("input", () => { const v = Number(n.value); if (v > 0) s.value = String(Math.log10(v)); });
    s.addEventListener("change", () => onApply(Number(n.value)));
    n.addEventListener("keydown", (e) => { if (e.key === "Enter") onApply(Number(n.value)); });
    $(applySel).addEventListener("click", () => onApply(Number(n.value)));
    return (v) => { n.value = HT.fmt(v, 3); s.value = String(Math.log10(v)); };
  }

  async function initStep2() {
    await loadSession();
    const set = logKnob("#gamma-bar-slider", "#gamma-bar", applyGamma, "#apply-gamma");
    function derived(g) {
      $("#lambda").textContent = HT.fmt(3.5 * Math.sqrt(g), 3);
      $("#alpha").textContent = HT.fmt(1.1 * g, 3);
    }
    async function applyGamma(g) {
      if (!(g > 0)) { showApiError({ field: "controller.gamma_bar", message: "γ̄ must be a positive number" }); return; }
      derived(g);
      await setController({ kind: "msta", gamma_bar: g, delta: 100, integral_window_m: 0 });
    }
    syncKnobs = () => { const c = controller(); if (c.gamma_bar) { set(c.gamma_bar); derived(c.gamma_bar); } };
    syncKnobs();
    await startLive();
    await sweepCard((g) => { set(g); return applyGamma(g); });
  }

  /** The tuning-assist card of steps 2–4 (tuning.js); `apply` sets the value. */
  function sweepCard(apply) {
    return HT.tuning.initSweep(sid, step, { apply, onError: reportError });
  }

  function reportError(e) {
    if (e instanceof HT.ApiError) showApiError(e); else showError(e && e.message ? e.message : String(e));
  }

  async function initStep3() {
    await loadSession();
    const input = $("#window-mm");
    let standing = null;
    syncKnobs = () => { const c = controller(); if (c.integral_window_m > 0) input.value = HT.fmt(c.integral_window_m * 1e3, 3); };
    syncKnobs();
    const live = await startLive((m) => {
      if (m.param_set === session.param_set && !(controller().integral_window_m > 0)) {
        standing = steadyError(m.metrics);
        $("#ss-reference").textContent = HT.fmt(mm(standing), 3);
      }
    });
    // The standing error with the integral off: the last step-2 cycle.
    for (const [, e] of live.history.sets) {
      if (e.controller && e.controller.kind === "msta" && !(e.controller.integral_window_m > 0) && e.last) standing = steadyError(e.last);
    }
    $("#ss-reference").textContent = HT.fmt(mm(standing), 3);
    $("#window-from-ss").addEventListener("click", () => {
      if (standing != null) input.value = HT.fmt(Math.max(2 * Math.abs(standing) * 1e3, 0.01), 3);
    });
    $("#apply-window").addEventListener("click", () => applyWindow());
    input.addEventListener("keydown", (e) => { if (e.key === "Enter") applyWindow(); });
    await sweepCard((w) => { input.value = HT.fmt(w * 1e3, 4); return setController({ integral_window_m: w }); });
    async function applyWindow() {
      const v = Number(input.value);
      if (!isFinite(v) || v < 0 || input.value === "") {
        showApiError({ field: "controller.integral_window_m", message: "the window must be a length ≥ 0 mm" });
        return;
      }
      await setController({ integral_window_m: v * 1e-3 });
    }
  }

  async function initStep4() {
    await loadSession();
    const set = logKnob("#delta-slider", "#delta", applyDelta, "#apply-delta");
    async function applyDelta(d) {
      if (!(d > 1)) { showApiError({ field: "controller.delta", message: "δ must be greater than 1" }); return; }
      await setController({ delta: d });
    }
    syncKnobs = () => { const c = controller(); if (c.delta) set(c.delta); };
    syncKnobs();
    await startLive();
    await sweepCard((d) => { set(d); return applyDelta(d); });
  }

  // ---------- step 1 ----------
  function rowsHtml(rows) {
    return rows.map((r) => `<tr><td>${r[0]}</td><td>${r[1]}</td><td class="num">${r[2]}</td><td>${r[3]}</td></tr>`).join("");
  }

  async function initStep1() {
    await loadSession();
    const view = await HT.api.get(`/sessions/${sid}/step`);
    const d = view.derived || {};
    const g = d.g_hat_full_opening_m_s || d.g_hat_m_s || {};
    $("#derived tbody").innerHTML = rowsHtml([
      ["Valve flow gain per edge", "K̂<sub>vA</sub>", HT.fmt(d.k_va_hat_m3_s_sqrt_pa, 4), "m³/s/√Pa"],
      ["Flow ratio K<sub>vB</sub>/K<sub>vA</sub>", "σ", HT.fmt(d.sigma, 4), "–"],
      ["Piston area", "A<sub>A</sub>", HT.fmt(d.area_a_m2 * 1e4, 4), "cm²"],
      ["Annulus area", "A<sub>B</sub>", HT.fmt(d.area_b_m2 * 1e4, 4), "cm²"],
      ["Area ratio A<sub>B</sub>/A<sub>A</sub>", "μ", HT.fmt(d.mu, 4), "–"],
      ["Supply pressure", "P<sub>S</sub>", HT.fmt(d.supply_pressure_pa / 1e5, 4), "bar"],
      ["Static load pressure", "P<sub>L0</sub>", HT.fmt(d.static_load_pressure_pa / 1e5, 4), "bar"],
      ["Gain estimate at full opening, extending", "Ĝ<sub>+</sub>", HT.fmt(g.extending, 4), "m/s per 100 %"],
      ["Gain estimate at full opening, retracting", "Ĝ<sub>−</sub>", HT.fmt(g.retracting, 4), "m/s per 100 %"],
    ].concat(gRange(d), sizingRows(d)));
    linearModel(d.linear);
    piDesign(d.pi_benchmark);
    await loadBode();
    const warnings = (d.warnings || []).map((w) => (typeof w === "string" ? w : w.message || JSON.stringify(w)));
    $("#warnings").innerHTML = warnings.length
      ? warnings.map((w) => `<li class="warning">${esc(w)}</li>`).join("")
      : '<li class="ok">No sizing warnings: the valve can drive the program at the tuned supply pressure.</li>';
  }

  /** Program speed against what the valve can deliver, per direction. */
  function sizingRows(d) {
    const peak = d.reference_peak_speed_m_s || {}, sz = d.sizing || {};
    const rows = [];
    for (const [dir, key, label] of [["extending", "extend", "extending"], ["retracting", "retract", "retracting"]]) {
      const c = sz[key];
      if (peak[dir] == null && !c) continue;
      const util = c && c.utilisation != null ? ` (${HT.fmt(c.utilisation * 100, 3)} % used)` : "";
      rows.push([`Peak program speed / drive capacity, ${label}`, "v", `${HT.fmt(Math.abs(peak[dir]), 3)} / ${HT.fmt(c && c.capacity_m_s, 3)}${util}`, "m/s"]);
    }
    const f = sz.load_force_n;
    if (f && f.max - f.min > 1e-6 * Math.max(1, Math.abs(f.max))) {
      rows.push(["Load force over the program (capacity at each direction's worst)", "F<sub>g</sub>", `${HT.fmt(f.min / 1e3, 3)} … ${HT.fmt(f.max / 1e3, 3)}`, "kN"]);
    }
    return rows;
  }

  function piDesign(pi) {
    const el = $("#pi-design");
    if (!el) return;
    if (!pi) { el.textContent = "No PI benchmark design (needs the linear model)."; return; }
    const m = (pi.margins || []).map((x) => `${x.direction}: GM ${HT.fmt(x.margins.gain_margin_db, 3)} dB, PM ${HT.fmt(x.margins.phase_margin_deg, 3)}°`).join("; ");
    el.textContent = `Benchmark PI for the verify step (designed at x = ${HT.fmt(pi.design_position_m * 1e3, 4)} mm): Kp ${HT.fmt(pi.kp, 3)} 1/s, Ki ${HT.fmt(pi.ki, 3)} 1/s², Kf± ${HT.fmt(pi.kf_pos, 3)}/${HT.fmt(pi.kf_neg, 3)} m/s; ${m}${pi.meets_spec === false ? " (outside the 8–9 dB / 75–85° box)" : ""}.`;
  }

  async function loadBode() {
    try {
      const r = await HT.api.get(`/sessions/${sid}/bode?points=120`);
      bode(r.bode);
    } catch (e) {
      $("#bode-note").textContent = "No Bode data: " + e.message;
    }
  }

  function gRange(d) {
    const r = d.g_hat_range_m_s;
    if (!r) return [];
    return [["Gain estimate over the stroke and program", "Ĝ", `${HT.fmt(r.min, 3)} … ${HT.fmt(r.max, 3)}`, "m/s per 100 %"]];
  }

  function linearModel(lin) {
    if (!lin) {
      $("#linear tbody").innerHTML = '<tr><td colspan="5" class="muted">Linear analysis not available for this axis.</td></tr>';
      return;
    }
    $("#linear tbody").innerHTML = (lin.operating_points || []).map((p) => `<tr><td>${HT.fmt(p.x_m * 1e3, 4)} mm</td>
      <td>${esc(p.direction)}</td><td class="num">${HT.fmt(p.omega_n_rad_s, 4)}</td><td class="num">${HT.fmt(p.zeta, 3)}</td>
      <td class="num">${HT.fmt(p.k_s_m_s, 3)}</td></tr>`).join("");
    const crit = lin.critical || {};
    const x = lin.critical_position_m != null ? lin.critical_position_m : crit.x_m;
    $("#critical-position").textContent = x == null ? "–"
      : `${HT.fmt(x * 1e3, 4)} mm${crit.direction ? " (" + crit.direction + ", ω_n = " + HT.fmt(crit.omega_n_rad_s, 4) + " rad/s)" : ""}`;
  }

  function bode(b) {
    if (!b || !b.h1_positive || !b.h1_positive.length) {
      $("#bode-note").textContent = "No Bode data in the analysis.";
      return;
    }
    // Above ~1000 rad/s only the valve delay's phase keeps growing: cut there
    // so the interesting range (ω_n, crossover) keeps its resolution.
    const keep = b.h1_positive.map((p) => p.omega_rad_s <= 1000);
    const w = b.h1_positive.map((p) => p.omega_rad_s).filter((_, i) => keep[i]);
    const pick = (arr, k) => (arr || []).map((p) => p[k]).filter((_, i) => keep[i]);
    const mag = [["H1 extending", pick(b.h1_positive, "magnitude_db"), HT.COLORS.pos], ["H1 retracting", pick(b.h1_negative, "magnitude_db"), HT.COLORS.neg]];
    const ph = [["H1 extending", pick(b.h1_positive, "phase_deg"), HT.COLORS.pos], ["H1 retracting", pick(b.h1_negative, "phase_deg"), HT.COLORS.neg]];
    if (b.loop_positive) {
      mag.push(["PI loop (ext.)", pick(b.loop_positive, "magnitude_db"), HT.COLORS.pi, true]);
      ph.push(["PI loop (ext.)", pick(b.loop_positive, "phase_deg"), HT.COLORS.pi, true]);
    }
    HT.staticPlot($("#plot-bode-mag"), "Bode magnitude [dB]", w, mag, { logX: true, xLabel: "ω [rad/s]", sync: "bode" });
    HT.staticPlot($("#plot-bode-phase"), "Bode phase [°]", w, ph, { logX: true, xLabel: "ω [rad/s]", sync: "bode" });
    $("#bode-note").textContent = "H1 = X_P/X_v of the linearised drive (2.93), (2.94) at the critical position; dashed: open loop with the benchmark PI, valve dynamics and delay.";
  }

  // ---------- verify ----------
  async function initVerify() {
    await loadSession();
    await renderLog();
    const last = await lastVerify();
    if (last) await renderVerify(last);
    await HT.tuning.initRobustness(sid, { controller, onError: reportError, onDone: renderLog });
    $("#run-verify").addEventListener("click", async () => {
      $("#verify-status").textContent = "Running both controllers on the program…";
      try {
        const res = await HT.api.post(`/sessions/${sid}/verify`);
        $("#verify-status").textContent = "Done.";
        await renderVerify(res);
        await renderLog();
      } catch (e) {
        $("#verify-status").textContent = "";
        if (e instanceof HT.ApiError) showApiError(e); else showError(String(e));
      }
    });
  }

  async function lastVerify() {
    try {
      const log = await HT.api.get(`/sessions/${sid}/log?kind=verify&limit=1000`);
      return log.length ? log[log.length - 1].data : null;
    } catch (e) { return null; }
  }

  /** The two sides of a verify result: {controller, metrics, trace?}. */
  function verifyParts(res) {
    const side = (x) => ({ controller: x.config || x.controller, metrics: x.metrics || {}, trace: x.trace });
    return { mst: side(res.controller || {}), pi: side(res.pi_benchmark || {}) };
  }

  /** Traces of both controllers on the session's program (batch simulate). */
  async function verifyTraces(parts) {
    const s = await HT.api.session(sid);
    const run = async (c) => {
      const doc = Object.assign({}, s.scenario, { controller: c });
      const r = await HT.api.post("/simulate?decimate=10", doc);
      return r.trace;
    };
    parts.mst.trace = parts.mst.trace || await run(parts.mst.controller);
    parts.pi.trace = parts.pi.trace || await run(parts.pi.controller);
    return parts;
  }

  async function renderVerify(res) {
    const parts = verifyParts(res);
    renderVerifyTable(parts);
    try { await verifyTraces(parts); } catch (e) { $("#verify-status").textContent = "Plots unavailable: " + e.message; return; }
    renderVerifyPlots(parts);
  }

  function renderVerifyTable({ mst, pi }) {
    const mm1 = mst.metrics || {}, pm = pi.metrics || {};
    const rows = [
      ["RMS error", mm(metric(mm1, "rms_error_m")), mm(metric(pm, "rms_error_m")), "mm"],
      ["Max error", mm(metric(mm1, "max_error_m")), mm(metric(pm, "max_error_m")), "mm"],
      ["Steady-state error at the dwells", mm(steadyError(mm1)), mm(steadyError(pm)), "mm"],
      ["RMS valve command", pct(metric(mm1, "rms_u")), pct(metric(pm, "rms_u")), "%"],
    ];
    $("#verify-table tbody").innerHTML = rows.map((r) => `<tr><td>${r[0]}</td><td class="num">${HT.fmt(r[1], 3)}</td><td class="num">${HT.fmt(r[2], 3)}</td><td>${r[3]}</td></tr>`).join("");
    $("#verify-pi").textContent = `M-STA: ${describeController(mst.controller)} · PI benchmark: ${describeController(pi.controller)}`;
  }

  function renderVerifyPlots({ mst, pi }) {
    const tm = (mst.trace || {}).t_s, tp = (pi.trace || {}).t_s;
    if (tm && tm.length) {
      const pe = alignTo(tm, tp, (pi.trace || {}).e_m), pu = alignTo(tm, tp, (pi.trace || {}).u);
      HT.staticPlot($("#plot-verify-error"), "Error [mm]", tm, [["M-STA", mst.trace.e_m.map((v) => v * 1e3), HT.COLORS.act], ["PI", pe.map((v) => (v == null ? null : v * 1e3)), HT.COLORS.pi]], { sync: "verify" });
      HT.staticPlot($("#plot-verify-valve"), "Valve command [%]", tm, [["M-STA", mst.trace.u.map((v) => v * 100), HT.COLORS.act], ["PI", pu.map((v) => (v == null ? null : v * 100)), HT.COLORS.pi]], { sync: "verify" });
    }
  }
  const pct = (v) => (v == null ? null : v * 100);
  function alignTo(t, tOther, v) {
    if (!tOther || !v) return t.map(() => null);
    let j = 0;
    return t.map((x) => { while (j + 1 < tOther.length && tOther[j + 1] <= x + 1e-9) j++; return v[j]; });
  }

  async function renderLog() {
    const tb = $("#log tbody");
    if (!tb) return;
    const log = await HT.api.get(`/sessions/${sid}/log?limit=1000`);
    tb.innerHTML = log.filter((e) => e.kind !== "cycle_metrics").map((e) => `<tr><td>${e.seq}</td>
      <td>${esc(new Date(e.t_ms).toISOString().replace("T", " ").slice(0, 19))}</td>
      <td>${esc(logText(e))}</td></tr>`).join("");
  }

  function logText(e) {
    const d = e.data || {};
    switch (e.kind) {
      case "created": return "Session created with " + describeController(d.controller);
      case "controller": return `Parameter set ${e.param_set}: ${describeController(d.controller)} (${d.source || ""})`;
      case "wizard": return `Wizard ${d.from} → ${d.to}`;
      case "scenario": return "Axis changed";
      case "speed": return `Live simulation speed × ${HT.fmt(d.speed, 3)}`;
      case "rename": return `Renamed from "${d.from}" to "${d.to}"`;
      case "evaluation": return `Evaluation: RMS ${HT.fmt(mm(metric(d.metrics, "rms_error_m")), 3)} mm, max ${HT.fmt(mm(metric(d.metrics, "max_error_m")), 3)} mm`;
      case "tuning_sweep": {
        const r = d.recommendation || {};
        return `Sweep of ${r.parameter || "?"} (${((d.sweep || {}).points || []).length} runs): ${HT.fmt(r.value, 4)} recommended – ${r.reason || ""}`;
      }
      case "robustness": return "Robustness check: " + (d.controllers || []).map((c) => `${c.label} worst max ${HT.fmt(mm(c.worst_max_error && c.worst_max_error.value_m), 3)} mm${(c.unstable_cases || []).length ? ", unstable in " + c.unstable_cases.length : ""}`).join(" vs ");
      case "verify": { const { mst, pi } = verifyParts(d); return `Verify: M-STA max ${HT.fmt(mm(metric(mst.metrics, "max_error_m")), 3)} mm vs PI ${HT.fmt(mm(metric(pi.metrics, "max_error_m")), 3)} mm`; }
      default: return e.kind;
    }
  }

  // ---------- export ----------
  async function initExport() {
    await loadSession();
    const stem = (session.name || "axis").replace(/[^A-Za-z0-9_-]+/g, "_");
    for (const [id, f, ext, extra] of [["json", "json", "json", ""], ["csv", "csv", "csv", ""], ["html", "html", "html", ""],
      ["st", "st", "st", ""], ["plcopen", "plcopen", "xml", ""], ["st-real", "st", "st", "&precision=real"]]) {
      const a = $("#dl-" + id);
      a.href = HT.api.sheetUrl(sid, f) + extra;
      if (f !== "html") a.setAttribute("download", `${stem}${extra ? "-real" : ""}.${ext}`);
    }
    try {
      const sheet = await HT.api.get(`/sessions/${sid}/sheet?format=json`);
      const t = sheet.tuning || {}, m = sheet.metrics || {};
      $("#sheet-summary tbody").innerHTML = [
        ["Valve", esc(sheet.valve && sheet.valve.name)], ["Cylinder", esc(sheet.cylinder && sheet.cylinder.name)],
        ["γ̄", HT.fmt(t.gamma_bar, 4) + " 1/s²"], ["δ", HT.fmt(t.delta, 4)], ["δ_isw", HT.fmt(t.integral_window_m * 1e3, 3) + " mm"],
        ["RMS / max error", `${HT.fmt(m.rms_error_m * 1e3, 3)} / ${HT.fmt(m.max_error_m * 1e3, 3)} mm`],
        ["Program", esc(sheet.program && sheet.program.description)],
      ].concat(evidenceRows(sheet)).map((r) => `<tr><td>${r[0]}</td><td>${r[1]}</td></tr>`).join("");
      const res = await fetch(HT.api.sheetUrl(sid, "st"));
      $("#st-preview").textContent = await res.text();
    } catch (e) {
      $("#st-preview").textContent = "";
      if (e instanceof HT.ApiError) showApiError(e); else showError(String(e));
    }
  }

  /** Summary rows for the sheet's tuning evidence (choices, robustness). */
  function evidenceRows(sheet) {
    const rows = (sheet.choices || []).map((c) => {
      const k = c.parameter === "integral_window_m" ? 1e3 : 1;
      return [`Step ${c.step} sweep`, `recommended ${HT.fmt(c.recommended * k, 4)}, exported ${HT.fmt(c.exported * k, 4)}${k !== 1 ? " mm" : ""} (${c.accepted ? "accepted" : "overridden"})`];
    });
    const rob = sheet.robustness;
    const m = rob && (rob.controllers || []).find((c) => c.label === "msta");
    rows.push(["Robustness check", m
      ? `worst max error ${HT.fmt(m.worst_max_error_m * 1e3, 3)} mm (${esc(m.worst_max_case)}) over ${m.cases} plants; ${m.unstable_cases.length ? "unstable in " + esc(m.unstable_cases.join(", ")) : "no instability"}`
      : "not run for these parameters (verify step)"]);
    return rows;
  }

  // ---------- setup ----------
  let scenario = null;
  let valves = [];

  function fillForm() {
    $$("[data-path]").forEach((inp) => {
      const v = HT.getPath(scenario, inp.dataset.path);
      if (inp.tagName === "SELECT") { if (v != null) inp.value = v; return; }
      inp.value = v == null ? "" : Number((v / Number(inp.dataset.scale || 1)).toPrecision(6));
    });
    const load = (scenario.axis && scenario.axis.load) || {};
    const boom = load.kind === "boom";
    $("#load-mass").hidden = boom;
    $("#load-boom").hidden = !boom;
    $$("[data-load]").forEach((i) => { i.disabled = i.dataset.load !== (boom ? "boom" : "mass"); });
    $("#load-kind-text").textContent = boom
      ? "Rotary boom lifted through the cylinder triangle (geometry from the preset; mass and inertia below)."
      : "Linear mass with a constant gravity force.";
    boreFromAreas();
    // The series selection described the previous numbers, not these.
    $("#cyl-series").value = "";
    $("#cyl-series").dispatchEvent(new Event("change"));
    const id = scenario.axis && scenario.axis.valve && scenario.axis.valve.catalog_id;
    selectValve(id, false);
  }

  function boreFromAreas() {
    const c = (scenario.axis && scenario.axis.cylinder) || {};
    if (c.area_a_m2 > 0) {
      const bore = Math.sqrt(4 * c.area_a_m2 / Math.PI);
      $("#cyl-bore").value = Number((bore * 1e3).toPrecision(5));
      if (c.area_b_m2 > 0 && c.area_b_m2 <= c.area_a_m2) {
        $("#cyl-rod").value = Number((Math.sqrt(4 * (c.area_a_m2 - c.area_b_m2) / Math.PI) * 1e3).toPrecision(5));
      }
    }
  }

  function areasFromBore() {
    const bore = Number($("#cyl-bore").value) * 1e-3, rod = Number($("#cyl-rod").value) * 1e-3;
    if (!(bore > 0)) return;
    const aa = Math.PI * bore * bore / 4, ab = aa - Math.PI * rod * rod / 4;
    $('[data-path="axis.cylinder.area_a_m2"]').value = Number((aa * 1e4).toPrecision(6));
    if (rod >= 0) $('[data-path="axis.cylinder.area_b_m2"]').value = Number((ab * 1e4).toPrecision(6));
  }

  /** The form's values written into a copy of the scenario. */
  function collect() {
    const s = JSON.parse(JSON.stringify(scenario));
    $$("[data-path]").forEach((inp) => {
      if (inp.disabled) return;
      if (inp.tagName === "SELECT") { HT.setPath(s, inp.dataset.path, inp.value); return; }
      const raw = inp.value.trim();
      // An empty or non-numeric field is sent as-is so the API names it.
      const v = raw === "" ? null : Number(raw);
      HT.setPath(s, inp.dataset.path, v == null || isNaN(v) ? raw : v * Number(inp.dataset.scale || 1));
    });
    if (s.reference && s.reference.kind !== "preset") s.reference = { kind: "preset", name: $("#program").value };
    return s;
  }

  async function saveSetup() {
    clearFieldErrors();
    $("#save-status").textContent = "Saving…";
    try {
      session = await HT.api.patchSession(sid, { scenario: collect() });
      scenario = session.scenario;
      $("#save-status").textContent = "Saved.";
      return true;
    } catch (e) {
      $("#save-status").textContent = "";
      if (e instanceof HT.ApiError) showApiError(e); else showError(String(e));
      throw e;
    }
  }

  async function loadPreset(which) {
    try {
      const s = await withCatalogValve(await presetScenario(which), which);
      const keep = controller();
      scenario = s;
      if (keep && keep.kind) scenario.controller = keep;
      fillForm();
      $("#save-status").textContent = "Preset loaded – press Save axis to keep it.";
    } catch (e) {
      showError("Preset not available: " + e.message);
    }
  }

  function valveSigma(v) {
    const s = v.sigma;
    return s && typeof s === "object" ? s.value : s;
  }

  function valveText(v) {
    const tc = v.type_code && typeof v.type_code === "object" ? v.type_code.value : v.type_code;
    return [v.manufacturer, tc || v.name || v.id, v.description].filter(Boolean).join(" · ");
  }

  function renderValveList() {
    const q = $("#valve-search").value.trim().toLowerCase();
    const f = $("#valve-filter").value;
    const words = q.split(/\s+/).filter(Boolean);
    const shown = valves.filter((v) => {
      const text = (valveText(v) + " " + v.id + " " + (v.family || "")).toLowerCase();
      if (!words.every((w) => text.includes(w))) return false;
      const sym = typeof v.symmetric === "boolean" ? v.symmetric : valveSigma(v) === 1;
      if (f === "symmetric" && !sym) return false;
      if (f === "asymmetric" && sym) return false;
      return true;
    });
    const sel = selectedValveId();
    $("#valve-list").innerHTML = shown.length
      ? shown.map((v) => `<li><button type="button" data-valve="${esc(v.id)}"${v.id === sel ? ' class="selected"' : ""}>
          <b>${esc(v.manufacturer || "")} ${esc((v.type_code && v.type_code.value) || v.type_code || v.id)}</b>
          <span class="muted small">${esc(v.size || "")} · ${HT.fmt(v.rated_flow_l_min, 3)} l/min at ${HT.fmt(v.rated_dp_per_edge_bar, 2)} bar/edge · σ = ${HT.fmt(valveSigma(v), 2)} · ${esc(v.characteristic || "")}, overlap ${HT.fmt(v.overlap_percent, 2)} %${v.has_estimates ? " · some values estimated" : ""}</span></button></li>`).join("")
      : '<li class="muted">No valve matches.</li>';
    $$("[data-valve]").forEach((b) => b.addEventListener("click", () => selectValve(b.dataset.valve, true)));
  }

  function selectedValveId() {
    return scenario && scenario.axis && scenario.axis.valve && scenario.axis.valve.catalog_id;
  }

  const FACT_LABELS = {
    rated_flow_l_min: ["Rated flow", "l/min"], rated_dp_bar: ["Rated pressure drop", "bar"], rated_dp_basis: ["Δp refers to", ""],
    sigma: ["Flow ratio σ", ""], overlap_percent: ["Overlap (deadband)", "%"], characteristic: ["Flow characteristic", ""],
    max_flow_l_min: ["Maximum flow", "l/min"], max_pressure_bar: ["Maximum pressure", "bar"], spool_symbol: ["Spool", ""],
    size: ["Size", ""], type_code: ["Type code", ""], lap: ["Lap", ""], omega1_rad_s: ["ω_v1 (2nd-order stage)", "rad/s"],
    omega2_rad_s: ["ω_v2 (1st-order stage)", "rad/s"], zeta: ["ζ_v", ""], slew_per_s: ["Slew rate", "1/s"], delay_s: ["Delay τ_vd", "s"],
    hysteresis_percent: ["Hysteresis", "%"], threshold_percent: ["Threshold", "%"], step_response_ms: ["Step response 0→100 %", "ms"],
  };

  /** Every {value, source} leaf of a catalogue entry as a fact row. */
  function facts(obj, out) {
    for (const [k, v] of Object.entries(obj || {})) {
      if (v && typeof v === "object" && !Array.isArray(v) && "value" in v && "source" in v) {
        const [label, unit] = FACT_LABELS[k] || [k.replace(/_/g, " "), ""];
        const val = Array.isArray(v.value) ? JSON.stringify(v.value)
          : typeof v.value === "number" ? String(Number(v.value.toPrecision(6))) : String(v.value);
        out.push({ label, value: val + (unit ? " " + unit : ""), source: v.source + (v.at ? ", " + v.at : ""), estimated: v.estimated, note: v.note });
      } else if (v && typeof v === "object" && !Array.isArray(v)) {
        facts(v, out);
      }
    }
    return out;
  }

  /** Facts of an inline valve (the scenario's own numbers). */
  function inlineValveFacts() {
    const v = (scenario.axis && scenario.axis.valve) || {};
    const d = v.dynamics || {};
    const rows = [
      ["Rated flow", v.rated_flow_m3_s == null ? null : HT.fmt(v.rated_flow_m3_s * 60000, 4) + " l/min"],
      ["Rated Δp per edge", v.rated_dp_per_edge_pa == null ? null : HT.fmt(v.rated_dp_per_edge_pa / 1e5, 4) + " bar"],
      ["Flow ratio σ", v.sigma == null ? null : HT.fmt(v.sigma, 3)],
      ["Deadband", v.deadband == null ? null : HT.fmt(v.deadband * 100, 3) + " %"],
      ["Flow curve points", Array.isArray(v.flow_curve) ? String(v.flow_curve.length) : null],
      ["ω_v1 / ω_v2", d.omega1_rad_s == null ? null : `${HT.fmt(d.omega1_rad_s, 4)} / ${HT.fmt(d.omega2_rad_s, 4)} rad/s`],
      ["ζ_v", d.zeta == null ? null : HT.fmt(d.zeta, 3)],
      ["Slew rate", d.slew_per_s == null ? null : HT.fmt(d.slew_per_s * 100, 4) + " %/s"],
      ["Delay τ_vd", d.delay_s == null ? null : HT.fmt(d.delay_s * 1e3, 3) + " ms"],
    ].filter((r) => r[1] != null);
    $("#valve-facts tbody").innerHTML = rows.map((r) => `<tr><td>${esc(r[0])}</td><td>${esc(r[1])}</td><td class="small">scenario (preset: seed Tables A.1, A.5, eqs. (4.27), (4.28))</td></tr>`).join("");
    $("#valve-sources").textContent = "Pick a catalogue valve above to use its data sheet instead.";
  }

  async function selectValve(id, userAction) {
    if (!id) { $("#valve-selected").textContent = "inline valve (not from the catalogue)"; inlineValveFacts(); return; }
    if (userAction) {
      HT.setPath(scenario, "axis.valve", { catalog_id: id });
      $("#save-status").textContent = "Valve changed – press Save axis to keep it.";
    }
    renderValveList();
    try {
      const v = await HT.api.get(`/catalog/valves/${encodeURIComponent(id)}`);
      const entry = v.entry || v;
      $("#valve-selected").textContent = valveText(entry);
      $("#valve-facts tbody").innerHTML = facts(entry, facts(v.derived ? { derived: v.derived } : {}, [])).map((f) => `<tr${f.estimated ? ' class="estimated"' : ""}>
        <td>${esc(f.label)}</td><td>${esc(f.value)}</td><td class="small">${esc(f.source)}${f.note ? `<br><span class="muted">${esc(f.note)}</span>` : ""}</td></tr>`).join("");
      const srcs = v.sources || entry.sources || [];
      $("#valve-sources").innerHTML = srcs.length ? "Sources: " + srcs.map((s) => `<b>${esc(s.id)}</b> ${esc(s.title)}`).join("; ") : "";
    } catch (e) {
      $("#valve-selected").textContent = id;
      $("#valve-facts tbody").innerHTML = `<tr><td colspan="3" class="muted">${esc(e.message)}</td></tr>`;
    }
  }

  /** Standard bore/rod pairs of the catalogue's cylinder series fill the areas. */
  async function cylinderSeries() {
    let series = [];
    try { series = await HT.api.get("/catalog/cylinders"); } catch (e) { return; }
    const sel = $("#cyl-series"), pair = $("#cyl-pair");
    for (const c of series) sel.add(new Option(c.name, c.id));
    sel.addEventListener("change", () => {
      const c = series.find((x) => x.id === sel.value);
      pair.innerHTML = '<option value="">–</option>';
      pair.disabled = !c;
      $("#cyl-series-note").textContent = c ? `Source ${c.source || ""}${c.nominal_pressure_bar ? " · nominal " + c.nominal_pressure_bar + " bar" : ""}. ${(c.notes || []).join(" ")}` : "";
      if (!c) return;
      for (const p of c.pairs || []) for (const r of p.rods_mm || []) pair.add(new Option(`Ø${p.bore_mm} / Ø${r} mm`, `${p.bore_mm}/${r}`));
    });
    pair.addEventListener("change", () => {
      if (!pair.value) return;
      const [b, r] = pair.value.split("/");
      $("#cyl-bore").value = b;
      $("#cyl-rod").value = r;
      areasFromBore();
    });
  }

  async function initSetup() {
    await loadSession();
    scenario = session.scenario;
    fillForm();
    $("#cyl-bore").addEventListener("input", areasFromBore);
    $("#cyl-rod").addEventListener("input", areasFromBore);
    $("#preset-axis2").addEventListener("click", () => loadPreset("axis2"));
    $("#preset-axis3").addEventListener("click", () => loadPreset("axis3"));
    $("#save-setup").addEventListener("click", () => saveSetup().catch(() => {}));
    $("#valve-search").addEventListener("input", renderValveList);
    $("#valve-filter").addEventListener("change", renderValveList);
    beforeNext = saveSetup;
    cylinderSeries();
    try {
      const list = await HT.api.get("/catalog/valves");
      valves = Array.isArray(list) ? list : list.valves || [];
    } catch (e) {
      valves = [];
      $("#valve-list").innerHTML = `<li class="muted">Catalogue not available: ${esc(e.message)}</li>`;
      return;
    }
    renderValveList();
  }

  // ---------- presets, index, resume ----------
  /** A preset scenario for the seed's axis 2 or axis 3 from the API. */
  async function presetScenario(which) {
    const names = which === "axis3" ? ["axis3_tc3", "axis3", "tc3"] : ["axis2_tc1", "axis2", "tc1"];
    let list = [];
    try { list = await HT.api.get("/presets"); } catch (e) { /* try the names directly */ }
    const ids = (Array.isArray(list) ? list : list.presets || []).map((p) => (typeof p === "string" ? p : p.name || p.id));
    const name = names.find((n) => ids.includes(n)) || ids.find((i) => names.some((n) => i.includes(n))) || names[0];
    const doc = await HT.api.get(`/presets/${encodeURIComponent(name)}`);
    return doc.scenario || doc;
  }

  /** The catalogue entries of the seed's bench valves (SPEC §9, Table A.1). */
  const PRESET_VALVES = { axis2: "rexroth-4wrte-10-v1-100l", axis3: "rexroth-4wree-10-v50" };

  /**
   * Use the catalogue entry of the preset's valve when the catalogue has it,
   * so its data-sheet facts and sources travel with the session.
   */
  async function withCatalogValve(scenario, which) {
    const id = PRESET_VALVES[which];
    try {
      await HT.api.get(`/catalog/valves/${id}`);
      const s = JSON.parse(JSON.stringify(scenario));
      s.axis.valve = { catalog_id: id };
      return s;
    } catch (e) {
      return scenario;
    }
  }

  async function initIndex() {
    $("#new-session").addEventListener("submit", async (ev) => {
      ev.preventDefault();
      showError("");
      try {
        const which = $("#new-preset").value;
        const scenario = await withCatalogValve(await presetScenario(which), which);
        const s = await HT.api.post("/sessions", { name: $("#new-name").value.trim(), scenario });
        location.href = `/wizard/${s.id}/setup`;
      } catch (e) {
        showError(e.field ? `${e.field}: ${e.message}` : e.message);
      }
    });
    try {
      const list = await HT.api.get("/sessions");
      const tb = $("#session-list tbody");
      tb.innerHTML = list.length ? list.map((s) => `<tr><td>${esc(s.name)}</td><td>${esc(s.wizard_step)}</td>
        <td>${esc(new Date(s.updated_ms).toLocaleString())}</td>
        <td><a class="button" href="/wizard/${esc(s.id)}/${esc(s.wizard_step)}">Resume</a></td></tr>`).join("")
        : '<tr><td colspan="4" class="muted">No sessions yet.</td></tr>';
    } catch (e) {
      $("#session-list tbody").innerHTML = `<tr><td colspan="4" class="error">${esc(e.message)}</td></tr>`;
    }
  }

  async function initResume() {
    try {
      const s = await HT.api.session(sid);
      location.replace(`/wizard/${sid}/${s.wizard_step}`);
    } catch (e) {
      $("#resume-msg").textContent = "Cannot resume: " + e.message;
    }
  }

  // ---------- boot ----------
  const INIT = { setup: initSetup, step1: initStep1, step2: initStep2, step3: initStep3, step4: initStep4, verify: initVerify, export: initExport };
  async function boot() {
    if (page === "index") return initIndex();
    if (page === "resume") return initResume();
    if (page !== "wizard") return;
    bindNav();
    try {
      await loadSession();
      // A step beyond the one the session reached cannot be worked on yet.
      if (STEPS.indexOf(step) > STEPS.indexOf(session.wizard_step)) {
        location.replace(`/wizard/${sid}/${session.wizard_step}`);
        return;
      }
      await INIT[step]();
      body.dataset.ready = "true";
    } catch (e) {
      showError(e.message || String(e));
      body.dataset.ready = "error";
    }
  }
  boot();
})(window.HT);
