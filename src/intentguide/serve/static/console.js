// intentguide operator console: plain JS over the JSON API (/api/...); plots with plotly.js.
"use strict";

const METRIC_LABELS = {fuel: "fuel", time: "time", observation: "observation",
                       safety_margin: "safety margin"};
const MC_METHOD_WORDS = {tangent: ", on the truth's tangent map", nonlinear: ", each integrated"};
const BEHAVIOUR_COLOURS = ["#2458c6", "#d9822b", "#1f9d55", "#9b3fb5", "#c23b3b", "#3a8ea8"];
const CHIEF_KEYS = ["a_m", "e", "i_deg", "raan_deg", "argp_deg", "mean_anomaly_deg"];
const AXES = ["R", "T", "N"];
const PROJECTIONS = [["plot-rt", "R-T plane", 1, 0], ["plot-nt", "N-T plane", 1, 2],
                     ["plot-rn", "R-N plane", 2, 0]];
const DIGITS = 6;  // significant digits of the numbers shown (the browser test reads them)
// Export buttons: [format, part, label]; the first part of a format is its main file.
const EXPORTS = [["json", "trajectory", "JSON"], ["oem", "deputy", "OEM"],
                 ["oem", "chief", "OEM chief"], ["oem-xml", "deputy", "OEM XML"],
                 ["csv", "states", "CSV"], ["csv", "burns", "burns CSV"],
                 ["opm", "maneuvers", "OPM"]];
const NEEDS_EPOCH = ["oem", "oem-xml", "opm"];
// Exported only for a valid plan (the export package's validity rule; JSON always): a
// status in EXPORTABLE_STATUSES and no failed verification.
const EXPORTABLE_STATUSES = ["converged", "propagated"];
const AS_IS_FORMATS = ["json"];

// The page's one state object (also read by the browser test).
const state = {
  scenario: null,      // intentguide.scenario/1 as edited
  intent: [],          // metric names, most important first
  intentFile: null,    // intentguide.intent/1 understood from words (its order: `intent`)
  describe: null,      // /api/describe answer for the scenario
  plan: null, waypoints: null, trajectory: null, candidates: null, views: null,
  decision: null,      // the decision stage: reason, chosen, the table's order
  verification: null,  // /api/verify checks
  safety: null,        // intentguide.safety/1 report
  fan: null,           // the report's drift arcs (views.drift_fan)
  dirty: false,        // waypoints edited since the last solve
  stale: false,        // an input changed since the results were computed
  describeCount: 0,    // scenario checks answered (or refused) so far
};
window.consoleState = state;

const $ = (id) => document.getElementById(id);
const fmt = (v) => (v === null || v === undefined) ? "–"
  : (typeof v === "number" ? Number(v.toPrecision(DIGITS)).toString() : String(v));

function setBusy(text) {
  document.body.dataset.busy = text ? "1" : "0";
  $("activity").textContent = text || "";
  for (const id of ["btn-plan", "btn-plan-seq"]) $(id).disabled = !!text;
  $("btn-resolve").disabled = !!text || !state.waypoints;
}

// Results computed from other inputs than the ones on the page are marked out of date at
// once (any change of the scenario, the intent, the stages or a waypoint), until the next
// plan or re-solve.
function markStale() {
  if (!state.trajectory) return;
  state.stale = true;
  document.body.classList.add("stale");
  $("stale").hidden = false;
}

function clearStale() {
  state.stale = false;
  document.body.classList.remove("stale");
  $("stale").hidden = true;
}

function bump() { document.body.dataset.revision = String(Number(document.body.dataset.revision) + 1); }

function showError(msg) {
  const box = $("error");
  box.hidden = !msg;
  box.textContent = msg || "";
}

// POST (or GET) JSON; a 422 is shown as "field: error", a 500 with its id.
async function api(path, body, asBlob) {
  const opts = body === undefined ? {} : {method: "POST", body: JSON.stringify(body),
                                          headers: {"Content-Type": "application/json"}};
  const resp = await fetch(path, opts);
  if (!resp.ok) {
    let info = {};
    try { info = await resp.json(); } catch (e) { info = {error: resp.statusText}; }
    const msg = info.field ? `${info.field}: ${info.error}`
      : `${info.error || resp.statusText}${info.id ? ` (id ${info.id})` : ""}`;
    const err = new Error(msg);
    err.status = resp.status;
    err.field = info.field;
    throw err;
  }
  if (!asBlob) return resp.json();
  // a file: [blob, the server's file name from Content-Disposition]
  const m = /filename="([^"]+)"/.exec(resp.headers.get("Content-Disposition") || "");
  return [await resp.blob(), m ? m[1] : "download"];
}

// --- scenario panel -----------------------------------------------------------------
function fillScenario(sc) {
  state.scenario = JSON.parse(JSON.stringify(sc));
  for (const k of CHIEF_KEYS) $(`chief-${k}`).value = sc.chief[k];
  sc.x0_roe_m.forEach((v, i) => { $(`x0-${i}`).value = v; });
  for (const k of ["r_koz_m", "beta", "dt_s", "drift_orbits"]) $(k).value = sc[k];
  $("mission").value = sc.mission || "";
  $("epoch_utc").value = sc.epoch_utc || "";
  const koz = sc.koz_semi_axes_rtn_m;
  $("koz-ellipsoid").checked = !!koz;
  [0, 1, 2].forEach((i) => { $(`koz-${i}`).value = koz ? koz[i] : sc.r_koz_m; });
  kozInputs();
  if (sc.intent) { state.intent = sc.intent.slice(); renderIntent(); }
}

function kozInputs() {
  for (const i of [0, 1, 2]) $(`koz-${i}`).disabled = !$("koz-ellipsoid").checked;
}

function numberField(id, field) {
  const el = $(id);
  const v = Number(el.value);
  if (el.value.trim() === "" || !Number.isFinite(v)) {
    el.classList.add("bad");
    throw Object.assign(new Error(`${field}: expected a finite number`), {field});
  }
  el.classList.remove("bad");
  return v;
}

