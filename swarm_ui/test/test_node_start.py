"""The browser-tool node started on a port another process holds: one clear error, the bad-config exit; its
page URL and token (its own, or ``SWARM_UI_TOKEN``), and refusals logged while it goes on."""
import asyncio
import json
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from swarm_interface.spin import EXIT_BAD_CONFIG
from swarm_ui.access import TOKEN_ENV

pytestmark = pytest.mark.ros


def test_a_taken_port_stops_the_node_with_one_error_naming_it():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        done = subprocess.run([sys.executable, "-m", "swarm_ui.node", "--ros-args", "-p", f"port:={port}"],
                              capture_output=True, text=True, timeout=60)
    out = done.stdout + done.stderr
    assert done.returncode == EXIT_BAD_CONFIG, out
    assert f"cannot serve the page on 127.0.0.1:{port}" in out and "in use" in out, out
    assert "Traceback" not in out, out


def start_node(env: dict) -> tuple[subprocess.Popen, "queue.Queue[str]"]:
    proc = subprocess.Popen([sys.executable, "-m", "swarm_ui.node", "--ros-args", "-p", "port:=0"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout], daemon=True).start()
    return proc, lines


def read_until(lines: "queue.Queue[str]", pattern: str, timeout: float = 60) -> re.Match:
    deadline = time.monotonic() + timeout
    seen = []
    while True:
        try:
            seen.append(lines.get(timeout=max(deadline - time.monotonic(), 0.1)))
        except queue.Empty:
            raise AssertionError(f"no line matching {pattern!r} in {''.join(seen)!r}") from None
        found = re.search(pattern, seen[-1])
        if found:
            return found


def stop(proc: subprocess.Popen) -> int:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    return proc.returncode


def status(url: str, headers: dict | None = None) -> int:
    """The HTTP status of a WebSocket handshake at ``url`` (101: open)."""
    from aiohttp import ClientSession, WSServerHandshakeError

    async def attempt() -> int:
        async with ClientSession() as session:
            try:
                async with session.ws_connect(url, headers=headers or {}) as ws:
                    assert json.loads((await ws.receive(timeout=10)).data)["type"] == "hello"
                    return 101
            except WSServerHandshakeError as exc:
                return exc.status
    return asyncio.run(asyncio.wait_for(attempt(), 30))


def test_the_node_logs_its_page_url_with_a_token_of_its_own():
    env = {k: v for k, v in os.environ.items() if k != TOKEN_ENV}
    proc, lines = start_node(env)
    try:
        url = read_until(lines, r"the page is at (http://127\.0\.0\.1:\d+/\?token=[\w-]{43})\s*$").group(1)
        address, token = url.split("?token=")
        assert status(f"ws{address[4:]}ws?token={token}") == 101
        assert status(f"ws{address[4:]}ws") == 403
        read_until(lines, rf"refused GET /ws from 127\.0\.0\.1: no token \(this server is {re.escape(address)}\)")
        assert proc.poll() is None
    finally:
        assert stop(proc) == 0


def test_a_token_given_in_the_environment_is_the_one_required_and_not_logged():
    token = "kept-across-restarts-0123456789"
    proc, lines = start_node({**os.environ, TOKEN_ENV: token})
    try:
        found = read_until(lines, rf"the page is at (http://127\.0\.0\.1:\d+/) \(with the token of {TOKEN_ENV}\)")
        socket = f"ws{found.group(1)[4:]}ws"
        assert status(f"{socket}?token={token}") == 101
        assert status(f"{socket}?token={token}", {"Origin": "http://evil.example"}) == 403
        assert status(f"{socket}?token={token}x") == 403
        read_until(lines, r"refused GET /ws from 127\.0\.0\.1: foreign Origin 'http://evil\.example'")
        read_until(lines, r"refused GET /ws from 127\.0\.0\.1: wrong token")
        assert status(f"{socket}?token={token}") == 101  # the node goes on
    finally:
        code = stop(proc)
        rest = "".join(lines.get() for _ in range(lines.qsize()))
    assert code == 0 and token not in rest and "Traceback" not in rest, rest


def test_a_short_token_in_the_environment_stops_the_node_naming_the_variable():
    done = subprocess.run([sys.executable, "-m", "swarm_ui.node", "--ros-args", "-p", "port:=0"],
                          env={**os.environ, TOKEN_ENV: "short"}, capture_output=True, text=True, timeout=60)
    assert done.returncode == EXIT_BAD_CONFIG and f"{TOKEN_ENV} must be at least" in done.stdout + done.stderr
