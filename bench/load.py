"""Load benchmark (issue 5, item 4): the bursts of tests/test_load_browser.py, measured.

One app on a viser server at 127.0.0.1, two headless Chromium pages (800x600, software
WebGL). Scenarios, in this order:
1. one page types 1000 alpha values into the slider's number box (100 per page task);
2. both pages at once, 500 events each: alpha from the first, r3 from the second;
3. a flood: 1000 GuiUpdateMessages back to back on a second websocket from the first page,
   past viser's client-side throttle (one update per 50 ms per page, the latest wins).

Per scenario: events per second in the page, updates that reached the controller, solves
per event, latency from each input event (the page's own timestamp) to the server's
scene holding the joints of that input or of a later one (p50/p95; alpha values are all
distinct, so each commit names its input), the catch-up from the last input to the final
joints, the most callbacks waiting in viser's thread pool (sampled every 2 ms) and the
process RSS before and after. Before and after the scenarios: single inputs at an
operator's pace (one every 0.25 s), input event -> new joints; the ones before are the
baseline measured in the same process. Page and Python clocks are compared first (the
sample with the shortest round trip) and latencies corrected by the difference.

    python bench/load.py                  # prints the tables (one to two minutes)
    python bench/load.py --write-readme   # and puts them into bench/README.md
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import common  # puts the checkout on sys.path
from common import machine, markdown_table, percentiles, replace_section, versions

sys.path.insert(0, str(common.REPO / "tests"))

import test_load_browser as scenario  # the bursts themselves
from browser import CHROMIUM_ARGS, LiveApp, chromium_path

PACKAGES = ("viser", "playwright", "numpy", "pin", "robin-viewer")
PACE = 0.25  # s between single inputs
TARGET_MS = 100.0  # issue 5: an event sent after the burst is answered within 100 ms

SMOOTH_JS = """({maxGap, span, timeout}) => new Promise(resolve => {
    const t0 = performance.now();
    let last = t0, start = t0;
    const frame = () => {
        const t = performance.now();
        if (t - last > maxGap) start = t;  // a stall: start the window again
        last = t;
        if (t - start >= span) resolve(true);
        else if (t - t0 > timeout) resolve(false);
        else requestAnimationFrame(frame);
    };
    requestAnimationFrame(frame);
})"""

PAGE_NOW_JS = "() => performance.timeOrigin + performance.now()"

# When the page hands each GUI update to viser's websocket worker: splits a typed input's latency
# into the page's part (input -> send) and the rest (send -> websocket -> viser -> solve -> scene).
SEND_HOOK_JS = """() => {
    if (window.__sends) return;
    window.__sends = [];
    const post = Worker.prototype.postMessage;
    Worker.prototype.postMessage = function (data, ...rest) {
        const m = data && data.type === 'send' ? data.message : null;
        if (m && m.type === 'GuiUpdateMessage' && m.updates && 'value' in m.updates)
            window.__sends.push([performance.timeOrigin + performance.now(), m.uuid, m.updates.value]);
        return post.call(this, data, ...rest);
    };
}"""

TAKE_SENDS_JS = "() => window.__sends.splice(0)"


def smooth(page, timeout: float = 60.0) -> bool:  # type: ignore[no-untyped-def]
    """Wait until the page has drawn for 3 s with no frame longer than 0.5 s: software WebGL
    compiles its shaders in one long stall after connecting, which must not fall into a measurement."""
    return bool(page.evaluate(SMOOTH_JS, {"maxGap": 500, "span": 3000, "timeout": 1e3 * timeout}))


def clock_skew(page, samples: int = 15) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """(page clock - Python wall clock, uncertainty) in s, from the sample with the shortest round trip."""
    best = None
    for _ in range(samples):
        t0 = time.time()
        now = page.evaluate(PAGE_NOW_JS) / 1000.0
        t1 = time.time()
        if best is None or t1 - t0 < best[1]:
            best = (now - (t0 + t1) / 2, t1 - t0)
    assert best is not None
    return best[0], best[1] / 2


class QueueSampler:
    """The most callbacks waiting in viser's thread pool, sampled every 2 ms in a thread."""

    def __init__(self, live: LiveApp) -> None:
        self.live, self.most = live, 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(0.002):
            self.most = max(self.most, scenario.executor_queue(self.live.server))

    def __enter__(self) -> QueueSampler:  # noqa: PYI034
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def answered(stream: scenario.Stream, commits: list[scenario.Commit], log: scenario.CommitLog, skew: float):  # type: ignore[no-untyped-def]
    """(per input event: s until a commit holds the joints of this input or a later one of the stream;
    (input index, commit wall time) of each input whose value a commit held, rising)."""
    index = {v: k for k, v in enumerate(stream.values)}
    assert len(index) == len(stream.values), "the inputs of a timed stream must be distinct values"
    stamps = [t - skew for t in stream.stamps]  # page clock -> Python wall clock
    marks: list[tuple[int, float]] = []
    for c in commits:
        k = index.get(stream.slider.gui(c.target))
        at = log.wall(c)
        if k is not None and at >= stamps[k] and (not marks or k > marks[-1][0]):
            marks.append((k, at))
    every, m = [], 0
    for k, t in enumerate(stamps):
        while m < len(marks) and marks[m][0] < k:
            m += 1
        if m == len(marks):
            raise AssertionError(f"input {k} of {stream.slider.label} was never answered")
        every.append(marks[m][1] - t)
    return every, marks


