"""The web server on its own: the page and its modules, one WebSocket with hello, pushed scenes and actions,
a taken port."""
import asyncio
import json
import re
import urllib.error
import urllib.request

import pytest
from aiohttp import ClientSession

from swarm_ui.server import STATIC_DIR, UiServer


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


def get(url: str) -> tuple[str, str]:
    """The content type and the text at ``url``."""
    with urllib.request.urlopen(url) as response:
        return response.headers.get_content_type(), response.read().decode()


def test_the_page_and_its_modules_are_served_with_their_types(server):
    kind, page = get(server.url)
    assert kind == "text/html" and page.startswith("<!DOCTYPE html>")
    assert '<script type="module" src="/static/main.js"></script>' in page
    modules = {path.name: path.read_text() for path in STATIC_DIR.glob("*.js")}
    assert "main.js" in modules and "app.js" not in modules
    for name, text in modules.items():
        assert get(server.url + "static/" + name) == ("text/javascript", text), name  # modules need a JS type
        imported = set(re.findall(r'^import .* from "\./([\w.]+)";$', text, flags=re.M))
        assert imported <= set(modules), (name, imported)
    assert get(server.url + "static/style.css")[0] == "text/css"


@pytest.mark.parametrize("path", ["static/missing.js", "static/..%2Fserver.py", "static/%2E%2E", "static/",
                                  "static/test/x.js", "static/../server.py"])
def test_nothing_but_the_static_files_is_served(server, path):
    with pytest.raises(urllib.error.HTTPError) as info:
        urllib.request.urlopen(server.url + path)
    assert info.value.code == 404


def test_a_page_gets_hello_then_scenes_and_its_actions_reach_the_node(server):
    received = []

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
