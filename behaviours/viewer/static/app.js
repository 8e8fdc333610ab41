// interseg viewer: a timeline of the run's ticks — a recorded run, or a live one growing as
// its snapshots arrive (server-sent events); step, play and scrub in both. When a live run
// ends the page stays, showing it as a recorded run.
//
// Everything shown comes from a run file or from any peer publishing tree/snapshot: it is
// written as text only (textContent, never innerHTML), and an image is shown only from this
// server or as a PNG data: URL. The server's Content-Security-Policy forbids inline script.
"use strict";

const $ = (id) => document.getElementById(id);
let structure = [];
let ticks = [];    // the tick records
let states = [];   // the merged state after each tick
// Questions shown when asked (by what they ask), until the transcript repeats them; and
// the pushes logged (by when they were made): one event each, however often they are updated.
let asked = new Map();
let pushed = new Map();
let runEnd = "";  // the recorded run's closing verdict (shown at its last tick)
let lastAnswer = "";  // the act of the person's last answer (a confirmed scene ends the run)
let follow = true; // live: the timeline stays at the newest tick
let playing = null;
let mode = "live";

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

function seconds(v) {
  return typeof v === "number" && isFinite(v) ? `${v.toFixed(1)} s` : "";
}

// A condition that answers "no" is not an error: drawn as "no", not as a failure.
const CONDITIONS = ["Check"];
// Each node kind's symbol (as `interseg tree --format unicode` draws them).
const SYMBOLS = {sequence: "→", selector: "?", parallel: "⇉", decorator: "◇", condition: "◆",
  action: "▸"};
const collapsed = new Set();  // ids of the subtrees folded away

// A node's kind: as recorded, or (runs recorded before kinds were) from its class name.
function kindOf(n, isParent) {
  if (typeof n.kind === "string" && n.kind in SYMBOLS) return n.kind;
  const type = text(n.type);
  if (isParent) {
    for (const k of ["Sequence", "Selector", "Parallel"]) if (type.includes(k)) return k.toLowerCase();
    return "decorator";
  }
  return CONDITIONS.includes(type) || text(n.name).trim().endsWith("?") ? "condition" : "action";
}

// Hide the nodes under a folded subtree.
function applyCollapse() {
  const hiddenUnder = new Set();
  for (const li of $("tree").children) {
    const parent = li.dataset.parent;
    const hidden = parent !== "" && (collapsed.has(parent) || hiddenUnder.has(parent));
    if (hidden) hiddenUnder.add(li.dataset.id);
    li.hidden = hidden;
    const t = li.querySelector(".toggle");
    if (t) t.textContent = collapsed.has(li.dataset.id) ? "⊞" : "⊟";
  }
}

function renderTree(status, tip) {
  const ul = $("tree");
  if (ul.children.length !== structure.length) {
    const parents = new Set(structure.map((n) => text(n.parent)));
    ul.replaceChildren(...structure.map((n) => {
      const id = text(n.id);
      const kind = kindOf(n, parents.has(id));
      const parts = [];
      if (parents.has(id)) {
        const t = el("span", "⊟", "toggle");
        t.title = "fold / unfold this subtree";
        t.addEventListener("click", () => {
          if (collapsed.has(id)) collapsed.delete(id); else collapsed.add(id);
          applyCollapse();
        });
        parts.push(t);
      }
      const sym = el("span", SYMBOLS[kind] + (n.memory ? "ᵐ" : ""), "kind");
      sym.title = kind + (n.memory ? ", with memory" : "");
      parts.push(sym, el("span", n.name, "name"), el("span", "", "fb"));
      const li = el("li", parts);
      li.dataset.id = id;
      li.dataset.parent = text(n.parent);
      li.dataset.kind = kind;
      li.style.paddingLeft = (4 + 14 * (Number(n.depth) || 0)) + "px";
      return li;
    }));
    applyCollapse();
  }
  const all = status && typeof status === "object" ? status : {};
  for (const li of ul.children) {
    const st = Array.isArray(all[li.dataset.id]) ? all[li.dataset.id] : ["I", ""];
    let letter = ["S", "F", "R", "I"].includes(st[0]) ? st[0] : "I";
    if (li.dataset.kind === "condition" && letter === "F") letter = "F no";
    li.className = letter + (String(tip) === li.dataset.id ? " tip" : "");
    li.querySelector(".fb").textContent = text(st[1]);
    li.title = text(st[1]);
  }
}

