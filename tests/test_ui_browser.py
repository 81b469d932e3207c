"""The browser tool end to end: ``swarmgail sim`` with its page in a real headless chromium.

One system (3 robots, foraging arena, rate factor 3) serves every test of the module, in
order; each test judges what happened from the ROS topics (poses, ``/swarm/behavior_state``,
the messages the page sent) or from the project's bag reader, never from page internals alone.
Each stage saves a screenshot under ``build/ui/``. The first test serves the page from a
bare :class:`~swarm_ui.server.UiServer` whose hello says other things than the project's
constants, to show the page draws what the server says. Pages without the run's token, of
another origin, or reached under another host name (DNS rebinding) are refused; after a restart
with a new token the page says so, and with the token kept it reconnects by itself.
"""
from __future__ import annotations

import http.server
import json
import math
import shutil
import threading
import time

import numpy as np
import pytest
from ros_system import wait_until
from ui_browser import (
    SimProcess,
    SwarmProbe,
    click,
    drag,
    launch_browser,
    open_page,
    page_positions,
    screenshot,
    wait_answer,
)

from swarm_bags.reader import read_bag
from swarm_behaviors.commands import BEHAVIORS
from swarm_robot.arena import Arena, parse_arena
from swarm_robot.robot_model import RADIUS
from swarm_ui.page import hello
from swarm_ui.scene import SceneState
from swarm_ui.server import UiServer

pytestmark = pytest.mark.ros
ROBOTS = 3


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = launch_browser(pw)
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def system(tmp_path_factory, browser):
    root = tmp_path_factory.mktemp("ui")
    system = {"root": root, "sim": SimProcess(robots=ROBOTS, log_dir=root / "logs", bag_dir=root / "bags")}
    try:
        system["sim"].wait_running()
        probe = system["probe"] = SwarmProbe(ROBOTS)
        wait_until(lambda: all(probe.received(probe.pose_topic(i)) for i in range(ROBOTS)), 30, "poses")
        system["errors"] = []
        system["page"] = open_page(browser, system["sim"].url, system["errors"])
        yield system
        system["page"].close()
    finally:
        if "probe" in system:
            system["probe"].close()
        sim = system["sim"]
        code = sim.stop()
        assert code == 0, "".join(sim.lines) + sim.node_log("swarm_ui")[-3000:]


@pytest.fixture
def ui(system):
    yield system
    assert not system["errors"], system["errors"]


def sent_once(probe, topic: str) -> list:
    """The messages on ``topic`` since it was cleared: exactly one, also half a second of sim time later."""
    wait_until(lambda: probe.received(topic), 20, f"a message on {topic}")
    probe.wait_sim_time(0.5, "late duplicates")
    sent = probe.received(topic)
    assert len(sent) == 1, sent
    return sent


ROBOT_SHAPES = """[...document.querySelectorAll('#layer-robots .robot')].map(g => [
    Number(g.querySelector('circle').getAttribute('r')), Number(g.querySelector('line').getAttribute('x2')),
    g.querySelector('circle').getAttribute('fill')])"""
"""Each robot as the page draws it: body radius (m), heading length (m), fill colour."""


def test_the_page_draws_robots_at_the_radius_the_server_sent(browser):
    radius, gray = 0.3, "#123456"  # not the project's 0.17 m, nor its colour of an unknown behaviour
    scene = SceneState(n_robots=2)
    for i, (x, y, th) in enumerate([(-1.0, 0.5, 0.0), (1.0, -0.5, math.pi / 2)]):
        scene.set_pose(i, 1, x, y, th)
    empty = Arena(mission="standing_still", name="empty")
    def greet(client: int) -> list[dict]:
        said = hello(client=client, n_robots=2, url="")
        said.update(robot_radius=radius, colors={**said["colors"], "unknown": gray})
        return [said, {"type": "arena", "arena": empty.to_dict(), "arena_file": "", "mission": empty.mission,
                       "seed": 1, "rate_factor": 1.0}]
    server = UiServer(host="127.0.0.1", port=0, frame=lambda: scene.frame(time.monotonic()),
                      on_action=lambda client, message: None, on_connect=greet, scene_rate=10.0)
    errors: list[str] = []
    try:
        page = open_page(browser, server.page_url, errors)
        assert page.evaluate("ui.config.robot_radius") == radius
        assert page.evaluate(ROBOT_SHAPES) == [[radius, radius, gray]] * 2
        # picking a robot by click uses the same radius: 0.25 m from its centre is on its body (not at 0.17 m)
        click(page, -1.0 + 0.25, 0.5)
        page.wait_for_function("ui.selected.size === 1", timeout=10_000)
        assert page.evaluate("[...ui.selected]") == [0]
        click(page, 1.0, -0.5 - 0.4)  # off both bodies: clears the selection
        page.wait_for_function("ui.selected.size === 0", timeout=10_000)
        screenshot(page, "radius_from_hello")
        page.close()
    finally:
        server.close()
    assert not errors, errors


