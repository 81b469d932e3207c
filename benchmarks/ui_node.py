"""The browser tool at 3 and 100 robots: scenes per second a real page receives, and the UI node's CPU share.

For N = 3 and 100 robots (``crowd`` arena, real time) three processes run: the simulator
node, the behaviours node (it publishes ``/swarm/behavior_state``) and the UI node
(``python -m swarm_ui.node``, scene rate 15 Hz, markers at 2 Hz). Debian's chromium
(Playwright, headless) opens the page; every robot is given Random, so the scene changes
all the time. Over each window the page's count of scene messages gives the update rate
a person sees, and ``/proc/<pid>/stat`` the UI node's CPU time (user + system, in cores).
The machine's 1-minute load average is recorded with each case: on a shared machine every
process waits for a core, the UI node's pushes included. The goal of issue 13 is the
baseline: 10 Hz at 100 robots under 0.2 cores. The scene core alone
(:meth:`SceneState.frame` + ``json.dumps`` at 100 robots) is timed in-process as well,
frames per second on one core.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import numpy as np
from sim_node import cpu_seconds
from timing import FULL, QUICK, rate

from swarm_interface.workspace import ARENA_DIR
from swarm_ui.access import TOKEN_ENV, new_token

ROBOTS = (3, 100)
SCENE_RATE = 15.0
GOAL_RATE = 10.0
GOAL_CORES = 0.2
START_TIMEOUT = 90.0
FRAMES = "[ui.framesReceived, ui.framesDrawn]"
"""Scenes the page has received, and drawn (the newest one per animation frame)."""


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def start(module: str, params: dict, env: dict | None = None) -> subprocess.Popen:
    args = [arg for k, v in params.items() for arg in ("-p", f"{k}:={v}")]
    return subprocess.Popen([sys.executable, "-m", module, "--ros-args", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=env)


def measure(robots: int, *, windows: int, seconds: float) -> dict:
    """``{"rate": scenes/s received, "drawn": scenes/s drawn, "cpu": UI node cores, "load": 1-min load}``
    of the window with the lowest CPU share (a busy machine only adds to it)."""
    from playwright.sync_api import sync_playwright

    arena = str(ARENA_DIR / "crowd.json")
    port = free_port()
    token = new_token()  # the page's token, given to the UI node as `swarmgail sim` does
    procs = [
        start("swarm_sim_node.node", {"robots": robots, "arena_file": arena, "rate_factor": 1.0}),
        start("swarm_behaviors.node", {"robots": robots, "arena_file": arena, "use_sim_time": "true"}),
        start("swarm_ui.node", {"robots": robots, "arena_file": arena, "port": port, "scene_rate": SCENE_RATE},
              env={**os.environ, TOKEN_ENV: token}),
    ]
    ui = procs[2]
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=shutil.which("chromium"), args=["--no-sandbox"])
            page = browser.new_page(viewport={"width": 1366, "height": 820})
            deadline = time.monotonic() + START_TIMEOUT
            while True:
                try:
                    page.goto(f"http://127.0.0.1:{port}/?token={token}")
                    break
                except Exception as exc:
                    if time.monotonic() > deadline or ui.poll() is not None:
                        raise RuntimeError("the UI node did not serve its page") from exc
                    time.sleep(0.5)
            page.wait_for_function("ui.scene && ui.scene.x.every(v => v !== null)", timeout=START_TIMEOUT * 1000)
            page.evaluate("""() => ui.ws.send(JSON.stringify({type: 'command', req: 1,
                             command: {behavior: 'random', robots: 'all'}}))""")
            time.sleep(2.0)
            best = None
            for _ in range(windows):
                w0, (f0, d0), c0 = time.monotonic(), page.evaluate(FRAMES), cpu_seconds(ui.pid)
                time.sleep(seconds)
                w1, (f1, d1), c1 = time.monotonic(), page.evaluate(FRAMES), cpu_seconds(ui.pid)
                window = {"rate": (f1 - f0) / (w1 - w0), "drawn": (d1 - d0) / (w1 - w0), "cpu": (c1 - c0) / (w1 - w0),
                          "load": os.getloadavg()[0]}
                if best is None or window["cpu"] < best["cpu"]:
                    best = window
            browser.close()
        return best
    finally:
        for proc in procs:
            proc.send_signal(signal.SIGINT)
        for proc in procs:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def frame_rate(robots: int, seconds: float) -> float:
    """Frames per second of the scene core (frame + JSON text) for ``robots`` robots in motion."""
    from swarm_ui.scene import SceneState

    scene = SceneState(n_robots=robots)
    rng = np.random.default_rng(0)
    state = {"step": 0}

    def chunk() -> float:
        for _ in range(10):
            k = state["step"] = state["step"] + 1
            scene.set_clock(k * 100_000_000, wall=k * 0.1)
            for i, (x, y) in enumerate(rng.uniform(-2, 2, (robots, 2)).tolist()):
                scene.set_pose(i, k * 100_000_000, x, y, 0.5)
            json.dumps(scene.frame(k * 0.1))
        return 10.0
    return rate(chunk, seconds)


def run(*, quick: bool = False) -> list[dict]:
    os.environ["ROS_DOMAIN_ID"] = str(150 + os.getpid() % 80)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    windows, seconds = (1, 2.0) if quick else (3, 4.0)
    timing = f"best of {windows} windows of {seconds:g} s (lowest CPU), robots on Random"
    records = []
    for robots in ROBOTS:
        result = measure(robots, windows=windows, seconds=seconds)
        params = {"robots": robots, "scene_rate_hz": SCENE_RATE, "rate_factor": 1.0, "arena": "crowd",
                  "timing": timing, "load_average": round(result["load"], 1)}
        records += [
            {"benchmark": "ui_page_scene_rate", "params": params, "value": result["rate"], "unit": "scenes/s",
             "baseline": "goal 10 Hz", "baseline_value": GOAL_RATE, "ratio": result["rate"] / GOAL_RATE},
            {"benchmark": "ui_page_draw_rate", "params": params, "value": result["drawn"], "unit": "scenes/s",
             "baseline": "goal 10 Hz", "baseline_value": GOAL_RATE, "ratio": result["drawn"] / GOAL_RATE},
            {"benchmark": "ui_node_cpu_share", "params": params, "value": result["cpu"], "unit": "cores",
             "baseline": "goal 0.2 cores", "baseline_value": GOAL_CORES, "ratio": result["cpu"] / GOAL_CORES},
        ]
    protocol = QUICK if quick else FULL
    per_second = max(frame_rate(100, protocol.seconds) for _ in range(protocol.repeats))
    records.append({"benchmark": "ui_scene_core_frames", "params": {"robots": 100, "timing": protocol.statistic},
                    "value": per_second, "unit": "frames/s (one core)", "baseline": "scene rate 15 Hz",
                    "baseline_value": SCENE_RATE, "ratio": per_second / SCENE_RATE})
    return records
