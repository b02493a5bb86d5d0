"""The operator console in a real headless Chromium (Debian's chromium + chromium-driver,
driven by selenium): start `intentguide serve`, load the page, plan the default scenario,
change the intent, override the behaviour sequence, move a waypoint, re-solve; at each step
the numbers the page shows are checked against the API's own answer to the same request.
The decision stage's candidates table, the safety report (its guarantee sentence and drift
fan), the keep-out ellipsoid, the CCSDS exports and the closed-loop panel (`/api/simulate`)
are checked the same way.
Screenshots go to out/browser/*.png. Run with `make test-browser` (marker `browser`, not in
the default suite)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.browser

CHROMIUM = Path(os.environ.get("CHROMIUM", "/usr/bin/chromium"))
CHROMEDRIVER = Path(os.environ.get("CHROMEDRIVER", "/usr/bin/chromedriver"))
ROOT = Path(__file__).resolve().parents[2]
SHOTS = ROOT / "out" / "browser"
CHROME_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--window-size=1600,1300")
START_TIMEOUT_S = 240.0   # server start with the neural stages loading on a busy machine
PLAN_TIMEOUT_S = 240.0
REL = 2e-5                # the page shows 6 significant digits
EPOCH = "2026-12-15T12:00:00Z"
KOZ_AXES_M = (25.0, 45.0, 25.0)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server():
    httpx = pytest.importorskip("httpx")
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep
               + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-c", "from intentguide.cli import main; main()",
                             "serve", "--port", str(port), "--workers", "1"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + START_TIMEOUT_S
    while True:
        try:
            h = httpx.get(base + "/api/health", timeout=2)
            if h.status_code == 200 and h.json()["ready"]:  # the workers loaded the models
                break
        except httpx.TransportError:
            pass
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"server did not start: {proc.communicate()[0][-2000:]}")
        time.sleep(0.5)
    client = httpx.Client(base_url=base, timeout=PLAN_TIMEOUT_S)
    yield base, client
    client.close()
    proc.terminate()
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    # This test runs only when asked for (`-m browser`, `make test-browser`): a missing
    # browser is a failure, never a silent skip.
    if not (CHROMIUM.exists() and CHROMEDRIVER.exists()):
        pytest.fail(f"needs {CHROMIUM} and {CHROMEDRIVER} (make test-browser installs them)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for flag in CHROME_FLAGS:
        opts.add_argument(flag)
    opts.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    downloads = tmp_path_factory.mktemp("downloads")
    opts.add_experimental_option("prefs", {"download.default_directory": str(downloads),
                                           "download.prompt_for_download": False})
    drv = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=opts)
    drv.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow",
                                                        "downloadPath": str(downloads)})
    drv.downloads = downloads
    drv.set_script_timeout(PLAN_TIMEOUT_S)
    yield drv
    drv.quit()


# --- helpers ------------------------------------------------------------------------
def _wait(drv, cond, what: str, timeout: float = PLAN_TIMEOUT_S):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = drv.execute_script(cond)
        if v:
            return v
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def _click_and_wait(drv, element_id: str) -> None:
    """Click, then wait until the page finished the request it started (revision bumped)."""
    rev = int(drv.execute_script("return document.body.dataset.revision"))
    drv.find_element("id", element_id).click()
    _wait(drv, f"return Number(document.body.dataset.revision) > {rev} "
               "&& document.body.dataset.busy === '0'", f"{element_id} to finish")


def _error(drv) -> str:
    return drv.execute_script("const e = document.getElementById('error');"
                              "return e.hidden ? '' : e.textContent")


def _shot(drv, name: str) -> Path:
    """A screenshot of the whole page (the viewport grown to the page's height)."""
    SHOTS.mkdir(parents=True, exist_ok=True)
    for _ in range(3):  # the plots re-lay out after a resize, which can change the height
        height = int(drv.execute_script("return document.documentElement.scrollHeight"))
        drv.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
            "width": 1600, "height": height, "deviceScaleFactor": 1, "mobile": False})
        time.sleep(0.5)
    path = SHOTS / f"{name}.png"
    drv.save_screenshot(str(path))
    drv.execute_cdp_cmd("Emulation.clearDeviceMetricsOverride", {})
    assert path.stat().st_size > 10_000
    return path