@dataclass(frozen=True)
class Measured:
    name: str
    burst: scenario.Burst
    latency: dict[str, float]  # ms, per input event of the timed stream
    page: dict[str, float] | None  # ms, input -> the page's send, per input whose own joints a commit held
    server: dict[str, float]  # ms, the page's send -> joints, the same inputs
    catch_up: float  # ms, last input event -> the commit holding every last value
    queued_most: int
    rss: tuple[float, float]  # MiB before, after

    def row(self) -> list[str]:
        b = self.burst
        first = min(s.stamps[0] for s in b.streams)
        last = max(s.stamps[-1] for s in b.streams)
        return [
            self.name,
            f"{b.events}",
            f"{b.events / max(last - first, 1e-9):,.0f}",
            f"{b.requests}",
            f"{b.solves}",
            f"{b.solves / b.events:.3f}",
            f"{self.latency['p50']:.0f} / {self.latency['p95']:.0f}",
            f"{self.server['n']:.0f}",
            f"{self.page['p50']:.0f} / {self.page['p95']:.0f}" if self.page else "n/a (sent by the script)",
            f"{self.server['p50']:.0f} / {self.server['p95']:.0f}",
            f"{self.catch_up:.0f}",
            f"{self.queued_most}",
            f"{self.rss[0]:.0f} -> {self.rss[1]:.0f}",
        ]


HEADERS = (
    "scenario",
    "events",
    "events/s in the page",
    "updates reaching the server",
    "solves",
    "solves per event",
    "input -> its (or a later input's) joints, p50 / p95 ms",
    "inputs with joints of their own",
    "of those: input -> page sends it, p50 / p95 ms",
    "page sends -> joints, p50 / p95 ms",
    "last input -> final joints, ms",
    "most callbacks queued",
    "RSS MiB before -> after",
)


def measure(name: str, live: LiveApp, log: scenario.CommitLog, skew: float, run, pages=()) -> Measured:  # type: ignore[no-untyped-def]
    """run() a burst; the first stream (alpha, distinct values) is timed; pages: those that typed (send hooks)."""
    since = log.mark()
    rss0 = scenario.rss_bytes() / 2**20
    with QueueSampler(live) as sampler:
        burst = run()
    rss1 = scenario.rss_bytes() / 2**20
    timed = burst.streams[0]
    every, marks = answered(timed, log.since(since), log, skew)
    stamps = [t - skew for t in timed.stamps]
    digits = timed.slider.decimals
    if pages:  # typed: when the page sent each value (values of other sliders have other uuids)
        uid = scenario.input_id(pages[0], timed.slider.label)
        taken = [sent for page in pages for sent in page.evaluate(TAKE_SENDS_JS)]
        sent = {round(v, digits): t / 1000.0 - skew for t, u, v in taken if u == uid}
    else:  # the flood sends from its own script: its stamps are the sends
        sent = {round(v, digits): t for v, t in zip(timed.values, stamps)}
    own = [(k, at, sent[round(timed.values[k], digits)]) for k, at in marks]  # a held value was sent
    page = [send - stamps[k] for k, _, send in own]
    server = [at - send for _, at, send in own]
    last = max(s.stamps[-1] for s in burst.streams) - skew
    return Measured(
        name,
        burst,
        percentiles(every, 1e3),
        percentiles(page, 1e3) if pages else None,
        percentiles(server, 1e3),
        1e3 * (log.wall(burst.done) - last),
        sampler.most,
        (rss0, rss1),
    )


def single_inputs(page, live: LiveApp, log: scenario.CommitLog, n: int, skew: float) -> list[float]:  # type: ignore[no-untyped-def]
    out = []
    for _ in range(n):
        time.sleep(PACE)
        out.append(scenario.probe(page, live, log, scenario.R3, scenario.r3_probe_value(live)) + skew)
    return out


