// The demonstration stage: select robots and give them behaviours (one /swarm/command each), place,
// move and delete beacons (one /swarm/beacons each), pause, reset, rate factor, recording a bag.
// The behaviour buttons, their keys and the beacon choice are built from the server's hello.
import { logEntry, send, setStatus } from "./connection.js";
import { $, fmt, has, setHint, title } from "./dom.js";
import { behaviorColor, clampPoint, drawBeacons, invalidateBeacons, markSelected, robotAt, view } from "./scene.js";

const TAKEN_KEYS = new Set(["a", "b", "p", "h"]);  // the stage's other shortcuts (see the help)
const DEFAULT_BEACON_RADIUS = 0.4;

export const demo = {
  robots: 0,
  selected: new Set(), selectedBeacon: null,
  mode: "select", pending: null,  // "target": `pending` is the behaviour; "beacon": the beacon so far
  keys: {},  // key -> behaviour
  commandEntries: new Map(), beaconQueue: [], counter: 0,
  dragBeacon: false,
};

// ------------------------------------------------------------------ configuration (the hello)

export function configure(hello) {
  if (hello.robots !== demo.robots) { demo.robots = hello.robots; demo.selected.clear(); }
  demo.keys = behaviorKeys(hello.behaviors);
  const keyOf = Object.fromEntries(Object.entries(demo.keys).map(([k, b]) => [b, k]));
  const targeted = new Set(hello.targeted);
  const row = $("behavior-buttons");
  row.replaceChildren();
  for (const name of hello.behaviors) {
    const button = document.createElement("button");
    button.dataset.behavior = name;
    button.textContent = title(name);
    button.title = `${title(name)}${targeted.has(name) ? ", then click the target" : ""}` +
      (keyOf[name] ? ` (${keyOf[name].toUpperCase()})` : "");
    button.style.borderLeft = `4px solid ${behaviorColor(name)}`;
    button.onclick = () => chooseBehavior(name);
    row.appendChild(button);
  }
  const choice = $("beacon-behavior");
  const kept = choice.value;
  choice.replaceChildren(...hello.behaviors.map((name) => new Option(name, name)));
  choice.value = hello.behaviors.includes(kept) ? kept : (hello.targeted[0] || hello.behaviors[0]);
  $("max-speed").max = hello.max_speed;
  $("max-speed").placeholder = hello.max_speed;
  $("help-behavior-keys").textContent = hello.behaviors.map((b) => (keyOf[b] || "").toUpperCase()).join(" ");
  $("help-behavior-text").textContent = `${hello.behaviors.map(title).join(", ")} for the selection` +
    (hello.targeted.length ? ` (${hello.targeted.map(title).join("/")}: then click the target)` : "");
  updateSelection();
}

// One key per behaviour: its first letter not taken, else its next one.
function behaviorKeys(names) {
  const keys = {};
  for (const name of names) {
    const key = [...name.toLowerCase()].find((c) => /[a-z]/.test(c) && !TAKEN_KEYS.has(c) && !has(keys, c));
    if (key) keys[key] = name;
  }
  return keys;
}

export function onArena(msg) {
  if (document.activeElement !== $("rate-factor")) $("rate-factor").value = msg.rate_factor;
}

// After each drawn scene: the buttons that follow it, the beacons (not while one is dragged).
export function onDrawn(s) {
  $("pause").textContent = s.paused ? "Resume" : "Pause";
  $("record").textContent = s.recording ? "Stop recording" : "Record";
  if (!demo.dragBeacon && drawBeacons(s.beacons, demo.selectedBeacon)) listBeacons(s.beacons);
}

// ------------------------------------------------------------------ selection and commands

function bounds() { return view.arena ? view.arena.bounds : null; }

function selectInRect(a, b, add) {
  const s = view.scene;
  if (!add) demo.selected.clear();
  if (!s) return;
  const [x0, x1] = [Math.min(a[0], b[0]), Math.max(a[0], b[0])];
  const [y0, y1] = [Math.min(a[1], b[1]), Math.max(a[1], b[1])];
  for (let i = 0; i < s.x.length; i++) {
    if (s.x[i] !== null && s.x[i] >= x0 && s.x[i] <= x1 && s.y[i] >= y0 && s.y[i] <= y1) demo.selected.add(i);
  }
  updateSelection();
}

function updateSelection() {
  const n = demo.selected.size;
  $("selection-count").textContent = `${n} selected` +
    (n && n <= 12 ? `: ${[...demo.selected].sort((a, b) => a - b).join(", ")}` : "");
  markSelected(demo.selected);
}