function readScenario() {
  const sc = JSON.parse(JSON.stringify(state.scenario));
  for (const k of CHIEF_KEYS) sc.chief[k] = numberField(`chief-${k}`, `scenario.chief.${k}`);
  sc.x0_roe_m = [0, 1, 2, 3, 4, 5].map((i) => numberField(`x0-${i}`, `scenario.x0_roe_m[${i}]`));
  for (const k of ["r_koz_m", "beta", "dt_s", "drift_orbits"]) sc[k] = numberField(k, `scenario.${k}`);
  sc.mission = $("mission").value || null;
  sc.epoch_utc = $("epoch_utc").value.trim() || null;
  sc.koz_semi_axes_rtn_m = $("koz-ellipsoid").checked
    ? [0, 1, 2].map((i) => numberField(`koz-${i}`, `scenario.koz_semi_axes_rtn_m[${i}]`)) : null;
  sc.intent = state.intent.slice();
  return sc;
}

async function describeScenario() {
  try {
    const d = await api("/api/describe", {scenario: readScenario()});
    state.scenario = d.scenario;
    state.describe = d;
    showError("");
    renderDescribe();
  } catch (e) {
    showError(e.message);
    $("x0-domain").textContent = "x0 domain: –";
    $("x0-domain").classList.add("bad");
  } finally {
    state.describeCount += 1;
  }
}

// The admissible t_f range of the chosen sequence, beside the operator's t_f field.
function renderTfRange() {
  const s = state.describe && state.describe.sequences[Number($("seq-select").value)];
  const dt = state.scenario ? state.scenario.dt_s : 900;
  $("tf-range").textContent = s ? `(${fmt(s.tf_min_s / 3600)}–${fmt(s.tf_max_s / 3600)} h, `
    + `${Math.round(s.tf_min_s / dt)}–${Math.round(s.tf_max_s / dt)} steps)` : "";
}

function renderDescribe() {
  const d = state.describe;
  const x0 = d.x0;
  const el = $("x0-domain");
  el.classList.toggle("bad", !x0.domain);
  el.textContent = x0.domain
    ? `x0 domain: ${x0.domain} (distance ${fmt(x0.distance_m)} m)`
    : `x0 lies in no domain (nearest ${x0.nearest} at ${fmt(x0.distance_m)} m)`;
  const sel = $("seq-select");
  sel.innerHTML = "";
  d.sequences.forEach((s, i) => {
    const o = document.createElement("option");
    o.value = String(i);
    o.textContent = `${s.b_seq.join(" → ")}  (${s.domains.join("→")}, t_f ${fmt(s.tf_min_s / 3600)}–${fmt(s.tf_max_s / 3600)} h)`;
    sel.appendChild(o);
  });
  $("btn-plan-seq").disabled = d.sequences.length === 0;
  renderTfRange();
  const box = $("export-buttons");
  if (!box.childElementCount) {
    for (const [f, part, label] of EXPORTS) {
      const b = document.createElement("button");
      b.type = "button";
      b.id = part === d.export_parts[f][0] ? `btn-export-${f}` : `btn-export-${f}-${part}`;
      b.textContent = label;
      b.dataset.format = f;
      b.dataset.available = d.export_formats.includes(f) ? "1" : "0";
      b.title = `download the trajectory as ${label}`;
      b.disabled = true;
      b.addEventListener("click", () => exportAs(f, part));
      box.appendChild(b);
    }
  }
  renderDomains();
}

function fillSelect(id, names, def) {
  const sel = $(id);
  sel.innerHTML = "";
  for (const n of names) {
    const o = document.createElement("option");
    o.value = n; o.textContent = n || "(none)";
    sel.appendChild(o);
  }
  if (def !== undefined && names.includes(def)) sel.value = def;
}

// --- intent --------------------------------------------------------------------------
function renderIntent() {
  const ol = $("intent-list");
  ol.innerHTML = "";
  state.intent.forEach((m, i) => {
    const li = document.createElement("li");
    li.dataset.metric = m;
    li.draggable = true;
    li.title = "drag to reorder";
    li.innerHTML = `<span>${METRIC_LABELS[m]}</span>`;
    li.addEventListener("dragstart", (ev) => {
      ev.dataTransfer.setData("text/plain", String(i));
      ev.dataTransfer.effectAllowed = "move";
      li.classList.add("dragging");
    });
    li.addEventListener("dragend", () => li.classList.remove("dragging"));
    li.addEventListener("dragover", (ev) => { ev.preventDefault(); li.classList.add("over"); });
    li.addEventListener("dragleave", () => li.classList.remove("over"));
    li.addEventListener("drop", (ev) => {
      ev.preventDefault();
      const from = Number(ev.dataTransfer.getData("text/plain"));
      if (Number.isInteger(from) && from !== i) dropMetric(from, i);
    });
    for (const [dir, label] of [[-1, "▲"], [1, "▼"]]) {
      const b = document.createElement("button");
      b.type = "button";
      b.textContent = label;
      b.className = dir < 0 ? "up" : "down";
      b.title = dir < 0 ? "more important" : "less important";
      b.disabled = (dir < 0 && i === 0) || (dir > 0 && i === state.intent.length - 1);
      b.addEventListener("click", () => moveMetric(i, dir));
      li.appendChild(b);
    }
    ol.appendChild(li);
  });
}

function dropMetric(from, to) {
  const [m] = state.intent.splice(from, 1);
  state.intent.splice(to, 0, m);
  renderIntent();
  markStale();
}

function moveMetric(i, dir) {
  const j = i + dir;
  [state.intent[i], state.intent[j]] = [state.intent[j], state.intent[i]];
  renderIntent();
  markStale();
}

// The words -> /api/intent: the order fills the list above; the limits and rules are
// kept (state.intentFile) and sent with the plan, the order as the list shows it.
async function understandIntent() {
  const text = $("intent-text").value;
  try {
    const sc = readScenario();
    const got = await api("/api/intent", {text, scenario: sc});
    state.intentFile = got.intent;
    const full = got.intent.priority.concat(METRICS_DEFAULT.filter(
      (m) => !got.intent.priority.includes(m)));
    state.intent = full;
    renderIntent();
    $("intent-understood").textContent = "understood as:\n" + got.understood.join("\n");
    showError("");
  } catch (e) {
    state.intentFile = null;
    $("intent-understood").textContent = "";
    showError(e.message);
  }
}

