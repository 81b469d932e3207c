// SwarmGAIL browser tool. Plain JS + SVG, no build step. World coordinates are metres;
// the SVG draws world (x, y) at (x, -y) so that y points up.
"use strict";

const SVG_NS = "http://www.w3.org/2000/svg";
const RADIUS = 0.17;
const TARGETED = new Set(["come", "leave"]);
const SNAP = 100;  // builder coordinates are rounded to 1 cm
const $ = (id) => document.getElementById(id);

const ui = {
  ws: null, connected: false, everConnected: false, client: null,
  robots: 0, behaviors: [], colors: {}, patchColors: {}, labels: [],
  arena: null, scene: null, mission: "", seed: null,
  selected: new Set(), selectedBeacon: null,
  stage: "demo", mode: "select", pending: null, req: 0, replies: {},
  beaconQueue: [], commandEntries: {}, counter: 0,
  build: null, buildSelected: null, tool: "select",
  framesReceived: 0, framesDrawn: 0, drawPending: false,
};
window.ui = ui;

// ------------------------------------------------------------------ helpers

function el(tag, attrs, parent) {
  const node = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}
const round = (v) => Math.round(v * SNAP) / SNAP;
const fmt = (v, d = 2) => (v === null || v === undefined ? "–" : Number(v).toFixed(d));

function svgPoint(evt) {
  const svg = $("arena");
  const p = svg.createSVGPoint();
  p.x = evt.clientX; p.y = evt.clientY;
  const q = p.matrixTransform(svg.getScreenCTM().inverse());
  return [q.x, -q.y];
}

// Screen (client) coordinates of a world point: used by people's tools and the browser tests.
ui.worldToClient = function (x, y) {
  const svg = $("arena");
  const p = svg.createSVGPoint();
  p.x = x; p.y = -y;
  const q = p.matrixTransform(svg.getScreenCTM());
  return [q.x, q.y];
};

function bounds() { return (ui.stage === "build" && ui.build ? ui.build.bounds : (ui.arena ? ui.arena.bounds : [-2, -2, 2, 2])); }
function clampPoint([x, y]) {
  const b = bounds();
  return [round(Math.min(b[2], Math.max(b[0], x))), round(Math.min(b[3], Math.max(b[1], y)))];
}

function setHint(text) { $("mode-hint").textContent = text || ""; }
function banner(text, ms) {
  const b = $("banner");
  b.textContent = text; b.hidden = !text;
  if (ms) setTimeout(() => { if (b.textContent === text) b.hidden = true; }, ms);
}

// ------------------------------------------------------------------ connection

function connect() {
  const ws = new WebSocket(`ws://${location.host}/ws`);
  ui.ws = ws;
  ws.onopen = () => {
    ui.connected = true;
    $("connection").textContent = "connected"; $("connection").className = "up";
    if (ui.everConnected) banner("Reconnected to the simulator.", 4000); else banner("");
    ui.everConnected = true;
  };
  ws.onmessage = (evt) => handle(JSON.parse(evt.data));
  ws.onclose = () => {
    ui.connected = false;
    $("connection").textContent = "reconnecting…"; $("connection").className = "down";
    banner("Lost the connection to the simulator; reconnecting…");
    setTimeout(connect, 1000);
  };
  ws.onerror = () => {};  // onclose follows and retries
}

function send(type, fields, entryText) {
  const req = ++ui.req;
  const entry = entryText ? logEntry(entryText) : null;
  if (!ui.connected) {
    if (entry) setStatus(entry, "failed", "not connected");
    return null;
  }
  ui.ws.send(JSON.stringify({ type, req, ...fields }));
  return new Promise((resolve) => { ui.replies[req] = { resolve, entry }; });
}

function handle(msg) {
  switch (msg.type) {
    case "hello": onHello(msg); break;
    case "arena": onArena(msg); break;
    case "scene": onScene(msg); break;
    case "status": onStatus(msg); break;
    case "reply": onReply(msg); break;
  }
}

function onHello(msg) {
  ui.client = msg.client; ui.behaviors = msg.behaviors; ui.colors = msg.colors; ui.patchColors = msg.patch_colors;
  ui.labels = msg.feature_labels;
  if (msg.robots !== ui.robots) { ui.robots = msg.robots; ui.selected.clear(); buildRobots(); }
  buildFeatureTable();
}