// A blackboard value in one short line: arrays by their shape, long lists by their length
// (the whole value in a collapsed block when it is long) — never a raw dump of numbers.
function shortValue(v, depth) {
  if (v === null || v === undefined) return "none";
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toPrecision(4);
  if (typeof v !== "object") return text(v);
  if (Array.isArray(v.array)) return `array ${v.array.join("×")}${v.dtype ? " " + v.dtype : ""}`;
  if (Array.isArray(v)) {
    if (depth > 0 || v.length > 6) return `list of ${v.length}`;
    return "[" + v.map((x) => shortValue(x, depth + 1)).join(", ") + "]";
  }
  const keys = Object.keys(v);
  if (depth > 0) return `{${keys.length} fields}`;
  const shown = keys.slice(0, 6).map((k) => `${k}: ${shortValue(v[k], depth + 1)}`);
  return "{" + shown.join(", ") + (keys.length > 6 ? `, … ${keys.length - 6} more` : "") + "}";
}

function renderBlackboard(bb, changed) {
  $("blackboard").replaceChildren(...Object.keys(bb || {}).sort().map((k) => {
    const line = shortValue(bb[k], 0);
    const full = JSON.stringify(bb[k], null, 1) || "";
    const cell = full.length > line.length + 40
      ? [el("details", [el("summary", line), el("pre", full.slice(0, 4000))])]
      : [el("span", line)];
    const isChanged = changed && k in changed;
    return el("tr", [el("td", (isChanged ? "● " : "") + k), el("td", cell)],
      isChanged ? "changed" : "");
  }));
}

// ------------------------------------------------------------------ plots (inline SVG)
const SVG = "http://www.w3.org/2000/svg";
// The colour of each spoken colour name: behaviours/images.py NAME_RGB (a test keeps them equal).
const NAME_RGB = {red: [220, 30, 40], orange: [245, 130, 20], yellow: [250, 220, 20],
  green: [40, 170, 60], blue: [30, 90, 220], purple: [140, 40, 180], pink: [245, 120, 190],
  brown: [140, 85, 40], white: [250, 250, 250], grey: [140, 140, 140], black: [25, 25, 25]};
const NEUTRAL_RGB = [160, 160, 160];
const rgbOf = (name) => `rgb(${(NAME_RGB[name] || NEUTRAL_RGB).join(",")})`;
const COLOURS = ["#1565c0", "#c62828", "#2e7d32", "#ef6c00", "#6a1b9a", "#00838f", "#ad1457",
  "#4e342e", "#9e9d24", "#37474f"];
// Line styles told apart when two segments share a colour name (six "red" segments): one
// per series, with the segment's number written at the line's end.
const DASHES = ["", "6 3", "2 2", "8 3 2 3", "1 3", "12 3", "4 1 1 1", "8 2 2 2 2 2"];

function svgEl(tag, attrs, content) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, String(v));
  if (content !== undefined) e.textContent = text(content);
  return e;
}

// A line chart: `series` [{name, colour, points: [[x, y], ...], dash?, tag?}] (`dash`: an SVG
// dash pattern; `tag`: written at the line's end), `spans` [[x0, x1]] shaded,
// `cursor` x of the tick shown; axes labelled with units; `steps`: a value holds until the next.
// Axis ticks at a round step (1, 2, 2.5 or 5 × 10^k), about four, from 0 to past `max`:
// {top, ticks: [[value, label]]}, each label with as many decimals as the step needs.
function niceTicks(max) {
  const m = max > 0 && isFinite(max) ? max : 1;
  const mag = 10 ** Math.floor(Math.log10(m / 4));
  const step = [1, 2, 2.5, 5, 10].map((f) => f * mag).find((v) => v >= m / 4 - 1e-12);
  const digits = (String(Number(step.toPrecision(2))).split(".")[1] || "").length;
  const n = Math.max(1, Math.ceil(m / step - 1e-9));
  return {top: n * step, ticks: Array.from({length: n + 1}, (_, k) => [k * step,
    (k * step).toFixed(digits)])};
}