function clearIntentText() {
  state.intentFile = null;
  $("intent-text").value = "";
  $("intent-understood").textContent = "";
}

function intentOfRequest() {
  return state.intentFile ? {...state.intentFile, priority: state.intent.slice()} : state.intent;
}

const METRICS_DEFAULT = ["fuel", "time", "observation", "safety_margin"];

// --- plan / solve --------------------------------------------------------------------
function integerField(id, field) {
  const el = $(id);
  const v = Number(el.value);
  if (el.value.trim() === "" || !Number.isInteger(v)) {
    el.classList.add("bad");
    throw Object.assign(new Error(`${field}: expected an integer`), {field});
  }
  el.classList.remove("bad");
  return v;
}

// The operator's time of flight [s] from the t_f [h] or the steps N field (null: neither
// given); the server checks it against the sequence's admissible range.
function operatorTf() {
  const h = $("tf-h").value.trim(), n = $("tf-steps").value.trim();
  if (h !== "" && n !== "") throw new Error("plan.tf_s: give t_f in hours or in steps, not both");
  if (n !== "") return integerField("tf-steps", "plan.tf_s (steps)") * state.scenario.dt_s;
  if (h === "") return null;
  const v = Number(h);
  if (!Number.isFinite(v) || v <= 0) {
    $("tf-h").classList.add("bad");
    throw new Error("plan.tf_s: expected a positive number of hours");
  }
  $("tf-h").classList.remove("bad");
  return v * 3600;
}

function operatorPlan(bSeq, tfS) {
  return {schema: "intentguide.plan/1", tf_s: tfS, b_seq: bSeq, source: "operator",
          reasoning: `The operator's choice: ${bSeq.join(", ")} over ${fmt(tfS / 3600)} h.`};
}

async function runPlan(withSequence, adopted) {
  let sc, body;
  try {
    sc = readScenario();
    body = {scenario: sc, intent: intentOfRequest(), reasoning: $("reasoning").value,
            waypointer: $("waypointer").value, seed: integerField("seed", "seed"),
            search: integerField("search", "search"), mc: integerField("mc", "mc"),
            mc_method: $("mc_method").value};
  } catch (e) { showError(e.message); return; }
  if (withSequence) {
    const s = state.describe && state.describe.sequences[Number($("seq-select").value)];
    if (!s) { showError("behaviors: choose an admissible sequence"); return; }
    let tf;
    try { tf = operatorTf(); } catch (e) { showError(e.message); return; }
    if (tf === null) body.behaviors = s.b_seq;  // t_f at the midpoint of the range
    else body.plan = operatorPlan(s.b_seq, tf);
  }
  if (adopted) body.plan = operatorPlan(adopted.b_seq, adopted.tf_s);
  setBusy(withSequence ? "planning with the chosen sequence…" : "planning…");
  const t0 = performance.now();
  try {
    const r = await api("/api/plan", body);
    Object.assign(state, {plan: r.plan, waypoints: r.waypoints, trajectory: r.trajectory,
                          candidates: r.candidates, decision: r.decision,
                          diagnosis: r.diagnosis, warnings: r.warnings,
                          verification: r.verification, safety: r.safety,
                          fan: r.views.drift_fan, views: r.views, dirty: false});
    showError("");
    clearStale();
    renderAll();
    $("latency").textContent = `plan: ${fmt((performance.now() - t0) / 1000)} s`;
  } catch (e) {
    showError(e.message);
  } finally {
    setBusy("");
    bump();
  }
}

async function resolve() {
  let sc;
  try { sc = readScenario(); } catch (e) { showError(e.message); return; }
  setBusy("re-solving…");
  const t0 = performance.now();
  try {
    const r = await api("/api/solve", {scenario: sc, plan: state.plan, waypoints: state.waypoints});
    const latency = (performance.now() - t0) / 1000;
    Object.assign(state, {trajectory: r.trajectory, views: r.views, verification: null,
                          safety: null, fan: null, candidates: null, decision: null,
                          diagnosis: r.trajectory.solver ? r.trajectory.solver.diagnosis : "",
                          warnings: r.warnings,
                          dirty: false});
    showError("");
    clearStale();
    renderAll();
    $("latency").textContent = `re-solve: ${fmt(latency)} s round trip (solver ${fmt(r.trajectory.solver.wall_s)} s)`;
    $("latency").dataset.seconds = String(latency);
    setBusy("verifying and certifying…");
    const mc = integerField("mc", "mc"), seed = integerField("seed", "seed");
    const [v, s] = await Promise.all([
      api("/api/verify", {trajectory: state.trajectory, mc: 0}),
      api("/api/safety", {trajectory: state.trajectory, mc, seed,
                          mc_method: $("mc_method").value})]);
    Object.assign(state, {verification: v, safety: s.safety, fan: s.drift_fan});
    // the record an export reads, as the plan's trajectory carries it
    state.trajectory = {...state.trajectory,
                        verification: {passed: v.passed, status: v.status, checks: v.checks}};
    renderExports();
    renderVerification();
    renderSafety();
    renderPlots();
  } catch (e) {
    showError(e.message);
  } finally {
    setBusy("");
    bump();
  }
}

// --- summary -----------------------------------------------------------------------
function renderAll() {
  renderSummary();
  renderBurns();
  renderWaypointTable();
  renderVerification();
  renderSafety();
  renderPlots();
  renderDomains();
  renderExports();
}

// Why the trajectory is not a valid plan to export ("" when it is one).
function notAPlan(t) {
  if (!EXPORTABLE_STATUSES.includes(t.status)) return `its status is ${t.status}, not converged`;
  if (t.verification && t.verification.passed !== true) return "it failed verification";
  return "";
}