def report(events: int, probes: int) -> str:
    from playwright.sync_api import sync_playwright

    path = chromium_path()
    if path is None:
        raise SystemExit("no chromium: apt-get install -y --no-install-recommends chromium")
    started = time.perf_counter()
    live = LiveApp()
    log = scenario.CommitLog(live)
    alpha, r3 = scenario.ALPHA, scenario.R3
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=path, headless=True, args=CHROMIUM_ARGS)
            try:
                first = scenario.load_page(browser, live)
                second = scenario.load_page(browser, live)
                settled = all([smooth(first), smooth(second)])
                for page in (first, second):
                    page.evaluate(SEND_HOOK_JS)
                skew, skew_error = clock_skew(first)
                idle = single_inputs(first, live, log, probes, skew)
                single_inputs(second, live, log, 2, skew)  # r3 from the second page too, before measuring
                half = events // 2
                rows = [
                    measure(
                        f"1 page, {events} alpha values typed",
                        live,
                        log,
                        skew,
                        lambda: scenario.type_burst(live, log, [(first, alpha, scenario.sweep(alpha, 40.0, events))]),
                        (first,),
                    ),
                    measure(
                        f"2 pages at once, {half} alpha + {half} r3 values typed",
                        live,
                        log,
                        skew,
                        lambda: scenario.type_burst(
                            live,
                            log,
                            [
                                (first, alpha, scenario.sweep(alpha, 130.0, half, -1)),
                                (second, r3, scenario.to_and_fro(half)),
                            ],
                        ),
                        (first, second),
                    ),
                    measure(
                        f"flood: {events} GuiUpdateMessages on a websocket from the page",
                        live,
                        log,
                        skew,
                        lambda: scenario.flood(first, live, log, alpha, scenario.sweep(alpha, 60.0, events)),
                    ),
                ]
                after = single_inputs(first, live, log, probes, skew)
            finally:
                browser.close()
    finally:
        live.stop()
    elapsed = time.perf_counter() - started
    base, loaded = percentiles(idle, 1e3), percentiles(after, 1e3)
    verdict = "met" if loaded["p95"] <= TARGET_MS else "NOT met"
    singles = markdown_table(
        ("single r3 input, one every 0.25 s", "n", "p50 ms", "p95 ms", "max ms", "p50 vs before"),
        [
            (
                name,
                f"{s['n']:.0f}",
                f"{s['p50']:.1f}",
                f"{s['p95']:.1f}",
                f"{s['max']:.1f}",
                f"{s['p50'] / base['p50']:.2f}x",
            )
            for name, s in (("before the bursts (baseline)", base), ("after the bursts", loaded))
        ],
    )
    size = f"{scenario.VIEWPORT['width']}x{scenario.VIEWPORT['height']}"
    stalled = "" if settled else " A page was still in its software-WebGL stall when the measurements began."
    return f"""### Load (`python bench/load.py`, {events} events per scenario, {elapsed:.0f} s)

Machine: {machine()}.
Packages: {versions(PACKAGES)}.
Two headless Chromium pages ({size}, software WebGL) on one app at 127.0.0.1. Page clock minus Python
clock: {1e3 * skew:+.1f} ms (± {1e3 * skew_error:.1f} ms), subtracted from the page's timestamps.{stalled}

{markdown_table(HEADERS, [r.row() for r in rows])}

- Typed bursts: the page runs {scenario.CHUNK} input events per task and React re-renders the GUI for
  each (the events/s column is the page's own rate). viser's page sends at most one GUI update
  per 50 ms, the latest value, from a timer that fires only between tasks: so few updates reach
  the server, and an event's latency is mostly the page's: the end of its task, a frame, the
  timer. The next columns split the inputs whose own value reached the server into the page's
  part (input -> handed to viser's websocket worker) and the rest (websocket -> viser ->
  callback -> solve -> scene).
- Flood: every update runs its callback on viser's thread pool (one request each); the
  controller solves the latest pending target whenever the solver is free, so "solves per
  event" is what its coalescing leaves, and the latency is the server's throughput.
- Latency columns time the alpha stream (distinct values, so each commit names its input); in
  the two-page burst the r3 stream repeats values (a drag to and fro) and only the catch-up
  covers it.

{singles}

- Issue 5 target, an event sent after the bursts answered within {TARGET_MS:.0f} ms: {verdict}
  (p95 {loaded["p95"]:.1f} ms, max {loaded["max"]:.1f} ms, from the page's input event to the
  server's scene holding the new joints).
"""


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--events", type=int, default=scenario.EVENTS, help="events per scenario (default 1000)")
    parser.add_argument("--probes", type=int, default=30, help="single inputs before and after (default 30)")
    parser.add_argument("--write-readme", action="store_true", help="replace the load section of bench/README.md")
    args = parser.parse_args(argv)
    if not 200 <= args.events <= 1000 or args.events % 200:
        # 100 values per page task; alpha sweeps 0.1 deg per event and must stay within reach (30..160 deg)
        parser.error("--events must be 200, 400, 600, 800 or 1000")
    if args.probes < 5:
        parser.error("--probes must be at least 5")
    text = report(args.events, args.probes)
    print(text)
    if args.write_readme:
        replace_section(Path(__file__).with_name("README.md"), "load", text)


if __name__ == "__main__":
    main()
