"""Load (issue 5, item 4): bursts of slider events from real Chromium pages against one app.

Two pages on one server. A burst types values into a slider's number box from inside the
page (`page.evaluate`: a native value set and an `input` event per value, so React runs the
box's onChange as for typing), 100 events per page task, the page free to draw between
tasks. viser's client sends at most one GUI update per 50 ms per page, the latest value
(`makeThrottledMessageSender`), so most of 1000 events never leave the page: the first
coalescing stage. To load the server itself, a flood opens another websocket from the page
and sends 1000 GuiUpdateMessages back to back, past that throttle: one callback each on
viser's thread pool, and the controller must coalesce them (one solve in progress plus one
for the latest target).

Checked, for typed bursts (one page, 1000 events; then both pages at once, 500 each on
different sliders) and for two floods: the server answers an input made after them (new
joints within `RESPONSE_BOUND`, generous for a loaded 2-core machine; the measured figures
are in bench/README.md, from bench/load.py, which runs these same bursts), solves are few,
nothing stays queued (the controller's pending target, viser's callback pool), the second
run leaves no memory behind (tracemalloc, RSS) and viser's replay buffer does not grow, and
both pages show the server's final values.

Clocks: the page stamps each input with `performance.timeOrigin + performance.now()` (wall
clock); the server's commit times (`time.perf_counter`) are mapped to the wall clock by one
offset taken in this process.
"""

from __future__ import annotations

import base64
import gc
import math
import threading
import time
import tracemalloc
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import msgspec
import numpy as np
import pytest
import viser
from browser import (
    PAGE_LAG,
    LiveApp,
    browser,  # noqa: F401 (fixture)
    input_id,
    live_app,  # noqa: F401 (fixture)
    open_page,
    read_number,
    wait_until,
)
from viser import _messages as viser_messages

from robin_viewer.app import Mode, RobotState
from robin_viewer.shape import SHAPE_NAMES

pytestmark = pytest.mark.browser

EVENTS = 1000
CHUNK = 100  # events per page task
RESPONSE_BOUND = 0.5  # s, input event -> its joints on the server, after the bursts (issue: 100 ms; see bench)
HEAP_BOUND = 1 << 20  # bytes of Python heap a 1000-event burst may leave behind: 1 KiB per event
RSS_BOUND = 32 << 20  # bytes of resident memory likewise (allocator arenas make RSS coarse)
VIEWPORT = {"width": 800, "height": 600}  # software WebGL costs by the pixel; the GUI panel fits
WAIT = PAGE_LAG  # s, for anything to arrive

# -- in the page ---------------------------------------------------------------------
BURST_JS = """async ({uid, values, chunk}) => {
    const box = document.querySelector(`[id="${uid}"]`).parentElement.querySelector('input.mantine-NumberInput-input');
    const setValue = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set;
    const channel = new MessageChannel();
    const nextTask = () => new Promise(resolve => { channel.port1.onmessage = () => resolve(); channel.port2.postMessage(0); });
    const stamps = [];
    box.focus();
    for (let k = 0; k < values.length; k++) {
        setValue.call(box, String(values[k]));
        stamps.push(performance.timeOrigin + performance.now());
        box.dispatchEvent(new Event('input', {bubbles: true}));
        if ((k + 1) % chunk === 0) await nextTask();
    }
    return stamps;
}"""

START_BURST_JS = "(args) => { window.__burst = (" + BURST_JS + ")(args); }"

OPEN_SOCKET_JS = """async ({url, protocol, hello}) => {
    const ws = new WebSocket(url, [protocol]);
    ws.binaryType = 'arraybuffer';
    await new Promise((resolve, reject) => { ws.onopen = resolve; ws.onerror = () => reject(new Error('websocket failed')); });
    ws.send(Uint8Array.from(atob(hello), c => c.charCodeAt(0)));
    window.__socket = ws;
}"""

