// The page's one WebSocket to the UI node: connecting and reconnecting, requests and their replies,
// and the action log that shows each request with its answer.
import { $, banner, has } from "./dom.js";

const RECONNECT_MS = 1000;
const LOG_LENGTH = 40;
// The run's token, from this page's own URL (`/?token=...`, as `swarmgail sim` prints it): the server
// refuses a WebSocket without it. It goes to this page's own server only.
const TOKEN = new URLSearchParams(location.search).get("token") || "";
const TOKEN_QUERY = `token=${encodeURIComponent(TOKEN)}`;

export const connection = {
  ws: null, connected: false, everConnected: false,
  refused: null,  // the server's reason once it refused this page (then the page stops trying)
  req: 0,
  replies: new Map(),  // req -> { resolve, entry }
};
let handlers = {};

// Connect, and call `messageHandlers[type](msg)` for every message but replies (which answer requests).
export function connect(messageHandlers) {
  handlers = messageHandlers;
  open();
}

function open() {
  const ws = new WebSocket(`ws://${location.host}/ws?${TOKEN_QUERY}`);
  connection.ws = ws;
  let opened = false;
  ws.onopen = () => {
    opened = true;
    connection.connected = true;
    $("connection").textContent = "connected"; $("connection").className = "up";
    if (connection.everConnected) banner("Reconnected to the simulator.", 4000); else banner("");
    connection.everConnected = true;
  };
  ws.onmessage = (evt) => receive(JSON.parse(evt.data));
  ws.onclose = () => {
    connection.connected = false;
    $("connection").textContent = "reconnecting…"; $("connection").className = "down";
    if (opened) {
      banner("Lost the connection to the simulator; reconnecting…");
      setTimeout(open, RECONNECT_MS);
    } else {
      retryUnlessRefused();
    }
  };
  ws.onerror = () => {};  // onclose follows and retries
}

// A WebSocket that did not open: either nothing answers on this address (the simulator is away: try
// again), or a server answers and refuses this page, HTTP 403 with the reason, which the WebSocket API
// does not show: asked again by a plain request. A restarted `swarmgail sim` has a new token (unless
// SWARM_UI_TOKEN keeps one): this page cannot connect to it, says so and stops trying.
async function retryUnlessRefused() {
  let reason = null;
  try {
    const answer = await fetch(`/ws?${TOKEN_QUERY}`, { cache: "no-store" });
    if (answer.status === 403) reason = (await answer.text()).trim().replace(/^refused: /, "");
  } catch (err) {
    // nothing answers
  }
  if (reason === null) {
    setTimeout(open, RECONNECT_MS);
    return;
  }
  connection.refused = reason;
  $("connection").textContent = "refused"; $("connection").className = "down";
  const hint = reason === "wrong token"
    ? "a restarted simulator has a new token: open the URL it printed"
    : "open the URL `swarmgail sim` printed, with its ?token=";
  banner(`The simulator refused this page (${reason}); ${hint}.`);
}

function receive(msg) {
  if (msg.type === "reply") onReply(msg);
  else if (has(handlers, msg.type)) handlers[msg.type](msg);
}

// Send the action `type` with `fields`; a promise of its reply, or null when not connected (then
// `entry`, a log entry, says so). The entry shows the reply unless it waits for a command status.
export function send(type, fields = {}, entry = null) {
  const req = ++connection.req;
  if (!connection.connected) {
    if (entry) setStatus(entry, "failed", "not connected");
    return null;
  }
  connection.ws.send(JSON.stringify({ type, req, ...fields }));
  return new Promise((resolve) => { connection.replies.set(req, { resolve, entry }); });
}

function onReply(msg) {
  const waiting = connection.replies.get(msg.req);
  if (waiting) {
    connection.replies.delete(msg.req);
    const entry = waiting.entry;
    if (entry && !entry.dataset.awaitStatus) setStatus(entry, msg.ok ? "ok" : "failed", msg.message);
    else if (entry && !msg.ok) setStatus(entry, "failed", msg.message);
    waiting.resolve(msg);
  } else if (!msg.ok) {
    setStatus(logEntry(msg.action || "notice"), "failed", msg.message);
  }
}

// ------------------------------------------------------------------ the action log

// A new entry at the top of the action log, pending until setStatus.
export function logEntry(text) {
  const li = document.createElement("li");
  li.innerHTML = `<span class="what"></span><span class="status pending">…</span>`;
  li.querySelector(".what").textContent = text;
  const log = $("log");
  log.insertBefore(li, log.firstChild);
  while (log.children.length > LOG_LENGTH) log.removeChild(log.lastChild);
  return li;
}

// Mark an entry `cls` (ok, failed, accepted, rejected) with the answer `text`.
export function setStatus(li, cls, text) {
  const s = li.querySelector(".status");
  s.className = `status ${cls}`; s.textContent = text;
  li.dataset.state = cls;
}