def test_live_view_shows_the_arena_robots_features_and_clock(ui):
    page, probe = ui["page"], ui["probe"]
    assert page.locator("#layer-robots .robot[visibility=visible]").count() == ROBOTS
    assert page.evaluate("ui.config.robot_radius") == RADIUS
    assert [shape[:2] for shape in page.evaluate(ROBOT_SHAPES)] == [[RADIUS, RADIUS]] * ROBOTS
    buttons = page.locator("#behavior-buttons button")
    assert buttons.evaluate_all("bs => bs.map(b => b.dataset.behavior)") == list(BEHAVIORS)
    assert page.locator("#beacon-behavior option").all_inner_texts() == list(BEHAVIORS)
    assert page.locator("#layer-floor .patch").count() == 2  # the nest and the source
    assert page.locator("#features tr").count() == 23
    assert page.locator("#features tr").first.inner_text().startswith("average_speed")
    t0 = float(page.inner_text("#sim-time").split()[1])
    page.wait_for_function(f"ui.scene.t > {t0 + 1.0}", timeout=30_000)
    shown = page_positions(page)
    assert np.abs(shown - probe.positions()).max() < 0.05  # the robots stand where the pose topics say
    assert page.inner_text("#rec-flag") == "not recording"
    page.wait_for_function("ui.scene.rewards > 0", timeout=30_000)
    assert "return" in page.inner_text("#reward")
    # the same scene for rviz2 / Foxglove: every robot and both patches, in the world frame
    wait_until(lambda: probe.received("/swarm/markers"), 20, "a MarkerArray")
    markers = probe.received("/swarm/markers")[-1]
    assert sorted(i for ns, i, _ in markers if ns == "robots") == list(range(ROBOTS))
    assert sum(ns == "patches" for ns, _, _ in markers) == 2
    assert {frame for ns, _, frame in markers if ns} == {"world"}
    page.keyboard.press("?")
    assert page.locator("#help").is_visible()
    screenshot(page, "live_view_help")
    page.keyboard.press("Escape")
    assert not page.locator("#help").is_visible()
    screenshot(page, "live_view")


def test_drag_select_two_robots_and_send_them_to_a_clicked_point(ui):
    page, probe = ui["page"], ui["probe"]
    pos = page_positions(page)
    a, b = 0, 1
    box = 0.12
    drag(page, tuple(pos[a] - box), tuple(pos[a] + box))
    drag(page, tuple(pos[b] - box), tuple(pos[b] + box), shift=True)
    assert page.evaluate("[...ui.selected].sort()") == [a, b]
    assert page.inner_text("#selection-count").startswith("2 selected")
    target = np.array([-1.2, 1.2])
    assert np.linalg.norm(pos[[a, b]] - target, axis=1).min() > 0.8
    probe.clear("/swarm/command")
    page.keyboard.press("c")
    click(page, *target)
    answer = wait_answer(page)
    assert answer["state"] == "accepted", answer
    sent = sent_once(probe, "/swarm/command")
    command = sent[0]
    assert command["behavior"] == "come" and command["robots"] == [a, b], command
    assert np.abs(np.array(command["target"]) - target).max() <= 0.02, command
    screenshot(page, "demo_come_sent")
    # arrival, from the pose topics: both robots at rest near the target, the first one on it
    wait_until(lambda: probe.resting([a, b], over=2.0), 90, "the two robots to come to rest")
    end = probe.positions()
    dist = np.linalg.norm(end[[a, b]] - np.array(command["target"]), axis=1)
    assert dist.min() < 0.25 and dist.max() < 0.6, dist
    others = [i for i in range(ROBOTS) if i not in (a, b)]
    assert np.linalg.norm(end[others] - pos[others], axis=1).max() < 0.3  # the unselected robot stayed
    screenshot(page, "demo_come_arrived")


