"""The web server on its own: the page and its modules, one WebSocket with hello, pushed scenes and actions,
a taken port; requests of a foreign origin or host, or without the token, refused."""
import asyncio
import json
import re
import urllib.error
import urllib.request
from urllib.parse import urlsplit

import pytest
from aiohttp import ClientSession, WSServerHandshakeError

from swarm_ui.server import STATIC_DIR, UiServer


@pytest.fixture
def server():
    actions, frames, logged = [], [], []

    def frame():
        frames.append(1)
        return {"t": len(frames)}
    srv = UiServer(host="127.0.0.1", port=0, frame=frame, on_action=lambda c, m: actions.append((c, m)),
                   on_connect=lambda c: [{"type": "hello", "client": c}], scene_rate=20.0, log=logged.append)
    srv.actions, srv.logged = actions, logged
    yield srv
    srv.close()


def socket_url(page_url: str) -> str:
    """The WebSocket URL a page opened at ``page_url`` (with its ``?token=``) connects to."""
    parts = urlsplit(page_url)
    return f"ws://{parts.netloc}/ws?{parts.query}"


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
        async with ClientSession() as session, session.ws_connect(socket_url(server.page_url)) as ws:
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


def test_the_page_url_carries_a_new_token_per_server(server):
    assert re.fullmatch(rf"http://127\.0\.0\.1:{server.port}/\?token=[\w-]{{43}}", server.page_url), server.page_url
    other = UiServer(host="127.0.0.1", port=0, frame=dict, on_action=lambda c, m: None, on_connect=lambda c: [],
                     scene_rate=10.0)
    try:
        assert other.token != server.token
    finally:
        other.close()
    given = UiServer(host="127.0.0.1", port=0, frame=dict, on_action=lambda c, m: None, on_connect=lambda c: [],
                     scene_rate=10.0, token="a-known-token-for-tests")
    try:
        assert given.page_url.endswith("/?token=a-known-token-for-tests")
    finally:
        given.close()


async def handshake(url: str, headers: dict | None = None, action: bool = True) -> tuple[int, str]:
    """(HTTP status, body or first message) of a WebSocket opened at ``url`` with ``headers``; once open,
    it sends a pause, as any page could."""
    async with ClientSession() as session:
        try:
            async with session.ws_connect(url, headers=headers or {}) as ws:
                first = (await ws.receive(timeout=5)).data
                if action:
                    await ws.send_str(json.dumps({"type": "pause", "req": 1}))
                    await ws.receive(timeout=5)
                return 101, first
        except WSServerHandshakeError as exc:
            async with session.get(url.replace("ws://", "http://", 1), headers=headers or {}) as answer:
                return exc.status, await answer.text()


def refused(server, url: str, headers: dict | None = None) -> tuple[int, str]:
    return asyncio.run(asyncio.wait_for(handshake(url, headers), 20))


def test_a_websocket_of_a_foreign_origin_is_refused_even_with_the_token(server):
    for origin in ("http://evil.example", f"http://evil.example:{server.port}", "null",
                   f"https://127.0.0.1:{server.port}", f"http://127.0.0.1:{server.port + 1}"):
        status, body = refused(server, socket_url(server.page_url), {"Origin": origin})
        assert (status, body) == (403, f"refused: foreign Origin {origin!r}\n"), origin
    assert server.actions == [] and server.clients == 0


def test_a_foreign_host_is_refused_for_the_page_its_files_and_the_websocket(server):
    host = {"Host": f"evil.example:{server.port}"}
    status, body = refused(server, socket_url(server.page_url), host)
    assert (status, body) == (403, f"refused: foreign Host 'evil.example:{server.port}'\n")

    async def get(path: str) -> int:
        async with ClientSession() as session, session.get(server.url + path, headers=host) as answer:
            return answer.status
    assert [asyncio.run(get(path)) for path in ("", "static/main.js", "static/missing.js")] == [403, 403, 403]
    assert server.actions == []


@pytest.mark.parametrize("query", ["", "?token=", "?token=wrong", "?token=%C3%A9", "?other=1"])
def test_a_websocket_without_the_token_is_refused(server, query):
    status, body = refused(server, server.url.replace("http", "ws", 1) + "ws" + query)
    assert status == 403 and body in ("refused: no token\n", "refused: wrong token\n"), (status, body)
    assert server.actions == [] and server.clients == 0


def test_the_served_names_of_loopback_are_accepted(server):
    for name in ("127.0.0.1", "localhost", "LOCALHOST", "[::1]"):
        own = {"Host": f"{name}:{server.port}", "Origin": f"http://{name.lower()}:{server.port}"}
        status, first = refused(server, socket_url(server.page_url), own)
        assert status == 101 and json.loads(first)["type"] == "hello", (name, status, first)
    assert len(server.actions) == 4


def test_each_refusal_is_logged_once_per_client_and_the_pages_go_on(server):
    received = []

    async def scenario():
        async with ClientSession() as session, session.ws_connect(socket_url(server.page_url)) as page:
            for _ in range(3):
                for url, headers in ((socket_url(server.page_url), {"Origin": "http://evil.example"}),
                                     (server.url.replace("http", "ws", 1) + "ws", {}),
                                     (server.url.replace("http", "ws", 1) + "ws?token=x", {})):
                    assert (await handshake(url, headers, action=False))[0] == 403
            while len(received) < 5:  # the page connected before keeps its scenes
                received.append(json.loads((await page.receive(timeout=5)).data))
    asyncio.run(asyncio.wait_for(scenario(), 20))
    assert sum(m["type"] == "scene" for m in received) >= 4
    assert server.logged == [
        f"refused GET /ws from 127.0.0.1: {reason} (this server is {server.url})"
        for reason in ("foreign Origin 'http://evil.example'", "no token", "wrong token")]
    assert server.refusals == 2 * 9  # each WebSocket refused, then its plain request