function onArena(msg) {
  ui.arena = msg.arena; ui.mission = msg.mission; ui.seed = msg.seed;
  if (document.activeElement !== $("rate-factor")) $("rate-factor").value = msg.rate_factor;
  if (!ui.build) loadBuild(JSON.parse(JSON.stringify(msg.arena)));
  drawFloor();
}

function onReply(msg) {
  const waiting = ui.replies[msg.req];
  if (waiting) {
    delete ui.replies[msg.req];
    if (waiting.entry && !waiting.entry.dataset.awaitStatus) setStatus(waiting.entry, msg.ok ? "ok" : "failed", msg.message);
    else if (waiting.entry && !msg.ok) setStatus(waiting.entry, "failed", msg.message);
    waiting.resolve(msg);
  } else if (!msg.ok) {
    setStatus(logEntry(msg.action || "notice"), "failed", msg.message);
  }
}

function onStatus(msg) {
  let entry = null;
  if (msg.kind === "command" && msg.id && ui.commandEntries[msg.id]) {
    entry = ui.commandEntries[msg.id]; delete ui.commandEntries[msg.id];
  } else if (msg.kind === "beacons" && ui.beaconQueue.length) {
    entry = ui.beaconQueue.shift();
  }
  if (entry) setStatus(entry, msg.status, msg.status === "accepted" ? "accepted" : `rejected: ${msg.reason}`);
}

// ------------------------------------------------------------------ action log

function logEntry(text) {
  const li = document.createElement("li");
  li.innerHTML = `<span class="what"></span><span class="status pending">…</span>`;
  li.querySelector(".what").textContent = text;
  const log = $("log");
  log.insertBefore(li, log.firstChild);
  while (log.children.length > 40) log.removeChild(log.lastChild);
  return li;
}
function setStatus(li, cls, text) {
  const s = li.querySelector(".status");
  s.className = `status ${cls}`; s.textContent = text;
  li.dataset.state = cls;
}

// ------------------------------------------------------------------ drawing: arena

function viewBox(b) {
  const pad = 0.08;
  $("arena").setAttribute("viewBox", `${b[0] - pad} ${-b[3] - pad} ${b[2] - b[0] + 2 * pad} ${b[3] - b[1] + 2 * pad}`);
}

function drawShape(shape, attrs, parent) {
  if (shape.shape === "circle") {
    return el("circle", { cx: shape.center[0], cy: -shape.center[1], r: shape.radius, ...attrs }, parent);
  }
  const [w, h] = shape.size;
  return el("rect", { x: shape.center[0] - w / 2, y: -shape.center[1] - h / 2, width: w, height: h, ...attrs }, parent);
}

function drawFloor() {
  const arena = ui.stage === "build" ? ui.build : ui.arena;
  const layer = $("layer-floor");
  layer.replaceChildren();
  if (!arena) return;
  const b = arena.bounds;
  viewBox(b);
  el("rect", { class: "floor", x: b[0], y: -b[3], width: b[2] - b[0], height: b[3] - b[1] }, layer);
  const edit = ui.stage === "build";
  const tag = (kind, k) => (edit ? { "data-kind": kind, "data-index": k, class: "editable" } : {});
  arena.patches.forEach((p, k) => {
    const a = tag("patches", k);
    drawShape(p, { ...a, fill: ui.patchColors[p.color] || p.color, stroke: "none", class: `patch ${a.class || ""}` }, layer);
  });
  arena.spawn_zones.forEach((z, k) => {
    const a = tag("spawn_zones", k);
    drawShape(z, { ...a, class: `spawn ${a.class || ""}` }, layer);
  });
  arena.walls.forEach((w, k) => {
    const a = tag("walls", k);
    el("line", { x1: w.start[0], y1: -w.start[1], x2: w.end[0], y2: -w.end[1], ...a, class: `wall ${a.class || ""}` }, layer);
    if (edit) el("line", { x1: w.start[0], y1: -w.start[1], x2: w.end[0], y2: -w.end[1], ...a, class: "wall-hit editable" }, layer);
  });
  if (edit && ui.buildSelected) {
    layer.querySelectorAll(`[data-kind="${ui.buildSelected[0]}"][data-index="${ui.buildSelected[1]}"]`)
      .forEach((n) => n.classList.add("selected"));
  }
  $("layer-robots").style.opacity = edit ? 0.35 : 1;
  $("layer-beacons").style.display = edit ? "none" : "";
  updateArenaSummary();
}