def test_a_beacon_placed_on_the_page_switches_a_robot(ui):
    page, probe = ui["page"], ui["probe"]
    pos = page_positions(page)
    robot = 2
    target = np.array([1.2, -1.2])
    page.select_option("#beacon-behavior", "come")
    page.fill("#beacon-radius", "0.3")
    page.keyboard.press("Escape")  # leave the radius field, so the key goes to the page
    probe.clear("/swarm/beacons")
    page.keyboard.press("b")
    click(page, *pos[robot])
    click(page, *target)
    answer = wait_answer(page)
    assert answer["state"] == "accepted", answer
    sent = sent_once(probe, "/swarm/beacons")
    assert len(sent[0]["beacons"]) == 1, sent
    beacon = sent[0]["beacons"][0]
    assert beacon["behavior"] == "come" and beacon["radius"] == 0.3
    wait_until(lambda: (probe.behavior_state() or {}).get("behaviors", [None] * ROBOTS)[robot] == "come",
               30, f"robot {robot} to switch to come")
    assert np.abs(np.array(probe.behavior_state()["targets"][robot]) - beacon["target"]).max() < 1e-3
    page.wait_for_function("document.querySelectorAll('#layer-beacons .beacon').length === 1", timeout=10_000)
    start = probe.positions()[robot]
    probe.wait_sim_time(3.0, "the switched robot to drive")
    moved = np.linalg.norm(start - beacon["target"]) - np.linalg.norm(probe.positions()[robot] - beacon["target"])
    assert moved > 0.3, moved
    screenshot(page, "demo_beacon")
    # delete it again: select it by clicking, Delete
    click(page, *beacon["center"])
    page.keyboard.press("Delete")
    assert wait_answer(page)["state"] == "accepted"
    wait_until(lambda: probe.received("/swarm/beacons")[-1] == {"beacons": []}, 20, "the empty beacon set")


def test_a_rejected_command_shows_the_reason_beside_it(ui):
    page = ui["page"]
    page.fill("#max-speed", "0.5")
    page.keyboard.press("Escape")
    page.keyboard.press("a")
    page.keyboard.press("r")
    answer = wait_answer(page)
    assert answer["what"] == "random all" and answer["state"] == "rejected", answer
    assert answer["status"] == "rejected: max_speed: must be in (0, 0.31] m/s, got 0.5", answer
    screenshot(page, "demo_rejected")
    page.fill("#max-speed", "")
    page.keyboard.press("Escape")


def test_record_a_bag_from_the_page_holds_the_page_commands(ui):
    page, probe, root = ui["page"], ui["probe"], ui["root"]
    page.fill("#bag-name", "page_demo")
    page.click("#record")
    page.wait_for_function("ui.scene.recording && ui.scene.recording.state === 'recording'", timeout=30_000)
    assert "recording page_demo" in page.inner_text("#rec-flag")
    page.keyboard.press("a")
    page.keyboard.press("r")
    assert wait_answer(page)["state"] == "accepted"
    command_id = page.evaluate("document.querySelector('#log li').dataset.id")
    probe.wait_sim_time(2.0, "recording")
    screenshot(page, "demo_recording")
    page.click("#record")
    answer = wait_answer(page)
    assert answer["state"] == "ok" and "wrote" in answer["status"], answer
    page.keyboard.press("s")
    assert wait_answer(page)["state"] == "accepted"
    bag = read_bag(root / "bags" / "page_demo")
    commands = [json.loads(m.decode().data) for m in bag.on("/swarm/command")]
    assert [c for c in commands if c.get("id") == command_id] == [
        {"behavior": "random", "robots": "all", "id": command_id}], commands
    statuses = [json.loads(m.decode().data) for m in bag.on("/swarm/command_status")]
    assert {"status": "accepted", "kind": "command", "id": command_id} in statuses
    assert len(bag.on("/vicon/robot_0/robot_0")) > 10