def _state(drv, key: str):
    return drv.execute_script(f"return JSON.parse(JSON.stringify(window.consoleState.{key}))")


def _shown_budgets(drv) -> dict[str, float]:
    out = {}
    for key in ("fuel_mps", "time_s", "observation", "safety_margin_m", "reward"):
        out[key] = float(drv.find_element("id", f"budget-{key}").text)
    return out


def _same_numbers(shown: dict[str, float], metrics: dict) -> None:
    for key, v in shown.items():
        assert v == pytest.approx(metrics[key], rel=REL, abs=1e-9), (key, v, metrics[key])


def _check_page_against(drv, api: dict) -> None:
    """Budgets, timeline, plan, candidates (in the decision's order, the chosen one
    marked), verification and the safety report as the API answered them."""
    _same_numbers(_shown_budgets(drv), api["trajectory"]["metrics"])
    segs = drv.find_elements("css selector", "#timeline .seg")
    assert [int(s.get_attribute("data-steps")) for s in segs] == [
        w["steps"] for w in api["waypoints"]["waypoints"]]
    assert drv.find_element("id", "reason").text == api["plan"]["reasoning"]
    rows = drv.find_elements("css selector", "#candidates tbody tr")
    cands = api["candidates"]["candidates"]
    assert len(rows) == len(cands) == api["search"]
    order = [int(r.get_attribute("data-index")) for r in rows]
    assert order == api["decision"]["order"]
    for row, i in zip(rows, order, strict=True):
        cells = row.find_elements("css selector", "td")
        assert cells[1].text == str(cands[i]["rank"])
        assert cells[2].text == ", ".join(cands[i]["b_seq"])
        assert cells[4].text == cands[i]["status"]
        if cands[i]["metrics"]:
            assert float(cells[5].text) == pytest.approx(cands[i]["metrics"]["fuel_mps"],
                                                         rel=REL)
        assert (row.get_attribute("class") == "chosen") == (i == api["candidates"]["chosen"])
    passed = drv.find_element("id", "verification").get_attribute("data-passed")
    assert passed == str(api["verification"]["passed"]).lower()
    # the burn table: the burn plan's burns (scp.burns), node and magnitude
    burns = [r.find_elements("css selector", "td")
             for r in drv.find_elements("css selector", "#burns tbody tr")]
    assert [int(c[0].text) for c in burns] == [b["node"] for b in api["burns"]["burns"]]
    for c, b in zip(burns, api["burns"]["burns"], strict=True):
        assert float(c[5].text) == pytest.approx(b["dv_mps"], rel=1e-5)
    _check_safety(drv, api["safety"])


def _check_safety(drv, report: dict) -> None:
    """The safety panel shows the report's guarantee sentence; the fan has its arcs."""
    _wait(drv, "return document.getElementById('safety').dataset.guarantee !== ''",
          "the safety report", 60)
    assert drv.find_element("id", "guarantee").text == report["guarantee"]
    assert drv.find_element("id", "safety").get_attribute("data-guarantee") == \
        report["guarantee"]
    fan = _state(drv, "fan")
    assert len(fan["rtn_m"]) == len(report["entries"])
    assert _state(drv, "safety")["keep_out"] == report["keep_out"]
    names = drv.execute_script(
        "return document.getElementById('plot-fan').data.map((t) => t.name)")
    assert f"worst after a burn: node {report['worst_after_burn']['node']}," in " ".join(names)


def _type(drv, element_id: str, value: float) -> None:
    """Select the field's text, type the value, Tab out (fires the change event)."""
    from selenium.webdriver.common.keys import Keys

    field = drv.find_element("id", element_id)
    field.send_keys(Keys.CONTROL, "a")
    field.send_keys(f"{value}{Keys.TAB}")


