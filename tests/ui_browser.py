"""Helpers of the browser tests: ``swarmgail sim`` as a real process, a probe on its topics, and a
headless Debian chromium driven by Playwright on its page.

Everything the tests judge comes from the ROS topics (poses, behaviour state, the messages the
page sent) or from the page's own text; waits have deadlines and movement is judged by the
stamps of simulated time.
"""
from __future__ import annotations

import json
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped
from ros_system import Probe, wait_until
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from swarm_behaviors.node import STATE_QOS
from swarm_interface import topics
from swarm_ui.access import TOKEN_ENV

REPO = Path(__file__).resolve().parent.parent
SHOTS = REPO / "build" / "ui"
URL = re.compile(r"open (http://127\.0\.0\.1:(\d+)/\?token=([\w-]+))$")
"""The URL ``swarmgail sim`` prints on its first line: the page's address, port, and the run's token."""
STATUS = re.compile(r"sim\s+[\d.]+ s \|")
MARKERS = "/swarm/markers"


class SimProcess:
    """``swarmgail sim`` with its page on ``port`` (0: any free port); ``url`` (with the token), ``port`` and
    ``token`` as it printed them on its first line.

    ``token``: the page's token, kept across restarts (``SWARM_UI_TOKEN``); None, as a user runs it: a new
    one for this run.
    """

    def __init__(self, *, robots: int, log_dir: Path, bag_dir: Path, port: int = 0, rate_factor: float = 3.0,
                 seed: int = 3, mission: str = "foraging", token: str | None = None):
        cmd = [sys.executable, "-m", "swarmgail.cli", "sim", "--robots", str(robots), "--mission", mission,
               "--rate-factor", str(rate_factor), "--seed", str(seed), "--ui-port", str(port),
               "--log-dir", str(log_dir), "--bag-dir", str(bag_dir), "--status-period", "1"]
        self.log_dir = log_dir
        env = {k: v for k, v in os.environ.items() if k != TOKEN_ENV}
        if token is not None:
            env[TOKEN_ENV] = token
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        self.lines: list[str] = []
        self._queue: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()
        first = self._next(60)
        match = URL.search(first.rstrip("\n"))
        assert match, f"the first line names no URL: {first!r}"
        self.url, self.port, self.token = match.group(1), int(match.group(2)), match.group(3)

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line)
            self._queue.put(line)

    def _next(self, timeout: float) -> str:
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            raise AssertionError(f"swarmgail sim printed nothing for {timeout} s: {''.join(self.lines)}") from None

    def wait_running(self, timeout: float = 60) -> None:
        """Until the first status line, and the page served at :attr:`url` (the UI node may start later)."""
        deadline = time.monotonic() + timeout
        while not STATUS.search(self._next(max(0.1, deadline - time.monotonic()))):
            assert self.proc.poll() is None, "".join(self.lines)
        deadline = time.monotonic() + timeout
        while True:
            try:
                with urllib.request.urlopen(self.url, timeout=5) as response:
                    if response.status == 200:
                        return
            except OSError:
                pass
            assert self.proc.poll() is None, "".join(self.lines)
            assert time.monotonic() < deadline, f"the page at {self.url} was not served: {''.join(self.lines)}"
            time.sleep(0.25)

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def node_log(self, name: str) -> str:
        path = self.log_dir / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""


class SwarmProbe(Probe):
    """Records every robot's pose (x, y, stamp s), the behaviour state and the page's messages."""

    def __init__(self, robots: int):
        super().__init__("ui_test_probe")
        self.robots = robots
        for i in range(robots):
            self.record(topics.robot_topic(topics.POSE, i), PoseStamped, convert=lambda m: (
                m.pose.position.x, m.pose.position.y, m.header.stamp.sec + m.header.stamp.nanosec * 1e-9))
        self.record(topics.BEHAVIOR_STATE, String, qos=STATE_QOS, convert=lambda m: json.loads(m.data))
        for topic in (topics.COMMAND, topics.BEACONS, topics.COMMAND_STATUS):
            self.record(topic, String, convert=lambda m: json.loads(m.data))
        self.record(MARKERS, MarkerArray, convert=lambda m: [(k.ns, k.id, k.header.frame_id) for k in m.markers])

    def pose_topic(self, i: int) -> str:
        return topics.robot_topic(topics.POSE, i)

    def path(self, i: int) -> np.ndarray:
        """Robot i's poses so far, (K, 3): x m, y m, stamp s."""
        return np.array(self.received(self.pose_topic(i))).reshape(-1, 3)

    def positions(self) -> np.ndarray:
        return np.array([self.received(self.pose_topic(i))[-1][:2] for i in range(self.robots)])

    def sim_time(self) -> float:
        return min(self.received(self.pose_topic(i))[-1][2] for i in range(self.robots))

    def wait_sim_time(self, seconds: float, what: str, timeout: float = 90) -> None:
        """Wait until every robot's pose is stamped ``seconds`` of simulated time after now."""
        t0 = self.sim_time()
        wait_until(lambda: self.sim_time() >= t0 + seconds, timeout, f"{seconds:g} s of simulated time ({what})")

    def resting(self, robots, *, over: float = 2.0, tolerance: float = 0.01) -> bool:
        """Whether the given robots moved less than ``tolerance`` m over the last ``over`` s of simulated time."""
        for i in robots:
            p = self.path(i)
            recent = p[p[:, 2] >= p[-1, 2] - over]
            if p[-1, 2] - p[0, 2] < over or np.abs(recent[:, :2] - recent[-1, :2]).max() > tolerance:
                return False
        return True

    def behavior_state(self) -> dict | None:
        states = self.received(topics.BEHAVIOR_STATE)
        return states[-1] if states else None