// ------------------------------------------------------------------ drawing: robots, beacons

function buildRobots() {
  for (const id of ["layer-robots", "layer-labels", "layer-trails"]) $(id).replaceChildren();
  ui.robotNodes = [];
  for (let i = 0; i < ui.robots; i++) {
    const trail = el("polyline", { class: "trail" }, $("layer-trails"));
    const g = el("g", { class: "robot", "data-i": i, visibility: "hidden" }, $("layer-robots"));
    const body = el("circle", { r: RADIUS, cx: 0, cy: 0 }, g);
    el("line", { x1: 0, y1: 0, x2: RADIUS, y2: 0 }, g);
    const label = el("text", { class: "label", visibility: "hidden" }, $("layer-labels"));
    label.textContent = i;
    ui.robotNodes.push({ g, body, label, trail, shown: false, code: null });
  }
}

function colorOf(code) { return ui.colors[ui.behaviors[code]] || ui.colors.unknown || "#777"; }

const fromMilli = (a) => a.map((v) => (v === null ? null : v / 1000));

function onScene(s) {
  // scenes come in mm and mrad; trails only when they changed. Keep the newest scene in metres
  // and radians; it is drawn on the next animation frame.
  for (const k of ["x", "y", "th", "tx", "ty"]) s[k] = fromMilli(s[k]);
  if (s.trail) ui.trails = s.trail.map(fromMilli);
  s.trail = ui.trails || s.x.map(() => []);
  ui.scene = s;
  ui.framesReceived++;
  if (!ui.drawPending) { ui.drawPending = true; requestAnimationFrame(drawScene); }
}

function drawScene() {
  ui.drawPending = false;
  const s = ui.scene;
  ui.framesDrawn = (ui.framesDrawn || 0) + 1;
  $("sim-time").textContent = s.t === null ? "sim –" : `sim ${s.t.toFixed(1)} s`;
  $("rtf").textContent = `RTF ${s.rtf === null ? "–" : s.rtf.toFixed(2)}`;
  $("paused-flag").hidden = !s.paused;
  $("pause").textContent = s.paused ? "Resume" : "Pause";
  const rec = s.recording;
  $("rec-flag").className = rec ? rec.state : "idle";
  $("rec-flag").textContent = rec ? `${rec.state === "recording" ? "● recording" : "starting"} ${rec.name}` : "not recording";
  $("record").textContent = rec ? "Stop recording" : "Record";
  if (!ui.robotNodes || ui.robotNodes.length !== s.x.length) { ui.robots = s.x.length; buildRobots(); }
  const targets = new Map();
  for (let i = 0; i < s.x.length; i++) {
    const n = ui.robotNodes[i];
    if (s.x[i] === null) continue;
    const x = s.x[i], y = s.y[i];
    if (!n.shown) { n.g.setAttribute("visibility", "visible"); n.label.setAttribute("visibility", "visible"); n.shown = true; }
    n.g.setAttribute("transform", `translate(${x} ${-y}) rotate(${(-s.th[i] * 180) / Math.PI})`);
    if (n.code !== s.b[i]) {
      n.code = s.b[i];
      n.body.setAttribute("fill", colorOf(n.code));
      n.trail.setAttribute("stroke", colorOf(n.code));
    }
    n.label.setAttribute("x", x); n.label.setAttribute("y", -y);
    const t = s.trail[i];
    let pts = "";
    for (let k = 0; k + 1 < t.length; k += 2) pts += `${t[k]},${-t[k + 1]} `;
    n.trail.setAttribute("points", `${pts}${x},${-y}`);
    if (s.tx[i] !== null && (s.b[i] === 2 || s.b[i] === 3)) targets.set(`${s.tx[i]},${s.ty[i]}`, s.b[i]);
  }
  drawTargets(targets);
  drawBeacons(s.beacons);
  updateFeatures(s);
}

