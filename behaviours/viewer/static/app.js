// interseg viewer: live (server-sent events) or a recorded run (timeline).
//
// Everything shown comes from a run file or from any peer publishing tree/snapshot: it is
// written as text only (textContent, never innerHTML), and an image is shown only from this
// server or as a PNG data: URL. The server's Content-Security-Policy forbids inline script.
"use strict";

const $ = (id) => document.getElementById(id);
let structure = [];
let runTicks = null;   // recorded run: the tick records
let runStates = null;  // recorded run: the merged state after each tick
let playing = null;

function text(v) {
  return v === undefined || v === null ? "" : String(v);
}

// The tree's nodes, whatever a run file or a peer sent: a list of objects.
function nodesOf(v) {
  return Array.isArray(v) ? v.filter((n) => n && typeof n === "object") : [];
}

// A new element holding `content` as text (a string) or as child nodes (an array).
function el(tag, content, className) {
  const e = document.createElement(tag);
  if (Array.isArray(content)) e.append(...content);
  else e.textContent = text(content);
  if (className) e.className = className;
  return e;
}

function renderTree(status, tip) {
  const ul = $("tree");
  if (ul.children.length !== structure.length) {
    ul.replaceChildren(...structure.map((n) => {
      const li = el("li", [el("span", n.name, "name"), el("span", "", "fb")]);
      li.dataset.id = text(n.id);
      li.style.paddingLeft = (4 + 14 * (Number(n.depth) || 0)) + "px";
      return li;
    }));
  }
  const all = status && typeof status === "object" ? status : {};
  for (const li of ul.children) {
    const st = Array.isArray(all[li.dataset.id]) ? all[li.dataset.id] : ["I", ""];
    const letter = ["S", "F", "R", "I"].includes(st[0]) ? st[0] : "I";
    li.className = letter + (String(tip) === li.dataset.id ? " tip" : "");
    li.querySelector(".fb").textContent = text(st[1]);
    li.title = text(st[1]);
  }
}

function renderBlackboard(bb) {
  $("blackboard").replaceChildren(...Object.keys(bb || {}).map((k) =>
    el("tr", [el("td", k), el("td", [el("pre", JSON.stringify(bb[k], null, 1))])])));
}

function renderTranscript(lines) {
  const items = Array.isArray(lines) ? lines : [];
  if (!items.length) { $("transcript").replaceChildren(el("p", "no dialog")); return; }
  $("transcript").replaceChildren(...items.map((t) => {
    t = t && typeof t === "object" ? t : {};
    const speaker = text(t.speaker);
    return el("p", [el("b", speaker + ":"), " " + text(t.text) + " ", el("i", t.act)],
      ["robot", "user"].includes(speaker) ? speaker : "");
  }));
}

function renderPushes(events) {
  if (!Array.isArray(events) || !events.length) {
    $("pushes").replaceChildren(el("tr", [el("td", "no push")]));
    return;
  }
  const cols = ["target_name", "status", "moved", "motion_m", "reason"];
  $("pushes").replaceChildren(
    el("tr", cols.map((c) => el("th", c))),
    ...events.map((e) => el("tr", cols.map((c) => el("td", (e || {})[c])))));
}

// Only this server's files and inlined PNGs are shown as images.
function safeImage(src) {
  return typeof src === "string" &&
    (src.startsWith("/files/") || src.startsWith("data:image/png;base64,"));
}

function render(state) {
  $("tick").textContent = text(state.tick);
  $("elapsed").textContent = state.elapsed_s !== undefined && state.elapsed_s !== null
    ? `${Number(state.elapsed_s).toFixed(1)} s` : "";
  renderTree(state.status, state.tip);
  const bb = state.bb && typeof state.bb === "object" ? state.bb : {};
  renderBlackboard(bb);
  renderTranscript(bb["/ask/transcript"]);
  renderPushes(bb["/push/events"]);
  if (safeImage(state.image) && $("image").getAttribute("src") !== state.image) {
    $("image").setAttribute("src", state.image);
  }
  $("verdict").textContent = bb["/loop/verdict"] ? "verdict: " + text(bb["/loop/verdict"]) : "";
  document.body.dataset.tick = text(state.tick);
}

// ------------------------------------------------------------------ recorded run
function buildRunStates(ticks) {
  const states = [];
  let bb = {}, image = "";
  for (const r of ticks) {
    bb = Object.assign({}, bb, r.bb || {});
    if (r.links && typeof r.links.image === "string" && r.links.image) {
      image = "/files/" + r.links.image;
    }
    states.push({tick: r.tick, elapsed_s: r.elapsed_s, status: r.status, tip: r.tip, bb, image});
  }
  return states;
}

function show(i) {
  const n = runStates.length;
  if (!n) return;
  i = Math.max(0, Math.min(n - 1, i));
  $("timeline").value = i;
  $("position").textContent = `${i + 1} / ${n}`;
  render(runStates[i]);
}

async function startRun() {
  const run = await (await fetch("/api/run")).json();
  structure = nodesOf(run.structure);
  runTicks = Array.isArray(run.ticks) ? run.ticks : [];
  runStates = buildRunStates(runTicks);
  $("timeline-bar").hidden = false;
  $("timeline").max = Math.max(0, runStates.length - 1);
  $("timeline").addEventListener("input", (e) => show(Number(e.target.value)));
  $("prev").addEventListener("click", () => show(Number($("timeline").value) - 1));
  $("next").addEventListener("click", () => show(Number($("timeline").value) + 1));
  $("play").addEventListener("click", () => {
    if (playing) { clearInterval(playing); playing = null; return; }
    playing = setInterval(() => {
      const i = Number($("timeline").value);
      if (i >= runStates.length - 1) { clearInterval(playing); playing = null; return; }
      show(i + 1);
    }, 150);
  });
  document.addEventListener("keydown", (e) => {
    if (e.key === "ArrowLeft") show(Number($("timeline").value) - 1);
    if (e.key === "ArrowRight") show(Number($("timeline").value) + 1);
  });
  show(0);
  if (run.end && run.end.verdict) $("verdict").textContent = "verdict: " + text(run.end.verdict);
}

// ------------------------------------------------------------------ live
function startLive(first) {
  if (first && first.tick >= 0) render(first);
  const source = new EventSource("/api/events");
  source.onmessage = async (e) => {
    const state = JSON.parse(e.data);
    if (state.structure_len !== structure.length) {
      structure = nodesOf((await (await fetch("/api/state")).json()).structure);
    }
    render(state);
    window.lastReceived = performance.now();
  };
  source.onerror = () => { $("mode").textContent = "live (reconnecting…)"; };
  source.onopen = () => { $("mode").textContent = "live"; };
}

(async function main() {
  const info = await (await fetch("/api/state")).json();
  structure = nodesOf(info.structure);
  $("mode").textContent = info.mode === "run" ? "recorded run" : "live";
  document.body.dataset.mode = info.mode;
  if (info.mode === "run") await startRun(); else startLive(info.state);
  document.body.dataset.ready = "1";
})();
