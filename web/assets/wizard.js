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
  // The step list comes from the server (web::steps::WizardStep via the
  // page's data-steps); pages without steps have none.
  const STEPS = (body.dataset.steps || "").split(" ").filter(Boolean);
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
  // The server sends sim-core's SPEC §6 metrics (OpenAPI schema `Metrics`)
  // under these names only.
  function steadyError(m) {
    return metric(m, "steady_state_error_m");
  }
  function limitCycle(m) {
    return !!(m && m.limit_cycle_detected);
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
      const log = await HT.api.getAll(`/sessions/${sid}/log?kind=created,controller,cycle_metrics,evaluation&limit=1000`);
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
    const sat = metric(m, "saturation_share");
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
    const syncAdaptation = adaptationSwitch();
    const stream = new HT.Stream(sid, {
      hello: (m) => { plots.rateHz = m.sample_rate_hz || 200; history.controller(m.param_set, m.controller); history.render(); },
      frame: (m) => {
        plots.push(m.samples);
        showRho(m);
        const c = $("#sample-count");
        if (c) c.textContent = `${plots.received} samples received, ${plots.bufferedPoints()} shown`;
        body.dataset.samples = String(plots.received);
      },
      cycle: (m) => {
        // A cycle during which the parameters changed belongs to no set.
        if (m.mixed) return;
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
        syncAdaptation();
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

  /**
   * The live adaptation switch (issue #15): adds or removes the controller's
   * `adaptation` section by the same PATCH as every other live change (its
   * last settings are kept for switching it on again). Returns the re-sync.
   */
  function adaptationSwitch() {
    const box = $("#live-adaptation");
    if (!box) return () => {};
    let kept = controller().adaptation || {};
    const sync = () => {
      const c = controller();
      // Adaptation corrects an AGC: the M-STA and the PI with AGC have one.
      box.disabled = !(c.kind === "msta" || c.kind === "pi_agc") || c.compensator === "none";
      box.checked = !!c.adaptation;
      if (c.adaptation) kept = c.adaptation;
    };
    box.addEventListener("change", async () => {
      const ok = await setController({ adaptation: box.checked ? kept : undefined });
      if (!ok) box.checked = !box.checked;
      sync();
    });
    sync();
    return sync;
  }

  /** The gain correction ρ̂ of a live frame's last sample (1 while adaptation is off). */
  function showRho(m) {
    const s = m.samples || {}, e = s.rho_extend || [], r = s.rho_retract || [];
    if (!e.length) return;
    const fmt = (v) => HT.fmt(v, 4);
    $("#rho-extend") && ($("#rho-extend").textContent = fmt(e[e.length - 1]));
    $("#rho-retract") && ($("#rho-retract").textContent = fmt(r[r.length - 1]));
    const el = $("#live-rho");
    if (el) el.classList.toggle("muted", !m.adaptation);
    body.dataset.rho = `${e[e.length - 1]},${r[r.length - 1]},${m.adaptation ? "on" : "off"}`;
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
    showChatter(d.switching_chatter);
    const blocker = d.limits && d.limits.blocker;
    $("#blocker").hidden = !blocker;
    if (blocker) $("#blocker").innerHTML = `<b>Next is blocked: ${esc(blocker.message)}</b><br>Way out: ${esc(blocker.way_out)}. Change it in <a href="/wizard/${esc(sid)}/setup">axis setup</a>.`;
    const warnings = (d.warnings || []).map((w) => (typeof w === "string" ? w : w.message || JSON.stringify(w)));
    $("#warnings").innerHTML = warnings.length
      ? warnings.map((w) => `<li class="warning">${esc(w)}</li>`).join("")
      : '<li class="ok">No sizing warnings: the valve can drive the program at the tuned supply pressure.</li>';
  }

  /** (4.29)/(4.30): the chattering a relay law would have on this valve and cycle time. */
  function showChatter(c) {
    const el = $("#chatter");
    if (!el || !c) return;
    el.textContent = `A switching law (u_v = ±100 %) on this valve would chatter with about ${HT.fmt(c.slew_amplitude_m * 1e3, 3)} mm amplitude from the slew limit alone `
      + `(4.29: ½·Ĝ/|ẋ_v|max, Ĝ = ${HT.fmt(c.gain_m_s * 1e3, 3)} mm/s per 100 %, slew ${HT.fmt(c.slew_per_s * 100, 4)} %/s) and ${HT.fmt(c.delay_amplitude_m * 1e3, 3)} mm from the delay `
      + `(4.30: Ĝ·τ, τ = valve delay ${HT.fmt(c.delay_s * 1e3, 3)} ms + PLC cycle ${HT.fmt(c.control_period_s * 1e3, 3)} ms). `
      + "That is why the guide uses the continuous M-STA. If these figures look wrong for your valve, check its slew and delay entries in axis setup.";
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
      const log = await HT.api.get(`/sessions/${sid}/log?kind=verify&newest_first=true&limit=1`);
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
    const log = await HT.api.getAll(`/sessions/${sid}/log?limit=1000`);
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
      const unverified = sheet.verification && sheet.verification.verified === false;
      $("#export-unverified").hidden = !unverified;
      if (unverified) $("#export-unverified").innerHTML = `<b>${esc(sheet.verification.message)}.</b> Every download below carries this mark. <a href="/wizard/${esc(sid)}/verify">Go to verify</a>.`;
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
      ? `worst max error ${HT.fmt(m.worst_max_error_m * 1e3, 3)} mm (${esc(m.worst_max_case)}) over ${m.cases} plants; ${m.unstable_cases.length ? "unstable in " + esc(m.unstable_cases.join(", ")) + "; " : ""}${(m.not_acceptable || []).length ? "not acceptable (saturation, chattering or stability beyond the thresholds) in " + esc(m.not_acceptable.join(", ")) : "every plant acceptable"}`
      : "not run for these parameters (verify step)"]);
    return rows;
  }

  // ---------- setup ----------
  let scenario = null;
  let valves = [];

  /** Remove a dotted path from an object (an empty optional field). */
  function delPath(obj, path) {
    const keys = path.split(".");
    const last = keys.pop();
    const parent = keys.reduce((o, k) => (o && typeof o === "object" ? o[k] : undefined), obj);
    if (parent && typeof parent === "object") delete parent[last];
  }

  function fillForm() {
    $$("[data-path]").forEach((inp) => {
      const v = HT.getPath(scenario, inp.dataset.path);
      if (inp.tagName === "SELECT") { if (v != null) inp.value = v; return; }
      inp.value = v == null ? "" : Number((v / Number(inp.dataset.scale || 1)).toPrecision(6));
    });
    const load = (scenario.axis && scenario.axis.load) || {};
    $("#load-kind").value = load.kind === "boom" ? "boom" : "mass";
    $("#gravity-mode").value = load.gravity_force_n != null ? "force" : "incline";
    if (load.kind !== "boom" && load.gravity_force_n == null && load.incline_deg == null) $("#incline-deg").value = "0";
    const supply = (scenario.axis && scenario.axis.supply) || {};
    $("#supply-kind").value = supply.kind === "pump" ? "pump" : "constant";
    showLoadKind();
    showSupplyKind();
    boreFromAreas();
    // The series selection described the previous numbers, not these.
    $("#cyl-series").value = "";
    $("#cyl-series").dispatchEvent(new Event("change"));
    forceRows = (scenario.events || []).filter((e) => e.kind === "force_step" || e.kind === "force_ramp").map((e) => Object.assign({}, e));
    renderForces();
    const id = scenario.axis && scenario.axis.valve && scenario.axis.valve.catalog_id;
    selectValve(id, false);
    return loadProgram(scenario.reference);
  }

  function showLoadKind() {
    const boom = $("#load-kind").value === "boom";
    $("#load-mass").hidden = boom;
    $("#load-boom").hidden = !boom;
    $$("[data-load]").forEach((i) => { i.disabled = i.dataset.load !== (boom ? "boom" : "mass"); });
    const mode = $("#gravity-mode").value;
    $$("[data-gravity]").forEach((l) => {
      l.hidden = boom || l.dataset.gravity !== mode;
      $$("input", l).forEach((i) => { i.disabled = l.hidden; });
    });
    $("#load-kind-text").textContent = boom
      ? "Rotary link lifted through the triangle C–O1–D (2.9)–(2.11): the equivalent mass J/d_τ² and gravity force change with the lever arm d_τ(x_P). Empty fields take the seed's axis-2 geometry (Table A.3)."
      : "A mass moved along the cylinder axis; gravity acts along that axis as m·g·sin(incline).";
    gravityNote();
  }

  function gravityNote() {
    const m = Number($('[data-path="axis.load.mass_kg"][data-load="mass"]').value), deg = Number($("#incline-deg").value);
    const el = $("#gravity-note");
    el.textContent = $("#load-kind").value === "mass" && $("#gravity-mode").value === "incline" && m > 0 && isFinite(deg)
      ? `Gravity along the axis: ${HT.fmt(m * 9.80665 * Math.sin(deg * Math.PI / 180), 4)} N (opposes extension when positive).` : "";
  }

  function showSupplyKind() {
    const k = $("#supply-kind").value;
    $$("[data-supply]").forEach((l) => { l.hidden = l.dataset.supply !== k; });
    $$("[data-supply-field]").forEach((i) => { i.disabled = i.dataset.supplyField !== k; });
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

  // ---------- external force profile ----------
  let forceRows = [];

  function renderForces() {
    const tb = $("#force-table tbody");
    tb.innerHTML = forceRows.map((e, i) => `<tr data-force="${i}">
      <td><input type="number" step="any" data-f="t_s" value="${esc(e.t_s)}" aria-label="force event ${i + 1} time"></td>
      <td><select data-f="kind" aria-label="force event ${i + 1} kind"><option value="force_step"${e.kind === "force_step" ? " selected" : ""}>step</option><option value="force_ramp"${e.kind === "force_ramp" ? " selected" : ""}>ramp</option></select></td>
      <td><input type="number" step="any" data-f="force_n" value="${esc(e.force_n)}" aria-label="force event ${i + 1} force"></td>
      <td><input type="number" step="any" data-f="duration_s" value="${e.kind === "force_ramp" ? esc(e.duration_s) : ""}"${e.kind === "force_ramp" ? "" : " disabled"} aria-label="force event ${i + 1} ramp time"></td>
      <td><button type="button" class="small" data-remove-force="${i}">remove</button> <span class="field-error" data-error-for="events[${i}]"></span></td></tr>`).join("");
    $$("[data-force]", tb).forEach((tr) => $$("[data-f]", tr).forEach((inp) => inp.addEventListener("change", () => {
      const e = forceRows[Number(tr.dataset.force)];
      e[inp.dataset.f] = inp.dataset.f === "kind" ? inp.value : Number(inp.value);
      if (e.kind === "force_step") delete e.duration_s; else if (e.duration_s == null) e.duration_s = 1;
      renderForces();
      scheduleCheck();
    })));
    $$("[data-remove-force]", tb).forEach((b) => b.addEventListener("click", () => { forceRows.splice(Number(b.dataset.removeForce), 1); renderForces(); scheduleCheck(); }));
  }

  // ---------- motion program editor ----------
  /** The program being edited: start (m), repeat, segments as in the scenario. */
  let program = { start_m: 0, repeat: 1, segments: [] };
  /** The last server check: limits per direction, program as simulated. */
  let lastCheck = null;

  async function loadProgram(ref) {
    let r = ref || {};
    if (r.kind === "preset") {
      try { r = await HT.api.get(`/programs/${encodeURIComponent(r.name)}`); } catch (e) { r = { start_m: 0, segments: [] }; }
    }
    program = { start_m: r.start_m || 0, repeat: r.repeat || 1, segments: (r.segments || []).map((s) => Object.assign({}, s)) };
    renderProgram();
  }

  function strokeMm() { return Number($('[data-path="axis.cylinder.stroke_m"]').value); }

  function segKind(s) { return s.type === "dwell" ? "dwell" : s.max_velocity_m_s != null ? "move_speed" : "move_time"; }

  function renderProgram() {
    $("#program-start").value = Number((program.start_m * 1e3).toPrecision(6));
    $("#program-repeat").value = program.repeat;
    const tb = $("#program-table tbody");
    const durations = programDurations();
    tb.innerHTML = program.segments.map((s, i) => {
      const k = segKind(s);
      const val = k === "move_speed" ? s.max_velocity_m_s * 1e3 : s.duration_s;
      return `<tr data-seg="${i}"><td>${i + 1}</td>
        <td><select data-s="kind" aria-label="segment ${i + 1} kind">
          <option value="move_time"${k === "move_time" ? " selected" : ""}>move in a time</option>
          <option value="move_speed"${k === "move_speed" ? " selected" : ""}>move at a speed limit</option>
          <option value="dwell"${k === "dwell" ? " selected" : ""}>dwell</option></select></td>
        <td><input type="number" step="any" data-s="to" value="${k === "dwell" ? "" : Number((s.to_m * 1e3).toPrecision(6))}"${k === "dwell" ? " disabled" : ""} aria-label="segment ${i + 1} target"></td>
        <td><input type="number" step="any" data-s="value" value="${val == null || !isFinite(val) ? "" : Number(Number(val).toPrecision(6))}" aria-label="segment ${i + 1} ${k === "move_speed" ? "speed limit" : "time"}"> <span class="unit">${k === "move_speed" ? "mm/s" : "s"}</span></td>
        <td class="num">${HT.fmt(durations[i], 4)}</td>
        <td><button type="button" class="small" data-seg-up="${i}" aria-label="move segment ${i + 1} up">↑</button>
          <button type="button" class="small" data-seg-remove="${i}" aria-label="remove segment ${i + 1}">remove</button>
          <span class="field-error" data-error-for="reference.segments[${i}]"></span></td></tr>`;
    }).join("");
    $$("[data-seg]", tb).forEach((tr) => $$("[data-s]", tr).forEach((inp) => inp.addEventListener("change", () => editSegment(Number(tr.dataset.seg), inp))));
    $$("[data-seg-remove]", tb).forEach((b) => b.addEventListener("click", () => { program.segments.splice(Number(b.dataset.segRemove), 1); programChanged(); }));
    $$("[data-seg-up]", tb).forEach((b) => b.addEventListener("click", () => {
      const i = Number(b.dataset.segUp);
      if (i > 0) { const [s] = program.segments.splice(i, 1); program.segments.splice(i - 1, 0, s); programChanged(); }
    }));
    previewProgram();
  }

  function editSegment(i, inp) {
    const s = program.segments[i], k = segKind(s);
    const v = inp.value.trim() === "" ? NaN : Number(inp.value);
    if (inp.dataset.s === "kind") {
      const to = s.to_m != null ? s.to_m : endPosition(i);
      const d = s.duration_s != null ? s.duration_s : 1;
      program.segments[i] = inp.value === "dwell" ? { type: "dwell", duration_s: d }
        : inp.value === "move_speed" ? { type: "quintic", to_m: to, max_velocity_m_s: 0.1 }
          : { type: "quintic", to_m: to, duration_s: d };
    } else if (inp.dataset.s === "to") {
      s.to_m = v * 1e-3;
    } else if (k === "move_speed") {
      s.max_velocity_m_s = v * 1e-3;
    } else {
      s.duration_s = v;
    }
    programChanged();
  }

  /** Position at the end of segment i − 1 (where segment i starts). */
  function endPosition(i) {
    let x = program.start_m;
    for (const s of program.segments.slice(0, i)) if (s.type === "quintic" && isFinite(s.to_m)) x = s.to_m;
    return x;
  }

  /** Each segment's duration, s (a speed-limited move: 1.875·|Δx|/v, as the server computes). */
  function programDurations() {
    let x = program.start_m;
    return program.segments.map((s) => {
      if (s.type !== "quintic") return s.duration_s;
      const d = s.max_velocity_m_s != null ? 1.875 * Math.abs(s.to_m - x) / s.max_velocity_m_s : s.duration_s;
      x = s.to_m;
      return d;
    });
  }

  function programChanged() {
    renderProgram();
    scheduleCheck();
  }

  /** A number as typed: up to 6 significant digits, no trailing zeros. */
  const plain = (v) => (isFinite(v) ? String(Number(Number(v).toPrecision(6))) : String(v));

  /** Local checks in the form's units (mm, mm/s, s); the server checks capacity. */
  function programMessages() {
    const out = [], stroke = strokeMm(), x0 = program.start_m * 1e3;
    if (!isFinite(x0) || x0 < 0 || x0 > stroke) out.push(`Start position ${plain(x0)} mm is outside the stroke 0 … ${plain(stroke)} mm.`);
    if (!program.segments.length) out.push("The program needs at least one segment.");
    if (!(Number.isInteger(program.repeat) && program.repeat >= 1)) out.push("Repeat count must be a whole number ≥ 1.");
    const dur = programDurations();
    program.segments.forEach((s, i) => {
      const n = `Segment ${i + 1}`;
      if (s.type === "quintic") {
        const to = s.to_m * 1e3;
        if (!isFinite(to)) out.push(`${n}: enter the target position in mm.`);
        else if (to < 0 || to > stroke) out.push(`${n}: target ${plain(to)} mm is outside the stroke 0 … ${plain(stroke)} mm.`);
        if (s.max_velocity_m_s != null && !(s.max_velocity_m_s > 0)) out.push(`${n}: the speed limit must be > 0 mm/s.`);
        else if (s.max_velocity_m_s != null && Math.abs(s.to_m - endPosition(i)) < 1e-9) out.push(`${n}: a move at a speed limit needs a distance (use a dwell to hold).`);
      }
      if (!(dur[i] > 0 && dur[i] <= 3600)) out.push(`${n}: the time must be in (0, 3600] s.`);
    });
    const end = endPosition(program.segments.length);
    if (program.repeat > 1 && Math.abs(end - program.start_m) > 1e-9) out.push(`A repeated program must end where it starts (${plain(x0)} mm); it ends at ${plain(end * 1e3)} mm.`);
    return out;
  }

  /** Position and velocity of one pass, sampled for the preview (quintic (SPEC §5)). */
  function sampleProgram() {
    const t = [], x = [], v = [], dur = programDurations();
    let t0 = 0, x0 = program.start_m;
    program.segments.forEach((s, i) => {
      const T = dur[i];
      if (!(T > 0) || !isFinite(T)) return;
      const to = s.type === "quintic" && isFinite(s.to_m) ? s.to_m : x0, d = to - x0;
      const n = Math.max(8, Math.min(200, Math.round(T * 40)));
      for (let k = 0; k <= n; k++) {
        const r = k / n;
        t.push(t0 + r * T);
        x.push((x0 + d * (10 * r ** 3 - 15 * r ** 4 + 6 * r ** 5)) * 1e3);
        v.push(d / T * (30 * r ** 2 - 60 * r ** 3 + 30 * r ** 4) * 1e3);
      }
      t0 += T;
      x0 = to;
    });
    return { t, x, v, total: t0 };
  }

  function previewProgram() {
    const p = sampleProgram(), stroke = strokeMm();
    if (p.t.length < 2) { $("#plot-program-x").innerHTML = ""; $("#plot-program-v").innerHTML = ""; return; }
    const flat = (y) => p.t.map(() => y);
    HT.staticPlot($("#plot-program-x"), "Program position [mm] with the stroke limits", p.t,
      [["position", p.x, HT.COLORS.ref], ["stroke 0", flat(0), HT.COLORS.neg, true], ["stroke end", flat(stroke), HT.COLORS.neg, true]], { sync: "program", height: 170 });
    const lines = [["velocity", p.v, HT.COLORS.act]];
    const cap = lastCheck && lastCheck.limits && lastCheck.limits.capacity_mm_s;
    if (cap) lines.push(["capacity extending", flat(cap[0]), HT.COLORS.pos, true], ["capacity retracting", flat(-cap[1]), HT.COLORS.pos, true]);
    HT.staticPlot($("#plot-program-v"), "Program velocity [mm/s]" + (cap ? " with the valve's capacity per direction" : ""), p.t, lines, { sync: "program", height: 170 });
    const reps = program.repeat > 1 ? ` × ${program.repeat} repeats = ${HT.fmt(p.total * program.repeat, 4)} s` : "";
    $("#program-summary").textContent = `One pass: ${HT.fmt(p.total, 4)} s${reps}. The run starts at the program's start position and lasts the whole program (no separate duration to keep in step).`;
  }

  let checkTimer = null, checkSeq = 0;
  function scheduleCheck() {
    clearTimeout(checkTimer);
    const seq = ++checkSeq;
    checkTimer = setTimeout(() => runCheck(seq), 350);
  }

  /** As-you-type: local messages, then the server's validation and limits. */
  async function runCheck(seq) {
    const local = programMessages();
    let res = null;
    try { res = await HT.api.post("/scenario/check", collect()); } catch (e) { res = null; }
    // A newer edit is pending: its check will show the messages.
    if (seq !== checkSeq) return;
    lastCheck = res;
    const items = local.map((m) => ({ cls: "error", text: m }));
    if (res && !res.valid && res.error) items.push({ cls: "error", text: `${res.error.message} — ${res.error.field}` });
    const l = res && res.limits;
    if (l) {
      ["extending", "retracting"].forEach((dir, i) => {
        const cls = l.utilisation[i] > 1 ? "error" : l.utilisation[i] > 0.9 ? "warning" : "ok";
        items.push({ cls, text: `${dir}: peak ${HT.fmt(l.peak_mm_s[i], 3)} mm/s of the valve's ${HT.fmt(l.capacity_mm_s[i], 3)} mm/s at this load and supply (${HT.fmt(l.utilisation[i] * 100, 3)} %)` });
      });
      if (l.blocker) items.push({ cls: "error blocker", text: `${l.blocker.message} ${l.blocker.way_out}.` });
      (l.warnings || []).filter((w) => w.code !== "sizing").forEach((w) => items.push({ cls: "warning", text: w.message }));
    }
    $("#program-messages").innerHTML = items.map((m) => `<li class="${m.cls}">${esc(m.text)}</li>`).join("");
    body.dataset.programCheck = String(Date.now());
    previewProgram();
  }

  /** The form's values written into a copy of the scenario. */
  function collect() {
    const s = JSON.parse(JSON.stringify(scenario));
    // Sections rebuilt from the form: only the chosen kind's fields remain.
    s.axis.load = { kind: $("#load-kind").value };
    s.axis.supply = { kind: $("#supply-kind").value };
    $$("[data-path]").forEach((inp) => {
      if (inp.disabled || (inp.closest("label") && inp.closest("label").hidden)) return;
      if (inp.tagName === "SELECT") { HT.setPath(s, inp.dataset.path, inp.value); return; }
      const raw = inp.value.trim();
      if (raw === "" && inp.dataset.optional) { delPath(s, inp.dataset.path); return; }
      // An empty or non-numeric field is sent as-is so the API names it.
      const v = raw === "" ? null : Number(raw);
      HT.setPath(s, inp.dataset.path, v == null || isNaN(v) ? raw : v * Number(inp.dataset.scale || 1));
    });
    pruneReliefs(s);
    s.reference = { kind: "segments", start_m: program.start_m, segments: program.segments, repeat: program.repeat };
    // The run follows the program: no stale start or duration (issue #11).
    if (s.sim) { delete s.sim.duration_s; delete s.sim.initial_position_m; }
    const other = (s.events || []).filter((e) => e.kind !== "force_step" && e.kind !== "force_ramp");
    s.events = other.concat(forceRows);
    if (!s.events.length) delete s.events;
    return s;
  }

  /** Relief valves whose fields were all left empty are not fitted (issue #14). */
  function pruneReliefs(s) {
    const r = s.axis.relief_valves;
    if (!r || typeof r !== "object") return;
    Object.keys(r).forEach((k) => { if (r[k] && typeof r[k] === "object" && !Object.keys(r[k]).length) delete r[k]; });
    if (!Object.keys(r).length) delete s.axis.relief_valves;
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
      $("#save-status").textContent = "Not saved – correct the field marked below; your entries stay in the form.";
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
      await fillForm();
      $("#save-status").textContent = "Preset loaded – press Save axis to keep it.";
      scheduleCheck();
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
          <span class="muted small">${esc(v.size || "")} · ${HT.fmt(v.rated_flow_l_min, 3)} l/min at ${HT.fmt(v.rated_dp_per_edge_bar, 2)} bar/edge · σ = ${HT.fmt(valveSigma(v), 2)} · ${esc(v.characteristic || "")}, overlap ${HT.fmt(v.overlap_percent, 2)} %${v.has_estimates ? " · some values estimated" : ""}</span>${v.user_defined ? ' <span class="badge">user</span>' : ""}</button></li>`).join("")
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
      scheduleCheck();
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

  // ---------- user-defined valve (data sheet → user catalogue) ----------
  /** The data-sheet form as the catalogue's flat user-valve input (docs/catalog.md). */
  function userValveInput() {
    const num = (sel) => { const r = $(sel).value.trim(); return r === "" ? undefined : Number(r); };
    const manufacturer = $("#uv-manufacturer").value.trim(), type = $("#uv-type").value.trim();
    const slug = (manufacturer + "-" + type).toLowerCase().replace(/[^a-z0-9]+/g, "-").replace(/^-|-$/g, "");
    const spool = $("#uv-spool").value;
    const v = {
      id: "user-" + (slug || "valve"), manufacturer, type_code: type, class: $("#uv-class").value,
      rated_flow_l_min: num("#uv-flow"), rated_dp_bar: num("#uv-dp"), rated_dp_basis: $("#uv-basis").value,
      sigma: spool === "custom" ? num("#uv-sigma") : Number(spool), overlap_percent: num("#uv-overlap") || 0,
      characteristic: $("#uv-char").value, max_pressure_bar: num("#uv-pmax"),
    };
    if (num("#uv-bw") != null) v[$("#uv-bw-kind").value] = num("#uv-bw");
    if (num("#uv-slew") != null) v.slew_per_s = num("#uv-slew") / 100;
    if (num("#uv-delay") != null) v.delay_s = num("#uv-delay") / 1000;
    const rows = $("#uv-table").value.split(/\n/).map((l) => l.trim()).filter(Boolean)
      .map((l) => l.split(/[:;,\s]+/).map(Number));
    if (rows.length) {
      const pct = rows.some(([u, f]) => u > 1 || f > 1);
      v.flow_curve = rows.map(([u, f]) => (pct ? [u / 100, f / 100] : [u, f]));
    }
    Object.keys(v).forEach((k) => v[k] === undefined && delete v[k]);
    return v;
  }

  async function saveUserValve() {
    $("#uv-status").textContent = "Saving…";
    try {
      const [id] = await HT.api.post("/catalog/user-valves", userValveInput());
      const list = await HT.api.get("/catalog/valves");
      valves = Array.isArray(list) ? list : list.valves || [];
      await selectValve(id, true);
      $("#uv-status").textContent = `Added ${id} to your catalogue and selected it.`;
    } catch (e) {
      $("#uv-status").textContent = "";
      const field = e.field ? ` (${e.field})` : "";
      $("#uv-status").innerHTML = `<span class="error">${esc(e.message)}${esc(field)}</span>`;
    }
  }

  /** Standard bore/rod pairs of the catalogue's cylinder series fill the areas. */
  async function cylinderSeries() {
    let series = [];
    try { series = await HT.api.get("/catalog/cylinders"); } catch (e) { return; }
    const sel = $("#cyl-series"), pair = $("#cyl-pair");
    for (const c of series) sel.add(new Option(c.name + (c.pairs && c.pairs.length ? "" : " (no bore/rod pairs on file)"), c.id));
    sel.addEventListener("change", () => {
      const c = series.find((x) => x.id === sel.value);
      pair.innerHTML = '<option value="">–</option>';
      pair.disabled = !c || !(c.pairs || []).length;
      $("#cyl-series-note").textContent = c ? `Source ${c.source || ""}${c.nominal_pressure_bar ? " · nominal " + c.nominal_pressure_bar + " bar" : ""}. ${(c.notes || []).join(" ")}${(c.pairs || []).length ? "" : " No bore/rod pairs are on file for this series: enter bore and rod from its data sheet."}` : "";
      if (!c) return;
      if (c.nominal_pressure_bar) { $("#cyl-rated").value = c.nominal_pressure_bar; scheduleCheck(); }
      for (const p of c.pairs || []) for (const r of p.rods_mm || []) pair.add(new Option(`Ø${p.bore_mm} / Ø${r} mm`, `${p.bore_mm}/${r}`));
    });
    pair.addEventListener("change", () => {
      if (!pair.value) return;
      const [b, r] = pair.value.split("/");
      $("#cyl-bore").value = b;
      $("#cyl-rod").value = r;
      areasFromBore();
      scheduleCheck();
    });
  }

  function bindProgramEditor() {
    $("#program-start").addEventListener("change", (e) => { program.start_m = Number(e.target.value) * 1e-3; programChanged(); });
    $("#program-repeat").addEventListener("change", (e) => { program.repeat = Number(e.target.value); programChanged(); });
    $("#add-move").addEventListener("click", () => {
      const from = endPosition(program.segments.length);
      const stroke = strokeMm() * 1e-3;
      const to = stroke > 0 ? (from < stroke / 2 ? 0.9 * stroke : 0.1 * stroke) : from;
      program.segments.push({ type: "quintic", to_m: Number(to.toPrecision(4)), duration_s: 2 });
      programChanged();
    });
    $("#add-dwell").addEventListener("click", () => { program.segments.push({ type: "dwell", duration_s: 1 }); programChanged(); });
    $("#program-preset").addEventListener("change", async (e) => {
      if (!e.target.value) return;
      await loadProgram({ kind: "preset", name: e.target.value });
      e.target.value = "";
      scheduleCheck();
    });
    $("#program-fit").addEventListener("click", fitProgramToStroke);
  }

  /** Map the program's positions linearly onto 10–90 % of this stroke (times kept). */
  function fitProgramToStroke() {
    const xs = [program.start_m].concat(program.segments.filter((s) => s.type === "quintic").map((s) => s.to_m));
    const lo = Math.min(...xs), hi = Math.max(...xs), stroke = strokeMm() * 1e-3;
    if (!(stroke > 0)) return;
    const map = (x) => Number((hi > lo ? 0.1 * stroke + (x - lo) / (hi - lo) * 0.8 * stroke : stroke / 2).toPrecision(4));
    program.start_m = map(program.start_m);
    program.segments.forEach((s) => { if (s.type === "quintic") s.to_m = map(s.to_m); });
    programChanged();
  }

  async function initSetup() {
    await loadSession();
    scenario = session.scenario;
    await fillForm();
    $("#cyl-bore").addEventListener("input", areasFromBore);
    $("#cyl-rod").addEventListener("input", areasFromBore);
    $("#preset-axis2").addEventListener("click", () => loadPreset("axis2"));
    $("#preset-axis3").addEventListener("click", () => loadPreset("axis3"));
    $("#save-setup").addEventListener("click", () => saveSetup().catch(() => {}));
    $("#valve-search").addEventListener("input", renderValveList);
    $("#valve-filter").addEventListener("change", renderValveList);
    $("#load-kind").addEventListener("change", showLoadKind);
    $("#gravity-mode").addEventListener("change", showLoadKind);
    $("#supply-kind").addEventListener("change", showSupplyKind);
    $("#add-force").addEventListener("click", () => { forceRows.push({ t_s: 1, kind: "force_step", force_n: 1000 }); renderForces(); scheduleCheck(); });
    bindProgramEditor();
    $("#uv-save").addEventListener("click", saveUserValve);
    $("#uv-spool").addEventListener("change", (e) => { $("#uv-sigma").disabled = e.target.value !== "custom"; });
    // Every form change re-checks the program against stroke and capacity.
    $("main") && $("main").addEventListener("input", (e) => { if (e.target.matches("[data-path], #cyl-bore, #cyl-rod")) { gravityNote(); scheduleCheck(); } });
    document.addEventListener("change", (e) => { if (e.target.matches("[data-path], select")) scheduleCheck(); });
    beforeNext = saveSetup;
    cylinderSeries();
    scheduleCheck();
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

  // ---------- looking back at an earlier step ----------
  /**
   * A tab to an earlier tuning step shows it for review only: its rule is
   * not in force (the session runs the later step's parameters), so its
   * knobs are locked until the engineer moves the wizard back here, which
   * installs the step's rule (issue #11). Which steps lock and the rule's
   * words come with the page (data-review-lock, data-step-rule; Rust's
   * WizardStep::locked_in_review and arrival_rule).
   */
  function reviewMode() {
    if (body.dataset.reviewLock !== "true") return;
    const rule = body.dataset.stepRule;
    const banner = document.createElement("div");
    banner.className = "review-banner";
    banner.id = "review-banner";
    banner.innerHTML = `You are looking back at this step; the session is at <b>${esc(session.wizard_step)}</b> and runs ${esc(describeController(controller()))}. `
      + `The knobs are locked because this step's rule${rule ? " (" + esc(rule) + ")" : ""} is not in force. `
      + `<button type="button" id="retune-here">Re-tune from this step</button>`;
    const main = $("main");
    main.insertBefore(banner, main.firstChild);
    body.dataset.review = "true";
    const allowed = (b) => b.id === "retune-here" || b.id === "pause" || b.closest("nav");
    main.addEventListener("click", (ev) => {
      const b = ev.target.closest("button");
      if (b && !allowed(b)) { ev.preventDefault(); ev.stopImmediatePropagation(); showError("This step is shown for review: use “Re-tune from this step” to change its parameter."); }
    }, true);
    $$("main .columns input[type=number], main .columns input[type=range]").forEach((i) => { i.disabled = true; });
    $("#retune-here").addEventListener("click", async () => {
      try {
        await HT.api.patchSession(sid, { wizard_step: step });
        location.reload();
      } catch (e) { reportError(e); }
    });
  }

  // ---------- boot ----------
  /** Each step's page script, by slug (web/tests/router.rs checks the keys are WizardStep's). */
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
      if (!INIT[step]) throw new Error(`no page script for step ${step}`);
      await INIT[step]();
      if (STEPS.indexOf(step) < STEPS.indexOf(session.wizard_step)) reviewMode();
      body.dataset.ready = "true";
    } catch (e) {
      showError(e.message || String(e));
      body.dataset.ready = "error";
    }
  }
  boot();
})(window.HT);