function renderExports() {
  const t = state.trajectory;
  const epoch = t && t.scenario.epoch_utc;
  const why = t ? notAPlan(t) : "";
  for (const b of document.querySelectorAll("#export-buttons button")) {
    const noEpoch = NEEDS_EPOCH.includes(b.dataset.format) && !epoch;
    const refused = !!why && !AS_IS_FORMATS.includes(b.dataset.format);
    b.disabled = b.dataset.available !== "1" || !t || noEpoch || refused;
    b.title = refused ? `not a valid plan (${why}): not exported as ${b.textContent}`
      : noEpoch ? "needs the scenario's epoch (UTC): set it and plan again"
      : `download the trajectory as ${b.textContent}`;
  }
  $("btn-png").disabled = !t;
}

function renderSummary() {
  const p = state.plan, t = state.trajectory;
  // an iterate that did not converge has no results: status and diagnosis, no budgets
  const converged = t.status === "converged", m = converged ? (t.metrics || {}) : {};
  $("reason").textContent = p.reasoning || "–";
  const dt = state.scenario.dt_s;
  $("plan-meta").textContent = `behaviours: ${p.b_seq.join(", ")} [${p.source}] · t_f ${fmt(p.tf_s)} s `
    + `(${fmt(p.tf_s / 3600)} h, N = ${Math.round(p.tf_s / dt)}) · waypoints [${state.waypoints.source}] `
    + `· status ${t.status}${t.solver && t.solver.conic_solves !== undefined
      ? ` (${t.solver.conic_solves} conic solve(s), ${t.solver.iterations} SCP iterations)` : ""}`
    + (converged ? "" : `: ${state.diagnosis || t.status}`);
  // the lines the CLI prints on stderr: a clipped search, features outside the training
  // ranges, an operator's waypoint off its box
  const wl = $("warnings");
  wl.innerHTML = "";
  for (const w of state.warnings || []) {
    const li = document.createElement("li");
    li.textContent = w;
    wl.appendChild(li);
  }
  const tl = $("timeline");
  tl.innerHTML = "";
  const total = state.waypoints.waypoints.reduce((a, w) => a + w.steps, 0);
  state.waypoints.waypoints.forEach((w, k) => {
    const seg = document.createElement("div");
    seg.className = "seg";
    seg.style.flex = String(w.steps / total);
    seg.style.background = BEHAVIOUR_COLOURS[k % BEHAVIOUR_COLOURS.length];
    seg.dataset.steps = String(w.steps);
    seg.title = `${w.behavior} → ${w.domain}: ${w.steps} steps (${fmt(w.steps * dt / 3600)} h)`;
    seg.innerHTML = `<b></b><span></span>`;
    seg.firstChild.textContent = w.behavior;
    seg.lastChild.textContent = `${w.steps} steps · ${fmt(w.steps * dt / 3600)} h → ${w.domain}`;
    tl.appendChild(seg);
  });
  const rows = [["fuel", "fuel_mps", "m/s"], ["time", "time_s", "s"],
                ["observation", "observation", `(${m.observation_steps ?? "–"} steps)`],
                ["safety margin", "safety_margin_m", "m"], ["reward", "reward", ""]];
  const tb = $("budgets").tBodies[0];
  tb.innerHTML = "";
  for (const [label, key, unit] of rows) {
    const tr = tb.insertRow();
    tr.insertCell().textContent = label;
    const c = tr.insertCell();
    c.className = "num";
    c.id = `budget-${key}`;
    c.dataset.key = key;
    c.textContent = converged ? fmt(m[key]) : "– (not converged)";
    tr.insertCell().textContent = unit;
  }
  const cb = $("candidates").tBodies[0];
  cb.innerHTML = "";
  const cands = state.candidates ? state.candidates.candidates : [];
  const chosen = state.candidates ? state.candidates.chosen : null;
  const order = state.decision ? state.decision.order : cands.map((_, i) => i);
  for (const i of order) {
    const c = cands[i];
    const tr = cb.insertRow();
    tr.className = i === chosen ? "chosen" : "";
    tr.dataset.index = String(i);
    const cm = (c.status === "converged" && c.metrics) || {};
    const cells = [i === chosen ? "✔ chosen" : "", c.rank, c.b_seq.join(", "),
                   fmt(c.tf_s / 3600), c.status, fmt(cm.fuel_mps), fmt(cm.time_s / 3600),
                   cm.observation === undefined ? "–" : `${fmt(cm.observation)} (${cm.observation_steps})`,
                   fmt(cm.safety_margin_m), fmt(c.score)];
    for (const v of cells) tr.insertCell().textContent = String(v);
    if (c.diagnosis) tr.title = c.diagnosis;
    const cell = tr.insertCell();
    if (i !== chosen) {  // the operator may adopt any other evaluated plan
      const b = document.createElement("button");
      b.type = "button";
      b.textContent = "adopt";
      b.className = "adopt";
      b.title = `plan with ${c.b_seq.join(", ")} over ${fmt(c.tf_s / 3600)} h (the operator's choice)`;
      b.addEventListener("click", () => runPlan(false, {b_seq: c.b_seq, tf_s: c.tf_s}));
      cell.appendChild(b);
    }
  }
  const d = state.decision;
  const operator = state.plan.source === "operator" || state.waypoints.source === "operator";
  $("candidates-note").textContent = !cands.length ? "" : operator
    ? "(operator override: the one plan given, evaluated; no search)" : (chosen === null
    ? `(none of ${cands.length} converged: the best attempt is shown)`
    : `(${cands.length} evaluated; strict lexicographic best for ${state.candidates.intent.map((m) => METRIC_LABELS[m]).join(" > ")}`
      + `${d && d.chosen_paper !== null && d.chosen_paper !== chosen ? `; the paper's R_o reading would pick rank ${cands[d.chosen_paper].rank}` : ""})`);
  if (!cands.length) {
    const tr = cb.insertRow();
    const c = tr.insertCell();
    c.colSpan = 11;
    c.textContent = "operator re-solve: no candidates were evaluated (press Plan to run the decision)";
  }
}

// The burn plan a person executes (the trajectory's burn_plan: impulses below the minimum
// impulse removed, the rest retargeted and re-verified; scp.burns).
function renderBurns() {
  const tb = $("burns").tBodies[0];
  tb.innerHTML = "";
  const b = state.trajectory && state.trajectory.burn_plan;
  $("burns-note").textContent = !b ? "" : `(${b.n_burns} burns of at least ${fmt(b.min_impulse_mps)} m/s`
    + (b.removed ? `; ${b.removed} smaller impulses (${fmt(b.removed_mps)} m/s in all) removed, `
      + `${b.retargeted ? "waypoints kept" : `waypoints off by ${fmt(b.waypoint_error_m)} m`}, `
      + `${b.passed ? "re-verified" : "FAILS re-verification"}` : "") + ")";
  if (!b) return;
  const num = (v) => Number(v).toPrecision(6);
  for (const r of b.burns) {
    const tr = tb.insertRow();
    const cells = [r.node, r.epoch_utc || `${fmt(r.t_s)} s`, ...r.dv_rtn_mps.map(num), num(r.dv_mps)];
    for (const v of cells) tr.insertCell().textContent = String(v);
  }
}

function renderVerification() {
  const el = $("verification");
  const v = state.verification;
  if (!v) { el.textContent = state.trajectory ? "pending…" : "–"; el.dataset.passed = ""; return; }
  el.dataset.passed = String(v.passed);
  const bad = v.checks.filter((c) => !c.passed).map((c) => c.name);
  el.innerHTML = `<div class="${v.passed ? "pass" : "fail"}"></div><ul></ul>`;
  el.firstChild.textContent = v.passed ? `PASSED (${v.checks.length} checks)` : `FAILED: ${bad.join(", ")}`;
  for (const c of v.checks) {
    const li = document.createElement("li");
    li.textContent = `${c.passed ? "✓" : "✗"} ${c.name}: ${fmt(c.value)} (limit ${fmt(c.limit)})`;
    el.lastChild.appendChild(li);
  }
}

function renderSafety() {
  const el = $("safety");
  const s = state.safety;
  if (!s) { el.textContent = state.trajectory ? "pending…" : "–"; el.dataset.guarantee = ""; return; }
  const safe = s.status === "converged" && s.chance_constraint_holds;
  el.dataset.guarantee = s.guarantee;
  el.dataset.holds = String(s.chance_constraint_holds);
  el.innerHTML = `<p class="${safe ? "pass" : "fail"}" id="guarantee"></p><ul></ul>`;
  el.firstChild.textContent = s.guarantee;
  const w = s.worst_after_burn, wm = s.worst_missed_burn, mc = s.monte_carlo;
  const ko = s.keep_out.semi_axes_rtn_m;
  const lines = [
    `keep-out ${ko[0] === ko[1] && ko[1] === ko[2] ? `sphere r = ${fmt(ko[0])} m` : `ellipsoid R/T/N ${ko.map(fmt).join(" / ")} m`}, `
      + `drift ${fmt(s.drift_orbits)} orbit(s) after each of ${s.n_burns} burns`,
    s.status !== "converged"
      ? `chance constraint not certified: the solver's status is ${s.status} (the numbers below are the free drift of its last iterate)`
      : `chance constraint on the dense grid (${s.dense_grid_samples} samples): max c = ${fmt(s.max_c_dense)} `
        + (s.chance_constraint_holds ? "≤ 0 ✓" : "> 0 ✗"),
    `worst after a burn: node ${w.node}, min range ${fmt(w.min_range_m)} m, d = ${fmt(w.min_distance_ratio)} (${s.truth ? "J2 truth" : "linear"})`,
    wm ? `burn missed (reported, not guaranteed): node ${wm.node}, min range ${fmt(wm.min_range_m)} m, d = ${fmt(wm.min_distance_ratio)}` : "no burn to miss",
    mc ? `Monte Carlo: ${mc.draws_per_burn} draws per burn (seed ${mc.seed}${MC_METHOD_WORDS[mc.method] || ""}): p = ${fmt(mc.p_trajectory)}, 95 % CI ${fmt(mc.ci_trajectory[0])}–${fmt(mc.ci_trajectory[1])}; design risk ${s.design_risk_per_drift != null ? `${fmt(s.design_risk_per_drift)} per drift` : `${fmt(s.design_risk_per_sample)} per sample`}`
      : "Monte Carlo not run",
  ];
  for (const t of lines) {
    const li = document.createElement("li");
    li.textContent = t;
    el.lastChild.appendChild(li);
  }
}

// --- waypoints: table, domain view, dragging -------------------------------------------
function box(name) { return state.describe.domains.find((d) => d.name === name); }

// Nearest point of a domain to (dlambda, v): clip dlambda; clip |v| into the E/I range on
// the side of v's sign for the passively safe domains (two branches), v itself otherwise.
function clampToDomain(name, dl, v) {
  const b = box(name);
  const cdl = Math.min(Math.max(dl, b.dlambda_m[0]), b.dlambda_m[1]);
  let cv;
  if (b.safe) {
    const s = v < 0 ? -1 : 1;
    cv = s * Math.min(Math.max(Math.abs(v), b.ei_m[0]), b.ei_m[1]);
  } else {
    cv = Math.min(Math.max(v, b.ei_m[0]), b.ei_m[1]);
  }
  return [cdl, cv];
}

function setWaypoint(k, dl, v) {
  const w = state.waypoints.waypoints[k];
  const [cdl, cv] = clampToDomain(w.domain, dl, v);
  const x = w.roe_m.slice();
  x[1] = cdl; x[3] = cv; x[5] = cv;
  w.roe_m = x;
  state.waypoints.source = "operator";
  state.dirty = true;
  markStale();
  renderWaypointTable();
  renderDomains();
  $("latency").textContent = "waypoints edited: press Re-solve";
}

function renderWaypointTable() {
  const tb = $("wp-table").tBodies[0];
  tb.innerHTML = "";
  if (!state.waypoints) return;
  state.waypoints.waypoints.forEach((w, k) => {
    const tr = tb.insertRow();
    tr.dataset.k = String(k);
    // a line may break after an underscore of a long behaviour name (zero-width space)
    for (const v of [k, w.behavior.replace(/_/g, "_\u200b"), w.domain, w.steps]) {
      tr.insertCell().textContent = String(v);
    }
    const b = box(w.domain);
    const v0 = 0.5 * (w.roe_m[3] + w.roe_m[5]);
    for (const [idx, val, lo, hi] of [[1, w.roe_m[1], b.dlambda_m[0], b.dlambda_m[1]],
                                       [3, v0, b.safe ? -b.ei_m[1] : b.ei_m[0], b.ei_m[1]]]) {
      const input = document.createElement("input");
      input.type = "number"; input.step = "any";
      input.id = `wp-${k}-${idx === 1 ? "dlambda" : "v"}`;
      input.value = String(Number(val.toPrecision(DIGITS)));
      input.title = `domain ${w.domain}: ${lo} to ${hi} m${b.safe && idx === 3 ? ` (|v| in ${b.ei_m[0]}–${b.ei_m[1]})` : ""}`;
      input.addEventListener("change", () => {
        const a = $(`wp-${k}-dlambda`).value, b = $(`wp-${k}-v`).value;
        const dl = Number(a), vv = Number(b);
        const ok = a.trim() !== "" && b.trim() !== "" && Number.isFinite(dl) && Number.isFinite(vv);
        input.classList.toggle("bad", !ok);
        if (ok) setWaypoint(k, dl, vv);
      });
      tr.insertCell().appendChild(input);
    }
  });
  $("btn-resolve").disabled = document.body.dataset.busy === "1";
}

const MARK_PX = 7;  // radius [px] of a draggable waypoint marker in the domain view

function renderDomains() {
  if (!state.describe) return;
  const shapes = [];
  const ann = [];
  for (const d of state.describe.domains) {
    const branches = d.safe ? [[d.ei_m[0], d.ei_m[1]], [-d.ei_m[1], -d.ei_m[0]]] : [d.ei_m];
    for (const [lo, hi] of branches) {
      shapes.push({type: "rect", x0: d.dlambda_m[0], x1: d.dlambda_m[1], y0: lo, y1: hi,
                   line: {color: "#8a94a6", width: 1}, fillcolor: "rgba(36,88,198,0.07)",
                   editable: false, layer: "below"});
      ann.push({x: 0.5 * (d.dlambda_m[0] + d.dlambda_m[1]), y: hi, text: d.name,
                showarrow: false, yanchor: "bottom", font: {size: 11, color: "#556"}});
    }
  }
  const traces = [];
  const scale = state.describe.domain_scale || 1;  // Table 1 grows above r_koz = 40 m
  const x0 = state.scenario.x0_roe_m;
  traces.push({x: [x0[1]], y: [0.5 * (x0[3] + x0[5])], mode: "markers+text", name: "x0",
               text: ["x0"], textposition: "bottom center",
               marker: {color: "#000", size: 11, symbol: "star"}});
  if (state.waypoints) {
    state.waypoints.waypoints.forEach((w, k) => {
      const v = 0.5 * (w.roe_m[3] + w.roe_m[5]);
      shapes.push({type: "circle", xsizemode: "pixel", ysizemode: "pixel",
                   xanchor: w.roe_m[1], yanchor: v, x0: -MARK_PX, x1: MARK_PX,
                   y0: -MARK_PX, y1: MARK_PX, editable: true, name: `wp${k}`,
                   fillcolor: BEHAVIOUR_COLOURS[k % BEHAVIOUR_COLOURS.length],
                   line: {color: "#000", width: 1}});
      ann.push({x: w.roe_m[1], y: v, text: `w${k}`, showarrow: false, xshift: 16,
                yshift: k % 2 ? -9 : 9, font: {size: 11}});  // neighbours in one box apart
    });
  }
  const layout = {title: {text: "waypoints in their domains (drag to move)", font: {size: 12}},
                  margin: {l: 50, r: 10, t: 30, b: 40}, shapes, annotations: ann,
                  xaxis: {title: {text: "δλ [m]"}, range: [-270 * scale, 270 * scale],
                          zeroline: false},
                  yaxis: {title: {text: "δe_y = δi_y [m]"}, range: [-80 * scale, 80 * scale],
                          zeroline: false},
                  showlegend: false};
  const el = $("plot-domains");
  Plotly.react(el, traces, layout, {displaylogo: false, responsive: true, displayModeBar: false,
                                    edits: {shapePosition: true}});
  if (!el.dataset.hooked) {
    el.dataset.hooked = "1";
    el.on("plotly_relayout", onDomainDrag);
  }
}

function onDomainDrag(ev) {
  if (!state.waypoints) return;
  const shapes = document.getElementById("plot-domains").layout.shapes;
  for (const key of Object.keys(ev)) {
    const m = /^shapes\[(\d+)\]\.(xanchor|yanchor|x0|y0)$/.exec(key);
    if (!m) continue;
    const s = shapes[Number(m[1])];
    const k = s && s.name && s.name.startsWith("wp") ? Number(s.name.slice(2)) : -1;
    if (k < 0) continue;
    setWaypoint(k, Number(s.xanchor), Number(s.yanchor));
    $("plot-domains").dataset.dragged = String(Number($("plot-domains").dataset.dragged || 0) + 1);
    return;
  }
}

// --- plots ----------------------------------------------------------------------------
function column(rows, i) { return rows.map((r) => r[i]); }

// The passive-safety keep-out zone: the safety report's (after a plan), else the scenario's
// ellipsoid, else its sphere r_koz_m; RTN semi-axes [m].
function kozAxes() {
  if (state.safety) return state.safety.keep_out.semi_axes_rtn_m;
  const sc = state.trajectory ? state.trajectory.scenario : state.scenario;
  return sc.koz_semi_axes_rtn_m || [sc.r_koz_m, sc.r_koz_m, sc.r_koz_m];
}

function kozLabel(ax) {
  return ax[0] === ax[1] && ax[1] === ax[2] ? `keep-out sphere r = ${fmt(ax[0])} m`
    : `keep-out ellipsoid R/T/N ${ax.map(fmt).join("/")} m`;
}

// The keep-out zone against range over time x = [t0, t1]: a sphere is one line; for an
// ellipsoid a range below its smallest semi-axis is inside and one above its largest is
// outside: both lines (the range plot and the closed-loop envelope).
function kozRangeLines(ax, x) {
  const lo = Math.min(...ax), hi = Math.max(...ax);
  const line = (y, name, dash) => ({x, y: [y, y], mode: "lines", name,
                                    line: {color: "#c62828", dash}});
  return lo === hi ? [line(lo, "keep-out", "solid")]
    : [line(lo, `keep-out, smallest semi-axis ${fmt(lo)} m`, "solid"),
       line(hi, `keep-out, largest semi-axis ${fmt(hi)} m`, "dot")];
}

function kozSurface(ax) {
  const n = 24, xs = [], ys = [], zs = [];
  for (let i = 0; i <= n; i++) {
    const th = Math.PI * i / n;
    const rx = [], ry = [], rz = [];
    for (let j = 0; j <= n; j++) {
      const ph = 2 * Math.PI * j / n;
      rx.push(ax[0] * Math.sin(th) * Math.cos(ph));
      ry.push(ax[1] * Math.sin(th) * Math.sin(ph));
      rz.push(ax[2] * Math.cos(th));
    }
    xs.push(rx); ys.push(ry); zs.push(rz);
  }
  return {type: "surface", x: xs, y: ys, z: zs, opacity: 0.35, showscale: false,
          colorscale: [[0, "#d33"], [1, "#d33"]], name: kozLabel(ax), hoverinfo: "name"};
}

// The keep-out section in the plane (ix, iy) (an ellipse; plotly draws the inscribed one),
// and the metrics' sphere r_koz_m dashed when an ellipsoid replaces it for safety.
function kozShapes(ax, ix, iy) {
  const shapes = [{type: "circle", x0: -ax[ix], x1: ax[ix], y0: -ax[iy], y1: ax[iy],
                   line: {color: "#d33"}, fillcolor: "rgba(221,51,51,0.15)"}];
  const r = (state.trajectory ? state.trajectory.scenario : state.scenario).r_koz_m;
  if (!(ax[0] === r && ax[1] === r && ax[2] === r)) {
    shapes.push({type: "circle", x0: -r, x1: r, y0: -r, y1: r,
                 line: {color: "#888", dash: "dot", width: 1}});
  }
  return shapes;
}

const LEGEND = {orientation: "h", x: 0, y: -0.22, yanchor: "top", font: {size: 10},
                bgcolor: "rgba(255,255,255,0.7)"};

// The keep-out zone's outline in a projection, as a legend entry (the filled shape is a
// layout shape, which a legend does not list).
function kozOutline(ax, ix, iy) {
  const th = Array.from({length: 65}, (_, k) => (2 * Math.PI * k) / 64);
  return {x: th.map((a) => ax[ix] * Math.cos(a)), y: th.map((a) => ax[iy] * Math.sin(a)),
          mode: "lines", name: `keep-out (${kozLabel(ax)})`, hoverinfo: "skip",
          line: {color: "#d33", width: 1}};
}

function renderPlots() {
  const t = state.trajectory, v = state.views;
  const ax = kozAxes();
  const nodes = t.rtn_m, dense = v.rtn_m;
  const wpn = v.waypoint_nodes.filter((j) => j < nodes.length);
  const wpts = wpn.map((j) => nodes[j]);
  const cfg = {displaylogo: false, responsive: true, displayModeBar: false};
  Plotly.react("plot-3d", [
    kozSurface(ax),
    {type: "scatter3d", mode: "lines", x: column(dense, 0), y: column(dense, 1), z: column(dense, 2),
     name: "trajectory", line: {color: "#2458c6", width: 4}},
    {type: "scatter3d", mode: "markers", x: column(nodes, 0), y: column(nodes, 1), z: column(nodes, 2),
     name: "nodes", marker: {size: 2, color: "#2458c6"}},
    {type: "scatter3d", mode: "markers", x: [nodes[0][0]], y: [nodes[0][1]], z: [nodes[0][2]],
     name: "start", marker: {size: 6, color: "#1f9d55"}},
    {type: "scatter3d", mode: "markers+text", x: column(wpts, 0), y: column(wpts, 1), z: column(wpts, 2),
     text: wpts.map((_, k) => `w${k}`), name: "waypoints", marker: {size: 6, color: "#d9822b", symbol: "diamond"}},
  ], {title: {text: `3-D RTN trajectory (${kozLabel(ax)})`, font: {size: 13}},
      margin: {l: 0, r: 0, t: 30, b: 0}, legend: {x: 0, y: 1},
      scene: {aspectmode: "data", xaxis: {title: {text: "R [m]"}}, yaxis: {title: {text: "T [m]"}},
              zaxis: {title: {text: "N [m]"}}}}, {...cfg, displayModeBar: true});
  for (const [id, title, ix, iy] of PROJECTIONS) {
    Plotly.react(id, [
      {x: column(dense, ix), y: column(dense, iy), mode: "lines", name: "trajectory",
       line: {color: "#2458c6", width: 1.5}},
      {x: [nodes[0][ix]], y: [nodes[0][iy]], mode: "markers", name: "start",
       marker: {color: "#1f9d55", size: 8}},
      {x: column(wpts, ix), y: column(wpts, iy), mode: "markers", name: "waypoints",
       marker: {color: "#d9822b", size: 9, symbol: "diamond", line: {color: "#000", width: 0.5}}},
      kozOutline(ax, ix, iy),
    ], {title: {text: title, font: {size: 12}}, margin: {l: 50, r: 10, t: 30, b: 80}, showlegend: true,
        legend: LEGEND, shapes: kozShapes(ax, ix, iy),
        xaxis: {title: {text: `${AXES[ix]} [m]`}},
        yaxis: {title: {text: `${AXES[iy]} [m]`}, scaleanchor: "x", scaleratio: 1}}, cfg);
  }
  renderFan(ax, dense, cfg);
  const range = (p) => Math.hypot(p[0], p[1], p[2]);
  const th = v.t_s.map((s) => s / 3600);
  const tn = t.t_s.map((s) => s / 3600);
  Plotly.react("plot-range", [
    {x: th, y: dense.map(range), mode: "lines", name: "range", line: {color: "#2458c6"}},
    {x: wpn.map((j) => tn[j]), y: wpts.map(range), mode: "markers", name: "waypoints",
     marker: {color: "#d9822b", size: 9, symbol: "diamond"}},
    ...kozRangeLines(ax, [th[0], th[th.length - 1]]),
  ], {title: {text: `range over time, ${kozLabel(ax)} (min margin ${fmt(t.metrics ? t.metrics.safety_margin_m : null)} m)`,
              font: {size: 12}},
      margin: {l: 50, r: 10, t: 30, b: 80}, showlegend: true, legend: LEGEND,
      xaxis: {title: {text: "time [h]"}}, yaxis: {title: {text: "range [m]"}, rangemode: "tozero"}}, cfg);
}

// The safety report's drift fan in the R-T plane: after each burn (grey; the worst red),
// from the final node, and each burn missed (dashed orange: reported, not guaranteed).
function renderFan(ax, dense, cfg) {
  const f = state.fan;
  const traces = [{x: column(dense, 1), y: column(dense, 0), mode: "lines", name: "trajectory",
                   line: {color: "rgba(36,88,198,0.45)", width: 1.2}}];
  let title = "drift fan: waiting for the safety report";
  if (f) {
    // the worst arc is the report's (closest approach on its full sampling)
    const wr = state.safety.worst_after_burn;
    const worst = f.kinds.findIndex((k, i) => k === wr.kind && f.nodes[i] === wr.node);
    for (const [kind, colour, dash, name] of [["after", "rgba(90,100,120,0.45)", "solid", "after a burn"],
                                              ["missed_burn", "rgba(217,130,43,0.6)", "dash", "burn missed"]]) {
      const fx = [], fy = [];
      f.rtn_m.forEach((arc, i) => {
        if (i === worst || (kind === "missed_burn") !== (f.kinds[i] === "missed_burn")) return;
        for (const p of arc) { fx.push(p[1]); fy.push(p[0]); }
        fx.push(null); fy.push(null);
      });
      traces.push({x: fx, y: fy, mode: "lines", name, line: {color: colour, width: 1, dash}});
    }
    if (worst >= 0) {
      const arc = f.rtn_m[worst];
      traces.push({x: column(arc, 1), y: column(arc, 0), mode: "lines",
                   name: `worst after a burn: node ${wr.node}, min range ${fmt(wr.min_range_m)} m, d = ${fmt(wr.min_distance_ratio)}`,
                   line: {color: "#c23b3b", width: 2.5}});
    }
    title = `drift fan of the safety report (${f.source === "truth" ? "J2 truth" : "linear model"}): ${fmt(state.safety.drift_orbits)} orbit(s) of free drift from every burn, R-T plane`;
  }
  Plotly.react("plot-fan", traces, {
    title: {text: title, font: {size: 12}},
    margin: {l: 50, r: 10, t: 30, b: 40}, showlegend: true,
    legend: {font: {size: 11}},
    shapes: kozShapes(ax, 1, 0),
    xaxis: {title: {text: "T [m]"}}, yaxis: {title: {text: "R [m]"}, scaleanchor: "x", scaleratio: 1}},
  cfg);
}

// --- export -----------------------------------------------------------------------------
function download(blob, name) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

async function exportAs(fmtName, part) {
  try {
    const [blob, name] = await api("/api/export", {trajectory: state.trajectory, format: fmtName,
                                                   part}, true);
    showError("");
    download(blob, name);
  } catch (e) { showError(e.message); }
}

// --- health, start ----------------------------------------------------------------------
async function pollHealth() {
  try {
    const h = await api("/api/health");
    const state_ = h.ready ? "server ok" : "server starting (loading the models)";
    $("health").textContent = `${state_} · ${h.version} · ${h.workers} worker(s) · ${h.in_flight} in flight`;
  } catch (e) { $("health").textContent = "server unreachable"; }
}

async function start() {
  const d = await api("/api/describe");
  state.describe = d;
  fillSelect("mission", ["", ...d.missions], d.scenario.mission || "");
  fillSelect("reasoning", d.stages.reasoners, "neural");
  fillSelect("waypointer", d.stages.waypointers, "neural");
  fillScenario(d.scenario);
  $("search").value = d.search_default;
  $("search").max = d.search_max;
  $("mc").value = d.mc_default;
  $("mc").max = d.mc_max;
  renderDescribe();
  $("koz-ellipsoid").addEventListener("change", kozInputs);
  for (const el of document.querySelectorAll("#scenario-panel input, #mission")) {
    if (el.type !== "file") el.addEventListener("change", describeScenario);
  }
  // any input the results depend on marks them out of date as soon as it changes
  for (const el of document.querySelectorAll(
    "#scenario-panel input, #scenario-panel select, #stages-panel input, #stages-panel select")) {
    el.addEventListener("input", markStale);
    el.addEventListener("change", markStale);
  }
  $("seq-select").addEventListener("change", renderTfRange);
  $("scenario-file").addEventListener("change", async (ev) => {
    const f = ev.target.files[0];
    if (!f) return;
    try {
      const sc = JSON.parse(await f.text());
      const dd = await api("/api/describe", {scenario: sc});
      fillScenario(dd.scenario);
      state.describe = dd;
      showError("");
      renderDescribe();
      markStale();
    } catch (e) { showError(e instanceof SyntaxError ? `scenario: not valid JSON (${e.message})` : e.message); }
  });
  $("btn-default").addEventListener("click", async () => {
    const dd = await api("/api/describe");
    fillScenario(dd.scenario);
    state.describe = dd;
    renderDescribe();
    markStale();
  });
  $("btn-intent-text").addEventListener("click", understandIntent);
  $("btn-intent-clear").addEventListener("click", clearIntentText);
  $("btn-plan").addEventListener("click", () => runPlan(false));
  $("btn-plan-seq").addEventListener("click", () => runPlan(true));
  $("btn-resolve").addEventListener("click", resolve);
  $("btn-png").addEventListener("click", () => {
    const id = $("png-view").value;
    Plotly.downloadImage(id, {format: "png", filename: id, width: 1000, height: 700});
  });
  pollHealth();
  setInterval(pollHealth, 5000);
  document.body.dataset.ready = "1";
}

start().catch((e) => showError(`console failed to start: ${e.message}`));
