"""The studio's Panel (Bokeh) application: controls, live plots, verdicts, files.

:class:`StudioApp` holds one session's :class:`~flexjoint.studio.state.StudioState`.
Every edit (a control, a dragged corner on the Bode plot, an uploaded config)
makes a new state, writes it to the page's URL (``?s=...``) and submits the
computation to a single-worker executor with a generation number; the worker
runs :func:`~flexjoint.studio.compute.compute_velocity` (on one BLAS thread,
:mod:`.blas`), then :func:`~flexjoint.studio.compute.compute_position` (the
position loop and the robustness envelope), then
:func:`~flexjoint.studio.compute.compute_nested` (the nested runs), polling the
generation so a newer input cancels a stale run, and hands each stage's result back to the
Bokeh document on its own thread (``add_next_tick_callback``). The UI thread
only copies arrays into the figures' data sources, and sends only the columns
that changed (the frequency grid, the loci, an unchanged corner stay on the page).

The page carries a status element (``#fj-status``) with the generation, the
stage, the timings and the key numbers as data attributes, for scripts and the
browser test.
"""

from __future__ import annotations

import html
import io
import json
import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import panel as pn
from bokeh.models import ColumnDataSource
from panel.io import hold

from ..errors import FlexjointError
from . import blas, compute, exports
from .figures import _finite, _put, _thin, build_figures, fit_range, legend_html
from .state import CONTROLS, StudioState, decode_state, design_config, encode_state, to_explicit

__all__ = ["StudioApp", "serve"]

_AUTO_TIP = "The automatic designer (specs -> weights, no hand tuning) is not available yet."

#: Pause (s) between handing stage 1 to the page and starting stage 2, so the
#: server's event loop sends the update without competing with stage 2 for the GIL.
STAGE_PAUSE = 0.05


