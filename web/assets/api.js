// api.js: thin client of the hydrotune REST API (docs/api.md) and the
// session's WebSocket stream, shared by every wizard page.
"use strict";

window.HT = window.HT || {};

(function (HT) {
  /** An API error with the server's {code, message, field} body. */
  class ApiError extends Error {
    constructor(status, body) {
      super((body && body.message) || ("HTTP " + status));
      this.status = status;
      this.code = body && body.code;
      this.field = body && body.field;
    }
  }

  async function request(method, path, body) {
    const opts = { method, headers: {}, credentials: "same-origin" };
    if (body !== undefined) {
      opts.headers["Content-Type"] = "application/json";
      opts.body = JSON.stringify(body);
    }
    const res = await fetch(path, opts);
    const text = await res.text();
    let data = null;
    try { data = text ? JSON.parse(text) : null; } catch (_) { data = text; }
    if (!res.ok) throw new ApiError(res.status, typeof data === "object" ? data : { message: text });
    return data;
  }

  /**
   * Every page of a paged list (the commissioning log): follows the
   * `X-Hydrotune-Next-After` cursor, at most `maxPages` pages.
   */
  async function getAll(path, maxPages = 20) {
    const out = [];
    let after = null;
    for (let page = 0; page < maxPages; page++) {
      const sep = path.includes("?") ? "&" : "?";
      const url = base + path + (after === null ? "" : `${sep}after=${after}`);
      const res = await fetch(url, { credentials: "same-origin" });
      const text = await res.text();
      let data = null;
      try { data = text ? JSON.parse(text) : null; } catch (_) { data = text; }
      if (!res.ok) throw new ApiError(res.status, typeof data === "object" ? data : { message: text });
      out.push(...data);
      after = res.headers.get("x-hydrotune-next-after");
      if (after === null) break;
    }
    return out;
  }

  const base = "/api/v1";
  HT.ApiError = ApiError;
  HT.api = {
    get: (p) => request("GET", base + p),
    getAll,
    post: (p, b) => request("POST", base + p, b === undefined ? {} : b),
    patch: (p, b) => request("PATCH", base + p, b),
    del: (p) => request("DELETE", base + p),
    session: (id) => request("GET", `${base}/sessions/${id}`),
    patchSession: (id, b) => request("PATCH", `${base}/sessions/${id}`, b),
    sheetUrl: (id, fmt) => `${base}/sessions/${id}/sheet?format=${fmt}`,
  };

  /**
   * The session's live stream. Reconnects with back-off; `handlers` gets
   * hello/frame/cycle/controller/status/gap/error messages by type.
   */
  class Stream {
    constructor(sessionId, handlers) {
      this.id = sessionId;
      this.handlers = handlers;
      this.ws = null;
      this.closed = false;
      this.retry = 500;
      this.open();
    }
    open() {
      const proto = location.protocol === "https:" ? "wss:" : "ws:";
      const ws = new WebSocket(`${proto}//${location.host}${base}/sessions/${this.id}/stream`);
      this.ws = ws;
      ws.onopen = () => { this.retry = 500; this.emit("open", {}); };
      ws.onmessage = (ev) => {
        let msg;
        try { msg = JSON.parse(ev.data); } catch (_) { return; }
        this.emit(msg.type, msg);
      };
      ws.onclose = () => {
        this.emit("close", {});
        if (this.closed) return;
        setTimeout(() => this.open(), this.retry);
        this.retry = Math.min(this.retry * 2, 8000);
      };
    }
    emit(type, msg) {
      const h = this.handlers[type];
      if (h) h(msg);
    }
    send(msg) {
      if (this.ws && this.ws.readyState === WebSocket.OPEN) {
        this.ws.send(JSON.stringify(msg));
        return true;
      }
      return false;
    }
    close() {
      this.closed = true;
      if (this.ws) this.ws.close();
    }
  }
  HT.Stream = Stream;

  /** Read a JSON path like "axis.cylinder.stroke_m" from an object. */
  HT.getPath = function (obj, path) {
    return path.split(".").reduce((o, k) => (o == null ? undefined : o[k]), obj);
  };
  /** Write a JSON path, creating objects on the way. */
  HT.setPath = function (obj, path, value) {
    const keys = path.split(".");
    let o = obj;
    for (let i = 0; i < keys.length - 1; i++) {
      if (o[keys[i]] == null || typeof o[keys[i]] !== "object") o[keys[i]] = {};
      o = o[keys[i]];
    }
    o[keys[keys.length - 1]] = value;
  };
  /** Format a number with `d` significant digits, "–" when missing. */
  HT.fmt = function (v, d) {
    if (v == null || !isFinite(v)) return "–";
    const digits = d || 4;
    if (v === 0) return "0";
    const mag = Math.floor(Math.log10(Math.abs(v)));
    if (mag >= 6 || mag < -4) return v.toExponential(digits - 1);
    return v.toFixed(Math.max(0, digits - 1 - mag));
  };
})(window.HT);