function chart(id, {series, spans, cursor, xMax, yMax, xLabel, yLabel, note, steps}) {
  const W = 420, H = 170, L = 42, R = 8, T = 8, B = 34;
  const svg = svgEl("svg", {viewBox: `0 0 ${W} ${H}`, width: "100%", role: "img"});
  const xt = niceTicks(xMax), yt = niceTicks(yMax);
  const xm = xt.top, ym = yt.top;
  const X = (x) => L + (W - L - R) * Math.min(1, Math.max(0, x / xm));
  const Y = (y) => H - B - (H - T - B) * Math.min(1, Math.max(0, y / ym));
  for (const [a, b] of spans || []) {
    svg.append(svgEl("rect", {x: X(a), y: T, width: Math.max(1, X(b) - X(a)), height: H - T - B,
      fill: "#ffe0b2", class: "span"}));
  }
  for (const [y, label] of yt.ticks) {
    svg.append(svgEl("line", {x1: L, x2: W - R, y1: Y(y), y2: Y(y), stroke: "#eee"}));
    svg.append(svgEl("text", {x: L - 4, y: Y(y) + 3, "text-anchor": "end", "font-size": 9},
      label));
  }
  for (const [x, label] of xt.ticks) {
    svg.append(svgEl("text", {x: X(x), y: H - B + 11, "text-anchor": "middle", "font-size": 9,
      class: "xtick"}, label));
  }
  svg.append(svgEl("line", {x1: L, x2: L, y1: T, y2: H - B, stroke: "#555"}));
  svg.append(svgEl("line", {x1: L, x2: W - R, y1: H - B, y2: H - B, stroke: "#555"}));
  svg.append(svgEl("text", {x: (L + W - R) / 2, y: H - 4, "text-anchor": "middle",
    "font-size": 10}, xLabel));
  svg.append(svgEl("text", {x: 10, y: (T + H - B) / 2, "text-anchor": "middle", "font-size": 10,
    transform: `rotate(-90 10 ${(T + H - B) / 2})`}, yLabel));
  for (const s of series) {
    if (!s.points.length) continue;
    const held = steps ? s.points.flatMap(([x, y], k) =>
      (k ? [[x, s.points[k - 1][1]], [x, y]] : [[x, y]])) : s.points;
    const pts = held.map(([x, y]) => `${X(x).toFixed(1)},${Y(y).toFixed(1)}`).join(" ");
    const line = {points: pts, fill: "none", stroke: s.colour, "stroke-width": 1.5,
      class: "series"};
    if (s.dash) line["stroke-dasharray"] = s.dash;
    svg.append(svgEl("polyline", line));
    if (s.tag) {
      const [x, y] = held[held.length - 1];
      svg.append(svgEl("text", {x: Math.min(X(x) + 2, W - R - 14), y: Y(y) - 2, "font-size": 8,
        fill: "#263238", class: "endtag"}, s.tag));
    }
  }
  if (typeof cursor === "number") {
    svg.append(svgEl("line", {x1: X(cursor), x2: X(cursor), y1: T, y2: H - B, stroke: "#263238",
      "stroke-dasharray": "3 2"}));
  }
  const legend = el("p", series.map((s) => {
    const n = s.count === undefined ? s.points.length : s.count;
    const sw = el("span", " " + s.name + (n ? ` (${n})` : ""));
    const key = svgEl("svg", {width: 22, height: 8, class: "key"});
    const stroke = {x1: 0, x2: 22, y1: 4, y2: 4, stroke: s.colour, "stroke-width": 2};
    if (s.dash) stroke["stroke-dasharray"] = s.dash;
    key.append(svgEl("line", stroke));
    sw.prepend(key);
    return sw;
  }), "legend");
  $(id).replaceChildren(svg, legend, el("p", note || "", "legend"));
  $(id).dataset.points = String(series.reduce((n, s) => n + s.points.length, 0));
}

