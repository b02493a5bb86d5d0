// The closed-loop panel: POST /api/simulate with the current (converged) trajectory; the
// summary (keep-out entries, target domain, delta-v, re-solves, worst run) and the true
// range envelope over time against the keep-out radius. Uses console.js's state, api(),
// fmt(), kozRangeLines() and showError().
"use strict";

(function () {
  const el = (id) => document.getElementById(id);

  function canSimulate() {
    return !!(state.trajectory && state.trajectory.status === "converged");
  }

  function missedBurn() {
    const v = el("sim-missed").value.trim();
    if (v === "" || v === "none") return null;
    if (v === "random") return "random";
    return Number.isInteger(Number(v)) ? Number(v) : v;   // the server names a bad value
  }

  function renderSummary(s, worstSeed) {
    const r = s.rates, dv = s.dv_mps, rs = s.resolve_s, w = s.worst_run;
    const pct = (x) => `${fmt(100 * x)} %`;
    el("sim-summary").innerHTML = "";
    const rows = [
      ["runs", `${s.runs} (seed ${s.seed}, re-plan ${s.replan})`],
      ["keep-out entries", `${s.koz_entries} runs (95 % CI ${pct(r.koz_entry.ci[0])}–${pct(r.koz_entry.ci[1])})`],
      ["in target domain", `${s.terminal_in_domain} (${pct(r.terminal_in_domain.p)}, CI ${pct(r.terminal_in_domain.ci[0])}–${pct(r.terminal_in_domain.ci[1])})`],
      ["min true range", `${fmt(s.min_range_m.min)} m (median ${fmt(s.min_range_m.median)} m)`],
      ["delta-v", `median ${fmt(dv.median)} m/s, p95 ${fmt(dv.p95)} (nominal ${fmt(dv.nominal)})`],
      ["re-solves", rs.median === null ? "none (open loop)"
        : `${s.resolves.total}, ${s.resolve_failures} failed, median ${fmt(1e3 * rs.median)} ms`],
      ["worst run", `${w.index} (seed ${worstSeed}): ${fmt(w.min_range_m)} m`
        + ` (replay: simulate PLANDIR --replay-seed ${worstSeed})`],
    ];
    const table = document.createElement("table");
    for (const [k, v] of rows) {
      const tr = table.insertRow();
      tr.insertCell().textContent = k;
      tr.insertCell().textContent = v;
    }
    el("sim-summary").appendChild(table);
  }

  function renderEnvelope(r) {
    const e = r.envelope;
    const band = (lo, hi, name, alpha) => [
      {x: e.t_h, y: e[lo], mode: "lines", line: {width: 0}, showlegend: false, hoverinfo: "skip"},
      {x: e.t_h, y: e[hi], mode: "lines", line: {width: 0}, fill: "tonexty",
       fillcolor: `rgba(36, 88, 198, ${alpha})`, name}];
    Plotly.react("plot-sim", [
      ...band("p0", "p100", "min–max", 0.15), ...band("p5", "p95", "5–95 %", 0.35),
      {x: e.t_h, y: e.p50, mode: "lines", name: "median", line: {color: "#2458c6"}},
      {x: r.nominal.t_h, y: r.nominal.range_m, mode: "lines", name: "nominal (linear)",
       line: {color: "black", dash: "dash", width: 1}},
      ...kozRangeLines(r.koz_semi_axes_rtn_m, [e.t_h[0], e.t_h[e.t_h.length - 1]]),
    ], {title: {text: `closed loop: true range of ${r.simulation.runs} runs`, font: {size: 13}},
        xaxis: {title: {text: "time [h]"}}, yaxis: {title: {text: "range [m]"}, rangemode: "tozero"},
        margin: {t: 40, r: 10}},
       {displaylogo: false, responsive: true, displayModeBar: false});
  }

  async function runSimulation() {
    const btn = el("btn-simulate");
    btn.disabled = true;
    el("sim-summary").textContent = "running…";
    try {
      const r = await api("/api/simulate", {
        trajectory: state.trajectory, runs: Number(el("sim-runs").value),
        seed: Number(el("sim-seed").value), replan: el("sim-replan").value,
        missed_burn: missedBurn()});
      showError("");
      renderSummary(r.simulation, r.worst_run_seed);
      renderEnvelope(r);
    } catch (e) {
      el("sim-summary").textContent = "–";
      showError(e.message);
    } finally {
      btn.disabled = !canSimulate();
    }
  }

  el("btn-simulate").addEventListener("click", runSimulation);
  // enable the button whenever the console shows a new trajectory (console.js bumps
  // body[data-revision] after every update)
  new MutationObserver(() => { el("btn-simulate").disabled = !canSimulate(); })
    .observe(document.body, {attributes: true, attributeFilter: ["data-revision", "data-busy"]});
})();