function selectAll() { for (let i = 0; i < view.robots; i++) demo.selected.add(i); updateSelection(); }
function selectNone() { demo.selected.clear(); updateSelection(); }

function chooseBehavior(behavior) {
  if (!demo.selected.size) { setStatus(logEntry(behavior), "failed", "select robots first (drag, click, or A for all)"); return; }
  if (view.config.targeted.includes(behavior)) {
    demo.mode = "target"; demo.pending = behavior;
    setHint(`${behavior}: click the target`);
  } else {
    sendCommand(behavior, null);
  }
}

function sendCommand(behavior, target) {
  const ids = [...demo.selected].sort((a, b) => a - b);
  const all = ids.length === view.robots;
  const command = { behavior, robots: all ? "all" : ids };
  if (target) command.target = target;
  const speed = parseFloat($("max-speed").value);
  if (!Number.isNaN(speed)) command.max_speed = speed;
  command.id = `ui${view.config.client || 0}-${++demo.counter}`;
  const entry = logEntry(`${behavior} ${all ? "all" : `[${ids.join(", ")}]`}` +
    (target ? ` → (${fmt(target[0])}, ${fmt(target[1])})` : ""));
  entry.dataset.id = command.id;
  entry.dataset.awaitStatus = "1";
  demo.commandEntries.set(command.id, entry);
  send("command", { command }, entry);
}

// A /swarm/command_status message: the answer to one of this page's commands or beacon sets.
export function onStatus(msg) {
  let entry = null;
  if (msg.kind === "command" && msg.id && demo.commandEntries.has(msg.id)) {
    entry = demo.commandEntries.get(msg.id); demo.commandEntries.delete(msg.id);
  } else if (msg.kind === "beacons" && demo.beaconQueue.length) {
    entry = demo.beaconQueue.shift();
  }
  if (entry) setStatus(entry, msg.status, msg.status === "accepted" ? "accepted" : `rejected: ${msg.reason}`);
}

// ------------------------------------------------------------------ beacons

function currentBeacons() { return view.scene ? view.scene.beacons.map((b) => ({ ...b })) : []; }

function sendBeacons(beacons, text) {
  const entry = logEntry(text);
  entry.dataset.awaitStatus = "1";
  if (send("beacons", { beacons }, entry)) demo.beaconQueue.push(entry);
}

function newBeaconId(beacons) {
  const ids = new Set(beacons.map((b) => b.id));
  let k = 0;
  while (ids.has(`b${k}`)) k++;
  return `b${k}`;
}

function startBeacon() {
  demo.mode = "beacon"; demo.pending = null;
  setHint("beacon: click its centre");
}

function placeBeacon(point) {
  const behavior = $("beacon-behavior").value;
  const radius = parseFloat($("beacon-radius").value) || DEFAULT_BEACON_RADIUS;
  if (!demo.pending) {
    demo.pending = { center: clampPoint(point, bounds()), radius, behavior };
    if (view.config.targeted.includes(behavior)) { setHint(`beacon (${behavior}): click its target`); return; }
  } else {
    demo.pending.target = clampPoint(point, bounds());
  }
  const beacons = currentBeacons();
  const beacon = { id: newBeaconId(beacons), ...demo.pending };
  beacons.push(beacon);
  endMode();
  sendBeacons(beacons, `beacon ${beacon.id} ${behavior} at (${fmt(beacon.center[0])}, ${fmt(beacon.center[1])})`);
}

function moveBeacon(id, center) {
  const beacons = currentBeacons();
  const b = beacons.find((x) => x.id === id);
  if (!b) return;
  b.center = clampPoint(center, bounds());
  sendBeacons(beacons, `move beacon ${id} to (${fmt(b.center[0])}, ${fmt(b.center[1])})`);
}

function deleteBeacon(id) {
  const beacons = currentBeacons().filter((b) => b.id !== id);
  if (demo.selectedBeacon === id) demo.selectedBeacon = null;
  sendBeacons(beacons, `delete beacon ${id}`);
}

function listBeacons(beacons) {
  const list = $("beacon-list");
  list.replaceChildren();
  for (const b of beacons) {
    const li = document.createElement("li");
    li.dataset.id = b.id;
    if (b.id === demo.selectedBeacon) li.className = "selected";
    li.textContent = `${b.id} ${b.behavior} at (${fmt(b.center[0])}, ${fmt(b.center[1])}) r ${fmt(b.radius)}` +
      (b.target ? ` → (${fmt(b.target[0])}, ${fmt(b.target[1])})` : "") + " ";
    const del = document.createElement("button");
    del.textContent = "delete";
    del.onclick = () => deleteBeacon(b.id);
    li.appendChild(del);
    list.appendChild(li);
  }
}