def draw_arena(page) -> None:
    """Clear the builder and draw a wall, a white circle, a black rectangle and a spawn zone."""
    page.keyboard.press("2")
    page.click("#build-clear")
    page.click("[data-tool=wall]")
    drag(page, (-1.5, 1.5), (-0.5, 1.5))
    page.click("[data-tool=white-circle]")
    drag(page, (-1.2, -1.2), (-0.8, -1.2))
    page.click("[data-tool=black-rectangle]")
    drag(page, (0.8, 0.8), (1.6, 1.4))
    page.click("[data-tool=spawn-rectangle]")
    drag(page, (-0.6, -0.6), (0.6, 0.6))
    page.fill("#arena-name", "page_built")
    page.fill("#arena-mission", "foraging")


def test_build_an_arena_export_reimport_equal_and_apply_it(ui):
    page, probe, root = ui["page"], ui["probe"], ui["root"]
    draw_arena(page)
    assert page.inner_text("#arena-summary").startswith("1 walls, 2 patches, 1 spawn zones")
    screenshot(page, "build_drawn")
    with page.expect_download() as first:
        page.click("#arena-export")
    exported = root / "exported.json"
    first.value.save_as(exported)
    data = json.loads(exported.read_text())
    arena = parse_arena(data)
    assert arena.name == "page_built" and len(arena.walls) == 1 and len(arena.patches) == 2
    assert np.allclose(arena.walls[0].start, (-1.5, 1.5), atol=0.02)
    assert arena.patches[0].shape == "circle" and abs(arena.patches[0].radius - 0.4) < 0.02
    assert arena.patches[1].color == "black" and np.allclose(arena.patches[1].size, (0.8, 0.6), atol=0.02)
    page.click("#build-clear")
    assert page.inner_text("#arena-summary").startswith("0 walls")
    page.set_input_files("#arena-import", str(exported))
    page.wait_for_function("document.querySelector('#arena-summary').textContent.startsWith('1 walls')",
                           timeout=20_000)
    with page.expect_download() as second:
        page.click("#arena-export")
    again = root / "exported_again.json"
    second.value.save_as(again)
    assert json.loads(again.read_text()) == data
    assert parse_arena(json.loads(again.read_text())) == arena
    # apply it to the running simulator: a reset into the new spawn zone
    page.click("#arena-apply")
    answer = wait_answer(page, timeout=30)
    assert answer["state"] == "ok" and "respawned" in answer["status"], answer
    wait_until(lambda: page.evaluate("ui.arena && ui.arena.name") == "page_built", 20, "the page to show the arena")
    probe.wait_sim_time(0.5, "poses after the reset")
    assert np.abs(probe.positions()).max() <= 0.6  # inside the new 1.2 m x 1.2 m spawn zone
    page.keyboard.press("1")
    page.wait_for_function("document.querySelectorAll('#layer-floor .wall').length === 1", timeout=10_000)
    screenshot(page, "build_applied")


def test_a_malformed_arena_shows_the_field_and_changes_nothing(ui):
    page, probe, root = ui["page"], ui["probe"], ui["root"]
    page.keyboard.press("2")
    before = page.inner_text("#arena-summary")
    bad = {"version": 1, "mission": "foraging",
           "patches": [{"color": "white", "shape": "circle", "center": [0.0, 0.0], "radius": -0.5}]}
    path = root / "bad.json"
    path.write_text(json.dumps(bad))
    page.set_input_files("#arena-import", str(path))
    page.wait_for_selector("#arena-error:not([hidden])", timeout=20_000)
    error = page.inner_text("#arena-error")
    assert error.startswith("patches[0].radius: must be positive"), error
    assert page.get_attribute("#arena-error", "data-field") == "patches[0].radius"
    assert page.inner_text("#arena-summary") == before  # the builder kept its arena
    screenshot(page, "build_error")
    # too many robots for the spawn zone: refused by apply, the simulator keeps running its arena
    page.fill("#arena-name", "tiny_spawn")
    page.evaluate("ui.build.spawn_zones = [{shape: 'rectangle', center: [0, 0], size: [0.4, 0.4]}]")
    page.click("#arena-apply")
    page.wait_for_selector("#arena-error:not([hidden])", timeout=20_000)
    assert page.inner_text("#arena-error").startswith("spawn_zones: too small for 3 robots")
    assert page.evaluate("ui.arena.name") == "page_built"
    probe.wait_sim_time(1.0, "the simulator to keep running")
    page.keyboard.press("1")