// When the push leaf ran, as [start, end] seconds, up to state `upto`.
function pushSpans(upto) {
  const push = structure.findIndex((n) => text(n.name) === "Push");
  const spans = [];
  let start = null;
  for (let i = 0; i <= upto && i < states.length; i++) {
    const st = (states[i].status || {})[String(push)];
    const running = Array.isArray(st) && st[0] === "R";
    const t = Number(states[i].elapsed_s) || 0;
    if (running && start === null) start = t;
    if (!running && start !== null) { spans.push([start, t]); start = null; }
  }
  if (start !== null) spans.push([start, Number(states[Math.min(upto, states.length - 1)].elapsed_s) || start]);
  return spans;
}

function renderPlots(upto) {
  const last = states.length ? Number(states[states.length - 1].elapsed_s) || 0 : 0;
  const now = states[upto] ? Number(states[upto].elapsed_s) || 0 : 0;
  const spans = pushSpans(upto);
  const force = [];
  // each segment's p(wrong) holds from one ranking until the next (to the tick shown while
  // it is still ranked), so a segment ranked once is drawn as a line, not as nothing
  const unc = new Map();
  let ranked = [];
  const hold = (t) => { for (const seg of ranked) { const u = unc.get(seg);
    u.points.push([t, u.points[u.points.length - 1][1]]); } };
  for (let i = 0; i <= upto && i < states.length; i++) {
    const s = states[i];
    const t = Number(s.elapsed_s) || 0;
    if (typeof s.force_N === "number") force.push([t, s.force_N]);
    if (!s.ranking) continue;
    hold(t);
    ranked = [];
    for (const [seg, p, name] of s.ranking) {
      if (!unc.has(seg)) unc.set(seg, {name, points: [], count: 0});
      const u = unc.get(seg);
      if (name) u.name = name;
      u.points.push([t, p]);
      u.count += 1;
      ranked.push(seg);
    }
  }
  hold(now);
  const fMax = Math.max(10, ...force.map((p) => p[1]));
  chart("wrench", {series: [{name: "|force| measured, N", colour: "#6a1b9a", points: force}],
    spans, cursor: now, xMax: last, yMax: fMax * 1.1, xLabel: "time since the start (s)",
    yLabel: "|force| (N)", note: `shaded: pushes (${spans.length}); ${force.length} readings`});
  // the colour says the segment's colour name; the line style and the number at the end of
  // the line tell segments of one colour apart
  const series = [...unc.entries()].sort().map(([seg, u], k) => ({
    name: u.name ? `${seg} ${u.name}` : seg,
    colour: u.name ? rgbOf(u.name) : COLOURS[k % COLOURS.length], points: u.points,
    count: u.count, dash: DASHES[k % DASHES.length], tag: String(seg).replace(/^segment /, "")}));
  chart("uncertainty", {series, spans, cursor: now, xMax: last, yMax: 1, steps: true,
    xLabel: "time since the start (s)", yLabel: "p(wrong)",
    note: "each segment's probability of being wrong at each ranking; #n: the segment " +
      "followed across re-segmentations (the report's table)"});
}
// What a turn says: its words when the dialog recorded them, else its act and arguments.
function words(t) {
  const said = text(t.text).trim();
  if (said) return said;
  const args = t.args && typeof t.args === "object" ? JSON.stringify(t.args) : "";
  return `[${text(t.act)}${args && args !== "{}" ? " " + args : ""}]`;
}

function notUnderstood(t) {
  return text(t.act) === "NotUnderstood" || text(t.act) === "" ||
    (t.args && typeof t.args === "object" && t.args.understood === false);
}