FLOOD_JS = """(messages) => {
    const bytes = messages.map(m => Uint8Array.from(atob(m), c => c.charCodeAt(0)));
    const stamps = [];
    for (const b of bytes) { stamps.push(performance.timeOrigin + performance.now()); window.__socket.send(b); }
    return stamps;
}"""


def load_page(chromium, live: LiveApp):  # type: ignore[no-untyped-def]
    """A small page on the app, connected, not waited on further (bench/load.py opens these too)."""
    return open_page(chromium, live, settle=0.0, viewport=VIEWPORT, timeout=2 * WAIT)


def wire(message: viser_messages.Message) -> str:
    """viser's wire format (msgpack of the message's fields and its type), base64 for the page."""
    return base64.b64encode(msgspec.msgpack.encode(message.as_serializable_dict())).decode()


# viser registers a connection as a client at its first camera message
CAMERA = viser_messages.ViewerCameraMessage(
    wxyz=(1.0, 0.0, 0.0, 0.0),
    position=(1.5, 0.0, 0.5),
    fov=1.0,
    near=0.01,
    far=100.0,
    image_height=600,
    image_width=800,
    look_at=(0.0, 0.0, 0.5),
    up_direction=(0.0, 0.0, 1.0),
)


# -- on the server -------------------------------------------------------------------
def rss_bytes() -> int:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def executor_queue(server: viser.ViserServer) -> int:
    """Callbacks waiting in viser's thread pool (viser 1.1.1 internals)."""
    return server._thread_executor._work_queue.qsize()  # type: ignore[attr-defined]


def replay_buffer(server: viser.ViserServer) -> int:
    """Messages viser keeps to replay to late joiners (viser 1.1.1 internals); updates of one value replace each other."""
    return len(server._websock_server._broadcast_buffer.message_from_id)  # type: ignore[attr-defined]


def pending(live: LiveApp) -> bool:
    """Whether the controller holds a target not yet solved (its internals: the one queue of the app)."""
    controller = live.app.controller
    with controller._lock:
        return controller._pending is not None


@dataclass(frozen=True)
class Commit:
    at: float  # time.perf_counter() when the scene had it (listeners run after the app's own)
    target: tuple[float, ...]  # shape target x, y, z, r3, r5, alpha (m, rad)
    ok: bool


class CommitLog:
    """Time and shape target of every commit (subscribed once per app: there is no unsubscribe)."""

    def __init__(self, live: LiveApp) -> None:
        self._cond = threading.Condition()
        self.commits: list[Commit] = []
        live.app.controller.subscribe(self._record)
        self.offset = time.time() - time.perf_counter()  # perf_counter -> wall clock

    def _record(self, state: RobotState) -> None:
        commit = Commit(time.perf_counter(), state.shape_target, state.status.ok)
        with self._cond:
            self.commits.append(commit)
            self._cond.notify_all()

    def mark(self) -> int:
        """A place in the log: `since(mark)` and `wait_for(..., since=mark)` see only the commits after it."""
        with self._cond:
            return len(self.commits)

    def since(self, mark: int) -> list[Commit]:
        with self._cond:
            return self.commits[mark:]

    def wait_for(self, predicate: Callable[[Commit], bool], since: int, timeout: float = WAIT) -> Commit | None:
        """The first commit after `since` (already logged or to come) that satisfies predicate."""
        end = time.monotonic() + timeout
        seen = since
        with self._cond:
            while True:
                for commit in self.commits[seen:]:
                    if predicate(commit):
                        return commit
                seen = len(self.commits)
                left = end - time.monotonic()
                if left <= 0 or not self._cond.wait(left):
                    return None

    def wall(self, commit: Commit) -> float:
        return commit.at + self.offset


@dataclass(frozen=True)
class Slider:
    """A shape slider: GUI value = scale * target[index], on a grid of `step`."""

    label: str
    index: int
    scale: float
    step: float

    @property
    def decimals(self) -> int:
        return max(0, -math.floor(math.log10(self.step)))

    def gui(self, target: Sequence[float]) -> float:
        """The slider value of a shape target, on the slider's grid."""
        return round(round(target[self.index] * self.scale / self.step) * self.step, self.decimals)

    def same(self, a: float, b: float) -> bool:
        return abs(a - b) < 0.25 * self.step