function drawTargets(targets) {
  const key = [...targets].join(";");
  if (key === ui.targetsDrawn) return;
  ui.targetsDrawn = key;
  const layer = $("layer-targets");
  layer.replaceChildren();
  const d = 0.07;
  for (const [key, code] of targets) {
    const [x, y] = key.split(",").map(Number);
    el("path", { class: "target", d: `M${x - d} ${-y - d}L${x + d} ${-y + d}M${x - d} ${-y + d}L${x + d} ${-y - d}`,
      stroke: colorOf(code) }, layer);
  }
}

function beaconKey(beacons) { return JSON.stringify(beacons); }

function drawBeacons(beacons) {
  const key = beaconKey(beacons) + (ui.selectedBeacon || "") + (ui.dragBeacon ? "drag" : "");
  if (key === ui.beaconsDrawn || ui.dragBeacon) return;
  ui.beaconsDrawn = key;
  const layer = $("layer-beacons");
  layer.replaceChildren();
  const list = $("beacon-list");
  list.replaceChildren();
  beacons.forEach((b) => {
    const color = ui.colors[b.behavior] || "#777";
    if (b.target) {
      el("line", { class: "beacon-link", x1: b.center[0], y1: -b.center[1], x2: b.target[0], y2: -b.target[1], stroke: color }, layer);
      el("circle", { class: "target", cx: b.target[0], cy: -b.target[1], r: 0.04, fill: color }, layer);
    }
    const c = el("circle", { class: "beacon", "data-id": b.id, cx: b.center[0], cy: -b.center[1], r: b.radius,
      fill: color, stroke: color }, layer);
    if (b.id === ui.selectedBeacon) c.classList.add("selected");
    el("text", { class: "beacon-text", x: b.center[0], y: -b.center[1] }, layer).textContent = `${b.id}: ${b.behavior}`;
    const li = document.createElement("li");
    li.dataset.id = b.id;
    if (b.id === ui.selectedBeacon) li.className = "selected";
    li.textContent = `${b.id} ${b.behavior} at (${fmt(b.center[0])}, ${fmt(b.center[1])}) r ${fmt(b.radius)}` +
      (b.target ? ` → (${fmt(b.target[0])}, ${fmt(b.target[1])})` : "") + " ";
    const del = document.createElement("button");
    del.textContent = "delete";
    del.onclick = () => deleteBeacon(b.id);
    li.appendChild(del);
    list.appendChild(li);
  });
}

function buildFeatureTable() {
  const table = $("features");
  table.replaceChildren();
  ui.featureCells = ui.labels.map((label) => {
    const tr = table.insertRow();
    tr.insertCell().textContent = label;
    const td = tr.insertCell();
    td.className = "value";
    return td;
  });
}

function updateFeatures(s) {
  if (!ui.featureCells) return;
  s.features.forEach((v, k) => { if (ui.featureCells[k]) ui.featureCells[k].textContent = fmt(v, 3); });
  $("reward").textContent = `reward ${fmt(s.reward, 3)} | return ${fmt(s.return, 2)} (${s.rewards} steps)`;
}

// ------------------------------------------------------------------ demonstration: selection and commands

function robotAt([x, y]) {
  const s = ui.scene;
  if (!s) return null;
  let best = null, bestD = RADIUS * 1.2;
  for (let i = 0; i < s.x.length; i++) {
    if (s.x[i] === null) continue;
    const d = Math.hypot(s.x[i] - x, s.y[i] - y);
    if (d < bestD) { best = i; bestD = d; }
  }
  return best;
}

function selectInRect(a, b, add) {
  const s = ui.scene;
  if (!add) ui.selected.clear();
  if (!s) return;
  const [x0, x1] = [Math.min(a[0], b[0]), Math.max(a[0], b[0])];
  const [y0, y1] = [Math.min(a[1], b[1]), Math.max(a[1], b[1])];
  for (let i = 0; i < s.x.length; i++) {
    if (s.x[i] !== null && s.x[i] >= x0 && s.x[i] <= x1 && s.y[i] >= y0 && s.y[i] <= y1) ui.selected.add(i);
  }
  updateSelection();
}

function updateSelection() {
  $("selection-count").textContent = `${ui.selected.size} selected` +
    (ui.selected.size && ui.selected.size <= 12 ? `: ${[...ui.selected].sort((a, b) => a - b).join(", ")}` : "");
  if (ui.robotNodes) ui.robotNodes.forEach((n, i) => n.g.classList.toggle("selected", ui.selected.has(i)));
}