// The dialog so far, and the question being asked (`asking`) until its answer comes.
function renderTranscript(lines, asking) {
  const items = Array.isArray(lines) ? lines.slice() : [];
  if (asking) items.push(Object.assign({}, asking, {speaker: "robot", pending: true}));
  if (!items.length) { $("transcript").replaceChildren(el("p", "no dialog")); return; }
  $("transcript").replaceChildren(...items.map((t) => {
    t = t && typeof t === "object" ? t : {};
    const speaker = text(t.speaker);
    const parts = [el("b", speaker + ":"), " " + words(t) + " "];
    if (t.pending) parts.push(el("i", "(asking now)", "asking"));
    else if (notUnderstood(t)) parts.push(el("i", "(not understood)", "nu"));
    else if (text(t.text).trim()) parts.push(el("i", t.act));
    return el("p", parts, ["robot", "user"].includes(speaker) ? speaker : "");
  }));
}

function renderPushes(events) {
  if (!Array.isArray(events) || !events.length) {
    $("pushes").replaceChildren(el("tr", [el("td", "no push")]));
    return;
  }
  // as the report's table heads them; the outcome is the status with its reason, once
  const cols = [
    ["target", (e) => text(e.target_name)],
    ["outcome", pushWords],
    ["moved", (e) => (typeof e.moved === "boolean" ? (e.moved ? "yes" : "no") : text(e.moved))],
    ["motion (m)", (e) => text(e.motion_m)],
  ];
  $("pushes").replaceChildren(
    el("tr", cols.map(([head]) => el("th", head))),
    ...events.map((e) => el("tr", cols.map(([, cell]) => el("td", cell(e || {}))))));
}

// Only this server's files and inlined PNGs are shown as images.
function safeImage(src) {
  return typeof src === "string" &&
    (src.startsWith("/files/") || src.startsWith("data:image/png;base64,"));
}

function fileUrl(name) {
  return typeof name === "string" && /^images\/[A-Za-z0-9_.-]+\.png$/.test(name)
    ? "/files/" + name : "";
}

function image(src, alt) {
  const img = el("img", "");
  if (safeImage(src)) img.setAttribute("src", src);
  img.setAttribute("alt", alt);
  return img;
}

function renderPairs(pairs) {
  if (!pairs.length) { $("pairs").replaceChildren(el("p", "no push yet")); return; }
  $("pairs").replaceChildren(...pairs.slice().reverse().map((p) => el("figure", [
    el("div", [image(fileUrl(p.before), "before"), image(fileUrl(p.after), "after")], "pair"),
    el("figcaption", `push ${text(p.push)} (${text(p.target)}): before | after — ` +
      (p.moved ? `moved ${text(p.motion_m)} m` : "nothing moved")),
  ])));
}

// ------------------------------------------------------------------ the event log
// A record's events. `asked` maps what a question asks (its act and the segment it is
// about, not its words: the recorder and the dialog node word it apart) to the event shown
// when it was asked; the dialog's transcript then words that event as it was said instead of
// adding a second one. `pushed` maps each push (when it was made and its target) to its
// event, so the push's analysis updates nothing and is logged once as "analysed". A turn is
// stamped with when it was said (its clock time against the record's).
function askedKey(t) {
  const args = t && typeof t.args === "object" && t.args ? t.args : {};
  const obj = args.object && typeof args.object === "object" ? args.object : {};
  return [text(t.act), text(obj.id), text(args.relation), text(args.nobjects)].join("|");
}

function pushKey(p) {
  return [text(p.t), text(p.target), text(p.step), text(p.round)].join("|");
}

// "pushed", or "failed — out of reach": the reason only when it says more than the status.
function pushWords(p) {
  const status = text(p.status);
  const reason = text(p.reason);
  return reason && reason !== status ? `${status} — ${reason}` : status;
}