class StudioApp:
    """One studio session: its state, widgets, figures and worker.

    Parameters
    ----------
    state : StudioState
        The state to start from.
    sync_url : bool
        Write the state into the page's URL after every edit (server sessions).
    start : bool
        Compute the state now.

    Examples
    --------
    >>> from flexjoint.studio.state import default_state
    >>> app = StudioApp(default_state(), sync_url=False, start=False)
    >>> sorted(app.sources)[:3]
    ['S', 'T', 'bounds_S']
    """

    def __init__(self, state: StudioState, *, sync_url: bool = True, start: bool = True) -> None:
        self.state = state
        self.gen = 0
        self.sync_url = sync_url
        self.doc = pn.state.curdoc
        self.worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fj-studio")
        self.files = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fj-files")
        self.velocity: compute.VelocityResult | None = None
        self.position: compute.PositionResult | None = None
        self._last_position: compute.PositionResult | None = None
        self.provisional: compute.Envelope | None = None
        self.nested: compute.NestedResult | None = None
        self._syncing = False
        self._vms = math.nan
        self._pms = math.nan
        self._edit_t = math.nan
        self._validated: tuple[StudioState, Any] | None = None
        self._lock = threading.Lock()
        self.sources: dict[str, ColumnDataSource] = {}
        self.status = pn.pane.HTML("", sizing_mode="stretch_width")
        self.progress = pn.indicators.Progress(active=False, value=-1, width=160, height=12)
        self.message = pn.pane.Alert("", alert_type="light", visible=False)
        self.verdict = pn.pane.HTML("", sizing_mode="stretch_width")
        self.table = pn.pane.HTML("", sizing_mode="stretch_width")
        self.derived = {lp: pn.pane.HTML("", sizing_mode="stretch_width") for lp in _LOOPS}
        self.loop_tabs = {lp: pn.Column(sizing_mode="stretch_width") for lp in _LOOPS}
        self.figures = self._figures()
        self.focus = pn.widgets.RadioButtonGroup(
            label="loop",
            options=list(_LOOPS),
            value=state.get("view.focus", "velocity"),
            css_classes=["fj-focus"],
        )
        self.focus.param.watch(lambda ev: self.edit("view.focus", ev.new), "value")
        self.layout = self._layout()
        for lp in _LOOPS:
            self._rebuild_loop(lp)
        if start:
            self.submit()

    # ------------------------------------------------------------------ layout
    def _layout(self) -> pn.viewable.Viewable:
        upload = pn.widgets.FileInput(accept=".toml", label="open config")
        upload.param.watch(self._upload, "value")
        auto = pn.widgets.Button(label="auto", disabled=True, description=_AUTO_TIP)
        fs = pn.widgets.FloatInput(label="fs for the C header (Hz)", value=4000.0, start=1.0)
        self.fs = fs
        report_btn = pn.widgets.Button(label="report")
        self.report_file = pn.widgets.FileDownload(
            filename="report.html", label="download report.html", visible=False
        )
        report_btn.on_click(self._make_report)
        files = pn.Column(
            pn.pane.Markdown(
                "The page's URL holds the whole state: copy it to share the design. "
                "The config file is a design config: `flexjoint design studio.toml` "
                "gives the same controller."
            ),
            pn.widgets.FileDownload(
                callback=lambda: io.BytesIO(exports.config_bytes(self.state)),
                filename="studio.toml",
                label="download config (studio.toml)",
            ),
            upload,
            pn.widgets.FileDownload(
                callback=lambda: io.BytesIO(
                    blas.with_default_threads(lambda: exports.controller_bytes(self._design()))
                ),
                filename="controller.json",
                label="export controller.json",
            ),
            fs,
            *(
                pn.widgets.FileDownload(
                    callback=lambda lp=lp: io.BytesIO(
                        blas.with_default_threads(
                            lambda: exports.c_header_bytes(self._design(), lp, float(fs.value))
                        )
                    ),
                    filename=f"flexjoint_{lp}.h",
                    label=f"export C header ({lp})",
                )
                for lp in _LOOPS
            ),
            report_btn,
            self.report_file,
            auto,
        )
        sim = pn.Column(
            *(
                self._number(p)
                for p in (
                    "simulation.torque_limit",
                    "simulation.amplitude",
                    "view.velocity_step",
                    "view.velocity_load",
                    "view.load_step",
                    "view.samples",
                )
            ),
            self._choice("solver.name", ["central", "lmi", "riccati"]),
            self._number("solver.relax"),
        )
        tabs = pn.Tabs(
            ("velocity", self.loop_tabs["velocity"]),
            ("position", self.loop_tabs["position"]),
            ("simulation", sim),
            ("files", files),
            dynamic=False,
        )

        def f(name: str) -> pn.viewable.Viewable:  # a figure and its legend under it
            html_ = legend_html(name)
            if not html_:
                return self.figures[name]
            return pn.Column(
                self.figures[name], pn.pane.HTML(html_, margin=(0, 10)), sizing_mode="stretch_width"
            )

        plots = pn.Column(
            pn.Row(self.focus, self.progress, self.status, sizing_mode="stretch_width"),
            self.message,
            self.verdict,
            pn.Row(f("S"), f("T"), f("nichols"), sizing_mode="stretch_width"),
            pn.Row(f("step"), f("load"), sizing_mode="stretch_width"),
            pn.Row(f("env_os"), f("env_tr"), sizing_mode="stretch_width"),
            self.table,
            sizing_mode="stretch_width",
        )
        return pn.Row(
            pn.Column(pn.pane.Markdown("## flexjoint studio"), tabs, width=360),
            plots,
            sizing_mode="stretch_width",
        )

    def _number(self, path: str) -> pn.widgets.Widget:
        ctl = CONTROLS[path]
        value = self.state.get(path)
        cls = pn.widgets.IntInput if ctl.integer else pn.widgets.FloatInput
        w = cls(label=ctl.label, value=value, start=ctl.lo, end=ctl.hi, css_classes=[_css(path)])
        w.param.watch(lambda ev, p=path: self.edit(p, ev.new), "value")
        return _now(w)

    def _choice(self, path: str, options: list[str]) -> pn.widgets.Widget:
        w = pn.widgets.Select(
            label=path.split(".")[-1], options=options, value=self.state.get(path)
        )
        w.param.watch(lambda ev, p=path: self.edit(p, ev.new), "value")
        return _now(w)

    def _text(self, path: str) -> pn.widgets.Widget:
        w = pn.widgets.TextInput(
            label=path.split(".", 1)[1],
            value=str(self.state.get(path, "")),
            css_classes=[_css(path)],
        )
        w.param.watch(lambda ev, p=path: self.edit(p, ev.new or None), "value")
        return _now(w)

    def _check(self, path: str, label: str) -> pn.widgets.Widget:
        w = pn.widgets.Checkbox(label=label, value=bool(self.state.get(path, False)))
        w.param.watch(lambda ev, p=path: self.edit(p, ev.new), "value")
        return _now(w)

    def _rebuild_loop(self, loop: str) -> None:
        """The controls of one loop for its mode (parameters or explicit weights)."""
        s = self.state
        items: list[Any] = []
        if s.mode(loop) == "from_specs":
            items.append(pn.pane.Markdown("**weights from specs** (drag the corners on |S|, |T|)"))
            for key in (
                "specs.overshoot",
                "specs.rise_time",
                "specs.settling_time",
                "specs.ramp_error",
                "omega1",
                "omega3",
                "lam_factor",
            ):
                items.append(self._number(f"{loop}.{key}"))
            btn = pn.widgets.Button(label="edit the weights (W2 shape) as transfer functions")
            btn.on_click(lambda _ev, lp=loop: self._explicit(lp))
            items.append(btn)
        else:
            items.append(pn.pane.Markdown("**explicit weights** (factored transfer functions)"))
            for key in ("W1", "W2", "W3", "WS", "WT"):
                items.append(self._text(f"{loop}.{key}"))
            items.append(self._number(f"{loop}.lambda"))
        items.append(self.derived[loop])
        items.append(pn.pane.Markdown("**post-processing** (steps 1-4)"))
        items.append(self._check(f"{loop}.post.integrator", "integrator (step 2)"))
        for key in ("post.remove_pairs_below", "post.fast_pole", "post.cancel_rtol", "post.kc"):
            items.append(self._number(f"{loop}.{key}"))
        search = pn.widgets.Checkbox(
            label="search Kc (largest meeting the requirements; slow)",
            value=s.get(f"{loop}.post.kc_search") is not None,
        )
        search.param.watch(lambda ev, lp=loop: self._kc_search(lp, ev.new), "value")
        items.append(search)
        items.append(pn.pane.Markdown("**requirements**"))
        for key in ("overshoot_max", "rise_time_max", "settling_time_max"):
            items.append(self._number(f"{loop}.requirements.{key}"))
        self.loop_tabs[loop].objects = items

    # ------------------------------------------------------------------ figures
    def _figures(self) -> dict[str, Any]:
        figs = build_figures(self.sources, self._dragged)
        return {k: pn.pane.Bokeh(v, sizing_mode="stretch_width") for k, v in figs.items()}

    # ------------------------------------------------------------------ edits
    def edit(self, path: str, value: Any) -> None:
        """Apply one edit: validate, store, write the URL, recompute."""
        if self._syncing:
            return
        self._edit_t = time.time()  # when the input reached the server (epoch, for the test)
        try:
            new = self.state.set(path, value)
            self._validated = (new, design_config(new))  # reused by the computation
        except FlexjointError as exc:
            self._say(f"not applied: {exc}", "danger")
            return
        self._set_state(new)

    def _set_state(self, new: StudioState, rebuild: bool = False) -> None:
        focus_only = new.config == self.state.config and new.view.get(
            "focus"
        ) != self.state.view.get("focus")
        self.state = new
        with hold(self.doc):  # the worker first, then the page's updates in one message
            if not focus_only:
                self.submit()
            self._say("", "light")
            if self.sync_url and pn.state.location is not None:
                pn.state.location.update_query(s=encode_state(new))
            if rebuild:
                self._syncing = True
                try:
                    for lp in _LOOPS:
                        self._rebuild_loop(lp)
                    self.focus.value = new.get("view.focus", "velocity")
                finally:
                    self._syncing = False
            if focus_only:
                self._draw()

    def _explicit(self, loop: str) -> None:
        self._set_state(to_explicit(self.state, loop), rebuild=True)

    def _kc_search(self, loop: str, on: bool) -> None:
        self.edit(f"{loop}.post.kc_search", {} if on else None)

    def _dragged(self, _attr: str, _old: Any, new: dict[str, list[Any]]) -> None:
        """A corner was dragged on the Bode plot: its frequency becomes the parameter."""
        if self._syncing:
            return
        loop = self.state.get("view.focus", "velocity")
        for name, x in zip(new.get("param", []), new.get("x", []), strict=False):
            path = f"{loop}.{name}"
            old = self.state.get(path)
            if (
                old is not None
                and x is not None
                and x > 0
                and not math.isclose(x, old, rel_tol=1e-9)
            ):
                before = self.state
                self.edit(path, float(x))  # out of range: shown, not clipped
                if self.state is before:
                    self._draw()  # the point back where the parameter is
                self._rebuild_loop(loop)
                return

    def _upload(self, ev: Any) -> None:
        from .state import state_from_toml

        try:
            new = state_from_toml(bytes(ev.new).decode("utf-8"))
            design_config(new)
        except (FlexjointError, UnicodeDecodeError) as exc:
            self._say(f"config not opened: {exc}", "danger")
            return
        self._set_state(new, rebuild=True)

    def _say(self, text: str, kind: str) -> None:
        self.message.object = html.escape(text)
        self.message.alert_type = kind
        self.message.visible = bool(text)

    # ------------------------------------------------------------------ work
    def submit(self) -> None:
        """Start computing the current state; a running stale computation stops
        at its next check and its result is dropped."""
        with self._lock:
            self.gen += 1
            g = self.gen
        state, cfg = self.state, None
        if self._validated is not None and self._validated[0] is state:
            cfg = self._validated[1]
        # the worker first (its results come as later callbacks: "computing" shows first)
        self.worker.submit(self._work, state, g, time.perf_counter(), cfg)
        self.progress.active = True
        self._status(g, "computing")

    def _stale(self, g: int) -> bool:
        return g != self.gen

    def _later(self, fn: Any, *args: Any) -> None:
        if self.doc is not None and self.doc.session_context is not None:
            self.doc.add_next_tick_callback(lambda: fn(*args))
        else:
            fn(*args)

    def _work(self, state: StudioState, g: int, t0: float, cfg: Any = None) -> None:
        def cancelled() -> bool:
            return self._stale(g)

        try:
            if cancelled():
                return
            cfg = design_config(state) if cfg is None else cfg  # parsed once for every stage
            c0 = time.process_time()  # the server's CPU during each stage (benchmarks)
            with blas.one_thread():  # the same bits, without waking a second BLAS thread
                vr = compute.compute_velocity(state, cancelled, cfg)
            vr.seconds["cpu"] = time.process_time() - c0
            shown = threading.Event()
            self._later(self._got_velocity, g, vr, t0, shown)
            # let the UI thread apply and send stage 1 before stage 2 competes for the GIL
            shown.wait(timeout=5.0)
            time.sleep(STAGE_PAUSE)
            # the envelope with the previous position controller first, where only the
            # velocity loop changed (the exact envelope of the redesigned loop follows)
            t1 = time.perf_counter()
            env = compute.provisional_envelope(state, cfg, vr.view.design, self._last_position)
            if env is not None and not cancelled():
                self._later(self._got_envelope, g, env, t0, time.perf_counter() - t1)
            # the position loop and the envelope next (shown before the nested runs)
            c0 = time.process_time()
            pr = compute.compute_position(state, cancelled, velocity=vr.view.design, cfg=cfg)
            pr.seconds["cpu"] = time.process_time() - c0
            self._later(self._got_position, g, pr, t0)
            nr = compute.compute_nested(state, cancelled, cfg=cfg, position=pr)
            self._later(self._got_nested, g, nr, t0)
        except compute.Cancelled:
            return
        except FlexjointError as exc:
            self._later(self._failed, g, str(exc))
        except Exception as exc:  # noqa: BLE001 - shown to the user, the session lives on
            self._later(self._failed, g, f"internal: {type(exc).__name__}: {exc}")

    def _failed(self, g: int, text: str) -> None:
        if self._stale(g):
            return
        self.progress.active = False
        self._say(text, "danger")
        self._status(g, "error", error=text)

    def _got_velocity(
        self, g: int, vr: compute.VelocityResult, t0: float, shown: threading.Event | None = None
    ) -> None:
        try:
            if self._stale(g):
                return
            with hold(self.doc):  # one message for every change of the stage
                self.velocity = vr
                self.provisional = None
                self.position = None
                self.nested = None
                self._draw()
                self._vms = 1e3 * (time.perf_counter() - t0)
                self._status(g, "velocity", velocity_ms=self._vms)
        finally:
            if shown is not None:
                # released one event-loop turn later, after the server queued this
                # stage's patch to the page (the next stage then competes for the GIL)
                self._later(shown.set)

    def _got_envelope(self, g: int, env: compute.Envelope, t0: float, secs: float) -> None:
        if self._stale(g) or self.position is not None:
            return
        with hold(self.doc):
            self.provisional = env
            self._draw()
            self._status(
                g,
                "envelope",
                velocity_ms=self._vms,
                provisional_ms=1e3 * (time.perf_counter() - t0),
                provisional_envelope_ms=1e3 * secs,
            )

    def _got_position(self, g: int, pr: compute.PositionResult, t0: float) -> None:
        self._last_position = pr  # the next change's provisional envelope starts from it
        if self._stale(g):
            return
        with hold(self.doc):
            self.position = pr
            self._draw()
            self._pms = 1e3 * (time.perf_counter() - t0)
            self._status(g, "position", velocity_ms=self._vms, position_ms=self._pms)

    def _got_nested(self, g: int, nr: compute.NestedResult, t0: float) -> None:
        if self._stale(g):
            return
        with hold(self.doc):
            self.nested = nr
            self._draw()
            self.progress.active = False
            self._status(
                g,
                "done",
                velocity_ms=self._vms,
                position_ms=self._pms,
                total_ms=1e3 * (time.perf_counter() - t0),
            )

    def _design(self) -> Any:
        for r in (self.nested, self.position):  # the position stage holds the design too
            if r is not None and r.state == self.state:
                return r.design
        return compute.compute_nested(self.state.set("view.samples", 8)).design

    def _make_report(self, _ev: Any) -> None:
        self._say("writing the report (figures drawn by flexjoint design's writer)...", "info")
        state = self.state

        def job() -> None:
            try:
                data = blas.with_default_threads(lambda: exports.report_bytes(self._design()))
            except FlexjointError as exc:
                self._later(self._say, f"report failed: {exc}", "danger")
                return
            if state == self.state:
                self._later(self._report_ready, data)

        self.files.submit(job)

    def _report_ready(self, data: bytes) -> None:
        self.report_file.file = io.BytesIO(data)
        self.report_file.visible = True
        self._say("report ready", "success")

    # ------------------------------------------------------------------ drawing
    def _status(self, g: int, stage: str, error: str = "", **ms: float) -> None:
        info: dict[str, Any] = {"gen": g, "stage": stage}
        if error:
            info["error"] = error
        if self.velocity is not None and stage != "computing":
            v = self.velocity.view
            info.update(
                gamma=v.gamma,
                kc=v.design.kc,
                verified=v.verified,
                passed=bool(all(c.passed for c in v.checks if c.required)),
            )
            info["S_peak"] = float(np.max(v.S))
            info.update({f"server_{k}_ms": 1e3 * x for k, x in self.velocity.seconds.items()})
        pos = self.nested if stage == "done" else self.position
        if pos is not None and stage in ("position", "done"):
            info["position_kc"] = pos.design.position.kc
            info["envelope_ms"] = 1e3 * pos.seconds["envelope"]
            info["position_cpu_ms"] = 1e3 * pos.seconds.get("cpu", math.nan)
            info["envelope_samples"] = pos.envelope.n
            info["nested_passed"] = bool(all(c.passed for c in pos.checks if c.required))
        info.update(ms)
        # epoch times of the input's arrival and of this status, so that a client on the
        # same machine splits its latency into input, server and page
        info.update(t_edit=self._edit_t, t_status=time.time())
        attrs = " ".join(
            f'data-{k.replace("_", "-")}="{html.escape(str(v))}"' for k, v in info.items()
        )
        text = f"gen {g}: {stage}" + "".join(f", {k} {v:.0f} ms" for k, v in ms.items())
        blob = json.dumps(info).replace("'", "&#39;")  # inside a single-quoted attribute
        self.status.object = f"<span id=\"fj-status\" {attrs} data-json='{blob}'>{text}</span>"

    def _draw(self) -> None:
        if self.velocity is None:
            return
        focus = self.state.get("view.focus", "velocity")
        pos = self.nested if self.nested is not None else self.position
        view = self.velocity.view if focus == "velocity" else None
        if focus == "position" and pos is not None:
            view = pos.view
        S = self.sources
        self._syncing = True
        try:
            if view is not None:
                self._draw_loop(view)
            if focus == "velocity":
                vr = self.velocity
                _put(S["step_lin"], _thin(vr.step_linear.t, vr.step_linear.speed))
                _put(S["step_sat"], _thin(vr.step_saturated.t, vr.step_saturated.speed))
                _put(S["load"], _thin(vr.load.t, vr.load.speed))
            elif self.nested is not None:
                nr = self.nested
                _put(S["step_lin"], _thin(nr.step_linear.t, nr.step_linear.qm))
                _put(S["step_sat"], _thin(nr.step_saturated.t, nr.step_saturated.qm))
                # the link-angle deviation after the load step (the step before it settled)
                after = nr.load.t >= nr.load.settings.load_time
                t, q = nr.load.t[after], nr.load.q[after]
                _put(S["load"], _thin(t, q - q[0]))
            if focus == "velocity" or self.nested is not None:
                self._fit("step", ("step_lin", "step_sat"))
                self._fit("load", ("load",))
            env = pos.envelope if pos is not None else self.provisional
            if env is not None:
                cols = {  # contiguous copies: the sample columns are strided views
                    "Jl": np.ascontiguousarray(env.values["Jl"], dtype=float),
                    "overshoot": _finite(100 * env.overshoot),
                    "rise_time": _finite(env.rise_time),
                    "color": ["#2ca02c" if ok else "#d62728" for ok in env.passed],
                }
                _put(S["envelope"], cols)
                self._fit("env_os", ("envelope",), x="Jl", y="overshoot", log_x=True)
                self._fit("env_tr", ("envelope",), x="Jl", y="rise_time", log_x=True)
            else:
                _put(S["envelope"], {"Jl": [], "overshoot": [], "rise_time": [], "color": []})
        finally:
            self._syncing = False
        self._draw_tables()

    def _draw_loop(self, v: compute.LoopView) -> None:
        S = self.sources
        w = v.omega
        # only the columns that changed go to the page (the grid, the loci and
        # the corner of the other weight mostly stay)
        _put(S["S"], {"x": w, "y": _finite(v.S, True)})
        _put(S["T"], {"x": w, "y": _finite(v.T, True)})
        _put(
            S["bounds_S"],
            {
                "x": w,
                "a": _finite(v.bounds["1/|W1|"], True),
                "b": _finite(v.bounds["gamma/|W1mod|"], True),
            },
        )
        _put(
            S["bounds_T"],
            {
                "x": w,
                "a": _finite(v.bounds.get("1/|WT|", w * np.nan), True),
                "b": _finite(v.bounds["gamma/|W2|"], True),
            },
        )
        for name, bounds in (("S", ("1/|W1|", "gamma/|W1mod|")), ("T", ("1/|WT|", "gamma/|W2|"))):
            curves = [getattr(v, name), *(v.bounds[k] for k in bounds if k in v.bounds)]
            fit_range(self.figures[name].object.y_range, curves, log=True)
        _put(S["nyq"], {"x": _finite(v.nichols_phase), "y": _finite(v.nichols_gain_db)})
        _put(
            S["loci"],
            {
                "xs": [_finite(c[0]) for c in v.loci.values()],
                "ys": [_finite(c[1]) for c in v.loci.values()],
                "label": list(v.loci),
            },
        )
        for key, names in (("handles_S", ("omega1",)), ("handles_T", ("omega3",))):
            hs = {k: h for k, h in v.handles.items() if k in names}
            _put(
                S[key],
                {
                    "x": [h[0] for h in hs.values()],
                    "y": [h[1] for h in hs.values()],
                    "param": list(hs),
                },
            )
        d = v.derived
        rows = "".join(
            f"<tr><td>{html.escape(k)}</td><td>{_fmt(x)}</td></tr>" for k, x in d.items()
        )
        self.derived[v.name].object = f"<b>derived</b><table class='fj-derived'>{rows}</table>"

    def _fit(
        self,
        fig: str,
        sources: tuple[str, ...],
        x: str = "x",
        y: str = "y",
        log_x: bool = False,
    ) -> None:
        """Fit a figure's ranges to what its sources now hold (stable limits:
        :func:`~flexjoint.studio.figures.fit_range`)."""
        f = self.figures[fig].object
        # x: a time grid or the sampled inertias, the same at every update
        fit_range(f.x_range, [self.sources[s].data[x] for s in sources], log_x, exact=True)
        fit_range(f.y_range, [self.sources[s].data[y] for s in sources], False)

    def _draw_tables(self) -> None:
        vr = self.velocity
        nr = self.nested if self.nested is not None else self.position
        assert vr is not None
        v = vr.view
        checks = list(v.checks) + (list(nr.checks) if nr is not None else [])
        ok = all(c.passed for c in checks if c.required)
        robust = all(c.passed for c in checks if not c.required)
        pending = (
            ""
            if self.nested is not None
            else " (nested runs: computing)"
            if nr is not None
            else " (position loop, nested runs and envelope: computing)"
        )
        if nr is None and self.provisional is not None:
            e = self.provisional
            pending += (
                f"; provisional envelope (previous position controller): "
                f"{int(e.passed.sum())} of {e.n} samples meet the position requirements"
            )
        mg = v.design.margins
        gm = _fmt(20 * math.log10(mg.gain_margin)) if 0 < mg.gain_margin < math.inf else "inf"
        head = (
            f"<b style='color:{'green' if ok else 'darkred'}'>"
            f"{'all requirements met' if ok else 'requirements missed'}</b>"
            + ("" if nr is None or robust else " (robustness checks: see the table)")
            + f"{pending} &nbsp; "
            f"velocity: gamma = {v.gamma:.6g} ({'verified' if v.verified else 'NOT verified'}), "
            f"Kc = {v.design.kc:.6g}, PM = {mg.phase_margin:.1f} deg, "
            f"GM = {gm} dB, wc = {mg.omega_c:.4g} rad/s"
        )
        if nr is not None:
            pv, pm = nr.view, nr.design.position.margins
            head += (
                f"; position: gamma = {pv.gamma:.6g}, Kc = {pv.design.kc:.6g}, "
                f"PM = {pm.phase_margin:.1f} deg; envelope {nr.envelope.n} samples in "
                f"{1e3 * nr.seconds['envelope']:.0f} ms"
            )
        self.verdict.object = f"<div id='fj-verdict' data-ok='{ok}'>{head}</div>"
        kind = {True: "pass", False: "FAIL"}
        rows = "".join(
            f"<tr class='{'pass' if c.passed else 'fail'}'><td>{html.escape(c.group)}</td>"
            f"<td>{html.escape(c.name)}</td><td>{_fmt(c.value)}</td><td>{_fmt(c.limit)}</td>"
            f"<td style='color:{'green' if c.passed else 'darkred'}'>{kind[c.passed]}"
            f"{'' if c.required else ' (info)'}</td><td>{html.escape(c.note)}</td></tr>"
            for c in checks
        )
        self.table.object = (
            "<table id='fj-checks' style='font-size:85%'><tr><th>loop</th><th>check</th>"
            f"<th>value</th><th>limit</th><th>verdict</th><th>note</th></tr>{rows}</table>"
        )


