// The arena builder: draw walls, patches (in the colours the server offers) and spawn zones by
// dragging, move and delete them, export and import arena files (the server validates an import),
// and apply the arena to the running simulator.
import { logEntry, send } from "./connection.js";
import { $, setHint, title } from "./dom.js";
import { clampPoint, drawFloor, drawShape, el, round, view } from "./scene.js";

const SHAPES = { rectangle: "▭", circle: "○" };
const MIN_SIZE = 0.05;  // m: smaller rectangles and circles are a click, not a drag
const MIN_WALL = 0.02;

export const builder = {
  arena: null,  // the arena being built (an arena object)
  selected: null,  // [kind, index] of the selected element
  tool: "select",
  active: false,  // whether the builder is the stage shown
};

// ------------------------------------------------------------------ configuration

// One rectangle and one circle tool per patch colour of the server's hello.
export function configure(hello) {
  const tools = $("patch-tools");
  tools.replaceChildren();
  for (const color of Object.keys(hello.patch_colors)) {
    for (const [shape, mark] of Object.entries(SHAPES)) {
      const button = document.createElement("button");
      button.dataset.tool = `${color}-${shape}`;
      button.textContent = `${title(color)} ${mark}`;
      button.title = `${title(color)} ${shape} patch`;
      button.onclick = () => setTool(button.dataset.tool);
      tools.appendChild(button);
    }
  }
  setTool(builder.tool);
}

// An arena message: the builder starts from the running arena (once).
export function offer(arena) { if (!builder.arena) load(copy(arena)); }

const copy = (value) => JSON.parse(JSON.stringify(value));

function load(arena) {
  builder.arena = arena;
  builder.selected = null;
  $("arena-name").value = arena.name || "";
  $("arena-mission").value = arena.mission || "";
  redraw();
}

// Show or leave the builder's stage.
export function activate(active) {
  builder.active = active;
  if (active) setTool(builder.tool);
}

// Draw the arena being built (only while the builder is shown) and its summary.
export function redraw() {
  if (builder.active) drawFloor(builder.arena, { edit: true, selected: builder.selected });
  updateSummary();
}

function updateSummary() {
  const a = builder.arena;
  if (!a) return;
  $("arena-summary").textContent = `${a.walls.length} walls, ${a.patches.length} patches, ` +
    `${a.spawn_zones.length} spawn zones, ${(a.beacons || []).length} beacons`;
}

function arenaObject() {
  const a = builder.arena;
  return {
    version: 1, name: $("arena-name").value, mission: $("arena-mission").value, bounds: a.bounds,
    walls: a.walls, patches: a.patches, spawn_zones: a.spawn_zones, beacons: a.beacons || [],
  };
}

// ------------------------------------------------------------------ elements

const clamp = (p) => clampPoint(p, builder.arena ? builder.arena.bounds : null);

function shapeFrom(tool, a, b) {
  if (tool.endsWith("circle")) {
    const r = round(Math.hypot(b[0] - a[0], b[1] - a[1]));
    return r >= MIN_SIZE ? { shape: "circle", center: a, radius: r } : null;
  }
  const w = round(Math.abs(b[0] - a[0])), h = round(Math.abs(b[1] - a[1]));
  if (w < MIN_SIZE || h < MIN_SIZE) return null;
  return { shape: "rectangle", center: [round((a[0] + b[0]) / 2), round((a[1] + b[1]) / 2)], size: [w, h] };
}

function addElement(tool, a, b) {
  const arena = builder.arena;
  if (tool === "wall") {
    if (Math.hypot(b[0] - a[0], b[1] - a[1]) < MIN_WALL) return;
    arena.walls.push({ start: a, end: b });
    builder.selected = ["walls", arena.walls.length - 1];
  } else {
    const shape = shapeFrom(tool, a, b);
    if (!shape) return;
    const kind = tool.slice(0, tool.lastIndexOf("-"));
    if (kind === "spawn") { arena.spawn_zones.push(shape); builder.selected = ["spawn_zones", arena.spawn_zones.length - 1]; }
    else { arena.patches.push({ color: kind, ...shape }); builder.selected = ["patches", arena.patches.length - 1]; }
  }
  redraw();
}