function selectAll() { for (let i = 0; i < ui.robots; i++) ui.selected.add(i); updateSelection(); }
function selectNone() { ui.selected.clear(); updateSelection(); }

function chooseBehavior(behavior) {
  if (ui.stage !== "demo") return;
  if (!ui.selected.size) { setStatus(logEntry(behavior), "failed", "select robots first (drag, click, or A for all)"); return; }
  if (TARGETED.has(behavior)) {
    ui.mode = "target"; ui.pending = behavior;
    setHint(`${behavior}: click the target`);
  } else {
    sendCommand(behavior, null);
  }
}

function sendCommand(behavior, target) {
  const ids = [...ui.selected].sort((a, b) => a - b);
  const command = { behavior, robots: ids.length === ui.robots ? "all" : ids };
  if (target) command.target = target;
  const speed = parseFloat($("max-speed").value);
  if (!Number.isNaN(speed)) command.max_speed = speed;
  command.id = `ui${ui.client || 0}-${++ui.counter}`;
  const text = `${behavior} ${ids.length === ui.robots ? "all" : `[${ids.join(", ")}]`}` +
    (target ? ` → (${fmt(target[0])}, ${fmt(target[1])})` : "");
  const entry = logEntry(text);
  entry.dataset.id = command.id;
  entry.dataset.awaitStatus = "1";
  ui.commandEntries[command.id] = entry;
  const req = ++ui.req;
  if (!ui.connected) { setStatus(entry, "failed", "not connected"); return; }
  ui.replies[req] = { resolve: () => {}, entry };
  ui.ws.send(JSON.stringify({ type: "command", req, command }));
}

// ------------------------------------------------------------------ demonstration: beacons

function currentBeacons() { return ui.scene ? ui.scene.beacons.map((b) => ({ ...b })) : []; }

function sendBeacons(beacons, text) {
  const entry = logEntry(text);
  entry.dataset.awaitStatus = "1";
  const req = ++ui.req;
  if (!ui.connected) { setStatus(entry, "failed", "not connected"); return; }
  ui.beaconQueue.push(entry);
  ui.replies[req] = { resolve: () => {}, entry };
  ui.ws.send(JSON.stringify({ type: "beacons", req, beacons }));
}

function newBeaconId(beacons) {
  const ids = new Set(beacons.map((b) => b.id));
  let k = 0;
  while (ids.has(`b${k}`)) k++;
  return `b${k}`;
}

function startBeacon() {
  if (ui.stage !== "demo") return;
  ui.mode = "beacon"; ui.pending = null;
  setHint("beacon: click its centre");
}

function placeBeacon(point) {
  const behavior = $("beacon-behavior").value;
  const radius = parseFloat($("beacon-radius").value) || 0.4;
  if (!ui.pending) {
    ui.pending = { center: clampPoint(point), radius, behavior };
    if (TARGETED.has(behavior)) { setHint(`beacon (${behavior}): click its target`); return; }
  } else {
    ui.pending.target = clampPoint(point);
  }
  const beacons = currentBeacons();
  const beacon = { id: newBeaconId(beacons), ...ui.pending };
  beacons.push(beacon);
  endMode();
  sendBeacons(beacons, `beacon ${beacon.id} ${behavior} at (${fmt(beacon.center[0])}, ${fmt(beacon.center[1])})`);
}

function moveBeacon(id, center) {
  const beacons = currentBeacons();
  const b = beacons.find((x) => x.id === id);
  if (!b) return;
  b.center = clampPoint(center);
  sendBeacons(beacons, `move beacon ${id} to (${fmt(b.center[0])}, ${fmt(b.center[1])})`);
}

function deleteBeacon(id) {
  const beacons = currentBeacons().filter((b) => b.id !== id);
  if (ui.selectedBeacon === id) ui.selectedBeacon = null;
  sendBeacons(beacons, `delete beacon ${id}`);
}

function endMode() { ui.mode = "select"; ui.pending = null; setHint(""); }

// ------------------------------------------------------------------ simulation and recording

function togglePause() {
  const paused = ui.scene && ui.scene.paused;
  send(paused ? "resume" : "pause", {}, paused ? "resume" : "pause");
}

function resetSim() {
  const raw = $("seed").value.trim();
  const fields = raw === "" ? {} : { seed: Number(raw) };
  send("reset", fields, `reset${raw === "" ? "" : ` seed ${raw}`}`);
}