_LOOPS = ("velocity", "position")


def _now(w: Any) -> Any:
    """Apply a widget's input at once (Panel waits 50 ms for more by default)."""
    w._debounce = 0
    return w


def _css(path: str) -> str:
    return "fj-" + path.replace(".", "-").replace("_", "-")


def _fmt(x: Any) -> str:
    if x is None:
        return ""
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, float, np.floating)):
        return f"{float(x):.6g}"
    return html.escape(str(x))


def _session(initial: StudioState) -> pn.viewable.Viewable:
    state = initial
    arg = pn.state.session_args.get("s") if pn.state.session_args else None
    if arg:
        try:
            state = decode_state(arg[0].decode("ascii"))
            design_config(state)
        except FlexjointError:
            state = initial
    # the first computation once the page is connected: changes made while the
    # browser is still pulling the document could be missed on the first load
    app = StudioApp(state, start=False)
    pn.state.onload(app.submit)
    return app.layout


def serve(
    state: StudioState, *, port: int = 5006, show: bool = True, address: str | None = None
) -> None:
    """Serve the studio (blocks until interrupted).

    Parameters
    ----------
    state : StudioState
        The state every new session starts from (unless its URL holds one).
    port : int
        TCP port (0: any free port).
    show : bool
        Open the page in the default browser.
    address : str, optional
        Address to listen on (default: localhost).

    Examples
    --------
    >>> serve  # doctest: +ELLIPSIS
    <function serve at ...>
    """
    # BLAS threads as they are but in the velocity stage (studio/blas.py: the same bits
    # there); the position controller moves at 1e-7 with the thread count
    pn.serve(
        lambda: _session(state),
        port=port,
        address=address,
        show=show,
        title="flexjoint studio",
        websocket_origin=[f"localhost:{port}", f"127.0.0.1:{port}"] if port else None,
    )
