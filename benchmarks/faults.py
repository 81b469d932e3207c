"""Fault injection: the reliability figures of issue 10, measured on the real nodes over real DDS.

Run by ``make bench`` (module ``faults`` of :mod:`run`) or, with items 4 (:mod:`faults_resume`)
and 7 (:mod:`faults_load`), by ``make faults`` (``benchmarks/run.py --only faults faults_resume
faults_load``). Each item of issue 10 is one function returning its
records (:data:`ITEMS`, in the order they run); add an item by adding a function there.
Records follow the harness's schema (README.md); ``params["item"]`` is the issue item and
``params["goal"]`` the value the system must reach. Figures are counts, not times:

* item 1, :func:`command_bursts`: commands and beacon sets answered, in order, out of a
  burst of 50 (then a ``stop``), and out of 1,000 commands/s for 10 s (2 s with ``--quick``),
  sent to the behaviours node with the command QoS.
* item 2, :func:`busy_domain`: with ``swarmgail sim`` running, ``swarmgail demo`` in its
  domain must refuse (exit 1) and the sim's clock must never step back.
* item 5, :func:`orphans_and_shm`: node processes still running after their starter
  (``swarmgail sim``, ``swarmgail train --launch-sim-nodes 1``) was SIGKILLed, and the
  FastDDS segments of SIGKILLed processes left in /dev/shm once an orchestrator started.
* issue 24, item 1, :func:`ui_access` (``params["issue"] == 24``): the browser tool of a running
  ``swarmgail sim`` answering a WebSocket of a foreign ``Origin``, a page and a WebSocket of a
  foreign ``Host`` (DNS rebinding), and a WebSocket without or with a wrong token: the HTTP
  status of each (goal 403, and no action performed); the printed URL's own page still drives the
  swarm (101 and its pause answered), the refusals are logged once per client and reason with
  no traceback, and the simulation goes on.
* issue 24, item 2, :func:`disk_full_recording`: ``swarmgail record`` beside a running ``swarmgail
  sim`` writing onto a 256 KiB tmpfs (a private mount namespace, ``unshare -m``; where that is not
  allowed, an injected ENOSPC): the messages read back from the bag (goal: as many as its one
  line says were kept), the exit status, the line, whether the bag is closed with metadata, and
  whether the sim went on.

Every wait has a deadline (a figure then shows the shortfall); nothing is timed. The ROS
domain is ``ROS_DOMAIN_ID`` or 70.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

BURST = 50
RATE = 1000.0
"""Commands per second of the sustained load."""
DEADLINE = 60.0
"""Wall seconds any one wait may take."""


def _record(name: str, value: float, unit: str, *, item: int, goal: float, **params) -> dict:
    return {"benchmark": f"faults_{name}", "params": {"item": item, "goal": goal, **params}, "value": float(value),
            "unit": unit, "baseline": None, "baseline_value": None, "ratio": None}


def _env() -> dict:
    from swarmgail.ros_env import apply_ros_defaults

    env = apply_ros_defaults(dict(os.environ), domain_id=os.environ.get("ROS_DOMAIN_ID", "70"))
    os.environ.update(env)
    return env


def _wait(condition, timeout: float = DEADLINE, poll: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll)
    return True


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (OSError, IndexError):
        return False


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


# ------------------------------------------------------------------ item 1


def command_bursts(*, quick: bool = False) -> list[dict]:
    """Item 1: every command and beacon set answered, in order, in a burst and under a sustained load."""
    import rclpy
    from std_msgs.msg import String

    from swarm_interface.qos import COMMAND_QOS
    from swarm_interface.spin import BackgroundNode

    env = _env()
    seconds = 2.0 if quick else 10.0
    node = subprocess.Popen([sys.executable, "-m", "swarm_behaviors.node", "--ros-args", "-p", "robots:=3"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    probe = BackgroundNode("faults_commands")
    answers: list[dict] = []
    try:
        probe.node.create_subscription(String, "/swarm/command_status",
                                       lambda m: answers.append(json.loads(m.data)), COMMAND_QOS)
        commands = probe.node.create_publisher(String, "/swarm/command", COMMAND_QOS)
        beacons = probe.node.create_publisher(String, "/swarm/beacons", COMMAND_QOS)
        if not _wait(lambda: commands.get_subscription_count() and beacons.get_subscription_count()
                     and probe.node.count_publishers("/swarm/command_status")):
            raise RuntimeError("the behaviours node did not come up")
        time.sleep(0.5)

        def answered(kind: str, ids: list[str]) -> tuple[int, bool]:
            want = set(ids)
            _wait(lambda: sum(a.get("id") in want for a in list(answers) if a["kind"] == kind) >= len(ids))
            got = [a["id"] for a in list(answers) if a["kind"] == kind and a.get("id") in want]
            return len(got), got == ids

        ids = [f"burst-{k}" for k in range(BURST)] + ["burst-stop"]
        for k, cid in enumerate(ids):
            behavior = "stop" if cid == "burst-stop" else ("random", "deploy")[k % 2]
            commands.publish(String(data=json.dumps({"behavior": behavior, "robots": "all", "id": cid})))
        n_commands, commands_in_order = answered("command", ids)
        set_ids = [f"set-{k}" for k in range(BURST)]
        for k, sid in enumerate(set_ids):
            zone = {"center": [0.0, 0.0], "radius": 0.1 + 0.01 * k, "behavior": "stop"}
            beacons.publish(String(data=json.dumps({"id": sid, "beacons": [zone]})))
        n_sets, sets_in_order = answered("beacons", set_ids)

        load_ids = [f"load-{k}" for k in range(int(RATE * seconds))]
        start = time.monotonic()
        for k, cid in enumerate(load_ids):
            while time.monotonic() < start + k / RATE:
                time.sleep(0.0002)
            commands.publish(String(data=json.dumps({"behavior": "stop", "robots": "all", "id": cid})))
        n_load, load_in_order = answered("command", load_ids)
    finally:
        probe.close()
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=15)
        except subprocess.TimeoutExpired:
            node.kill()
        if rclpy.ok():
            rclpy.try_shutdown()
    return [
        _record("burst_commands_answered", n_commands, f"of {len(ids)} answered", item=1, goal=len(ids),
                in_order=commands_in_order, burst=BURST),
        _record("burst_beacon_sets_answered", n_sets, f"of {len(set_ids)} answered", item=1, goal=len(set_ids),
                in_order=sets_in_order, burst=BURST),
        _record("sustained_commands_answered", n_load, f"of {len(load_ids)} answered", item=1, goal=len(load_ids),
                in_order=load_in_order, rate_hz=RATE, seconds=seconds),
    ]


# ------------------------------------------------------------------ item 2


def busy_domain(*, quick: bool = False) -> list[dict]:
    """Item 2: `swarmgail demo` beside a running `swarmgail sim` refuses and leaves the sim's clock alone."""
    import tempfile

    env = _env()
    sim = subprocess.Popen([sys.executable, "-m", "swarmgail.cli", "sim", "--no-ui", "--robots", "3",
                            "--rate-factor", "2", "--status-period", "0.5"], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        if not _wait(lambda: "RTF" in (sim.stdout.readline() or "RTF"), DEADLINE):
            raise RuntimeError("swarmgail sim did not start")
        with tempfile.TemporaryDirectory() as tmp:
            demo = subprocess.run([sys.executable, "-m", "swarmgail.cli", "demo", "--mission", "foraging", "--out",
                                   str(Path(tmp) / "hijack")], env=env, capture_output=True, text=True, timeout=300)
            bag_written = (Path(tmp) / "hijack").exists()
        sim.send_signal(signal.SIGINT)
        sim.wait(timeout=30)
        stderr = sim.stderr.read()
    finally:
        if sim.poll() is None:
            sim.kill()
            sim.wait()
    return [
        _record("demo_in_busy_domain_refused", demo.returncode == 1 and not bag_written, "1 = refused", item=2,
                goal=1, exit_code=demo.returncode),
        _record("sim_clock_jumps_caused_by_demo", stderr.count("went back"), "jumps", item=2, goal=0),
    ]


# ------------------------------------------------------------------ item 5


def orphans_and_shm(*, quick: bool = False) -> list[dict]:
    """Item 5: no node outlives its SIGKILLed starter; dead processes' segments are gone once an orchestrator starts."""
    import tempfile

    from swarm_interface.processes import MIN_AGE, SHM_DIR, stale_segments

    env = _env()
    before = {p.name for p in stale_segments(min_age=0.0)}

    def kill_starter(cmd: list[str], is_node, expected: int) -> tuple[int, int]:
        """(nodes it had started, nodes still running a deadline after the starter was SIGKILLed)."""
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        nodes: list[int] = []
        try:
            def started() -> bool:
                nodes[:] = [c for c in _children(proc.pid) if is_node(c)]
                return len(nodes) >= expected or proc.poll() is not None
            _wait(started, 120)
            time.sleep(3.0)  # let the nodes' participants come up (and map their shared memory)
            proc.kill()
            proc.wait()
            _wait(lambda: not any(_alive(p) for p in nodes), 30)
            left = [p for p in nodes if _alive(p)]
        finally:
            for p in nodes:
                if _alive(p):
                    os.kill(p, signal.SIGKILL)
        return len(nodes), len(left)

    def cmdline(pid: int) -> str:
        try:
            return Path(f"/proc/{pid}/cmdline").read_text()
        except OSError:
            return ""

    sim_nodes, sim_left = kill_starter([sys.executable, "-m", "swarmgail.cli", "sim", "--no-ui", "--robots", "3"],
                                       lambda pid: "swarm_" in cmdline(pid) or "feature_aggregator" in cmdline(pid), 3)
    with tempfile.TemporaryDirectory() as tmp:
        train_nodes, train_left = kill_starter(
            [sys.executable, "-m", "swarmgail.cli", "train", "ppo", "--mission", "aggregation", "--envs", "2",
             "--timesteps", "1000000", "--no-progress", "--out", str(Path(tmp) / "run"), "--sim", "ros",
             "--launch-sim-nodes", "1"], lambda pid: "lockstep_node" in cmdline(pid), 1)
    leaked = {p.name for p in stale_segments(min_age=0.0)} - before
    time.sleep(MIN_AGE)  # younger lock files are left alone: their participant may be starting up
    subprocess.run([sys.executable, "-m", "swarmgail.cli", "sim", "--no-ui", "--robots", "1", "--duration", "2"],
                   env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120)
    remaining = {n for n in leaked if (SHM_DIR / n).exists()}
    return [
        _record("nodes_left_after_sim_sigkill", sim_left, f"of {sim_nodes} nodes", item=5, goal=0),
        _record("nodes_left_after_trainer_sigkill", train_left, f"of {train_nodes} nodes", item=5, goal=0),
        _record("shm_segments_left_by_sigkills", len(leaked), "segments before reclaim", item=5, goal=len(leaked)),
        _record("shm_segments_left_after_orchestrator_start", len(remaining), f"of {len(leaked)} segments", item=5,
                goal=0),
    ]


# ------------------------------------------------------------------ issue 24, item 1

UI_URL = r"open (http://127\.0\.0\.1:(\d+)/)\?token=([\w-]+)$"
"""The page URL on ``swarmgail sim``'s first line: address, port, token."""
SIM_TIME = r"sim\s+([\d.]+) s \|"
ATTEMPTS = 3
"""Times each refused request is made (it is logged the first time only)."""


def ui_access(*, quick: bool = False) -> list[dict]:
    """Issue 24 item 1: foreign origin, foreign host, missing and wrong token refused (HTTP 403) by the browser
    tool of a running ``swarmgail sim``; its own page (the printed URL) still drives the swarm."""
    import asyncio
    import queue
    import re
    import secrets
    import tempfile
    import threading

    from aiohttp import ClientSession, WSServerHandshakeError

    env = _env()
    env.pop("SWARM_UI_TOKEN", None)  # a token of its own for this run, as a user starts it

    async def socket(url: str, headers: dict) -> tuple[int, bool]:
        """(HTTP status of a WebSocket handshake, whether a pause sent once it was open was answered ok); an
        accepted pause is resumed at once."""
        async with ClientSession() as session:
            try:
                async with session.ws_connect(url, headers=headers) as ws:
                    async def ask(action: str, req: int) -> bool:
                        await ws.send_str(json.dumps({"type": action, "req": req}))
                        async for msg in ws:  # past the hello, the arena and the scenes
                            data = json.loads(msg.data)
                            if data.get("type") == "reply" and data.get("req") == req:
                                return bool(data.get("ok"))
                        return False
                    paused = await ask("pause", 1)
                    if paused:
                        await ask("resume", 2)
                    return 101, paused
            except WSServerHandshakeError as exc:
                return exc.status, False

    async def page(url: str, headers: dict) -> int:
        async with ClientSession() as session, session.get(url, headers=headers) as answer:
            return answer.status

    def repeated(make) -> list:
        return [asyncio.run(asyncio.wait_for(make(), DEADLINE)) for _ in range(ATTEMPTS)]

    with tempfile.TemporaryDirectory() as tmp:
        sim = subprocess.Popen([sys.executable, "-m", "swarmgail.cli", "sim", "--robots", "3", "--ui-port", "0",
                                "--status-period", "0.5", "--log-dir", tmp, "--bag-dir", tmp], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=lambda: [lines.put(line) for line in sim.stdout], daemon=True).start()

        def sim_time() -> float:
            """The simulated time of the next status line."""
            deadline = time.monotonic() + DEADLINE
            while True:
                found = re.search(SIM_TIME, lines.get(timeout=max(0.1, deadline - time.monotonic())))
                if found:
                    return float(found.group(1))
        try:
            found = re.search(UI_URL, lines.get(timeout=DEADLINE).rstrip())
            if found is None:
                raise RuntimeError("swarmgail sim printed no page URL on its first line")
            address, port, token = found.group(1), int(found.group(2)), found.group(3)
            ws = address.replace("http://", "ws://", 1) + "ws"
            own = f"http://127.0.0.1:{port}"
            evil_host = {"Host": f"evil.example:{port}"}

            def serving() -> bool:
                try:
                    return asyncio.run(asyncio.wait_for(page(address, {}), 5)) == 200
                except (OSError, TimeoutError):
                    return sim.poll() is not None
            if not _wait(serving, DEADLINE, poll=0.5) or sim.poll() is not None:
                raise RuntimeError("the browser tool of swarmgail sim did not serve its page")
            t_before = sim_time()
            origin = repeated(lambda: socket(f"{ws}?token={token}", {"Origin": "http://evil.example"}))
            host_page = repeated(lambda: page(address, evil_host))
            host_socket = repeated(lambda: socket(f"{ws}?token={token}", evil_host))
            missing = repeated(lambda: socket(ws, {"Origin": own}))
            wrong = repeated(lambda: socket(f"{ws}?token={secrets.token_urlsafe(32)}", {"Origin": own}))
            accepted = asyncio.run(asyncio.wait_for(socket(f"{ws}?token={token}", {"Origin": own}), DEADLINE))
            while not lines.empty():
                lines.get()
            t_after = sim_time()
            sim_time()
            t_later = sim_time()
            log = (Path(tmp) / "swarm_ui.log").read_text(errors="replace")
        finally:
            sim.send_signal(signal.SIGINT)
            try:
                code = sim.wait(timeout=30)
            except subprocess.TimeoutExpired:
                sim.kill()
                code = sim.wait()
    logged = [line for line in log.splitlines() if "refused GET" in line]

    def refusal(name: str, attempts: list, **params) -> dict:
        statuses = [a[0] if isinstance(a, tuple) else a for a in attempts]
        answered = sum(a[1] for a in attempts if isinstance(a, tuple))
        return _record(name, statuses[0], "HTTP status", item=1, goal=403, issue=24, statuses=statuses,
                       actions_answered_ok=answered, **params)
    return [
        refusal("ui_foreign_origin_refused", origin, origin="http://evil.example", request="WebSocket with the token"),
        refusal("ui_foreign_host_refused", host_page, host=f"evil.example:{port}", request="the page (GET /)",
                websocket_statuses=[a[0] for a in host_socket],
                websocket_actions_answered_ok=sum(a[1] for a in host_socket)),
        refusal("ui_missing_token_refused", missing, origin=own, request="WebSocket without ?token="),
        refusal("ui_wrong_token_refused", wrong, origin=own, request="WebSocket with another random token"),
        _record("ui_own_page_accepted", accepted[0], "HTTP status", item=1, goal=101, issue=24, origin=own,
                request="WebSocket of the printed URL", pause_answered_ok=accepted[1]),
        _record("ui_refusals_logged", len(logged), f"log lines for {5 * ATTEMPTS} refused requests, 4 reasons",
                item=1, goal=4, issue=24, tracebacks=log.count("Traceback"),
                sim_seconds_during_refusals=round(t_after - t_before, 2),
                sim_running_after=t_later > t_after, sim_exit_code=code),
    ]


# ------------------------------------------------------------------ issue 24, item 2

SMALL_DISK = "256k"
"""Size of the tmpfs ``swarmgail record`` fills (about 40 s of a 3-robot sim)."""
INJECTED = """
import errno, os, sys
from swarm_bags.writer import BagWriter, McapFile
given, real_write, real_some = [0], BagWriter.write, McapFile.write_some
def write(writer, *args, **kwargs):
    given[0] += 1
    return real_write(writer, *args, **kwargs)
def write_some(file, data, offset):  # the disk is full while the writer holds its reserve
    if file.reserved and given[0] >= 2000:
        real_some(file, data[: len(data) // 2], offset)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    return real_some(file, data, offset)
BagWriter.write, McapFile.write_some = write, write_some
from swarmgail.cli import main
sys.exit(main(sys.argv[1:]))
"""
"""``python -c`` of a ``swarmgail record`` whose disk fills up after 2,000 messages (no tmpfs allowed)."""


def disk_full_recording(*, quick: bool = False) -> list[dict]:
    """Issue 24 item 2: a full disk stops ``swarmgail record`` with one line, exit 1 and a readable bag; the sim
    goes on."""
    import queue
    import re
    import shutil
    import tempfile
    import threading

    from swarm_bags.reader import read_bag

    env = _env()
    sim = subprocess.Popen([sys.executable, "-m", "swarmgail.cli", "sim", "--no-ui", "--robots", "3",
                            "--rate-factor", "4", "--status-period", "0.5"], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in sim.stdout], daemon=True).start()

    def status_line() -> bool:
        try:
            return "RTF" in lines.get(timeout=DEADLINE)
        except queue.Empty:
            return False
    try:
        if not _wait(status_line, DEADLINE):
            raise RuntimeError("swarmgail sim did not start")
        with tempfile.TemporaryDirectory() as tmp:
            mnt, copy = Path(tmp) / "small", Path(tmp) / "copy"
            mnt.mkdir()
            record = ["-m", "swarmgail.cli", "record", "--out", f"{mnt}/bag", "--session-timeout", "10"]
            script = (f'mount -t tmpfs -o size={SMALL_DISK} tmpfs "$0" || exit 97; py=$1; dst=$2; shift 2; '
                      '"$py" "$@"; rc=$?; cp -a "$0/bag" "$dst" 2>/dev/null; exit $rc')
            disk = f"tmpfs of {SMALL_DISK}"
            rec = subprocess.run(["unshare", "-m", "sh", "-c", script, str(mnt), sys.executable, str(copy), *record],
                                 env=env, capture_output=True, text=True, timeout=600) \
                if shutil.which("unshare") else None
            if rec is None or rec.returncode == 97 or (rec.returncode != 1 and "unshare:" in rec.stderr):
                disk = "injected ENOSPC after 2,000 messages"
                record[4] = str(copy)
                rec = subprocess.run([sys.executable, "-c", INJECTED, *record[2:]], env=env, capture_output=True,
                                     text=True, timeout=600)
            errors = [line for line in rec.stderr.splitlines() if "error" in line.lower() or "Traceback" in line]
            line = errors[0] if errors else ""
            stated = re.search(r"\(([\d.]+) s recorded, (\d+) messages kept", line)
            try:
                bag = read_bag(copy)
                read_back, closed, metadata = len(bag.messages), bag.complete, bag.metadata is not None
            except ValueError:  # BagError: nothing readable
                read_back, closed, metadata = 0, False, False
        while not lines.empty():
            lines.get()
        sim_running = sim.poll() is None and status_line() and status_line()
    finally:
        sim.send_signal(signal.SIGINT)
        try:
            sim.wait(timeout=30)
        except subprocess.TimeoutExpired:
            sim.kill()
            sim.wait()
    return [_record("disk_full_while_recording", read_back, "messages read back from the bag", item=2,
                    goal=int(stated.group(2)) if stated else -1, issue=24, exit_code=rec.returncode, line=line,
                    one_line=len(errors) == 1 and line.startswith("error: recording stopped: "),
                    traceback="Traceback" in rec.stderr, seconds_recorded=float(stated.group(1)) if stated else None,
                    bag_closed_with_metadata=closed and metadata, sim_running_after=sim_running, disk=disk)]


ITEMS = (command_bursts, busy_domain, orphans_and_shm, ui_access, disk_full_recording)
"""One function per item of issue 10 (and issue 24's :func:`ui_access`, :func:`disk_full_recording`), each
``f(*, quick) -> list[record]``."""


def run(*, quick: bool = False) -> list[dict]:
    records = []
    for item in ITEMS:
        print(f"   {item.__name__} ...", flush=True)
        records += item(quick=quick)
    return records
