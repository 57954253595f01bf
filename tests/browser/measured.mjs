// measured.mjs: browser end-to-end test of the import card (issue #12) in
// headless Chromium (Debian's package, playwright-core; no browser download).
// Usage: node measured.mjs BASE_URL ARTIFACT_DIR CSV_FILE
// On a fresh axis-3 session at step 1: import a PLC-like CSV (semicolons,
// decimal commas, ms/mm/%/bar) with a column mapping chosen in the form, see
// the findings and the twin-against-machine overlay with its residual, run
// an identification of K_vA, accept it, see the better fit and the sheet
// citing the measurement, then revert.
import { chromium } from "playwright-core";
import { mkdirSync } from "node:fs";
import { join } from "node:path";

const [base, artifacts, csv] = process.argv.slice(2);
mkdirSync(artifacts, { recursive: true });
const executablePath = process.env.HYDROTUNE_CHROMIUM || "/usr/bin/chromium";
let failed = 0;
function check(name, ok, detail) {
  if (!ok) failed++;
  console.log(`${ok ? "ok  " : "FAIL"} ${name}${detail === undefined ? "" : " — " + detail}`);
  return !!ok;
}

const browser = await chromium.launch({
  executablePath, headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
const page = await (await browser.newContext({ viewport: { width: 1440, height: 1000 } })).newPage();
const errors = [];
page.on("console", (m) => { if (m.type() === "error" && !m.text().startsWith("Failed to load resource")) errors.push(m.text()); });
page.on("pageerror", (e) => errors.push(String(e)));
const shot = (name) => page.screenshot({ path: join(artifacts, `${name}.png`), fullPage: true });
const api = async (method, path, data) => {
  const r = await page.request.fetch(base + "/api/v1" + path, { method, data, headers: { Origin: base } });
  return { status: r.status(), body: await r.json().catch(() => null) };
};
const card = (attr, value, timeout) => page.waitForFunction(([a, v]) => {
  const c = document.querySelector("#measured-card");
  const s = document.querySelector("#import-status");
  if (s && s.classList.contains("error") && s.textContent) throw new Error(s.textContent);
  return c && c.dataset[a] === v;
}, [attr, value], { timeout: timeout || 60000 });
const nrmse = async (signal) => Number(await page.locator(`#compare-fit tr[data-signal="${signal}"] td`).nth(1).innerText());

try {
  const doc = (await api("GET", "/presets/axis3_tc3")).body;
  const created = await api("POST", "/sessions", { name: "measured axis 3", scenario: doc });
  check("session created", created.status === 201, created.status);
  const id = created.body.id;
  const next = await api("POST", `/sessions/${id}/wizard/next`);
  check("session at step 1", next.status === 200 && next.body.wizard_step === "step1", JSON.stringify(next.body).slice(0, 200));
  await page.goto(`${base}/wizard/${id}/step1`);
  await card("ready", "true");

  await page.setInputFiles("#import-file", csv);
  await page.waitForFunction(() => document.querySelectorAll("#map-x option").length > 1);
  await page.selectOption("#map-t", "Zeit");
  await page.selectOption("#unit-t", "ms");
  await page.selectOption("#map-x", "Ist");
  await page.selectOption("#unit-x", "mm");
  await page.selectOption("#map-u", "Ventil");
  await page.selectOption("#unit-u", "%");
  await page.selectOption("#map-pa", "pA");
  await page.selectOption("#unit-pa", "bar");
  await page.selectOption("#map-pb", "pB");
  await page.selectOption("#unit-pb", "bar");
  await page.fill("#import-name", "steps");
  await page.click("#import-run");
  await page.waitForFunction(() => (document.querySelector("#import-findings caption") || {}).textContent, null, { timeout: 60000 });
  const caption = await page.locator("#import-findings caption").innerText();
  check("import findings shown", caption.includes("steps") && caption.includes("2500 samples"), caption);
  const listed = (await api("GET", `/sessions/${id}/measurements`)).body;
  check("mapping remembered with the session", listed[0].map === "t=Zeit:ms,x=Ist:mm,u=Ventil:%,pa=pA:bar,pb=pB:bar", listed[0].map);

  await page.click("#compare-run");
  await card("compared", "1");
  const plots = await page.locator("#overlay-plots .uplot").count();
  check("overlay and residual plotted (x, p_A, p_B)", plots === 6, plots);
  const before = await nrmse("x_m");
  check("data-sheet twin drifts from the machine", before > 0.05, `NRMSE x ${before}`);
  await shot("1-compare");

  for (const box of await page.locator("#identify-params input").all()) {
    if ((await box.getAttribute("value")) !== "k_va_scale") await box.uncheck();
  }
  await page.click("#identify-run");
  await card("identified", "converged", 120000);
  const k = Number(await page.locator('#identify-estimates tr[data-param="k_va_scale"] td').nth(2).innerText());
  check("K_vA scale identified", Math.abs(k - 0.85) < 0.01, k);
  await shot("2-identified");

  await page.click("#calibration-accept");
  await card("calibrated", "true");
  await card("compared", "2");
  const after = await nrmse("x_m");
  check("calibrated twin fits the machine", after < 0.02 && after < before / 5, `NRMSE x ${before} → ${after}`);
  const statusText = await page.locator("#calibration-status").innerText();
  check("calibration stated on the card", statusText.includes("“steps”"), statusText);
  await shot("3-accepted");

  const msta = { kind: "msta", gamma_bar: 3, delta: 8, integral_window_m: 0.0002 };
  const patched = await api("PATCH", `/sessions/${id}`, { controller: msta });
  check("controller set for the sheet", patched.status === 200, patched.status);
  await page.goto(`${base}/api/v1/sessions/${id}/sheet?format=html`);
  const sheet = await page.locator("#calibration").evaluate((h) => h.nextElementSibling.textContent);
  check("the sheet cites the measurement", sheet.includes("calibrated on") && sheet.includes("steps (#1, 2500 samples"), sheet.slice(0, 200));
  await shot("4-sheet");

  await page.goto(`${base}/wizard/${id}/step1`);
  await card("calibrated", "true");
  await page.click("#calibration-revert");
  await card("calibrated", "false");
  const log = (await api("GET", `/sessions/${id}/log?kind=calibration,calibration_reverted`)).body;
  check("accept and revert both logged", log.map((e) => e.kind).join(",") === "calibration,calibration_reverted", log.map((e) => e.kind));
  const axis = (await api("GET", `/sessions/${id}`)).body.scenario.axis;
  // The session echoes its typed document: keys in schema order, so compare
  // the values, not the key order.
  const canon = (v) => JSON.stringify(v, (_, x) => (x && typeof x === "object" && !Array.isArray(x)
    ? Object.fromEntries(Object.entries(x).sort(([a], [b]) => (a < b ? -1 : a > b ? 1 : 0)))
    : x));
  check("revert restored the data-sheet axis", canon(axis) === canon(doc.axis), `${canon(axis)} vs ${canon(doc.axis)}`);
} catch (e) {
  check("walk completed", false, e.stack || e);
  await shot("error").catch(() => {});
}
check("no script errors", errors.length === 0, errors.join(" | "));
await browser.close();
process.exit(failed ? 1 : 0);