function eventsOf(r, prevVerdict, asked, pushed) {
  const out = [];
  const links = r.links && typeof r.links === "object" ? r.links : {};
  const t0 = typeof r.t === "number" && typeof r.elapsed_s === "number" ? r.t - r.elapsed_s : null;
  for (const t of Array.isArray(links.turns) ? links.turns : []) {
    if (!t || typeof t !== "object") continue;
    const user = text(t.speaker) === "user";
    if (user) lastAnswer = text(t.act);
    const shown = user ? undefined : asked.get(askedKey(t)) || asked.get("words|" + words(t));
    if (shown) {
      asked.delete(askedKey(t));
      asked.delete("words|" + words(t));
      shown.text = `robot asks: ${words(t)}`;  // as it was said
      continue;
    }
    const nu = notUnderstood(t) ? " (not understood)" : "";
    const at = t0 !== null && typeof t.t === "number" ? t.t - t0 : undefined;
    out.push({kind: user ? "answer" : "question", text: `${text(t.speaker)}: ${words(t)}${nu}`, at});
  }
  const q = links.question && typeof links.question === "object" ? links.question : null;
  if (q) {
    const e = {kind: "question", text: `robot asks: ${words(q)}`};
    asked.set(askedKey(q), e);
    asked.set("words|" + words(q), e);
    out.push(e);
  }
  const push = links.push && typeof links.push === "object" ? links.push : null;
  if (push && !pushed.has(pushKey(push))) {
    const e = {kind: "push", text: `push ${text(push.target_name)}: ${pushWords(push)}`};
    pushed.set(pushKey(push), e);
    out.push(e);
  }
  const pair = links.push_images && typeof links.push_images === "object" ? links.push_images : null;
  if (pair) {
    const target = pair.target ? ` (${text(pair.target)})` : "";
    out.push({kind: "analysis", text: `push ${text(pair.push)}${target} analysed: ` +
      (pair.moved ? `moved ${text(pair.motion_m)} m` : "nothing moved")});
  }
  const bb = r.bb && typeof r.bb === "object" ? r.bb : {};
  const verdict = text(bb["/loop/verdict"]);
  if (verdict && verdict !== prevVerdict) {
    // as take_stock words it (steps.finish.worded_verdict; older recordings hold the bare one): a scene the person confirmed ended by
    // their word, not because the ranker trusted every segment
    const said = verdict === "every segment is confident" && lastAnswer === "ConfirmScene"
      ? `the person confirmed the scene (${verdict})` : verdict;
    out.push({kind: verdict.startsWith("failed") ? "failure" : "verdict", text: "verdict: " + said});
  }
  return out;
}

function renderEvents(upto) {
  const rows = [];
  for (let i = 0; i <= upto && i < states.length; i++) {
    for (const e of states[i].events) {
      const when = e.at === undefined ? states[i].elapsed_s : e.at;
      const tr = el("tr", [el("td", seconds(when)), el("td", e.kind), el("td", e.text)],
        e.kind + (i === upto ? " now" : ""));
      tr.dataset.index = String(i);
      tr.addEventListener("click", () => { follow = false; show(i); });
      rows.push(tr);
    }
  }
  if (!rows.length) rows.push(el("tr", [el("td", "nothing yet")]));
  $("events").replaceChildren(...rows);
}

// ------------------------------------------------------------------ the timeline
function append(records) {
  for (const r of records) {
    if (!r || typeof r !== "object") continue;
    const prev = states.length ? states[states.length - 1] : {bb: {}, image: "", pairs: []};
    const bb = Object.assign({}, prev.bb, r.bb && typeof r.bb === "object" ? r.bb : {});
    const links = r.links && typeof r.links === "object" ? r.links : {};
    const img = fileUrl(links.image) || prev.image;
    const pairs = links.push_images && typeof links.push_images === "object"
      ? prev.pairs.concat([links.push_images]) : prev.pairs;
    const tracks = links.tracks && typeof links.tracks === "object" ? links.tracks : prev.tracks || {};
    const names = links.names && typeof links.names === "object" ? links.names : prev.names || {};
    const rk = r.bb && Array.isArray(r.bb["/rank/ranking"]) ? r.bb["/rank/ranking"] : null;
    const ranking = rk ? rk.filter((e) => Array.isArray(e) && typeof e[1] === "number")
      .map(([id, p]) => {
        const t = tracks[String(id)];
        return [Array.isArray(t) ? `#${t[0]}` : `segment ${id}`, p, text(names[String(id)])];
      }) : null;
    ticks.push(r);
    states.push({tick: r.tick, elapsed_s: r.elapsed_s, status: r.status, tip: r.tip, bb,
      changed: r.bb || {}, image: img, pairs, tracks, names, ranking,
      force_N: typeof r.force_N === "number" && isFinite(r.force_N) ? r.force_N : undefined,
      asking: links.question && typeof links.question === "object" ? links.question
        : (Array.isArray(links.turns) && links.turns.length ? null : prev.asking || null),
      events: eventsOf(r, text(prev.bb["/loop/verdict"]), asked, pushed)});
    // the header's verdict: in the event log's words, from the tick it was set
    const said = states[states.length - 1].events.find((e) => e.text.startsWith("verdict: "));
    states[states.length - 1].verdict = said ? said.text : (bb["/loop/verdict"] ? prev.verdict : "");
  }
  $("timeline").max = Math.max(0, states.length - 1);
  renderAxis();
}