def test_pause_resume_rate_and_reset_with_a_seed_from_the_page(ui):
    page, probe = ui["page"], ui["probe"]
    page.keyboard.press("p")
    answer = wait_answer(page)
    assert answer["state"] == "ok" and answer["status"].startswith("paused at t="), answer
    paused_at = float(answer["status"].split("t=")[1].split()[0])
    page.wait_for_selector("#paused-flag:not([hidden])", timeout=10_000)
    wait_until(lambda: probe.sim_time() <= paused_at, 10, "the poses to stop at the pause")
    page.keyboard.press("p")
    assert wait_answer(page)["status"].startswith("running from t=")
    probe.wait_sim_time(0.5, "the clock to run again")
    page.fill("#rate-factor", "2")
    page.click("#rate-set")
    answer = wait_answer(page)
    assert answer["state"] == "ok" and answer["status"] == "rate factor 2", answer
    before = probe.positions()
    page.fill("#seed", "11")
    page.click("#reset")
    answer = wait_answer(page, timeout=30)
    assert answer["state"] == "ok" and "respawned with seed 11" in answer["status"], answer
    probe.wait_sim_time(0.5, "poses after the reset")
    assert np.linalg.norm(probe.positions() - before, axis=1).max() > 0.05  # respawned
    wait_until(lambda: page.evaluate("ui.seed") == 11, 10, "the page to show the seed")


BROWSER_NOISE = ("WebSocket connection to", "Failed to load resource")
"""What chromium itself logs of each refused or failed connection attempt (never the page's own errors)."""


def quiet(errors: list[str]) -> list[str]:
    return [e for e in errors if not any(noise in e for noise in BROWSER_NOISE)]


def refusals(sim, reason: str) -> int:
    """Lines of the UI node's log that report a refusal for ``reason``."""
    return sum("refused GET" in line and reason in line for line in sim.node_log("swarm_ui").splitlines())


def wait_refused(page, reason: str) -> None:
    page.wait_for_function(f"ui.refused === {json.dumps(reason)}", timeout=60_000)
    assert not page.evaluate("ui.connected") and page.evaluate("ui.framesReceived") == 0
    assert page.inner_text("#connection") == "refused"


def test_pages_without_the_token_of_another_origin_or_host_are_refused(ui, browser):
    sim, main = ui["sim"], ui["page"]
    address = f"http://127.0.0.1:{sim.port}/"
    errors: list[str] = []
    # the page without a token, and with another run's: served, but its WebSocket is refused; it says why
    lone = browser.new_page()
    lone.on("pageerror", lambda exc: errors.append(f"page error: {exc}"))
    lone.goto(address)
    wait_refused(lone, "no token")
    assert "refused this page (no token); open the URL `swarmgail sim` printed" in lone.inner_text("#banner")
    screenshot(lone, "refused_no_token")
    lone.goto(address + "?token=" + "x" * len(sim.token))
    wait_refused(lone, "wrong token")
    assert "a restarted simulator has a new token: open the URL it printed" in lone.inner_text("#banner")
    lone.close()
    # a page of another origin (another port of this host) opening a WebSocket with the right token
    with http_site() as other:
        foreign = browser.new_page()
        foreign.goto(other)
        opened = foreign.evaluate("""url => new Promise(done => { const ws = new WebSocket(url);
            ws.onopen = () => done('open'); ws.onclose = () => done('closed'); })""",
                                  f"ws://127.0.0.1:{sim.port}/ws?token={sim.token}")
        assert opened == "closed"
        foreign.close()
    # DNS rebinding: another name that resolves to 127.0.0.1, with the right token: the page itself is refused
    rebinding = browser.browser_type.launch(executable_path=shutil.which("chromium"), headless=True, args=[
        "--no-sandbox", "--host-resolver-rules=MAP evil.example 127.0.0.1"])
    try:
        page = rebinding.new_page()
        response = page.goto(f"http://evil.example:{sim.port}/?token={sim.token}")
        assert response.status == 403
        assert page.inner_text("body").startswith(f"refused: foreign Host 'evil.example:{sim.port}'")
    finally:
        rebinding.close()
    # each refusal logged once with its reason, no traceback; the real page kept its scenes
    reasons = ["no token", "wrong token", f"foreign Origin '{other.rstrip('/')}'",
               f"foreign Host 'evil.example:{sim.port}'"]
    wait_until(lambda: all(refusals(sim, r) for r in reasons), 20, "the refusals in the UI node's log")
    assert [refusals(sim, r) for r in reasons] == [1] * len(reasons), sim.node_log("swarm_ui")[-3000:]
    assert "Traceback" not in sim.node_log("swarm_ui")
    assert not errors, errors
    t0 = main.evaluate("ui.scene.t")
    main.wait_for_function(f"ui.connected && ui.scene.t > {t0 + 0.5}", timeout=30_000)


