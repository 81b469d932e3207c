// The live view: the arena floor, robots, trails, targets and beacons in the SVG, the clock and the
// features. Everything the server knows (robot radius, behaviour names and colours, which behaviours
// take a target, feature labels, the scene's units) comes from its hello (`configure`).
// World coordinates are metres; the SVG draws world (x, y) at (x, -y) so that y points up.
import { $, fmt } from "./dom.js";

const SVG_NS = "http://www.w3.org/2000/svg";
const SNAP = 100;  // points the page sends are rounded to 1 cm
const PAD = 0.08;  // m of margin around the arena

export const view = {
  config: null,  // the server's hello
  robots: 0, radius: null, targetedCodes: new Set(),
  arena: null, mission: "", seed: null,  // the arena the simulator runs, from the arena messages
  scene: null, trails: null,  // the newest scene, in metres and radians
  robotNodes: [], featureCells: null, targetsDrawn: null, beaconsDrawn: null,
  framesReceived: 0, framesDrawn: 0, drawPending: false,
  onDrawn: null,  // called with every scene drawn
};

// ------------------------------------------------------------------ SVG helpers

export function el(tag, attrs, parent) {
  const node = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

export const round = (v) => Math.round(v * SNAP) / SNAP;

// A point rounded to 1 cm and kept inside `bounds` [xmin, ymin, xmax, ymax] (if any).
export function clampPoint([x, y], bounds) {
  if (!bounds) return [round(x), round(y)];
  return [round(Math.min(bounds[2], Math.max(bounds[0], x))), round(Math.min(bounds[3], Math.max(bounds[1], y)))];
}

// The world point (m) under a pointer event.
export function svgPoint(evt) {
  const svg = $("arena");
  const p = svg.createSVGPoint();
  p.x = evt.clientX; p.y = evt.clientY;
  const q = p.matrixTransform(svg.getScreenCTM().inverse());
  return [q.x, -q.y];
}

// Screen (client) coordinates of a world point: used by people's tools and the browser tests.
export function worldToClient(x, y) {
  const svg = $("arena");
  const p = svg.createSVGPoint();
  p.x = x; p.y = -y;
  const q = p.matrixTransform(svg.getScreenCTM());
  return [q.x, q.y];
}

function viewBox(b) {
  $("arena").setAttribute("viewBox", `${b[0] - PAD} ${-b[3] - PAD} ${b[2] - b[0] + 2 * PAD} ${b[3] - b[1] + 2 * PAD}`);
}

export function drawShape(shape, attrs, parent) {
  if (shape.shape === "circle") {
    return el("circle", { cx: shape.center[0], cy: -shape.center[1], r: shape.radius, ...attrs }, parent);
  }
  const [w, h] = shape.size;
  return el("rect", { x: shape.center[0] - w / 2, y: -shape.center[1] - h / 2, width: w, height: h, ...attrs }, parent);
}

// ------------------------------------------------------------------ configuration

// Take the server's hello; rebuilds the robots when their number or radius changed.
export function configure(hello) {
  view.config = hello;
  view.targetedCodes = new Set(hello.targeted.map((name) => hello.behaviors.indexOf(name)));
  if (hello.robots !== view.robots || hello.robot_radius !== view.radius) {
    view.robots = hello.robots; view.radius = hello.robot_radius;
    buildRobots();
  }
  for (const n of view.robotNodes) n.code = null;  // colours may have changed: paint again
  view.targetsDrawn = null; view.beaconsDrawn = null;
  buildFeatureTable(hello.feature_labels);
}

// An arena message: the arena the simulator runs now.
export function setArena(msg) {
  view.arena = msg.arena; view.mission = msg.mission; view.seed = msg.seed;
}

export function colorOf(code) { return behaviorColor(view.config ? view.config.behaviors[code] : undefined); }

export function behaviorColor(name) {
  const colors = view.config ? view.config.colors : {};
  return colors[name] || colors.unknown || "#777";
}

// ------------------------------------------------------------------ the floor

// Draw `arena`'s floor, patches, spawn zones and walls. `edit`: the builder's view (elements carry
// data-kind / data-index, `selected` [kind, index] is highlighted, robots fade, beacons hide).
export function drawFloor(arena, { edit = false, selected = null } = {}) {
  const layer = $("layer-floor");
  layer.replaceChildren();
  $("layer-robots").style.opacity = edit ? 0.35 : 1;
  $("layer-beacons").style.display = edit ? "none" : "";
  if (!arena) return;
  const b = arena.bounds;
  viewBox(b);
  el("rect", { class: "floor", x: b[0], y: -b[3], width: b[2] - b[0], height: b[3] - b[1] }, layer);
  const patchColors = view.config ? view.config.patch_colors : {};
  const tag = (kind, k) => (edit ? { "data-kind": kind, "data-index": k, class: "editable" } : {});
  arena.patches.forEach((p, k) => {
    const a = tag("patches", k);
    drawShape(p, { ...a, fill: patchColors[p.color] || p.color, stroke: "none", class: `patch ${a.class || ""}` }, layer);
  });
  arena.spawn_zones.forEach((z, k) => {
    const a = tag("spawn_zones", k);
    drawShape(z, { ...a, class: `spawn ${a.class || ""}` }, layer);
  });
  arena.walls.forEach((w, k) => {
    const a = tag("walls", k);
    const ends = { x1: w.start[0], y1: -w.start[1], x2: w.end[0], y2: -w.end[1] };
    el("line", { ...ends, ...a, class: `wall ${a.class || ""}` }, layer);
    if (edit) el("line", { ...ends, ...a, class: "wall-hit editable" }, layer);
  });
  if (edit && selected) {
    layer.querySelectorAll(`[data-kind="${selected[0]}"][data-index="${selected[1]}"]`)
      .forEach((n) => n.classList.add("selected"));
  }
}

// ------------------------------------------------------------------ robots

function buildRobots() {
  for (const id of ["layer-robots", "layer-labels", "layer-trails"]) $(id).replaceChildren();
  view.robotNodes = [];
  const r = view.radius;
  for (let i = 0; i < view.robots; i++) {
    const trail = el("polyline", { class: "trail" }, $("layer-trails"));
    const g = el("g", { class: "robot", "data-i": i, visibility: "hidden" }, $("layer-robots"));
    const body = el("circle", { r, cx: 0, cy: 0 }, g);
    el("line", { x1: 0, y1: 0, x2: r, y2: 0 }, g);
    const label = el("text", { class: "label", visibility: "hidden" }, $("layer-labels"));
    label.textContent = i;
    view.robotNodes.push({ g, body, label, trail, shown: false, code: null });
  }
}

// Highlight the robots in the Set `selected`.
export function markSelected(selected) {
  view.robotNodes.forEach((n, i) => n.g.classList.toggle("selected", selected.has(i)));
}

// The robot whose body holds the world point (with a 20 % margin), or null.
export function robotAt([x, y]) {
  const s = view.scene;
  if (!s) return null;
  let best = null, bestD = view.radius * 1.2;
  for (let i = 0; i < s.x.length; i++) {
    if (s.x[i] === null) continue;
    const d = Math.hypot(s.x[i] - x, s.y[i] - y);
    if (d < bestD) { best = i; bestD = d; }
  }
  return best;
}

// ------------------------------------------------------------------ scenes

export function onScene(s) {
  // scenes come in 1/scene_scale m and rad; trails only when they changed. Keep the newest scene
  // in metres and radians; it is drawn on the next animation frame.
  if (!view.config) return;
  const scale = view.config.scene_scale;
  const units = (a) => a.map((v) => (v === null ? null : v / scale));
  for (const k of ["x", "y", "th", "tx", "ty"]) s[k] = units(s[k]);
  if (s.trail) view.trails = s.trail.map(units);
  s.trail = view.trails || s.x.map(() => []);
  view.scene = s;
  view.framesReceived++;
  if (!view.drawPending) { view.drawPending = true; requestAnimationFrame(drawScene); }
}

function drawScene() {
  view.drawPending = false;
  const s = view.scene;
  view.framesDrawn++;
  drawStatus(s);
  if (view.robotNodes.length !== s.x.length) { view.robots = s.x.length; buildRobots(); }
  const targets = new Map();
  for (let i = 0; i < s.x.length; i++) {
    const n = view.robotNodes[i];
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
    if (s.tx[i] !== null && view.targetedCodes.has(s.b[i])) targets.set(`${s.tx[i]},${s.ty[i]}`, s.b[i]);
  }
  drawTargets(targets);
  updateFeatures(s);
  if (view.onDrawn) view.onDrawn(s);
}

function drawStatus(s) {
  $("sim-time").textContent = s.t === null ? "sim –" : `sim ${s.t.toFixed(1)} s`;
  $("rtf").textContent = `RTF ${s.rtf === null ? "–" : s.rtf.toFixed(2)}`;
  $("paused-flag").hidden = !s.paused;
  const rec = s.recording;
  $("rec-flag").className = rec ? rec.state : "idle";
  $("rec-flag").textContent = rec ? `${rec.state === "recording" ? "● recording" : "starting"} ${rec.name}` : "not recording";
}

function drawTargets(targets) {
  const key = [...targets].join(";");
  if (key === view.targetsDrawn) return;
  view.targetsDrawn = key;
  const layer = $("layer-targets");
  layer.replaceChildren();
  const d = 0.07;
  for (const [point, code] of targets) {
    const [x, y] = point.split(",").map(Number);
    el("path", { class: "target", d: `M${x - d} ${-y - d}L${x + d} ${-y + d}M${x - d} ${-y + d}L${x + d} ${-y - d}`,
      stroke: colorOf(code) }, layer);
  }
}

// Draw the beacons (the one with id `selected` highlighted); false if they are drawn so already.
export function drawBeacons(beacons, selected) {
  const key = JSON.stringify(beacons) + (selected || "");
  if (key === view.beaconsDrawn) return false;
  view.beaconsDrawn = key;
  const layer = $("layer-beacons");
  layer.replaceChildren();
  for (const b of beacons) {
    const color = behaviorColor(b.behavior);
    if (b.target) {
      el("line", { class: "beacon-link", x1: b.center[0], y1: -b.center[1], x2: b.target[0], y2: -b.target[1], stroke: color }, layer);
      el("circle", { class: "target", cx: b.target[0], cy: -b.target[1], r: 0.04, fill: color }, layer);
    }
    const c = el("circle", { class: "beacon", "data-id": b.id, cx: b.center[0], cy: -b.center[1], r: b.radius,
      fill: color, stroke: color }, layer);
    if (b.id === selected) c.classList.add("selected");
    el("text", { class: "beacon-text", x: b.center[0], y: -b.center[1] }, layer).textContent = `${b.id}: ${b.behavior}`;
  }
  return true;
}

// Draw the beacons again on the next scene even if they did not change.
export function invalidateBeacons() { view.beaconsDrawn = null; }

// ------------------------------------------------------------------ features

function buildFeatureTable(labels) {
  const table = $("features");
  table.replaceChildren();
  view.featureCells = labels.map((label) => {
    const tr = table.insertRow();
    tr.insertCell().textContent = label;
    const td = tr.insertCell();
    td.className = "value";
    return td;
  });
}

function updateFeatures(s) {
  if (!view.featureCells) return;
  s.features.forEach((v, k) => { if (view.featureCells[k]) view.featureCells[k].textContent = fmt(v, 3); });
  $("reward").textContent = `reward ${fmt(s.reward, 3)} | return ${fmt(s.return, 2)} (${s.rewards} steps)`;
}
