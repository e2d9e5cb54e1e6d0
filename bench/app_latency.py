"""Latency of the teleoperation app (issue 3 targets).

1. Server side: one slider event, handled end to end (GUI value -> solve_shape -> FK check
   -> scene, GUI inputs and gizmo), as a browser event runs it: `handle.value = v` runs the
   handle's on_update in the calling thread. Target: p99 <= 2 ms. The joint readouts, status
   line and markdown are refreshed by another thread at most 30 times a second; their cost
   per refresh is its own row. Baselines measured in the same process: `Robin.solve_shape`
   alone, and ViserUrdf.update_cfg (the stock scene update).
2. Browser: an input in headless Chromium (Playwright) until the server has the new joints
   on screen. Target: p95 <= 30 ms on localhost. Measured from the input event in the page
   (its timestamp, same machine clock) and, for comparison, from the Playwright call, which
   also waits for the page's main thread (busy drawing software-WebGL frames).

Run: python bench/app_latency.py [--events 600] [--browser-events 120] [--pace 0.1] [--no-browser]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import viser

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from common import percentiles

from robin_viewer.app import AppOptions, RobinApp
from robin_viewer.app.controller import Controller
from robin_viewer.section4 import q_init
from robin_viewer.shape import SHAPE_NAMES


def table(title: str, rows: list[tuple[str, dict[str, float]]], baseline: str | None = None) -> None:
    print(f"\n{title}")
    base = dict(rows).get(baseline) if baseline else None
    head = f"{'':44s} {'n':>5s} {'p50 ms':>8s} {'p95 ms':>8s} {'p99 ms':>8s} {'max ms':>8s}"
    print(head + (f" {'p50 / ' + baseline:>24s}" if base else ""))
    for name, s in rows:
        line = f"{name:44s} {s['n']:5d} {s['p50']:8.3f} {s['p95']:8.3f} {s['p99']:8.3f} {s['max']:8.3f}"
        if base:
            line += f" {s['p50'] / base['p50']:24.2f}"
        print(line)


def sweeps(app: RobinApp) -> list[tuple[str, float]]:
    """Slider drags an operator makes: each coordinate out and back in slider steps."""
    t = app.controller.state.shape_target
    out: list[tuple[str, float]] = []
    for name, lo, hi, step in (
        ("r3", 0.406, 0.49, 0.001),
        ("r5", 0.40, 0.47, 0.001),
        ("alpha", 80.0, 100.0, 0.1),
        ("z", 0.52, 0.60, 0.001),
        ("x", 0.34, 0.38, 0.001),
    ):
        n = round((hi - lo) / step)
        values = [round(lo + k * step, 4) for k in range(n + 1)]
        out += [(name, v) for v in values + values[::-1]]
        # back to the start value so the next sweep starts from section 4
        index = SHAPE_NAMES.index(name)
        out.append((name, round(math.degrees(t[index]), 1) if name == "alpha" else round(t[index], 3)))
    return out


def server_side(events: int) -> None:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        app = RobinApp(AppOptions(port=0), server)
        handles = {i.key: i.handle for i in app.controls.shape_inputs}
        plan = sweeps(app)
        plan = (plan * (events // len(plan) + 1))[:events]
        handled, solve_only = [], []
        bad: list[str] = []
        app.controller.subscribe(lambda st: None if st.status.ok else bad.append(st.status.text))
        for _ in range(2):  # warm-up pass, then the measured one
            handled.clear()
            for name, value in plan:
                h = handles[name]
                t0 = time.perf_counter()
                h.value = value
                handled.append((time.perf_counter() - t0) * 1e3)
        # baseline 1: the solver alone on the same targets, from the same joints
        controller = Controller(app.robin, q_init())
        states = []
        for name, value in plan:
            t = list(controller.state.shape_target)
            index = SHAPE_NAMES.index(name)
            t[index] = math.radians(value) if name == "alpha" else value
            states.append((t, controller.state.q))
            controller.request_shape(**{name: t[index]})
        for target, q in states:
            t0 = time.perf_counter()
            app.robin.solve_shape(target, q)
            solve_only.append((time.perf_counter() - t0) * 1e3)
        # baseline 2: the stock scene update for the same joints
        stock, fast = [], []
        viser_urdf = app.scene.robot.viser_urdf
        order = app.scene.robot._order
        for target, q in states[:200]:
            cfg = np.array([q[i] for i in order])
            t0 = time.perf_counter()
            viser_urdf.update_cfg(cfg)
            stock.append((time.perf_counter() - t0) * 1e3)
            t0 = time.perf_counter()
            app.scene.robot.pose(q)
            fast.append((time.perf_counter() - t0) * 1e3)
        refresh = []
        app.settle()
        views = [app.controls._latest_view]
        handles["r3"].value = round(handles["r3"].value + 0.01, 3)
        app.settle()
        views.append(app.controls._latest_view)  # two states, so that every refresh writes new values
        for k in range(200):
            t0 = time.perf_counter()
            app.controls._write_readouts(views[k % 2])
            refresh.append((time.perf_counter() - t0) * 1e3)
        rows = [
            ("solve_shape alone (baseline)", percentiles(solve_only)),
            ("one slider event, end to end", percentiles(handled)),
            ("ViserUrdf.update_cfg (stock scene update)", percentiles(stock)),
            ("RobotUrdf.pose (the app's scene update)", percentiles(fast)),
            ("readout refresh (other thread, <= 30 Hz)", percentiles(refresh)),
        ]
        table("Server side: one slider event (target p99 <= 2 ms)", rows, baseline="solve_shape alone (baseline)")
        p99 = percentiles(handled)["p99"]
        app.close()
        print(
            f"\nend-to-end p99 {p99:.3f} ms: {'meets' if p99 <= 2.0 else 'MISSES'} the 2 ms target"
            f"; {app.controller.solves} solves for {app.controller.requests} requests, {len(bad)} targets not reached"
        )
    finally:
        server.stop()


STAMP_INPUTS = """() => {
    window.__inputs = [];
    const stamp = () => window.__inputs.push(performance.timeOrigin + performance.now());
    document.addEventListener('keydown', stamp, true);
    document.addEventListener('beforeinput', stamp, true);
}"""


def browser_side(events: int, pace: float) -> None:
    from browser import CHROMIUM_ARGS, LiveApp, chromium_path, input_id, number_box, open_page
    from playwright.sync_api import sync_playwright

    path = chromium_path()
    if path is None:
        print("\nBrowser: no chromium found; skipped")
        return
    live = LiveApp()
    app = live.app
    try:
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=path, headless=True, args=CHROMIUM_ARGS)
            try:
                page = open_page(b, live, settle=4.0)
                page.evaluate(STAMP_INPUTS)

                def measure(send) -> tuple[float, float]:  # type: ignore[no-untyped-def]
                    """(browser input event -> joints on screen, Playwright call -> joints) in ms."""
                    version, count = app.controller.state.version, page.evaluate("window.__inputs.length")
                    t0 = time.time()
                    t0_perf = time.perf_counter()
                    send()
                    assert app.wait_for_version(version + 1, 5.0), "no new joints within 5 s"
                    done_perf = app.commits.at
                    done_wall = t0 + (done_perf - t0_perf)
                    event = page.evaluate(f"window.__inputs[{count}]") / 1000.0
                    time.sleep(pace)  # an operator's pace; back-to-back inputs queue behind software WebGL frames
                    return (done_wall - event) * 1e3, (done_perf - t0_perf) * 1e3

                results = []
                thumb = page.locator(f'[id="{input_id(page, "r3")}"] [role="slider"]')
                thumb.focus()
                pairs = [
                    measure(lambda k=k: page.keyboard.press("ArrowRight" if (k // 30) % 2 == 0 else "ArrowLeft"))
                    for k in range(events)
                ]
                results.append(("r3 thumb, arrow key: input event -> joints", percentiles([a for a, _ in pairs])))
                results.append(("r3 thumb, arrow key: Playwright call -> joints", percentiles([c for _, c in pairs])))
                box = number_box(page, "r5")
                pairs = []
                for k in range(events):
                    value = round(0.41 + 0.001 * (k % 40), 3)
                    if abs(app.controls.shape_inputs[4].handle.value - value) < 1e-12:
                        value = round(value + 0.0005, 4)
                    box.focus()
                    page.keyboard.press("Control+A")
                    pairs.append(measure(lambda v=value: page.keyboard.insert_text(repr(v))))
                results.append(("r5 number box, typed: input event -> joints", percentiles([a for a, _ in pairs])))
                results.append(("r5 number box, typed: Playwright call -> joints", percentiles([c for _, c in pairs])))
                rtt = []
                for _ in range(events):
                    t0 = time.perf_counter()
                    page.keyboard.press("Shift")
                    rtt.append((time.perf_counter() - t0) * 1e3)
                    time.sleep(pace)
                results.append(("Playwright key press alone (baseline)", percentiles(rtt)))
                fps = page.evaluate(FPS)
                table(
                    f"Browser input -> new joints on the server (target p95 <= 30 ms); one input every {pace * 1e3:.0f} ms,"
                    f" page renders {fps:.0f} frames/s (software WebGL)",
                    results,
                    baseline="Playwright key press alone (baseline)",
                )
                worst = max(s["p95"] for name, s in results if "input event" in name)
                print(
                    f"\nworst p95, input event -> joints: {worst:.1f} ms: {'meets' if worst <= 30.0 else 'MISSES'} the 30 ms target"
                )
            finally:
                b.close()
    finally:
        live.stop()


FPS = """() => new Promise(resolve => {
    let n = 0; const t0 = performance.now();
    const frame = () => { n++; if (performance.now() - t0 < 2000) requestAnimationFrame(frame); else resolve(n / ((performance.now() - t0) / 1000)); };
    requestAnimationFrame(frame);
})"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--events", type=int, default=600, help="server-side slider events")
    parser.add_argument("--browser-events", type=int, default=120, help="browser inputs per method")
    parser.add_argument("--pace", type=float, default=0.1, help="seconds between browser inputs")
    parser.add_argument("--no-browser", action="store_true")
    args = parser.parse_args()
    server_side(args.events)
    if not args.no_browser:
        browser_side(args.browser_events, args.pace)


if __name__ == "__main__":
    main()