class http_site:
    """A page of another origin: a bare HTTP server on another port of 127.0.0.1 (``with``: its URL)."""

    def __enter__(self) -> str:
        class Blank(http.server.BaseHTTPRequestHandler):
            def do_GET(self):
                body = b"<!DOCTYPE html><title>another site</title>"
                self.send_response(200)
                self.send_header("Content-Type", "text/html")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):
                pass
        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Blank)
        threading.Thread(target=self.server.serve_forever, daemon=True).start()
        return f"http://127.0.0.1:{self.server.server_address[1]}/"

    def __exit__(self, *exc) -> None:
        self.server.shutdown()
        self.server.server_close()


def test_after_a_restart_the_page_says_it_needs_the_new_url_or_reconnects_with_a_kept_token(ui):
    """A restarted `swarmgail sim` has a new token: the open page cannot connect, says so and stops trying;
    the new URL works. Restarted with the same token (SWARM_UI_TOKEN), the page reconnects by itself."""
    page, system = ui["page"], ui
    sockets: list = []
    page.on("websocket", lambda ws: sockets.append(ws.url))
    old = system["sim"]
    system["probe"].close()
    assert old.stop() == 0, "".join(old.lines)
    page.wait_for_function("!ui.connected", timeout=20_000)
    assert "reconnecting" in page.inner_text("#banner")
    sim = SimProcess(robots=ROBOTS, log_dir=system["root"] / "logs2", bag_dir=system["root"] / "bags", port=old.port)
    system["sim"] = sim
    system["probe"] = SwarmProbe(ROBOTS)
    assert sim.token != old.token
    sim.wait_running()
    page.wait_for_function("ui.refused === 'wrong token'", timeout=60_000)
    assert not page.evaluate("ui.connected")
    assert "(wrong token); a restarted simulator has a new token: open the URL it printed" in page.inner_text(
        "#banner")
    screenshot(page, "restarted_new_token")
    tried = len(sockets)
    time.sleep(3.0)  # three reconnection periods: it stopped trying
    assert len(sockets) == tried
    assert refusals(sim, "wrong token") == 1, sim.node_log("swarm_ui")[-3000:]
    page.goto(sim.url)
    page.wait_for_function("ui.connected && ui.scene && ui.scene.t !== null", timeout=60_000)
    assert page.evaluate("ui.refused") is None
    # the same token kept across a restart: the page reconnects by itself
    system["probe"].close()
    assert sim.stop() == 0, "".join(sim.lines)
    page.wait_for_function("!ui.connected", timeout=20_000)
    assert "reconnecting" in page.inner_text("#banner")
    kept = SimProcess(robots=ROBOTS, log_dir=system["root"] / "logs3", bag_dir=system["root"] / "bags",
                      port=old.port, token=sim.token)
    system["sim"] = kept
    system["probe"] = SwarmProbe(ROBOTS)
    assert kept.token == sim.token and kept.port == old.port
    kept.wait_running()
    page.wait_for_function("ui.connected && ui.scene && ui.scene.t !== null", timeout=60_000)
    assert "Reconnected" in page.inner_text("#banner")
    # the browser itself logs each refused or failed connection attempt; nothing else may show
    system["errors"][:] = quiet(system["errors"])
    assert page.evaluate("ui.arena.name") == "foraging"
    screenshot(page, "reconnected")