// Under the timeline: seconds at round steps and a marker for each event (push, question,
// answer, analysis, failure, verdict), placed by time on the wrench and uncertainty plots'
// axis (0 to the last tick's seconds); a marker click shows that event's tick.
function renderAxis() {
  const n = states.length;
  const tMax = n ? Number(states[n - 1].elapsed_s) || 0 : 0;
  const at = (t) => (tMax > 0 ? Math.max(0, Math.min(100, (100 * t) / tMax)) : 0) + "%";
  const parts = [];
  const rough = tMax / 6;
  const mag = rough > 0 ? 10 ** Math.floor(Math.log10(rough)) : 1;
  const step = [1, 2, 5, 10].map((m) => m * mag).find((v) => v >= rough) || mag;
  for (let k = 0; n && k * step <= tMax * (1 + 1e-9); k++) {
    const lab = el("span", seconds(k * step), "sec");
    lab.style.left = at(k * step);
    lab.dataset.s = String(k * step);
    parts.push(lab);
  }
  states.forEach((st, i) => {
    for (const e of st.events) {
      const when = typeof e.at === "number" && isFinite(e.at) ? e.at : Number(st.elapsed_s) || 0;
      const m = el("span", "", "mark " + e.kind);
      m.style.left = at(when);
      m.dataset.s = String(when);
      m.title = `${seconds(when)} ${e.kind}: ${e.text}`;
      m.addEventListener("click", () => { follow = false; show(i); });
      parts.push(m);
    }
  });
  $("axis").replaceChildren(...parts);
  $("axis").dataset.marks = String(parts.filter((p) => p.classList.contains("mark")).length);
  $("axis").dataset.seconds = String(tMax);
}

function render(state, i) {
  $("tick").textContent = text(state.tick);
  $("elapsed").textContent = seconds(state.elapsed_s);
  renderTree(state.status, state.tip);
  const bb = state.bb && typeof state.bb === "object" ? state.bb : {};
  renderBlackboard(bb, state.changed);
  renderTranscript(bb["/ask/transcript"], state.asking);
  renderPushes(bb["/push/events"]);
  renderPairs(state.pairs || []);
  renderEvents(i);
  renderPlots(i);
  // the picture of this tick: none before the first (scrubbed back, the later one goes)
  const pictured = safeImage(state.image);
  if (!pictured) $("image").removeAttribute("src");
  else if ($("image").getAttribute("src") !== state.image) $("image").setAttribute("src", state.image);
  $("image").hidden = !pictured;
  $("noimage").hidden = pictured;
  const ended = i === states.length - 1 && runEnd && runEnd !== text(bb["/loop/verdict"])
    ? "verdict: " + runEnd : "";  // a verdict the run closed with (Ctrl-C) but never ticked
  $("verdict").textContent = ended || state.verdict || "";
  document.body.dataset.tick = text(state.tick);
}

// "209 / 280 · 41.2 s", and while scrubbed back from a run that goes on, how far it has got.
function positionText(i) {
  const n = states.length;
  const at = states[i] ? seconds(states[i].elapsed_s) : "";
  const latest = n && i < n - 1 ? seconds(states[n - 1].elapsed_s) : "";
  return `${i + 1} / ${n}` + (at ? ` · ${at}` : "") + (latest ? ` (latest ${latest})` : "");
}