def _drag_waypoint(drv, wps: dict) -> tuple[int, list[float]]:
    """Drag the first waypoint outside domain a (a wide box) 40 px to the right in the
    domain view; returns its index and its state before."""
    from selenium.webdriver.common.action_chains import ActionChains

    k = next(i for i, w in enumerate(wps["waypoints"]) if w["domain"] != "a")
    index = drv.execute_script(
        "return document.getElementById('plot-domains').layout.shapes"
        f".findIndex((s) => s.name === 'wp{k}')")
    shape = drv.find_element("css selector", f"#plot-domains path[data-index='{index}']")
    drv.execute_script("arguments[0].scrollIntoView({block: 'center'})", shape)
    dragged = int(drv.execute_script(
        "return Number(document.getElementById('plot-domains').dataset.dragged || 0)"))
    (ActionChains(drv).move_to_element(shape).click_and_hold().move_by_offset(10, 0)
     .move_by_offset(30, 0).release().perform())
    _wait(drv, "return Number(document.getElementById('plot-domains').dataset.dragged || 0)"
               f" > {dragged}", "the drag to reach the page", 10)
    return k, wps["waypoints"][k]["roe_m"]


def _type_and_describe(drv, element_id: str, value: float) -> None:
    """Type into a scenario field and wait for the page's /api/describe answer."""
    drv.execute_script("window.__described = window.consoleState.describeCount || 0")
    _type(drv, element_id, value)
    _wait(drv, "return (window.consoleState.describeCount || 0) > window.__described",
          f"the scenario check after editing {element_id}", 30)


def _downloaded(drv, name: str, timeout: float = 30.0) -> Path:
    """The file the browser saved as `name` in its download folder (complete)."""
    path = drv.downloads / name
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and not list(drv.downloads.glob("*.crdownload")):
            return path
        time.sleep(0.2)
    raise AssertionError(f"{name} was not downloaded (folder: "
                         f"{[p.name for p in drv.downloads.iterdir()]})")


def _plan_body(drv) -> dict:
    """The request the page sends for Plan, rebuilt from what the page shows."""
    return {"scenario": _state(drv, "scenario"), "intent": _state(drv, "intent"),
            "reasoning": drv.find_element("id", "reasoning").get_attribute("value"),
            "waypointer": drv.find_element("id", "waypointer").get_attribute("value"),
            "seed": int(drv.find_element("id", "seed").get_attribute("value")),
            "search": int(drv.find_element("id", "search").get_attribute("value")),
            "mc": int(drv.find_element("id", "mc").get_attribute("value"))}


def _drag_metric(drv, metric: str, to: int) -> None:
    """Drag an intent row onto row `to` (HTML5 drag and drop, dispatched as the browser
    does: chromedriver's mouse actions do not start native drags)."""
    drv.execute_script("""
        const items = [...document.querySelectorAll('#intent-list li')];
        const src = items.find((li) => li.dataset.metric === arguments[0]);
        const dst = items[arguments[1]];
        const dt = new DataTransfer();
        src.dispatchEvent(new DragEvent('dragstart', {bubbles: true, dataTransfer: dt}));
        dst.dispatchEvent(new DragEvent('dragover', {bubbles: true, cancelable: true,
                                                     dataTransfer: dt}));
        dst.dispatchEvent(new DragEvent('drop', {bubbles: true, cancelable: true,
                                                 dataTransfer: dt}));
        src.dispatchEvent(new DragEvent('dragend', {bubbles: true, dataTransfer: dt}));
    """, metric, to)


