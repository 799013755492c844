"""The studio in a real browser: headless Chromium (Debian's package) driven by Playwright.

One test walks the acceptance path: start ``flexjoint studio`` on a free port,
load the page, check the plots and verdict against the Python API, move a
weight parameter (typed into its control, and dragged with the mouse on the
Bode plot), measure the update time over ten changes (printed),
export the config and controller.json, re-run ``flexjoint design`` on the
exported config (same controller to 1e-9), and re-open the exported state from
the URL and from the config file.

``FLEXJOINT_STUDIO_SCREENSHOTS=DIR`` also writes the screenshots of the main
views (``docs/studio-*.png`` are made this way).

Skipped, with the reason, without panel, playwright or a chromium binary.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

#: Set by .ci/run: a missing browser or package is then a failure, not a skip.
REQUIRED = os.environ.get("FLEXJOINT_REQUIRE_BROWSER") == "1"
CHROMIUM = next(
    (p for p in (shutil.which("chromium"), "/usr/bin/chromium") if p and Path(p).exists()), None
)
if REQUIRED and CHROMIUM is None:
    raise RuntimeError("FLEXJOINT_REQUIRE_BROWSER=1 but no chromium binary")
if not REQUIRED:
    pytest.importorskip("panel", reason="the studio needs the optional extra flexjoint[studio]")
    pytest.importorskip("playwright.sync_api", reason="playwright (Python) not installed")
from playwright import sync_api  # noqa: E402

ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
ROOT = Path(__file__).resolve().parents[1]
#: Identical computations in two processes (the server limits BLAS to one thread,
#: the test process does not): agreement to well below any printed digit.
SAME_RTOL = 1e-7
#: Export -> `flexjoint design` must give the same controller (the acceptance bound).
EXPORT_RTOL = 1e-9

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="no chromium binary (apt-get install chromium)"),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    port = _free_port()
    log = tmp_path_factory.mktemp("studio") / "server.log"
    env = dict(
        os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")
    )
    with open(log, "w") as fh:
        proc = subprocess.Popen(
            [sys.executable, "-m", "flexjoint.cli", "studio", "--port", str(port), "--no-browser"],
            stdout=fh,
            stderr=subprocess.STDOUT,
            env=env,
        )
    url = f"http://localhost:{port}/"
    deadline = time.monotonic() + 120
    while True:  # a TCP connect, not a GET: each page request opens a session
        try:
            socket.create_connection(("127.0.0.1", port), timeout=2).close()
            break
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                pytest.fail(f"the studio server did not start:\n{log.read_text()[-3000:]}")
            time.sleep(0.5)
    _SERVER_PID[url] = proc.pid
    yield url
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            tempfile.mkdtemp(prefix="fj-chromium-"),
            executable_path=CHROMIUM,
            args=ARGS,
            headless=True,
            viewport={"width": 1500, "height": 1150},
            accept_downloads=True,
        )
        yield ctx
        ctx.close()


def _server_cpu(url: str) -> float | None:
    """CPU seconds (user + system) of the studio server so far (Linux ``/proc``)."""
    pid = _SERVER_PID.get(url)
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError, TypeError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


_SERVER_PID: dict[str, int] = {}


def _status(page) -> dict:
    return json.loads(page.locator("#fj-status").get_attribute("data-json"))


#: In the page: the status element's generation and stage, or ``null`` until they
#: are ``gen`` and one of ``stages`` (or "error"). The element's host is looked up
#: once through the shadow roots and kept: a query that walks every shadow root at
#: each poll loads the page's main thread and delays the rendering it measures.
_STATUS_IS = """([gen, stages]) => {
  function find(root) {
    const el = root.querySelector('#fj-status');
    if (el) return el;
    for (const n of root.querySelectorAll('*'))
      if (n.shadowRoot) { const f = find(n.shadowRoot); if (f) return f; }
    return null;
  }
  const host = window.__fjStatusHost;
  let el = host && host.isConnected ? host.querySelector('#fj-status') : null;
  if (!el) { el = find(document); if (!el) return null; window.__fjStatusHost = el.parentNode; }
  const g = el.getAttribute('data-gen'), s = el.getAttribute('data-stage');
  return g === String(gen) && (stages.includes(s) || s === 'error')
    ? el.getAttribute('data-json') : null;
}"""
#: Resolves once the page has painted what it holds (two animation frames, then a task).
_PAINTED = """() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(
  () => setTimeout(r, 0))))"""


def _wait(page, gen: int, stages: tuple[str, ...], timeout: float = 120.0) -> dict:
    """Wait (polled in the page at each animation frame) until generation ``gen``
    reaches one of ``stages``, then until the page has painted it; its status."""
    try:
        handle = page.wait_for_function(
            _STATUS_IS, arg=[gen, list(stages)], polling="raf", timeout=1e3 * timeout
        )
    except sync_api.TimeoutError:
        try:
            last = _status(page)
        except Exception:  # noqa: BLE001 - the status element itself is missing
            last = "none shown"
        pytest.fail(f"timeout waiting for generation {gen} {stages}; last status {last}")
    st = json.loads(handle.json_value())
    if st.get("stage") == "error":
        pytest.fail(f"the studio reported an error: {st.get('error', '')}")
    page.evaluate(_PAINTED)
    return st


def _source(page, name: str, column: str) -> np.ndarray:
    values = page.evaluate(
        """([name, column]) => {
            for (const doc of Bokeh.documents) {
                const m = doc.get_model_by_name(name);
                if (m) return Array.from(m.data[column], v => (v === null ? NaN : v));
            }
            return null;
        }""",
        [name, column],
    )
    assert values is not None, name
    return np.array(values, dtype=float)


#: Page coordinates of a handle and of the frequency ``x`` on its plot, from BokehJS's
#: views (the plot frame's scales and the canvas position).
_HANDLE_PIXELS = """([src, x]) => {
  function* walk(v) { yield v; if (v.children) for (const c of v.children()) yield* walk(c); }
  const roots = Bokeh.index.values ? [...Bokeh.index.values()] : Object.values(Bokeh.index);
  for (const r of roots) for (const v of walk(r)) {
    if (!v.frame || !v.renderer_views) continue;
    for (const rv of v.renderer_views.values()) {
      const ds = rv.model.data_source;
      if (ds && ds.name === src) {
        const fx = v.frame.x_scale, fy = v.frame.y_scale;
        const rect = v.canvas_view.el.getBoundingClientRect();
        return [rect.left + fx.compute(ds.data.x[0]), rect.top + fy.compute(ds.data.y[0]),
                rect.left + fx.compute(x)];
      }
    }
  }
  return null;
}"""


def _open(browser, url: str):
    page = browser.new_page()
    page.goto(url)
    page.locator("#fj-status").wait_for(timeout=120_000)
    return page


def _type(page, css: str, value: float) -> tuple[float, float]:
    """Type ``value`` into a control and commit it with Enter; the ``perf_counter``
    and epoch times of the Enter (where the change starts: the typing before it
    is the test's)."""
    box = page.locator(f".{css} input")
    box.fill(repr(value))
    t0, e0 = time.perf_counter(), time.time()
    box.press("Enter")
    return t0, e0


def _shot(page, name: str) -> None:
    out = os.environ.get("FLEXJOINT_STUDIO_SCREENSHOTS")
    if not out:
        return
    path = Path(out) / f"studio-{name}.png"
    time.sleep(2.0)  # the last update rendered
    page.screenshot(path=str(path), full_page=False)
    try:  # keep the PNGs small: a 256-colour palette
        from PIL import Image

        Image.open(path).convert("RGB").quantize(256).save(path, optimize=True)
    except ImportError:  # pragma: no cover
        pass


def _python_api(state):
    from flexjoint.design.job import design_velocity
    from flexjoint.lti import frequency_response
    from flexjoint.studio.compute import OMEGA
    from flexjoint.studio.state import design_config

    ld = design_velocity(design_config(state))
    return ld, np.abs(frequency_response(ld.loop.S, OMEGA))


def _zpk(rec: dict, loop: str) -> tuple[float, np.ndarray, np.ndarray]:
    z = rec[loop]["zpk"]
    roots = [np.sort_complex(np.array([complex(*r) for r in z[k]])) for k in ("zeros", "poles")]
    return float(z["gain"]), roots[0], roots[1]


def test_studio_in_the_browser(server, browser, tmp_path):
    from flexjoint.studio.state import default_state, state_from_toml

    page = _open(browser, server)
    st = _wait(page, 1, ("done",))
    # the page agrees with the Python API for the same settings
    state = default_state()
    ld, S = _python_api(state)
    assert_allclose(st["gamma"], ld.synthesis.gamma, rtol=SAME_RTOL)
    assert st["kc"] == ld.kc and st["verified"] and st["passed"] == ld.passed
    assert_allclose(_source(page, "S", "y"), S, rtol=SAME_RTOL)
    assert "all requirements met" in page.locator("#fj-verdict").inner_text()
    assert _source(page, "envelope", "Jl").size == st["envelope_samples"] == 256

    # move a weight parameter (omega1, the |W1|^-1 corner) by typing it
    S0, gamma0 = _source(page, "S", "y"), st["gamma"]
    _type(page, "fj-velocity-omega1", 1.5e-3)
    st = _wait(page, 2, ("done",))
    state = state.set("velocity.omega1", 1.5e-3)
    ld, S = _python_api(state)
    assert_allclose(st["gamma"], ld.synthesis.gamma, rtol=SAME_RTOL)
    assert abs(st["gamma"] - gamma0) > 1e-6  # the synthesis changed (gamma by 3e-5 here)
    S1 = _source(page, "S", "y")
    assert np.nanmax(np.abs(np.log(S1 / S0))) > 0.1  # the plot moved
    assert_allclose(S1, S, rtol=SAME_RTOL)
    assert st["passed"] == ld.passed
    handles = _source(page, "handles_S", "x")
    assert_allclose(handles, [1.5e-3], rtol=1e-12)

    # drag the corner with the mouse (Bokeh's point-draw tool on the |S| plot)
    for _attempt in range(3):  # a gesture can miss while the page is still re-laying out
        x0, y0, x1 = page.evaluate(_HANDLE_PIXELS, ["handles_S", 8e-4])
        page.mouse.move(x0, y0)
        page.mouse.down()
        for k in range(1, 11):
            page.mouse.move(x0 + (x1 - x0) * k / 10, y0)
        page.mouse.up()
        deadline = time.monotonic() + 10
        while _status(page)["gen"] < 3 and time.monotonic() < deadline:
            time.sleep(0.05)
        if _status(page)["gen"] >= 3:
            break
    st = _wait(page, 3, ("done",))
    dragged = float(page.locator(".fj-velocity-omega1 input").input_value())
    assert_allclose(dragged, 8e-4, rtol=0.02)  # to the pixel
    state = state.set("velocity.omega1", dragged)
    ld, S = _python_api(state)
    assert_allclose(st["gamma"], ld.synthesis.gamma, rtol=SAME_RTOL)
    assert_allclose(_source(page, "S", "y"), S, rtol=SAME_RTOL)
    assert_allclose(_source(page, "handles_S", "x"), [dragged], rtol=1e-12)

    # update time over ten changes of omega1 (each run to completion before the next):
    # the velocity loop shown (stage "velocity"), the robustness envelope shown (stage
    # "position": position loop + envelope, before the nested runs; stage "envelope" before
    # it: the envelope with the previous position controller), everything ("done")
    velocity_ms, envelope_shown_ms, done_ms, envelope_ms, server_ms = [], [], [], [], []
    cpu0, split, provisional_ms = _server_cpu(server), [], []
    stage_cpu: list[tuple[float, float]] = []  # server CPU during the velocity, position stages
    gen = 3
    for w1 in np.geomspace(2e-4, 2e-3, 10):
        gen += 1
        t0, e0 = _type(page, "fj-velocity-omega1", float(w1))
        st = _wait(page, gen, ("velocity", "envelope", "position", "done"))
        velocity_ms.append(1e3 * (time.perf_counter() - t0))
        if st["stage"] == "velocity":  # the split: input -> server, server, server -> page
            split.append(
                (
                    1e3 * (st["t_edit"] - e0),
                    1e3 * (st["t_status"] - st["t_edit"]),
                    1e3 * (time.time() - st["t_status"]),
                )
            )
        server_ms.append(st.get("velocity_ms", st["server_total_ms"]))
        st = _wait(page, gen, ("envelope", "position", "done"))
        provisional_ms.append(1e3 * (time.perf_counter() - t0))
        st = _wait(page, gen, ("position", "done"))
        envelope_shown_ms.append(1e3 * (time.perf_counter() - t0))
        st = _wait(page, gen, ("done",))
        done_ms.append(1e3 * (time.perf_counter() - t0))
        envelope_ms.append(st["envelope_ms"])
        stage_cpu.append((st["server_cpu_ms"], st["position_cpu_ms"]))
        assert st["envelope_samples"] >= 200
    cpu1 = _server_cpu(server)
    cpu = None if cpu0 is None or cpu1 is None else (cpu1 - cpu0) / 10
    # a baseline in this process, now: the velocity design alone (the machine's load varies)
    base, base_cpu = [], []
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        _python_api(state)
        base.append(1e3 * (time.perf_counter() - t0))
        base_cpu.append(1e3 * (time.process_time() - c0))
    print(
        f"\nbaseline: design_velocity + |S| in the test process median "
        f"{statistics.median(base):.0f} ms wall, {statistics.median(base_cpu):.0f} ms CPU "
        f"(load average {os.getloadavg()[0]:.1f}); velocity update / baseline = "
        f"{statistics.median(velocity_ms) / statistics.median(base):.2f}"
    )
    print(
        f"studio update (browser, measured under load): velocity loop synthesis + verification"
        f" + plots median {statistics.median(velocity_ms):.0f} ms "
        f"(min {min(velocity_ms):.0f}, max {max(velocity_ms):.0f}; on the server, input to "
        f"result: median {statistics.median(server_ms):.0f} ms); provisional envelope (new "
        f"velocity loop, previous position controller) shown median "
        f"{statistics.median(provisional_ms):.0f} ms after the change; exact envelope shown "
        f"median {statistics.median(envelope_shown_ms):.0f} ms after the change (its "
        f"computation, {st['envelope_samples']} samples, batch engine: median "
        f"{statistics.median(envelope_ms):.0f} ms); everything incl. the nested runs median "
        f"{statistics.median(done_ms):.0f} ms; server CPU per change (all stages) "
        + ("n/a" if cpu is None else f"{1e3 * cpu:.0f} ms")
    )
    vcpu = statistics.median(c[0] for c in stage_cpu)
    pcpu = statistics.median(c[1] for c in stage_cpu)
    print(
        f"server CPU per stage (medians, the server process during the stage): velocity "
        f"stage {vcpu:.0f} ms (design, plots, runs; / baseline CPU = "
        f"{vcpu / statistics.median(base_cpu):.2f}), position stage {pcpu:.0f} ms "
        f"(position loop, nested loop, envelope)"
    )
    if split:
        med = [statistics.median(x[i] for x in split) for i in range(3)]
        print(
            "velocity update split (medians): input to server {:.0f} ms, server (parse, "
            "design, plot data, until the status is written) {:.0f} ms, to the page and "
            "painted there {:.0f} ms".format(*med)
        )

    # a burst of inputs faster than the computation: the stale ones are dropped
    # (their generations never reach "done"), the last one is shown
    seen = set()
    for w1 in (5e-4, 6e-4, 7e-4):
        _type(page, "fj-velocity-omega1", w1)
        time.sleep(0.2)
        seen.add(_status(page)["gen"])
    state = state.set("velocity.omega1", 7e-4)
    ld, _ = _python_api(state)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        st = _status(page)
        if st["stage"] == "done" and st["gen"] > gen and st["gamma"] == st.get("gamma"):
            if abs(st["gamma"] / ld.synthesis.gamma - 1) < SAME_RTOL:
                break
        time.sleep(0.02)
    assert_allclose(st["gamma"], ld.synthesis.gamma, rtol=SAME_RTOL)
    assert st["gen"] >= gen + 2, (st, seen)  # at least two of the three arrived
    gen = st["gen"]
    _shot(page, "velocity")
    page.locator(".fj-focus .bk-btn", has_text="position").click()
    time.sleep(1.0)
    _shot(page, "position")

    # export: the config and controller.json
    page.locator(".bk-tab", has_text="files").click()
    with page.expect_download() as dl:
        page.get_by_text("download config (studio.toml)").click()
    cfg_path = tmp_path / "studio.toml"
    dl.value.save_as(cfg_path)
    with page.expect_download() as dl:
        page.get_by_text("export controller.json").click()
    studio_json = tmp_path / "studio-controller.json"
    dl.value.save_as(studio_json)
    with page.expect_download() as dl:
        page.get_by_text("export C header (velocity)").click()
    header = tmp_path / "flexjoint_velocity.h"
    dl.value.save_as(header)
    assert "flexjoint_velocity" in header.read_text()
    _shot(page, "files")
    exported = state_from_toml(cfg_path.read_text())
    assert exported.config == state.config

    # `flexjoint design` on the exported config gives the same controller
    out = tmp_path / "design"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "flexjoint.cli",
            "design",
            str(cfg_path),
            "--out",
            str(out),
            "--no-figures",
            "-q",
        ],
        capture_output=True,
        check=False,
        text=True,
        env=env,
        timeout=600,
    )
    assert run.returncode in (0, 1), run.stderr
    a = json.loads(studio_json.read_text())
    b = json.loads((out / "controller.json").read_text())
    for loop in ("velocity", "position"):
        (ka, za, pa), (kb, zb, pb) = _zpk(a, loop), _zpk(b, loop)
        assert_allclose(ka, kb, rtol=EXPORT_RTOL)
        assert_allclose(za, zb, rtol=EXPORT_RTOL, atol=EXPORT_RTOL)
        assert_allclose(pa, pb, rtol=EXPORT_RTOL, atol=EXPORT_RTOL)

    # re-open the shared URL: the same state and design
    url = page.url
    assert "?s=" in url
    again = _open(browser, url)
    st2 = _wait(again, 1, ("done",))
    assert st2["gamma"] == st["gamma"] and st2["position_kc"] == st["position_kc"]
    assert again.locator(".fj-velocity-omega1 input").input_value() == "0.0007"
    again.close()

    # re-open the exported config file in a fresh session
    fresh = _open(browser, server)
    _wait(fresh, 1, ("done",))
    fresh.locator(".bk-tab", has_text="files").click()
    fresh.locator("input[type=file]").set_input_files(str(cfg_path))
    st3 = _wait(fresh, 2, ("done",))
    assert st3["gamma"] == st["gamma"]
    fresh.close()
    page.close()