function setRate() {
  const value = Number($("rate-factor").value);
  send("rate", { rate_factor: value }, `rate factor ${value}`);
}

function toggleRecord() {
  if (ui.scene && ui.scene.recording) { send("record_stop", {}, "stop recording"); return; }
  const name = $("bag-name").value.trim() || `ui_${new Date().toISOString().replace(/[-:]/g, "").slice(0, 15)}`;
  $("bag-name").value = name;
  send("record_start", { name }, `record ${name}`);
}

// ------------------------------------------------------------------ arena builder

function loadBuild(arena) {
  ui.build = arena;
  ui.buildSelected = null;
  $("arena-name").value = arena.name || "";
  $("arena-mission").value = arena.mission || "";
  if (ui.stage === "build") drawFloor();
}

function buildArena() {
  const a = ui.build;
  return {
    version: 1, name: $("arena-name").value, mission: $("arena-mission").value, bounds: a.bounds,
    walls: a.walls, patches: a.patches, spawn_zones: a.spawn_zones, beacons: a.beacons || [],
  };
}

function updateArenaSummary() {
  if (!ui.build) return;
  const a = ui.build;
  $("arena-summary").textContent = `${a.walls.length} walls, ${a.patches.length} patches, ` +
    `${a.spawn_zones.length} spawn zones, ${(a.beacons || []).length} beacons`;
}

function shapeFrom(tool, a, b) {
  if (tool.endsWith("circle")) {
    const r = round(Math.hypot(b[0] - a[0], b[1] - a[1]));
    return r >= 0.05 ? { shape: "circle", center: a, radius: r } : null;
  }
  const w = round(Math.abs(b[0] - a[0])), h = round(Math.abs(b[1] - a[1]));
  if (w < 0.05 || h < 0.05) return null;
  return { shape: "rectangle", center: [round((a[0] + b[0]) / 2), round((a[1] + b[1]) / 2)], size: [w, h] };
}

function addElement(tool, a, b) {
  const arena = ui.build;
  if (tool === "wall") {
    if (Math.hypot(b[0] - a[0], b[1] - a[1]) < 0.02) return;
    arena.walls.push({ start: a, end: b });
    ui.buildSelected = ["walls", arena.walls.length - 1];
  } else {
    const shape = shapeFrom(tool, a, b);
    if (!shape) return;
    const [kind] = tool.split("-");
    if (kind === "spawn") { arena.spawn_zones.push(shape); ui.buildSelected = ["spawn_zones", arena.spawn_zones.length - 1]; }
    else { arena.patches.push({ color: kind, ...shape }); ui.buildSelected = ["patches", arena.patches.length - 1]; }
  }
  drawFloor();
}

function moveElement([kind, k], dx, dy, original) {
  const item = ui.build[kind][k];
  const shift = (p) => clampPoint([p[0] + dx, p[1] + dy]);
  if (kind === "walls") { item.start = shift(original.start); item.end = shift(original.end); }
  else item.center = shift(original.center);
  drawFloor();
}

function deleteSelectedElement() {
  if (!ui.buildSelected) return;
  const [kind, k] = ui.buildSelected;
  ui.build[kind].splice(k, 1);
  ui.buildSelected = null;
  drawFloor();
}

function setTool(tool) {
  ui.tool = tool;
  document.querySelectorAll("[data-tool]").forEach((b) => b.classList.toggle("active", b.dataset.tool === tool));
  setHint(tool === "select" ? "" : `${tool}: drag on the arena`);
}

function arenaError(text, field) {
  const box = $("arena-error");
  box.hidden = false;
  box.textContent = text;
  box.dataset.field = field || "";
}

function clearArenaError() { const box = $("arena-error"); box.hidden = true; box.textContent = ""; box.dataset.field = ""; }