def launch_browser(playwright):
    """Debian's chromium, headless, driven by Playwright."""
    path = shutil.which("chromium")
    assert path, "chromium is not installed: run `make browser` (make test does)"
    return playwright.chromium.launch(executable_path=path, args=["--no-sandbox"], headless=True)


def open_page(browser, url: str, errors: list[str]):
    """A new page on ``url`` that appends console errors and page errors to ``errors``."""
    page = browser.new_page(viewport={"width": 1366, "height": 820}, accept_downloads=True)
    page.on("console", lambda msg: errors.append(f"console {msg.type}: {msg.text}") if msg.type == "error" else None)
    page.on("pageerror", lambda exc: errors.append(f"page error: {exc}"))
    page.goto(url)
    page.wait_for_function("window.ui && ui.framesReceived > 3 && ui.scene && ui.scene.x.every(v => v !== null)",
                           timeout=60_000)
    return page


def screenshot(page, name: str) -> Path:
    SHOTS.mkdir(parents=True, exist_ok=True)
    path = SHOTS / f"{name}.png"
    page.screenshot(path=str(path))
    return path


def client_point(page, x: float, y: float) -> tuple[float, float]:
    """Where the world point (x, y) m is on the screen."""
    return tuple(page.evaluate("([x, y]) => ui.worldToClient(x, y)", [x, y]))


def drag(page, a: tuple[float, float], b: tuple[float, float], *, shift: bool = False, steps: int = 8) -> None:
    """Press at world point ``a``, move to ``b`` and release (holding Shift if asked)."""
    if shift:
        page.keyboard.down("Shift")
    page.mouse.move(*client_point(page, *a))
    page.mouse.down()
    page.mouse.move(*client_point(page, *b), steps=steps)
    page.mouse.up()
    if shift:
        page.keyboard.up("Shift")


def click(page, x: float, y: float) -> None:
    page.mouse.click(*client_point(page, x, y))


def page_positions(page) -> np.ndarray:
    """The robot positions (N, 2) m the page shows."""
    return np.array(page.evaluate("[ui.scene.x, ui.scene.y]")).T  # the page keeps metres


def last_log(page) -> dict:
    """The newest entry of the page's action log: its text and its answer."""
    return page.evaluate("""() => { const li = document.querySelector('#log li');
        return li ? {what: li.querySelector('.what').textContent, state: li.dataset.state || 'pending',
                     status: li.querySelector('.status').textContent} : null; }""")


def wait_answer(page, timeout: float = 20) -> dict:
    """The newest action's answer once it has one (accepted/ok or rejected/failed)."""
    page.wait_for_function("() => { const li = document.querySelector('#log li'); return li && li.dataset.state; }",
                           timeout=timeout * 1000)
    return last_log(page)


# ------------------------------------------------------------ a hand-style demonstration

HAND_TARGET = (0.0, 0.0)
"""Where the hand demonstration of Aggregation sends every robot: the arena centre (m)."""
HAND_SECONDS = 55.0
"""Simulated seconds the hand demonstration records (the re-executed episode is 51 s)."""