R3 = Slider("r3", SHAPE_NAMES.index("r3"), 1.0, 0.001)
ALPHA = Slider("alpha", SHAPE_NAMES.index("alpha"), math.degrees(1.0), 0.1)


def sweep(slider: Slider, start: float, n: int, direction: int = 1) -> list[float]:
    """n distinct slider values from start, one step apart (alpha 30..160 deg is in reach at section 4)."""
    return [round(start + direction * k * slider.step, slider.decimals) for k in range(n)]


def to_and_fro(n: int, low: float = 0.41, high: float = 0.49) -> list[float]:
    """n values of r3 in 1 mm steps, low .. high and back, as a drag to and fro."""
    steps = round((high - low) / R3.step)
    cycle = [round(low + k * R3.step, 3) for k in range(steps + 1)]
    cycle += cycle[-2:0:-1]
    return [cycle[k % len(cycle)] for k in range(n)]


def server_value(live: LiveApp, slider: Slider) -> float:
    return float(next(i.handle.value for i in live.app.controls.shape_inputs if i.key == slider.label))


def reached(live: LiveApp, log: CommitLog, since: int, finals: dict[Slider, float]) -> Commit:
    """The first commit after `since` holding every final value (a page's last, throttled send comes last)."""
    commit = log.wait_for(lambda c: all(s.same(s.gui(c.target), v) for s, v in finals.items()), since)
    assert commit is not None, f"the server never reached {finals}; it holds {live.app.controller.state.shape_target}"
    assert live.app.settle(WAIT), "the app did not settle"
    return commit


def probe(page, live: LiveApp, log: CommitLog, slider: Slider, value: float) -> float:  # type: ignore[no-untyped-def]
    """Seconds from one input event in the page to the commit of its value on the server."""
    assert not slider.same(server_value(live, slider), value), "a probe must change the value"
    since = log.mark()
    (stamp,) = page.evaluate(BURST_JS, {"uid": input_id(page, slider.label), "values": [value], "chunk": 1})
    commit = log.wait_for(lambda c: slider.same(slider.gui(c.target), value), since)
    assert commit is not None, f"{slider.label} = {value} from the page never reached the server"
    assert live.app.settle(WAIT)
    latency = log.wall(commit) - stamp / 1000.0
    assert latency > -0.01, f"a commit {-latency:.3f} s before its input: the page and server clocks disagree"
    return latency


def r3_probe_value(live: LiveApp) -> float:
    r3 = server_value(live, R3)
    return round(r3 + (0.01 if r3 < 0.45 else -0.01), 3)


@dataclass(frozen=True)
class Stream:
    """One page's part of a burst: the values it typed and when (wall clock, s)."""

    slider: Slider
    values: list[float]
    stamps: list[float]


@dataclass(frozen=True)
class Burst:
    streams: list[Stream]
    requests: int  # GUI updates that reached the controller
    solves: int
    done: Commit  # the first commit holding every stream's last value
    pending: bool  # a target still pending after settling
    queued: int  # callbacks left in viser's pool after settling

    @property
    def events(self) -> int:
        return sum(len(s.values) for s in self.streams)


def _counts(live: LiveApp) -> tuple[int, int]:
    return live.app.controller.requests, live.app.controller.solves


def _burst(live: LiveApp, log: CommitLog, since: int, counts: tuple[int, int], streams: list[Stream]) -> Burst:
    done = reached(live, log, since, {s.slider: s.values[-1] for s in streams})
    requests, solves = _counts(live)
    return Burst(streams, requests - counts[0], solves - counts[1], done, pending(live), executor_queue(live.server))