function show(i) {
  const n = states.length;
  if (!n) return;
  i = Math.max(0, Math.min(n - 1, i));
  $("timeline").value = i;
  $("position").textContent = positionText(i);
  $("follow").hidden = mode !== "live" || i === n - 1;
  render(states[i], i);
  document.body.dataset.index = String(i);
}

function step(d) {
  follow = false;
  const i = Number($("timeline").value) + d;
  show(i);
  if (i >= states.length - 1) follow = true;
}

function bindTimeline() {
  $("timeline").addEventListener("input", (e) => {
    const i = Number(e.target.value);
    follow = i >= states.length - 1;
    show(i);
  });
  $("prev").addEventListener("click", () => step(-1));
  $("next").addEventListener("click", () => step(1));
  $("follow").addEventListener("click", () => { follow = true; show(states.length - 1); });
  $("play").addEventListener("click", () => {
    if (playing) { clearInterval(playing); playing = null; $("play").textContent = "play"; return; }
    if (Number($("timeline").value) >= states.length - 1) show(0);
    follow = false;
    $("play").textContent = "pause";
    playing = setInterval(() => {
      const i = Number($("timeline").value);
      if (i >= states.length - 1) {
        if (mode === "live") { follow = true; return; }
        clearInterval(playing); playing = null; $("play").textContent = "play"; return;
      }
      show(i + 1);
    }, 150);
  });
  document.addEventListener("keydown", (e) => {
    if (e.key === "ArrowLeft") step(-1);
    if (e.key === "ArrowRight") step(1);
  });
}

function setMode(m) {
  mode = m;
  document.body.dataset.mode = m;
  $("mode").textContent = m === "run" ? "recorded run" : "live";
}

// ------------------------------------------------------------------ recorded run
async function loadRun(keepPlace) {
  const run = await (await fetch("/api/run")).json();
  const at = Number($("timeline").value);
  structure = nodesOf(run.structure);
  ticks = [];
  states = [];
  asked = new Map();
  pushed = new Map();
  lastAnswer = "";
  append(Array.isArray(run.ticks) ? run.ticks : []);
  setMode("run");
  show(keepPlace && !follow ? at : (keepPlace ? states.length - 1 : 0));
  runEnd = run.end && run.end.verdict ? text(run.end.verdict) : "";
  if (runEnd) show(Number($("timeline").value));
}

// ------------------------------------------------------------------ live
async function startLive() {
  const run = await (await fetch("/api/run")).json();
  structure = nodesOf(run.structure);
  append(Array.isArray(run.ticks) ? run.ticks : []);
  if (states.length) show(states.length - 1);
  const source = new EventSource("/api/events");
  source.onmessage = async (e) => {
    const msg = JSON.parse(e.data);
    if (msg.mode === "run") {  // the run has ended: it stays, as a recorded run
      source.close();
      await loadRun(true);
      $("mode").textContent = "recorded run (the run has ended)";
      return;
    }
    if (msg.structure_len !== structure.length) {
      structure = nodesOf((await (await fetch("/api/state")).json()).structure);
    }
    const recs = Array.isArray(msg.records) ? msg.records : [];
    const first = Number(msg.first) || 0;
    append(recs.slice(Math.max(0, ticks.length - first)));
    if (follow && states.length) show(states.length - 1);
    else $("position").textContent = positionText(Number($("timeline").value));
    window.lastReceived = performance.now();
  };
  source.onerror = () => { if (mode === "live") $("mode").textContent = "live (reconnecting…)"; };
  source.onopen = () => { if (mode === "live") $("mode").textContent = "live"; };
}

(async function main() {
  const info = await (await fetch("/api/state")).json();
  structure = nodesOf(info.structure);
  setMode(info.mode === "run" ? "run" : "live");
  bindTimeline();
  if (info.mode === "run") await loadRun(false); else await startLive();
  document.body.dataset.ready = "1";
})();
