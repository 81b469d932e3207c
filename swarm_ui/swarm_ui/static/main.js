// SwarmGAIL browser tool: plain ES modules and SVG, no build step. This entry wires the connection
// (connection.js) to the live view (scene.js), the demonstration stage (demo.js) and the arena
// builder (builder.js); it owns the stages, the keyboard, the pointer and `window.ui`.
import * as builder from "./builder.js";
import { connect, connection } from "./connection.js";
import * as demo from "./demo.js";
import { $ } from "./dom.js";
import * as scene from "./scene.js";

const DRAG_START = 0.03;  // m the pointer moves before a press becomes a drag
const stages = { demo: demo.pointer, build: builder.pointer };
const app = { stage: "demo", drag: null };

// The page's state, read-only, for people's tools and the browser tests.
window.ui = {
  get connected() { return connection.connected; },
  get refused() { return connection.refused; },
  get ws() { return connection.ws; },
  get config() { return scene.view.config; },
  get client() { return scene.view.config ? scene.view.config.client : null; },
  get stage() { return app.stage; },
  get scene() { return scene.view.scene; },
  get framesReceived() { return scene.view.framesReceived; },
  get framesDrawn() { return scene.view.framesDrawn; },
  get arena() { return scene.view.arena; },
  get mission() { return scene.view.mission; },
  get seed() { return scene.view.seed; },
  get selected() { return demo.demo.selected; },
  get build() { return builder.builder.arena; },
  worldToClient: scene.worldToClient,
};

// ------------------------------------------------------------------ messages

function onHello(msg) {
  scene.configure(msg);
  demo.configure(msg);
  builder.configure(msg);
  drawFloor();
}

function onArena(msg) {
  scene.setArena(msg);
  demo.onArena(msg);
  builder.offer(msg.arena);
  drawFloor();
}

function drawFloor() {
  if (app.stage === "build") builder.redraw();
  else scene.drawFloor(scene.view.arena);
}

// ------------------------------------------------------------------ stages

function setStage(stage) {
  app.stage = stage;
  $("stage-demo").classList.toggle("active", stage === "demo");
  $("stage-build").classList.toggle("active", stage === "build");
  $("panel-demo").hidden = stage !== "demo";
  $("panel-build").hidden = stage !== "build";
  demo.endMode();
  builder.activate(stage === "build");
  scene.invalidateBeacons();
  drawFloor();
}

// ------------------------------------------------------------------ pointer

function pointerDown(evt) {
  if (evt.button !== 0) return;
  app.drag = { start: scene.svgPoint(evt), shift: evt.shiftKey, moved: false };
  stages[app.stage].down(app.drag, evt);
  $("arena").setPointerCapture(evt.pointerId);
}

function pointerMove(evt) {
  const d = app.drag;
  if (!d) return;
  const p = scene.svgPoint(evt);
  if (Math.hypot(p[0] - d.start[0], p[1] - d.start[1]) > DRAG_START) d.moved = true;
  if (d.moved) stages[app.stage].move(d, p);
}

function pointerUp(evt) {
  const d = app.drag;
  app.drag = null;
  if (d) stages[app.stage].up(d, scene.svgPoint(evt));
}

// ------------------------------------------------------------------ keyboard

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
    demo.escape();
    builder.escape();
    return;
  }
  if (key === "1") return setStage("demo");
  if (key === "2") return setStage("build");
  const handled = app.stage === "build" ? builder.keyDown(key) : demo.keyDown(key);
  if (handled) evt.preventDefault();
}

// ------------------------------------------------------------------ wiring

function wire() {
  demo.wire();
  builder.wire();
  scene.view.onDrawn = demo.onDrawn;
  $("stage-demo").onclick = () => setStage("demo");
  $("stage-build").onclick = () => setStage("build");
  $("help-button").onclick = () => { $("help").hidden = !$("help").hidden; };
  $("help-close").onclick = () => { $("help").hidden = true; };
  const svg = $("arena");
  svg.addEventListener("pointerdown", pointerDown);
  svg.addEventListener("pointermove", pointerMove);
  svg.addEventListener("pointerup", pointerUp);
  document.addEventListener("keydown", keyDown);
}

wire();
connect({ hello: onHello, arena: onArena, scene: scene.onScene, status: demo.onStatus });