@dataclass(frozen=True)
class HandRecording:
    """What :func:`record_hand_aggregation` did: the bag and what the page and the topics showed."""

    path: Path
    """The bag directory the page's recorder wrote."""
    command: dict
    """The page's Come command as it went out on ``/swarm/command``."""
    answer: dict
    """The page's action-log entry of the Come command once the behaviours node answered."""
    sim_start: float
    """Simulated time (s) of the newest poses once the recorder had started (it creates the bag directory
    then; the bag starts at or just before it)."""
    sim_stop: float
    """Simulated time (s) when Record was clicked again."""
    sim_clicked: float
    """Simulated time (s) of the newest poses just before Record was clicked: the bag cannot start earlier."""
    sim_stopped: float
    """Simulated time (s) of the newest poses 2 s (simulated) after the page had the stop's answer: the bag
    ends before it."""
    wall_seconds: float
    """Wall seconds from starting the simulator to its exit."""


def record_hand_aggregation(out_dir: Path, name: str, *, robots: int = 3, rate_factor: float = 3.0, seed: int = 3,
                            seconds: float = HAND_SECONDS, log_dir: Path | None = None,
                            timeout: float = 240.0) -> HandRecording:
    """Record ``out_dir/name``: the Aggregation mission demonstrated by hand through the browser tool.

    Starts ``swarmgail sim --mission aggregation`` (its page records into ``out_dir``), opens the
    page in headless chromium and acts as a person: types the bag name, clicks Record, presses
    ``a`` (select all) and ``c`` (Come), clicks the arena centre, and clicks Record again once
    ``seconds`` of simulated time (from the pose stamps) have passed since the recorder started (the
    bag ends about a second of simulated time later: the stop's round trip and the recorder's grace).
    Every wait has a deadline (``timeout`` wall seconds for the recording);
    AssertionError when the page, the behaviours node or the simulator misbehaves.
    """
    from playwright.sync_api import sync_playwright

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if (out_dir / name).exists():
        raise FileExistsError(f"{out_dir / name} exists already; remove it or choose another name")
    log_dir = Path(log_dir) if log_dir is not None else Path(tempfile.mkdtemp(prefix="hand_demo_logs_"))
    begin = time.monotonic()
    sim = SimProcess(mission="aggregation", robots=robots, rate_factor=rate_factor, seed=seed, log_dir=log_dir,
                     bag_dir=out_dir)
    probe = None
    try:
        sim.wait_running()
        probe = SwarmProbe(robots)
        wait_until(lambda: all(probe.received(probe.pose_topic(i)) for i in range(robots)), 30, "poses")
        errors: list[str] = []
        with sync_playwright() as pw:
            browser = launch_browser(pw)
            try:
                page = open_page(browser, sim.url, errors)
                page.fill("#bag-name", name)
                sim_clicked = probe.sim_time()
                page.click("#record")
                started = wait_answer(page, timeout=30)
                assert started["state"] == "ok", started
                # the recorder starts at the first /clock it gets, after discovery: seconds later on a busy
                # machine. It creates the bag directory then; the recording is timed from that moment.
                wait_until((out_dir / name).exists, 30, f"the recorder to create {out_dir / name}")
                sim_start = probe.sim_time()
                page.wait_for_function("ui.scene.recording && ui.scene.recording.state === 'recording'",
                                       timeout=30_000)
                page.keyboard.press("a")
                page.keyboard.press("c")
                click(page, *HAND_TARGET)
                answer = wait_answer(page)
                assert answer["state"] == "accepted", answer
                command_id = page.evaluate("document.querySelector('#log li').dataset.id")
                def sent() -> list[dict]:
                    return [c for c in probe.received(topics.COMMAND) if c.get("id") == command_id]
                wait_until(sent, 20, f"the page's command {command_id} on {topics.COMMAND}")
                command = sent()[0]
                screenshot(page, "hand_come_sent")
                wait_until(lambda: probe.sim_time() >= sim_start + seconds, timeout,
                           f"{seconds:g} s of simulated time since the recording started")
                sim_stop = probe.sim_time()
                screenshot(page, "hand_before_stop")
                page.click("#record")
                stopped = wait_answer(page, timeout=30)
                assert stopped["state"] == "ok" and "wrote" in stopped["status"], stopped
                answered = probe.sim_time()  # the probe may lag the recorder: 2 s of simulated time more bound it
                wait_until(lambda: probe.sim_time() >= answered + 2.0, 60, "2 s of simulated time after the stop")
                sim_stopped = probe.sim_time()
            finally:
                browser.close()
        assert not errors, errors
    finally:
        if probe is not None:
            probe.close()
        code = sim.stop()
    assert code == 0, "".join(sim.lines) + sim.node_log("swarm_ui")[-3000:]
    return HandRecording(path=out_dir / name, command=command, answer=answer, sim_start=sim_start,
                         sim_stop=sim_stop, sim_clicked=sim_clicked, sim_stopped=sim_stopped,
                         wall_seconds=time.monotonic() - begin)