def type_burst(live: LiveApp, log: CommitLog, plan: list[tuple[object, Slider, list[float]]]) -> Burst:
    """Every (page, slider, values) of plan at once, each page typing its values; returns once the server holds the last ones."""

    def args(page, slider: Slider, values: list[float]) -> dict[str, object]:  # type: ignore[no-untyped-def]
        return {"uid": input_id(page, slider.label), "values": values, "chunk": CHUNK}

    counts, since = _counts(live), log.mark()
    for page, slider, values in plan[1:]:
        page.evaluate(START_BURST_JS, args(page, slider, values))  # type: ignore[attr-defined]
    page, slider, values = plan[0]
    stamps = [page.evaluate(BURST_JS, args(page, slider, values))]  # type: ignore[attr-defined]
    stamps += [page.evaluate("() => window.__burst") for page, _, _ in plan[1:]]  # type: ignore[attr-defined]
    streams = [Stream(s, v, [t / 1000.0 for t in ts]) for (_, s, v), ts in zip(plan, stamps)]
    return _burst(live, log, since, counts, streams)


def flood(page, live: LiveApp, log: CommitLog, slider: Slider, values: list[float]) -> Burst:  # type: ignore[no-untyped-def]
    """values as GuiUpdateMessages, back to back, on a second websocket from the page (past viser's client throttle)."""
    uid = input_id(page, slider.label)
    messages = [wire(viser_messages.GuiUpdateMessage(uid, {"value": float(v)})) for v in values]
    before = len(live.clients)
    url = live.url.replace("http://", "ws://")
    page.evaluate(OPEN_SOCKET_JS, {"url": url, "protocol": f"viser-v{viser.__version__}", "hello": wire(CAMERA)})
    try:
        assert wait_until(lambda: len(live.clients) > before, WAIT), "the server never registered the page's socket"
        counts, since = _counts(live), log.mark()
        stamps = page.evaluate(FLOOD_JS, messages)
        # the socket stays open until all are handled: viser skips the callbacks of a client that has gone
        assert wait_until(lambda: _counts(live)[0] - counts[0] >= len(values), WAIT), (
            f"{_counts(live)[0] - counts[0]} of {len(values)} updates reached the controller"
        )
        return _burst(live, log, since, counts, [Stream(slider, values, [t / 1000.0 for t in stamps])])
    finally:
        page.evaluate("() => window.__socket.close()")


# -- fixtures ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def live(live_app: LiveApp) -> LiveApp:  # noqa: F811 (browser's fixture, by this module's short name)
    return live_app


@pytest.fixture(scope="module")
def log(live: LiveApp) -> CommitLog:
    return CommitLog(live)


@pytest.fixture(scope="module")
def pages(browser, live):  # noqa: F811
    first = load_page(browser, live)
    second = load_page(browser, live)
    yield first, second
    second.close()
    first.close()


@dataclass(frozen=True)
class Memory:
    """What a run left behind: Python heap (tracemalloc), RSS, and viser's replay buffer before and after."""

    heap: int  # bytes still allocated of those allocated during the run
    rss: int  # bytes
    replay: tuple[int, int]

    def check(self) -> None:
        assert self.heap < HEAP_BOUND, f"the Python heap grew by {self.heap / 1024:.0f} KiB"
        assert self.rss < RSS_BOUND, f"RSS grew by {self.rss / 2**20:.1f} MiB"
        before, after = self.replay
        assert after <= before, f"viser's replay buffer grew from {before} to {after} messages"


def traced(live: LiveApp, run: Callable[[], Burst]) -> tuple[Burst, Memory]:
    replay = replay_buffer(live.server)
    gc.collect()
    rss = rss_bytes()
    tracemalloc.start()
    try:
        burst = run()
        gc.collect()
        heap = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    return burst, Memory(heap, rss_bytes() - rss, (replay, replay_buffer(live.server)))


@dataclass(frozen=True)
class Run:
    bursts: tuple[Burst, Burst]  # the second one traced
    memory: Memory
    response: float  # s, one input after the bursts -> its joints