export function endMode() { demo.mode = "select"; demo.pending = null; setHint(""); }

// Esc: cancel the mode, clear the selections.
export function escape() {
  endMode(); selectNone();
  demo.selectedBeacon = null; invalidateBeacons();
}

// ------------------------------------------------------------------ simulation and recording

function togglePause() {
  const paused = view.scene && view.scene.paused;
  const action = paused ? "resume" : "pause";
  send(action, {}, logEntry(action));
}

function resetSim() {
  const raw = $("seed").value.trim();
  send("reset", raw === "" ? {} : { seed: Number(raw) }, logEntry(`reset${raw === "" ? "" : ` seed ${raw}`}`));
}

function setRate() {
  const value = Number($("rate-factor").value);
  send("rate", { rate_factor: value }, logEntry(`rate factor ${value}`));
}

function toggleRecord() {
  if (view.scene && view.scene.recording) { send("record_stop", {}, logEntry("stop recording")); return; }
  const name = $("bag-name").value.trim() || `ui_${new Date().toISOString().replace(/[-:]/g, "").slice(0, 15)}`;
  $("bag-name").value = name;
  send("record_start", { name }, logEntry(`record ${name}`));
}

// ------------------------------------------------------------------ pointer and keys

// The pointer on the arena, given the drag so far ({ start, shift, moved }) and the world point.
export const pointer = {
  down(drag, evt) {
    const target = evt.target;
    if (demo.mode === "select" && target.classList.contains("beacon") && view.scene) {
      const b = view.scene.beacons.find((x) => x.id === target.dataset.id);
      drag.beacon = b ? { id: b.id, center: b.center, node: target } : null;
      demo.dragBeacon = true;
    }
  },
  move(drag, p) {
    if (drag.beacon) {
      drag.beacon.node.setAttribute("cx", p[0]); drag.beacon.node.setAttribute("cy", -p[1]);
    } else if (demo.mode === "select") {
      const r = $("drag-rect");
      r.setAttribute("x", Math.min(drag.start[0], p[0])); r.setAttribute("y", -Math.max(drag.start[1], p[1]));
      r.setAttribute("width", Math.abs(p[0] - drag.start[0])); r.setAttribute("height", Math.abs(p[1] - drag.start[1]));
      r.style.display = "";
    }
  },
  up(drag, p) {
    demo.dragBeacon = false;
    $("drag-rect").style.display = "none";
    if (demo.mode === "target") {
      const behavior = demo.pending;
      endMode();
      sendCommand(behavior, clampPoint(p, bounds()));
    } else if (demo.mode === "beacon") {
      placeBeacon(p);
    } else if (drag.beacon) {
      if (drag.moved) moveBeacon(drag.beacon.id, p);
      else demo.selectedBeacon = demo.selectedBeacon === drag.beacon.id ? null : drag.beacon.id;
      invalidateBeacons();
    } else if (drag.moved) {
      selectInRect(drag.start, p, drag.shift);
    } else {
      const i = robotAt(p);
      if (i === null) { if (!drag.shift) selectNone(); }
      else if (drag.shift) { if (demo.selected.has(i)) demo.selected.delete(i); else demo.selected.add(i); updateSelection(); }
      else { demo.selected.clear(); demo.selected.add(i); updateSelection(); }
      if (demo.selectedBeacon) { demo.selectedBeacon = null; invalidateBeacons(); }
    }
  },
};

// A key of this stage (lower case, or a name such as "Delete"); true if it was one.
export function keyDown(key) {
  if (has(demo.keys, key)) chooseBehavior(demo.keys[key]);
  else if (key === "a") selectAll();
  else if (key === "b") { startBeacon(); return false; }
  else if (key === "p") { togglePause(); return false; }
  else if ((key === "Delete" || key === "Backspace") && demo.selectedBeacon) deleteBeacon(demo.selectedBeacon);
  else return false;
  return true;
}

export function wire() {
  $("select-all").onclick = selectAll;
  $("select-none").onclick = selectNone;
  $("beacon-place").onclick = startBeacon;
  $("pause").onclick = togglePause;
  $("reset").onclick = resetSim;
  $("rate-set").onclick = setRate;
  $("record").onclick = toggleRecord;
  $("drag-rect").style.display = "none";
}