function exportArena() {
  const arena = buildArena();
  const blob = new Blob([JSON.stringify(arena, null, 2) + "\n"], { type: "application/json" });
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = `${arena.name || "arena"}.json`;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

async function importArena(file) {
  clearArenaError();
  $("arena-result").textContent = "";
  const text = await file.text();
  let data;
  try { data = JSON.parse(text); } catch (e) { arenaError(`file: not valid JSON (${e.message})`, "file"); return; }
  const reply = await send("arena_check", { arena: data }, `import ${file.name}`);
  if (!reply) return;
  if (reply.ok) loadBuild(reply.arena);
  else arenaError(reply.message, reply.field);
}

async function applyArena() {
  clearArenaError();
  $("arena-result").textContent = "applying…";
  const reply = await send("arena_apply", { arena: buildArena() }, "apply arena");
  if (!reply) { $("arena-result").textContent = "not connected"; return; }
  $("arena-result").textContent = reply.ok ? reply.message : "refused; the simulator keeps its arena";
  if (!reply.ok) arenaError(reply.message, reply.field);
}

// ------------------------------------------------------------------ stages

function setStage(stage) {
  ui.stage = stage;
  $("stage-demo").classList.toggle("active", stage === "demo");
  $("stage-build").classList.toggle("active", stage === "build");
  $("panel-demo").hidden = stage !== "demo";
  $("panel-build").hidden = stage !== "build";
  endMode();
  if (stage === "build") setTool(ui.tool);
  ui.beaconsDrawn = null;
  drawFloor();
}

// ------------------------------------------------------------------ pointer

function pointerDown(evt) {
  if (evt.button !== 0) return;
  const p = svgPoint(evt);
  const target = evt.target;
  ui.drag = { start: p, shift: evt.shiftKey, moved: false };
  if (ui.stage === "demo") {
    if (ui.mode === "select" && target.classList.contains("beacon")) {
      const b = ui.scene.beacons.find((x) => x.id === target.dataset.id);
      ui.drag.beacon = b ? { id: b.id, center: b.center, node: target } : null;
      ui.dragBeacon = true;
    }
  } else if (ui.tool === "select") {
    if (target.dataset && target.dataset.kind) {
      const sel = [target.dataset.kind, Number(target.dataset.index)];
      ui.buildSelected = sel;
      ui.drag.element = { sel, original: JSON.parse(JSON.stringify(ui.build[sel[0]][sel[1]])) };
    } else {
      ui.buildSelected = null;
    }
    drawFloor();
  } else {
    ui.drag.preview = el("g", {}, $("layer-overlay"));
  }
  $("arena").setPointerCapture(evt.pointerId);
}

function pointerMove(evt) {
  const d = ui.drag;
  if (!d) return;
  const p = svgPoint(evt);
  if (Math.hypot(p[0] - d.start[0], p[1] - d.start[1]) > 0.03) d.moved = true;
  if (!d.moved) return;
  if (ui.stage === "demo") {
    if (d.beacon) {
      d.beacon.node.setAttribute("cx", p[0]); d.beacon.node.setAttribute("cy", -p[1]);
    } else if (ui.mode === "select") {
      const r = $("drag-rect");
      r.setAttribute("visible", "true");
      r.setAttribute("x", Math.min(d.start[0], p[0])); r.setAttribute("y", -Math.max(d.start[1], p[1]));
      r.setAttribute("width", Math.abs(p[0] - d.start[0])); r.setAttribute("height", Math.abs(p[1] - d.start[1]));
      r.style.display = "";
    }
  } else if (d.element) {
    moveElement(d.element.sel, round(p[0] - d.start[0]), round(p[1] - d.start[1]), d.element.original);
  } else if (d.preview) {
    d.preview.replaceChildren();
    const a = clampPoint(d.start), b = clampPoint(p);
    if (ui.tool === "wall") el("line", { class: "preview", x1: a[0], y1: -a[1], x2: b[0], y2: -b[1] }, d.preview);
    else {
      const shape = shapeFrom(ui.tool, a, b);
      if (shape) drawShape(shape, { class: "preview" }, d.preview);
    }
  }
}

function pointerUp(evt) {
  const d = ui.drag;
  ui.drag = null;
  ui.dragBeacon = false;
  $("drag-rect").style.display = "none";
  if (!d) return;
  const p = svgPoint(evt);
  if (ui.stage === "build") {
    if (d.preview) { d.preview.remove(); if (d.moved) addElement(ui.tool, clampPoint(d.start), clampPoint(p)); }
    return;
  }
  if (ui.mode === "target") {
    const behavior = ui.pending;
    endMode();
    sendCommand(behavior, clampPoint(p));
  } else if (ui.mode === "beacon") {
    placeBeacon(p);
  } else if (d.beacon) {
    if (d.moved) moveBeacon(d.beacon.id, p);
    else { ui.selectedBeacon = ui.selectedBeacon === d.beacon.id ? null : d.beacon.id; }
    ui.beaconsDrawn = null;
  } else if (d.moved) {
    selectInRect(d.start, p, d.shift);
  } else {
    const i = robotAt(p);
    if (i === null) { if (!d.shift) selectNone(); }
    else if (d.shift) { if (ui.selected.has(i)) ui.selected.delete(i); else ui.selected.add(i); updateSelection(); }
    else { ui.selected.clear(); ui.selected.add(i); updateSelection(); }
    if (ui.selectedBeacon) { ui.selectedBeacon = null; ui.beaconsDrawn = null; }
  }
}

// ------------------------------------------------------------------ keyboard

const KEYS = { s: "stop", r: "random", c: "come", l: "leave", d: "deploy" };

function keyDown(evt) {
  if (evt.target.tagName === "INPUT" || evt.target.tagName === "SELECT" || evt.target.tagName === "TEXTAREA") {
    if (evt.key === "Escape") evt.target.blur();
    return;
  }
  if (evt.ctrlKey || evt.metaKey || evt.altKey) return;
  const key = evt.key.length === 1 ? evt.key.toLowerCase() : evt.key;
  const help = $("help");
  if (key === "?" || (key === "h" && !evt.shiftKey)) { help.hidden = !help.hidden; evt.preventDefault(); return; }
  if (key === "Escape") {
    if (!help.hidden) { help.hidden = true; return; }
    endMode(); selectNone(); ui.selectedBeacon = null; ui.beaconsDrawn = null; ui.buildSelected = null;
    if (ui.stage === "build") drawFloor();
    return;
  }
  if (key === "1") return setStage("demo");
  if (key === "2") return setStage("build");
  if (ui.stage === "build") {
    if (key === "v") setTool("select");
    else if (key === "w") setTool("wall");
    else if (key === "Delete" || key === "Backspace") { deleteSelectedElement(); evt.preventDefault(); }
    return;
  }
  if (KEYS[key]) { chooseBehavior(KEYS[key]); evt.preventDefault(); }
  else if (key === "a") { selectAll(); evt.preventDefault(); }
  else if (key === "b") startBeacon();
  else if (key === "p") togglePause();
  else if ((key === "Delete" || key === "Backspace") && ui.selectedBeacon) { deleteBeacon(ui.selectedBeacon); evt.preventDefault(); }
}

// ------------------------------------------------------------------ wiring

function wire() {
  document.querySelectorAll("[data-behavior]").forEach((b) => { b.onclick = () => chooseBehavior(b.dataset.behavior); });
  document.querySelectorAll("[data-tool]").forEach((b) => { b.onclick = () => setTool(b.dataset.tool); });
  $("select-all").onclick = selectAll;
  $("select-none").onclick = selectNone;
  $("beacon-place").onclick = startBeacon;
  $("pause").onclick = togglePause;
  $("reset").onclick = resetSim;
  $("rate-set").onclick = setRate;
  $("record").onclick = toggleRecord;
  $("stage-demo").onclick = () => setStage("demo");
  $("stage-build").onclick = () => setStage("build");
  $("help-button").onclick = () => { $("help").hidden = !$("help").hidden; };
  $("help-close").onclick = () => { $("help").hidden = true; };
  $("build-delete").onclick = deleteSelectedElement;
  $("build-clear").onclick = () => { ui.build.walls = []; ui.build.patches = []; ui.build.spawn_zones = []; ui.buildSelected = null; drawFloor(); };
  $("build-current").onclick = () => { if (ui.arena) loadBuild(JSON.parse(JSON.stringify(ui.arena))); drawFloor(); };
  $("arena-export").onclick = exportArena;
  $("arena-import").onchange = (evt) => { const f = evt.target.files[0]; if (f) importArena(f); evt.target.value = ""; };
  $("arena-apply").onclick = applyArena;
  const svg = $("arena");
  svg.addEventListener("pointerdown", pointerDown);
  svg.addEventListener("pointermove", pointerMove);
  svg.addEventListener("pointerup", pointerUp);
  document.addEventListener("keydown", keyDown);
  $("drag-rect").style.display = "none";
  viewBox([-2, -2, 2, 2]);
}

wire();
connect();