@pytest.fixture(scope="module")
def typed(pages, live, log) -> Run:
    """1000 values typed in one page, then 500 + 500 in both pages at once (different sliders)."""
    first, second = pages
    assert live.app.controller.state.mode == Mode.SHAPE
    # r3 once from the second page: every slider the bursts move has its place in viser's buffers
    probe(second, live, log, R3, r3_probe_value(live))
    a = type_burst(live, log, [(first, ALPHA, sweep(ALPHA, 40.0, EVENTS))])
    plan = [(first, ALPHA, sweep(ALPHA, 130.0, EVENTS // 2, -1)), (second, R3, to_and_fro(EVENTS // 2))]
    b, memory = traced(live, lambda: type_burst(live, log, plan))
    time.sleep(0.2)  # an operator's next input, past viser's 50 ms send throttle
    return Run((a, b), memory, probe(first, live, log, R3, r3_probe_value(live)))


@pytest.fixture(scope="module")
def flooded(pages, live, log) -> Run:
    """Two floods of 1000 GuiUpdateMessages from the first page, the second one traced."""
    page = pages[0]
    a = flood(page, live, log, ALPHA, sweep(ALPHA, 60.0, EVENTS))
    b, memory = traced(
        live, lambda: flood(page, live, log, ALPHA, sweep(ALPHA, a.streams[0].values[-1] - 0.1, EVENTS, -1))
    )
    time.sleep(0.2)
    return Run((a, b), memory, probe(page, live, log, R3, r3_probe_value(live)))


# -- the checks ----------------------------------------------------------------------
def answers(run: Run, live: LiveApp) -> None:
    assert run.response < RESPONSE_BOUND, f"input -> joints took {1e3 * run.response:.0f} ms after the bursts"
    state = live.app.controller.state
    assert state.status.ok, state.status.text
    achieved = live.app.robin.shape_coordinates(state.q)  # the joints realise the target (Algorithm 2)
    np.testing.assert_allclose(achieved[:5], np.asarray(state.shape_target[:5]), rtol=0, atol=1e-9)
    assert abs(math.remainder(achieved[5] - state.shape_target[5], 2 * math.pi)) < 1e-9


def test_the_server_answers_an_input_after_typed_bursts(typed, live):
    answers(typed, live)


def test_typed_bursts_are_coalesced_and_nothing_stays_queued(typed):
    for burst in typed.bursts:
        assert burst.events == EVENTS
        assert 1 <= burst.solves <= burst.requests <= burst.events
        assert burst.solves * 10 <= burst.events, f"{burst.solves} solves for {burst.events} events"
        assert not burst.pending and burst.queued == 0
        assert burst.done.ok


def test_memory_stays_flat_over_a_second_typed_burst(typed):
    typed.memory.check()


def test_both_pages_show_the_servers_final_values(typed, pages, live):
    state = live.app.controller.state
    # the second burst moved alpha from the first page and r3 from the second: both changes survived it
    second = typed.bursts[1]
    assert ALPHA.same(ALPHA.gui(second.done.target), second.streams[0].values[-1])
    assert R3.same(R3.gui(second.done.target), second.streams[1].values[-1])
    for page in pages:
        for slider in (R3, ALPHA):
            expected = slider.gui(state.shape_target)
            assert wait_until(lambda p=page, s=slider, v=expected: s.same(read_number(p, s.label), v), WAIT), (
                f"a page shows {slider.label} = {read_number(page, slider.label)}, the server {expected}"
            )


def test_a_flood_past_the_client_throttle_is_coalesced(flooded):
    """Every update runs its callback (one request each), the controller solves a few of them, nothing is left."""
    for burst in flooded.bursts:
        assert burst.requests == EVENTS
        assert 1 <= burst.solves <= EVENTS // 4, f"{burst.solves} solves for {EVENTS} updates"
        assert not burst.pending and burst.queued == 0
        assert burst.done.ok


def test_memory_stays_flat_over_a_second_flood(flooded):
    flooded.memory.check()


def test_the_server_answers_an_input_after_the_floods(flooded, live):
    answers(flooded, live)