def _check_simulation(drv, api) -> None:
    """The closed-loop panel: fly the shown (converged) plan a few runs with re-planning and
    a missed burn, and check the summary and the range envelope against the API's answer to
    the same request (`/api/simulate`, the library's `sim.simulate`)."""
    from selenium.webdriver.support.ui import Select

    assert drv.find_element("id", "btn-simulate").is_enabled()
    for eid, value in (("sim-runs", "3"), ("sim-seed", "5"), ("sim-missed", "0")):
        box = drv.find_element("id", eid)
        box.clear()
        box.send_keys(value)
    Select(drv.find_element("id", "sim-replan")).select_by_value("every-burn")
    drv.find_element("id", "btn-simulate").click()
    _wait(drv, "return document.querySelector('#sim-summary table') !== null",
          "the closed-loop summary")
    assert _error(drv) == ""
    rows = {r.find_elements("css selector", "td")[0].text:
            r.find_elements("css selector", "td")[1].text
            for r in drv.find_elements("css selector", "#sim-summary tr")}
    ref = api.post("/api/simulate", json={
        "trajectory": _state(drv, "trajectory"), "runs": 3, "seed": 5,
        "replan": "every-burn", "missed_burn": 0}).json()
    s = ref["simulation"]
    assert rows["runs"] == "3 (seed 5, re-plan every-burn)"
    assert rows["keep-out entries"].startswith(f"{s['koz_entries']} runs")
    assert rows["in target domain"].startswith(f"{s['terminal_in_domain']} (")
    shown_min = float(rows["min true range"].split(" m")[0])
    assert shown_min == pytest.approx(s["min_range_m"]["min"], rel=REL)
    shown_dv = float(rows["delta-v"].split()[1])
    assert shown_dv == pytest.approx(s["dv_mps"]["median"], rel=REL)
    assert rows["re-solves"].startswith(f"{s['resolves']['total']}, "
                                        f"{s['resolve_failures']} failed")
    # the run seed is 64-bit: shown exactly (not rounded by a JavaScript number)
    assert ref["worst_run_seed"] == str(s["worst_run"]["seed"])
    assert rows["worst run"].startswith(f"{s['worst_run']['index']} (seed "
                                        f"{s['worst_run']['seed']})")
    assert rows["worst run"].endswith(f"--replay-seed {s['worst_run']['seed']})")
    plot = drv.execute_script(
        "const d = document.getElementById('plot-sim').data;"
        "return d.map(t => ({name: t.name || '', n: t.y.length, y0: t.y[0]}))")
    # the zone's range bounds: one line for a sphere; for this ellipsoid its smallest and
    # largest semi-axis (a range below the one is inside, above the other outside)
    koz = [t["y0"] for t in plot if t["name"].startswith("keep-out")]
    axes = ref["koz_semi_axes_rtn_m"]
    assert koz == sorted({min(axes), max(axes)}) and koz[0] == ref["r_koz_m"]
    median = next(t for t in plot if t["name"] == "median")
    assert median["n"] == len(ref["envelope"]["p50"]) > 10
    _shot(drv, "05b-closed-loop")