function moveElement([kind, k], dx, dy, original) {
  const item = builder.arena[kind][k];
  const shift = (p) => clamp([p[0] + dx, p[1] + dy]);
  if (kind === "walls") { item.start = shift(original.start); item.end = shift(original.end); }
  else item.center = shift(original.center);
  redraw();
}

function deleteSelected() {
  if (!builder.selected) return;
  const [kind, k] = builder.selected;
  builder.arena[kind].splice(k, 1);
  builder.selected = null;
  redraw();
}

function clearAll() {
  Object.assign(builder.arena, { walls: [], patches: [], spawn_zones: [] });
  builder.selected = null;
  redraw();
}

function setTool(tool) {
  builder.tool = tool;
  document.querySelectorAll("[data-tool]").forEach((b) => b.classList.toggle("active", b.dataset.tool === tool));
  if (builder.active) setHint(tool === "select" ? "" : `${tool}: drag on the arena`);
}

// Esc: deselect.
export function escape() { builder.selected = null; redraw(); }

// ------------------------------------------------------------------ files and the simulator

function arenaError(text, field) {
  const box = $("arena-error");
  box.hidden = false;
  box.textContent = text;
  box.dataset.field = field || "";
}

function clearArenaError() { const box = $("arena-error"); box.hidden = true; box.textContent = ""; box.dataset.field = ""; }

function exportArena() {
  const arena = arenaObject();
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
  const reply = await send("arena_check", { arena: data }, logEntry(`import ${file.name}`));
  if (!reply) return;
  if (reply.ok) load(reply.arena);
  else arenaError(reply.message, reply.field);
}

async function applyArena() {
  clearArenaError();
  $("arena-result").textContent = "applying…";
  const reply = await send("arena_apply", { arena: arenaObject() }, logEntry("apply arena"));
  if (!reply) { $("arena-result").textContent = "not connected"; return; }
  $("arena-result").textContent = reply.ok ? reply.message : "refused; the simulator keeps its arena";
  if (!reply.ok) arenaError(reply.message, reply.field);
}

// ------------------------------------------------------------------ pointer and keys

// The pointer on the arena, given the drag so far ({ start, shift, moved }) and the world point.
export const pointer = {
  down(drag, evt) {
    const target = evt.target;
    if (builder.tool === "select") {
      if (target.dataset && target.dataset.kind) {
        const sel = [target.dataset.kind, Number(target.dataset.index)];
        builder.selected = sel;
        drag.element = { sel, original: copy(builder.arena[sel[0]][sel[1]]) };
      } else {
        builder.selected = null;
      }
      redraw();
    } else {
      drag.preview = el("g", {}, $("layer-overlay"));
    }
  },
  move(drag, p) {
    if (drag.element) {
      moveElement(drag.element.sel, round(p[0] - drag.start[0]), round(p[1] - drag.start[1]), drag.element.original);
    } else if (drag.preview) {
      drag.preview.replaceChildren();
      const a = clamp(drag.start), b = clamp(p);
      if (builder.tool === "wall") el("line", { class: "preview", x1: a[0], y1: -a[1], x2: b[0], y2: -b[1] }, drag.preview);
      else {
        const shape = shapeFrom(builder.tool, a, b);
        if (shape) drawShape(shape, { class: "preview" }, drag.preview);
      }
    }
  },
  up(drag, p) {
    if (drag.preview) {
      drag.preview.remove();
      if (drag.moved) addElement(builder.tool, clamp(drag.start), clamp(p));
    }
  },
};

// A key of this stage; true if it was one.
export function keyDown(key) {
  if (key === "v") setTool("select");
  else if (key === "w") setTool("wall");
  else if (key === "Delete" || key === "Backspace") { deleteSelected(); return true; }
  return false;
}

export function wire() {
  document.querySelectorAll("#panel-build [data-tool]").forEach((b) => { b.onclick = () => setTool(b.dataset.tool); });
  $("build-delete").onclick = deleteSelected;
  $("build-clear").onclick = clearAll;
  $("build-current").onclick = () => { if (view.arena) load(copy(view.arena)); };
  $("arena-export").onclick = exportArena;
  $("arena-import").onchange = (evt) => { const f = evt.target.files[0]; if (f) importArena(f); evt.target.value = ""; };
  $("arena-apply").onclick = applyArena;
}
