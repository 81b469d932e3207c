"""The web server on its own: the page, one WebSocket with hello, pushed scenes and actions, a taken port."""
import asyncio
import json
import threading
import urllib.request

import pytest
from aiohttp import ClientSession

from swarm_ui.server import UiServer


@pytest.fixture
def server():
    actions, frames = [], []

    def frame():
        frames.append(1)
        return {"t": len(frames)}
    srv = UiServer(host="127.0.0.1", port=0, frame=frame, on_action=lambda c, m: actions.append((c, m)),
                   on_connect=lambda c: [{"type": "hello", "client": c}], scene_rate=20.0)
    srv.actions = actions
    yield srv
    srv.close()


def test_the_page_and_its_files_are_served(server):
    assert urllib.request.urlopen(server.url).read().startswith(b"<!DOCTYPE html>")
    assert b"function connect" in urllib.request.urlopen(server.url + "static/app.js").read()


def test_a_page_gets_hello_then_scenes_and_its_actions_reach_the_node(server):
    received, done = [], threading.Event()

    async def page():
        async with ClientSession() as session, session.ws_connect(server.url + "ws") as ws:
            await ws.send_str(json.dumps({"type": "pause", "req": 1}))
            await ws.send_str("not json")
            async for msg in ws:
                received.append(json.loads(msg.data))
                if sum(m["type"] == "scene" for m in received) >= 5:
                    break
            server.send(received[0]["client"], {"type": "reply", "req": 1, "ok": True})
            received.append(json.loads((await ws.receive()).data))
    asyncio.run(asyncio.wait_for(page(), 20))
    assert received[0]["type"] == "hello"
    assert any(m["type"] == "reply" and m["ok"] is False and "not JSON" in m["message"] for m in received)
    scenes = [m["t"] for m in received if m["type"] == "scene"]
    assert scenes == sorted(scenes) and len(scenes) >= 5
    assert received[-1] == {"type": "reply", "req": 1, "ok": True}
    assert server.actions == [(received[0]["client"], {"type": "pause", "req": 1})]


def test_a_taken_port_is_refused_with_the_reason(server):
    with pytest.raises(ValueError, match=f"cannot serve the page on 127.0.0.1:{server.port}: .*in use"):
        UiServer(host="127.0.0.1", port=server.port, frame=dict, on_action=lambda c, m: None,
                 on_connect=lambda c: [], scene_rate=10.0)