# --- the session --------------------------------------------------------------------
def test_console_session(server, browser):
    base, api = server
    drv = browser
    drv.get(base + "/")
    _wait(drv, "return document.body.dataset.ready === '1'", "the page to start", 60)
    assert drv.find_element("id", "x0-domain").text.startswith("x0 domain: b")
    assert drv.execute_script("return typeof Plotly") == "object"  # served locally
    _wait(drv, "return document.getElementById('health').textContent"
               ".startsWith('server ok')", "the health line (the server is ready)", 30)

    # 0. editing the scenario: x0's domain follows; a bad value is one line naming the field
    _type_and_describe(drv, "x0-1", 50.0)
    assert drv.find_element("id", "x0-domain").text.startswith("x0 lies in no domain")
    _type_and_describe(drv, "x0-1", 180.0)
    assert drv.find_element("id", "x0-domain").text.startswith("x0 domain: b")
    # a 100 m keep-out radius scales Table 1 by 2.5 (`scenario.domains`): the boxes and the
    # domain view grow with it, and the default x0 lies in none of them
    _type_and_describe(drv, "r_koz_m", 100.0)
    assert _state(drv, "describe")["domain_scale"] == 2.5
    assert drv.find_element("id", "x0-domain").text.startswith("x0 lies in no domain")
    assert drv.execute_script("return document.getElementById('plot-domains').layout"
                              ".xaxis.range") == [-675, 675]
    _shot(drv, "00-domains-scaled-rkoz-100m")
    _type_and_describe(drv, "r_koz_m", 30.0)
    assert _state(drv, "describe")["domain_scale"] == 1.0
    assert drv.find_element("id", "x0-domain").text.startswith("x0 domain: b")
    _type_and_describe(drv, "chief-e", 1.5)
    assert _error(drv).startswith("scenario.chief.e: ")
    _type_and_describe(drv, "chief-e", 0.0005581)
    assert _error(drv) == ""
    _type_and_describe(drv, "epoch_utc", EPOCH)  # absolute times for the CCSDS exports
    assert _state(drv, "scenario")["epoch_utc"] == EPOCH
    assert int(drv.find_element("id", "search").get_attribute("value")) == \
        _state(drv, "describe")["search_default"]

    # 1. plan the default scenario with the default (neural) stages
    _click_and_wait(drv, "btn-plan")
    assert _error(drv) == ""
    r1 = api.post("/api/plan", json=_plan_body(drv)).json()
    _check_page_against(drv, r1)
    assert _state(drv, "plan") == r1["plan"]
    _shot(drv, "01-plan-default")

    # 2. change the intent: drag "time" to the bottom, then move "fuel" to the top with
    # the buttons, plan again
    intent = _state(drv, "intent")
    _drag_metric(drv, "time", 3)
    intent = [m for m in intent if m != "time"] + ["time"]
    assert _state(drv, "intent") == intent
    k = intent.index("fuel")
    for _ in range(k):
        drv.find_element("css selector", "#intent-list li[data-metric=fuel] button.up").click()
    new_intent = ["fuel"] + [m for m in intent if m != "fuel"]
    shown = [li.get_attribute("data-metric")
             for li in drv.find_elements("css selector", "#intent-list li")]
    assert shown == new_intent != intent
    _click_and_wait(drv, "btn-plan")
    assert _error(drv) == ""
    assert _state(drv, "candidates")["intent"] == new_intent
    r2 = api.post("/api/plan", json=_plan_body(drv)).json()
    assert r2["candidates"]["intent"] == new_intent
    _check_page_against(drv, r2)
    _shot(drv, "02-intent-fuel-first")

    # 2b. adopt another row of the candidates table: the operator's plan is that candidate
    cands = r2["candidates"]["candidates"]
    row = next(r for r in drv.find_elements("css selector", "#candidates tbody tr")
               if r.find_elements("css selector", "button.adopt")
               and cands[int(r.get_attribute("data-index"))]["status"] == "converged")
    pick_c = cands[int(row.get_attribute("data-index"))]
    drv.execute_script("window.__rev = document.body.dataset.revision")
    row.find_element("css selector", "button.adopt").click()
    _wait(drv, "return document.body.dataset.revision !== window.__rev", "the adopted plan")
    assert _error(drv) == ""
    adopted = _state(drv, "plan")
    assert (adopted["b_seq"], adopted["tf_s"], adopted["source"]) == (
        pick_c["b_seq"], pick_c["tf_s"], "operator")
    assert _state(drv, "trajectory")["metrics"]["fuel_mps"] == pytest.approx(
        pick_c["metrics"]["fuel_mps"], rel=1e-6)  # the same plan as the candidate evaluated

    # 3. a keep-out ellipsoid and a 2-orbit drift horizon; override the behaviour
    # sequence with another admissible one
    drv.execute_script("window.__described = window.consoleState.describeCount || 0")
    drv.find_element("id", "koz-ellipsoid").click()
    _wait(drv, "return (window.consoleState.describeCount || 0) > window.__described",
          "the scenario check after choosing the ellipsoid", 30)
    for i, a in enumerate(KOZ_AXES_M):
        _type_and_describe(drv, f"koz-{i}", a)
    _type_and_describe(drv, "drift_orbits", 2.0)
    assert _error(drv) == ""
    assert _state(drv, "scenario")["koz_semi_axes_rtn_m"] == list(KOZ_AXES_M)
    seqs = _state(drv, "describe")["sequences"]
    current = _state(drv, "plan")["b_seq"]
    pick = next(i for i, s in enumerate(seqs) if s["b_seq"] != current)
    from selenium.webdriver.support.ui import Select

    Select(drv.find_element("id", "seq-select")).select_by_value(str(pick))
    # the operator's time of flight, in steps, inside the sequence's admissible range
    dt = _state(drv, "scenario")["dt_s"]
    lo_n, hi_n = (round(seqs[pick][k] / dt) for k in ("tf_min_s", "tf_max_s"))
    n_steps = (lo_n + hi_n) // 2 + (1 if (lo_n + hi_n) // 2 < hi_n else 0)
    assert f"{lo_n}–{hi_n} steps" in drv.find_element("id", "tf-range").text
    _type(drv, "tf-steps", n_steps)
    _click_and_wait(drv, "btn-plan-seq")
    assert _error(drv) == ""
    plan3 = _state(drv, "plan")
    assert plan3["b_seq"] == seqs[pick]["b_seq"] and plan3["source"] == "operator"
    assert plan3["tf_s"] == n_steps * dt
    r3 = api.post("/api/plan", json={**_plan_body(drv), "plan": plan3}).json()
    _check_page_against(drv, r3)
    assert r3["safety"]["keep_out"]["semi_axes_rtn_m"] == list(KOZ_AXES_M)
    assert r3["safety"]["drift_orbits"] == 2.0
    assert "for 2 orbits of free drift" in drv.find_element("id", "guarantee").text
    _shot(drv, "03-override-sequence")

    # 4. move waypoint 0 inside its domain (and see an out-of-domain value clamped)
    wps = _state(drv, "waypoints")
    dom = wps["waypoints"][0]["domain"]
    box = next(d for d in _state(drv, "describe")["domains"] if d["name"] == dom)
    lo, hi = box["dlambda_m"]
    target = lo + 0.25 * (hi - lo)
    _type(drv, "wp-0-dlambda", hi + 1000.0)  # outside: clamped to the box edge
    assert float(drv.find_element("id", "wp-0-dlambda").get_attribute("value")) == hi
    _type(drv, "wp-0-dlambda", target)
    moved = _state(drv, "waypoints")
    assert moved["waypoints"][0]["roe_m"][1] == pytest.approx(target)
    assert moved["source"] == "operator"
    # ... and drag another waypoint with the mouse in the domain view
    k, before = _drag_waypoint(drv, moved)
    moved = _state(drv, "waypoints")
    after = moved["waypoints"][k]["roe_m"]
    assert after[1] != pytest.approx(before[1])
    wbox = next(d for d in _state(drv, "describe")["domains"]
                if d["name"] == moved["waypoints"][k]["domain"])
    assert wbox["dlambda_m"][0] <= after[1] <= wbox["dlambda_m"][1]
    assert after[3] == after[5]
    _click_and_wait(drv, "btn-resolve")
    _wait(drv, "return document.getElementById('verification').dataset.passed !== ''",
          "the verification of the re-solve")
    assert _error(drv) == ""
    traj = _state(drv, "trajectory")
    assert traj["waypoints"]["waypoints"][0]["roe_m"][1] == pytest.approx(target)
    r4 = api.post("/api/solve", json={"scenario": _state(drv, "scenario"),
                                      "plan": _state(drv, "plan"),
                                      "waypoints": moved}).json()
    _same_numbers(_shown_budgets(drv), r4["trajectory"]["metrics"])
    body = _plan_body(drv)
    s4 = api.post("/api/safety", json={"trajectory": r4["trajectory"], "mc": body["mc"],
                                       "seed": body["seed"]}).json()
    _check_safety(drv, s4["safety"])
    assert drv.find_elements("css selector", "#candidates tbody tr td")[0].get_attribute(
        "colspan") == "11"  # an operator re-solve evaluates no candidates
    ver = api.post("/api/verify", json={"trajectory": r4["trajectory"]}).json()
    assert drv.find_element("id", "verification").get_attribute("data-passed") == str(
        ver["passed"]).lower()
    latency = float(drv.find_element("id", "latency").get_attribute("data-seconds"))
    assert latency > 0 and "re-solve" in drv.find_element("id", "latency").text
    path = _shot(drv, "04-waypoint-moved-resolved")
    (SHOTS / "latency.json").write_text(json.dumps({"resolve_round_trip_s": latency}))
    assert path.exists()
    # 5. export: the trajectory as JSON (what the page holds), CCSDS OEM (parsed by the
    # `oem` package; its epochs span the plan from the typed epoch) and OPM, a view as PNG
    drv.find_element("id", "btn-export-json").click()
    saved = _downloaded(drv, "trajectory.json")
    assert json.loads(saved.read_text()) == traj
    from astropy.time import Time
    from oem import OrbitEphemerisMessage

    for button, name in (("btn-export-oem", "trajectory.oem"),
                         ("btn-export-oem-chief", "trajectory.chief.oem")):
        drv.find_element("id", button).click()
        states = [st for seg in OrbitEphemerisMessage.open(_downloaded(drv, name)).segments
                  for st in seg.states]
        t0 = Time(EPOCH.rstrip("Z"), scale="utc")
        assert (states[0].epoch - t0).sec == pytest.approx(0.0, abs=1e-5)
        assert (states[-1].epoch - t0).sec == pytest.approx(traj["t_s"][-1], abs=1e-5)
    drv.find_element("id", "btn-export-opm").click()
    assert "CCSDS_OPM_VERS" in _downloaded(drv, "trajectory.opm").read_text()
    drv.find_element("id", "btn-export-csv-burns").click()
    assert _downloaded(drv, "trajectory.burns.csv").stat().st_size > 0
    assert _error(drv) == ""
    _shot(drv, "05-exported")
    _check_simulation(drv, api)
    Select(drv.find_element("id", "png-view")).select_by_value("plot-rt")
    drv.find_element("id", "btn-png").click()
    assert _downloaded(drv, "plot-rt.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # 6. the views have legends; the waypoint numbers fit their fields; a changed input
    # marks every result out of date at once
    for pid in ("plot-rt", "plot-nt", "plot-rn", "plot-range"):
        assert drv.execute_script(f"return document.getElementById('{pid}').layout.showlegend")
    names = drv.execute_script("return document.getElementById('plot-rt').data.map(t => t.name)")
    assert any(n.startswith("keep-out") for n in names) and "waypoints" in names
    # the range plot's zone: the ellipsoid in force (smallest and largest semi-axis), not
    # the scenario's sphere r_koz_m
    koz = drv.execute_script(
        "return document.getElementById('plot-range').data"
        ".filter(t => (t.name || '').startsWith('keep-out')).map(t => t.y[0])")
    axes = _state(drv, "safety")["keep_out"]["semi_axes_rtn_m"]
    assert koz == sorted({min(axes), max(axes)})
    clipped = drv.execute_script(
        "return [...document.querySelectorAll('#wp-table input')]"
        ".filter(e => e.scrollWidth > e.clientWidth).map(e => e.id)")
    assert clipped == []
    assert drv.find_element("id", "stale").get_attribute("hidden") is not None
    _type(drv, "seed", 3)
    assert _state(drv, "stale") is True
    assert drv.find_element("id", "stale").is_displayed()
    _shot(drv, "06-inputs-changed-out-of-date")
    severe = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"
              and "status of 422" not in e["message"]]  # the bad value typed in step 0
    assert severe == [], severe

