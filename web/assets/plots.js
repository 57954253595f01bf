// plots.js: uPlot charts of the wizard. Live plots keep bounded column
// buffers (a sliding time window, capped in points), redraw at most once per
// animation frame, and support pause, drag-to-zoom (pauses) and a cursor
// read-out synchronised across the four charts.
"use strict";

window.HT = window.HT || {};

(function (HT) {
  const COLORS = { ref: "#888", act: "#1f5fa8", err: "#c0392b", u: "#8e44ad", xv: "#16a085",
    pa: "#d35400", pb: "#2980b9", ps: "#7f8c8d", pos: "#1f5fa8", neg: "#c0392b", pi: "#e67e22" };

  function width(el) {
    return Math.max(320, Math.floor((el.clientWidth || 640) - 4));
  }

  /** A uPlot series; `style` is `true` for dashed or `{ dash, points }` (points only, no line). */
  function series(label, stroke, style) {
    const st = typeof style === "object" && style ? style : { dash: !!style };
    const s = { label, stroke, width: 1.4, points: { show: false }, value: (u, v) => (v == null ? "–" : HT.fmt(v, 4)) };
    if (st.dash) s.dash = [6, 4];
    if (st.points) {
      s.width = 0;
      s.paths = () => null;
      s.points = { show: true, size: 11, width: 2, stroke, fill: "#fff" };
    }
    if (st.bars) {
      // Histogram bars; `bars` is uPlot's alignment (-1 left, 0 centre, 1 right)
      // so two series side by side do not hide each other.
      s.paths = uPlot.paths.bars({ size: [0.45, 60], align: st.bars });
      s.fill = stroke;
      s.width = 0;
    }
    return s;
  }

  /** Definitions of the four live charts: columns and display scaling. */
  const LIVE = [
    { id: "plot-position", title: "Position [mm]", cols: [["x_ref_m", "reference", COLORS.ref, 1e3, true], ["x_m", "actual", COLORS.act, 1e3]] },
    { id: "plot-error", title: "Error e = x − x_ref [mm]", cols: [["e_m", "error", COLORS.err, 1e3]] },
    { id: "plot-valve", title: "Valve [%]", cols: [["u", "command u_v", COLORS.u, 100], ["x_v", "spool x_v", COLORS.xv, 100, true]] },
    { id: "plot-pressure", title: "Pressures [bar]", cols: [["p_a_pa", "p_A", COLORS.pa, 1e-5], ["p_b_pa", "p_B", COLORS.pb, 1e-5], ["p_s_pa", "p_S", COLORS.ps, 1e-5, true]] },
  ];

  /** The live charts of steps 2–4, fed with stream frames. */
  class LivePlots {
    constructor(opts) {
      this.windowS = opts.windowS || 20;
      this.rateHz = opts.rateHz || 200;
      this.paused = false;
      this.onPause = opts.onPause || (() => {});
      this.t = [];
      this.cols = {};
      this.received = 0;
      this.pending = false;
      this.charts = [];
      for (const def of LIVE) {
        const el = document.getElementById(def.id);
        if (!el) continue;
        for (const c of def.cols) this.cols[c[0]] = [];
        this.charts.push({ def, el, u: this.make(def, el) });
      }
      window.addEventListener("resize", () => this.resize());
    }

    make(def, el) {
      const opts = {
        title: def.title, width: width(el), height: 180,
        scales: { x: { time: false } },
        series: [{ label: "t [s]", value: (u, v) => (v == null ? "–" : v.toFixed(3)) }]
          .concat(def.cols.map((c) => series(c[1], c[2], c[4]))),
        axes: [{ label: "" }, { size: 56, space: 22 }],
        cursor: { sync: { key: "hydrotune-live" }, drag: { x: true, y: false } },
        legend: { live: true },
        hooks: { setSelect: [(u) => { if (u.select.width > 0) this.setPaused(true); }] },
      };
      const u = new uPlot(opts, this.data(def), el);
      u.over.addEventListener("dblclick", () => this.setPaused(false));
      return u;
    }

    /** A snapshot for uPlot: the buffers keep changing while a paused or
     *  zoomed chart must keep showing the samples it was drawn with. */
    data(def) {
      return [this.t.slice()].concat(def.cols.map((c) => this.cols[c[0]].map((v) => (v == null ? null : v * c[3]))));
    }

    /** Append a frame's samples and trim to the window. */
    push(samples) {
      const t = samples.t_s || [];
      if (!t.length) return;
      this.received += t.length;
      for (let i = 0; i < t.length; i++) this.t.push(t[i]);
      for (const k in this.cols) {
        const src = samples[k] || [];
        const dst = this.cols[k];
        for (let i = 0; i < t.length; i++) dst.push(src[i] == null ? null : src[i]);
      }
      this.trim();
      this.schedule();
    }

    trim() {
      const cap = Math.ceil(this.windowS * this.rateHz * 1.05) + 64;
      const tEnd = this.t[this.t.length - 1];
      let drop = 0;
      while (drop < this.t.length && (this.t[drop] < tEnd - this.windowS || this.t.length - drop > cap)) drop++;
      if (drop > 0) {
        this.t.splice(0, drop);
        for (const k in this.cols) this.cols[k].splice(0, drop);
      }
    }

    /** Forget the buffered samples (e.g. after a scenario restart). */
    clear() {
      this.t.length = 0;
      for (const k in this.cols) this.cols[k].length = 0;
      this.schedule();
    }

    schedule() {
      if (this.pending || this.paused) return;
      this.pending = true;
      requestAnimationFrame(() => {
        this.pending = false;
        if (!this.paused) this.redraw();
      });
    }

    redraw() {
      for (const c of this.charts) c.u.setData(this.data(c.def), true);
    }

    setPaused(p) {
      this.paused = p;
      this.onPause(p);
      if (!p) this.redraw();
    }

    setWindow(s) {
      this.windowS = s;
      this.trim();
      this.schedule();
    }

    resize() {
      for (const c of this.charts) c.u.setSize({ width: width(c.el), height: 180 });
    }

    bufferedPoints() {
      return this.t.length;
    }
  }
  HT.LivePlots = LivePlots;

  /**
   * A static chart: x values and a list of [label, values, color, style]
   * (style: dashed flag or `{ points: true }` for markers). `logX` for Bode
   * plots and sweeps over log-spaced grids; `logY` drops values ≤ 0.
   */
  HT.staticPlot = function (el, title, x, lines, opts) {
    if (!el) return null;
    el.innerHTML = "";
    const o = opts || {};
    const u = new uPlot({
      title, width: width(el), height: o.height || 190,
      scales: { x: { time: false, distr: o.logX ? 3 : 1 }, y: { distr: o.logY ? 3 : 1 } },
      series: [{ label: o.xLabel || "t [s]", value: (u, v) => (v == null ? "–" : HT.fmt(v, 4)) }]
        .concat(lines.map((l) => series(l[0], l[2] || COLORS.act, l[3]))),
      axes: [{ label: o.xLabel || "" }, { size: 56, space: 22, label: o.yLabel || "" }],
      cursor: { sync: { key: o.sync || "static" }, drag: { x: true, y: false } },
    }, [x].concat(lines.map((l) => (o.logY ? l[1].map((v) => (v > 0 ? v : null)) : l[1]))), el);
    window.addEventListener("resize", () => u.setSize({ width: width(el), height: o.height || 190 }));
    return u;
  };
  HT.COLORS = COLORS;
})(window.HT);
