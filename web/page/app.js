"use strict";
const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const COLORS = ["#6cb6ff", "#f0c060", "#7fc97f", "#ef6b6b", "#c792ea", "#4fd6be", "#ff9e64"];
const WINDOW_MS = 30000;
const now = () => performance.timeOrigin + performance.now();
// What tests and scripts read: the state as the page sees it.
const fb = window.fb = { hello: null, comps: null, vars: new Map(), frames: 0, overlay: null,
  series: [], replies: [], latency: [], split: [], probe: params.get("probe"), messages: 0,
  log: [] };
const LOG_KEPT = 500; // as the server keeps (hub.hpp kLogKept)
const LEVELS = ["?", "DEBUG", "INFO", "WARN", "ERROR", "FATAL"];
const percepts = new Map(); // Camera/image seq -> BallPerception/ball found in it
let shown = null; // the image on the canvas: {img, meta, matched}
let ws = null, nextId = 1, pending = new Map(), openContracts = new Set(), trail = [];

// Every value the page shows comes from the blackboard, where any local process may write: it
// goes into text nodes and attributes, never into markup (and the server's CSP runs no inline
// script besides). h(tag, props, ...children): strings become text nodes.
function h(tag, props, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(props || {})) {
    if (k === "class") e.className = v;
    else if (k === "data") for (const [dk, dv] of Object.entries(v)) e.dataset[dk] = String(dv);
    else if (k.startsWith("on")) e[k] = v;
    else e.setAttribute(k, String(v));
  }
  for (const c of kids.flat()) if (c !== null && c !== undefined) e.append(c instanceof Node ? c : String(c));
  return e;
}
function fmt(v, d = 3) {
  if (v === null || v === undefined) return "–";
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toFixed(d);
  if (Array.isArray(v)) return "[" + v.map((x) => fmt(x, 3)).join(", ") + "]";
  return String(v);
}
function log(text, ok) {
  const d = document.createElement("div");
  d.className = ok ? "ok" : "bad";
  d.textContent = new Date().toLocaleTimeString() + "  " + text;
  $("log").prepend(d);
}

// --- the socket -----------------------------------------------------------------------------
function connect() {
  const token = params.get("token");
  ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws" +
    (token ? "?token=" + encodeURIComponent(token) : ""));
  ws.binaryType = "arraybuffer";
  ws.onopen = () => { $("conn").textContent = "live"; $("conn").className = "on";
    ws.send(JSON.stringify({ type: "frames", on: true })); };
  ws.onclose = () => { $("conn").textContent = "disconnected, retrying"; $("conn").className = "off";
    setTimeout(connect, 1000); };
  ws.onmessage = (e) => {
    fb.messages++;
    if (typeof e.data !== "string") return onFrame(e.data);
    const m = JSON.parse(e.data);
    if (m.type === "hello") onHello(m);
    else if (m.type === "components") onComponents(m);
    else if (m.type === "vars") onVars(m);
    else if (m.type === "reply") onReply(m);
    else if (m.type === "log") onLog(m);
    else if (m.type === "history") onHistory(m);
  };
}
function command(c, what) {
  const id = nextId++;
  pending.set(id, what);
  ws.send(JSON.stringify(Object.assign({ type: "command", id }, c)));
  return id;
}
function onReply(m) {
  const what = pending.get(m.id) || "command";
  pending.delete(m.id);
  fb.replies.push({ id: m.id, what, ok: m.ok, code: m.code, message: m.message });
  log(what + ": " + (m.ok ? "ok" : "refused (" + m.code + "): " + m.message), m.ok);
}
// --- the log: the blackboard's log ring, as fb-web's hub keeps it ------------------------------
function onLog(m) {
  for (const l of m.lines) fb.log.push(l);
  if (fb.log.length > LOG_KEPT) fb.log.splice(0, fb.log.length - LOG_KEPT);
  showLog();
}
function showLog() {
  const min = Number($("log-level").value), f = $("log-filter").value.toLowerCase();
  const shownLines = fb.log.filter((l) => l.lv >= min &&
    (!f || l.n.toLowerCase().includes(f) || l.x.toLowerCase().includes(f)));
  const c = $("console"), atEnd = c.scrollTop + c.clientHeight >= c.scrollHeight - 4;
  c.replaceChildren(...shownLines.map((l) => {
    const t = new Date(l.t);
    const hms = t.toTimeString().slice(0, 8) + "." + String(t.getMilliseconds()).padStart(3, "0");
    return h("div", { class: "lv" + l.lv }, hms + " " + (LEVELS[l.lv] || "?").padEnd(5) + " " + l.n + ": " + l.x);
  }));
  $("log-count").textContent = shownLines.length + " of " + fb.log.length;
  if (atEnd) c.scrollTop = c.scrollHeight;
}
$("log-level").onchange = showLog;
$("log-filter").oninput = showLog;

function onHello(m) {
  fb.hello = m;
  $("bb").textContent = m.blackboard;
  document.title = "fb-web · " + m.blackboard;
  $("allow").textContent = m.allow.length ? "allow-write: " + m.allow.join(" ") : "read-only";
  $("steer-mode").replaceChildren(m.allow.length ? "allowed: " + m.allow.join(" ")
    : h("span", { class: "ro" }, "read-only (fb-web --allow-write GLOB): changes are refused"));
  askHistory([...new Set(fb.series.map((s) => s.name)), "sim/robot"]);
}
// The last minute fb-web kept: what came before this page opened, plotted and drawn as the trail.
function askHistory(names) {
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify({ type: "history", names }));
}
function onHistory(m) {
  for (const [name, pts] of Object.entries(m.vars)) {
    for (const s of fb.series) if (s.name === name) {
      const first = s.points.length ? s.points[0][0] : Infinity;
      const old = [];
      for (const [t, v] of pts) {
        const x = s.idx === null ? v : Array.isArray(v) ? v[s.idx] : null;
        if (t < first && typeof x === "number") old.push([t, x]);
      }
      s.points.unshift(...old);
      s.history = old.length;
    }
    if (name === "sim/robot")
      trail.unshift(...pts.filter(([, v]) => Array.isArray(v)).map(([, v]) => [v[0], v[1]]));
  }
}

// --- components -----------------------------------------------------------------------------
const edits = new Map(); // "Component/param" -> what the user typed and has not sent yet
function onComponents(m) {
  fb.comps = m;
  const focused = document.activeElement && document.activeElement.dataset.key;
  $("clock").textContent = "clock " + m.clock + " " + (m.now_ns / 1e9).toFixed(1) + " s";
  $("comp-count").textContent = m.components.length + " registered";
  $("tree").textContent = treeText(m.components);
  const body = $("components").tBodies[0];
  body.replaceChildren();
  for (const c of m.components) {
    const tr = body.insertRow();
    tr.dataset.name = c.name;
    const s = c.stats;
    const held = c.holders.map((h) => h.name + (h.component ? "" : " (op)")).join(", ");
    const open = (e) => { e.preventDefault();
      openContracts.has(c.name) ? openContracts.delete(c.name) : openContracts.add(c.name); onComponents(fb.comps); };
    const verb = (v) => h("button", { data: { verb: v }, onclick: () => command({ verb: v, component: c.name }, v + " " + c.name) }, v);
    const num = (x) => h("td", { class: "num" }, x);
    tr.replaceChildren(
      h("td", {}, h("a", { href: "#", class: "cname", onclick: open }, c.name)),
      h("td", {}, h("span", { class: "state st-" + String(c.shown_state).replace(/[^a-z_]/g, "") }, c.shown_state)),
      num(c.pid), num(fmt(c.freq_hz, 1) + " Hz"), num(s.rate_hz == null ? "–" : fmt(s.rate_hz, 1)),
      num(s.step_us_mean == null ? "–" : fmt(s.step_us_mean, 0) + " µs"),
      num(s.jitter_us_p99 == null ? "–" : fmt(s.jitter_us_p99, 0) + " µs"),
      num(s.cpu_pct == null ? "–" : fmt(s.cpu_pct, 1) + " %"),
      h("td", {}, c.actuators.join(", ") || "–"), h("td", {}, held || "–"),
      h("td", {}, verb("activate"), " ", verb("deactivate")));
    if (openContracts.has(c.name)) {
      const ct = body.insertRow();
      const td = ct.insertCell();
      td.colSpan = 11;
      td.appendChild(contractView(c));
    }
  }
  links(m.links);
  if (focused) { const el = document.querySelector(`input[data-key="${CSS.escape(focused)}"]`); if (el) el.focus(); }
}
function treeText(cs) {
  const ops = new Set();
  for (const c of cs) for (const h of c.holders) if (!h.component) ops.add(h.name);
  let out = "";
  const seen = new Set();
  const walk = (parent, pre) => {
    for (const c of cs) if (c.holders.some((h) => h.component && h.name === parent)) {
      out += `${pre}└─ ${c.name} [${c.shown_state}, ${c.freq_hz.toFixed(1)} Hz]\n`;
      if (!seen.has(c.name)) { seen.add(c.name); walk(c.name, pre + "   "); }
    }
  };
  for (const op of ops) {
    out += op + " (operator)\n";
    for (const c of cs) if (c.holders.some((h) => !h.component && h.name === op)) {
      out += `└─ ${c.name} [${c.shown_state}, ${c.freq_hz.toFixed(1)} Hz]\n`;
      seen.add(c.name);
      walk(c.name, "   ");
    }
  }
  const idle = cs.filter((c) => !c.holders.length).map((c) => c.name + " [" + c.shown_state + "]");
  return out + (idle.length ? "not held: " + idle.join(", ") : "");
}
function contractView(c) {
  const k = c.contract || {};
  const d = h("div", { class: "contract" }, h("div", {}, k.doc || ""),
    h("div", { class: "dim" }, "actuators: " + ((c.actuators || []).join(", ") || "none"),
      k.children && k.children.length ? " · may activate: " + k.children.join(", ") : ""));
  for (const kind of ["inputs", "outputs"]) {
    d.append(h("div", { class: "dim" }, kind));
    d.append(h("table", {}, (k[kind] || []).map((p) => h("tr", {}, h("td", {}, p.name), h("td", {}, p.type),
      h("td", {}, p.doc || ""), h("td", {}, p.min !== undefined ? "[" + p.min + ", " + p.max + "]" : "")))));
  }
  const send = (p, input) => () => {
    const raw = input.value.trim();
    const v = raw === "true" ? true : raw === "false" ? false : Number(raw);
    if (raw === "" || (typeof v === "number" && !Number.isFinite(v)))
      return log(`modulate ${c.name} ${p}=${raw}: expected a number`, false);
    edits.delete(c.name + "/" + p);
    command({ verb: "modulate", component: c.name, params: { [p]: v } }, `modulate ${c.name} ${p}=${raw}`);
  };
  const row = (name, type, value, range, doc) => {
    const key = c.name + "/" + name;
    const input = h("input", { class: "param", data: { p: name, key }, value: edits.get(key) ?? value,
      oninput: () => edits.set(key, input.value) });
    return h("tr", {}, h("td", {}, name), h("td", {}, type), h("td", { class: "num" }, fmt(value, 2)),
      h("td", {}, range), h("td", {}, input, " ", h("button", { data: { p: name }, onclick: send(name, input) }, "modulate")),
      h("td", {}, doc));
  };
  d.append(h("div", { class: "dim" }, "parameters"), h("table", { class: "params" },
    row("freq", "double", c.freq_hz, "(0, 1000] Hz", "step frequency"),
    c.params.map((p) => row(p.name, p.type, p.value ?? p.default,
      "[" + p.min + ", " + p.max + "] default " + p.default, p.doc || ""))));
  return d;
}
function links(ls) {
  const body = $("links").tBodies[0];
  body.replaceChildren();
  for (const l of ls || []) {
    const tr = body.insertRow();
    tr.replaceChildren(h("td", {}, l.src + " → " + l.dst), h("td", {}, "gain " + l.gain + " offset " + l.offset),
      h("td", {}, h("button", { onclick: () => command({ verb: "disconnect", dst: l.dst }, "disconnect " + l.dst) }, "disconnect")));
  }
}
$("c-go").onclick = () => command({ verb: "connect", src: $("c-src").value.trim(), dst: $("c-dst").value.trim(),
  gain: Number($("c-gain").value), offset: Number($("c-off").value) },
  "connect " + $("c-src").value + " -> " + $("c-dst").value);

// --- variables ------------------------------------------------------------------------------
function onVars(m) {
  const t = now();
  for (const v of m.vars) {
    if (v.gone) { fb.vars.delete(v.n); continue; }
    const value = v.m ? v.m.value : null;
    fb.vars.set(v.n, { name: v.n, type: v.ty, value, seq: v.q, summary: v.s, rate: v.r, writer: v.w,
                       link: v.l, at: v.at, stamp_ns: v.m ? v.m.stamp_ns : 0 });
    if (fb.probe === v.n && typeof value === "number") {
      fb.latency.push(t - value);
      // where the time goes: write -> fb-web's read, its read -> its send, its send -> the page
      fb.split.push([v.at - value, m.t - v.at, t - m.t]);
    }
    for (const s of fb.series) if (s.name === v.n) {
      const x = s.idx === null ? value : Array.isArray(value) ? value[s.idx] : null;
      if (typeof x === "number") s.points.push([t, x]);
    }
    if (v.n === "sim/robot" && Array.isArray(value)) trail.push([value[0], value[1]]);
    if (v.n === "BallPerception/ball" && Array.isArray(value) && value.length >= 5) {
      percepts.set(value[4], value);
      if (percepts.size > 64) percepts.delete(percepts.keys().next().value);
      if (shown && !shown.matched && value[4] === shown.meta.seq) paint(); // its percept came
    }
  }
  if (trail.length > 3000) trail.splice(0, trail.length - 3000);
  if (fb.latency.length > 10000) fb.latency.splice(0, fb.latency.length - 10000);
  if (fb.split.length > 10000) fb.split.splice(0, fb.split.length - 10000);
}
function matches(name, f) {
  if (!f) return true;
  if (/[*?[]/.test(f)) {
    const re = new RegExp("^" + f.replace(/[.+^${}()|\\]/g, "\\$&").replace(/\*/g, ".*").replace(/\?/g, ".") + "$");
    return re.test(name);
  }
  return name.toLowerCase().includes(f.toLowerCase());
}
// Rows are kept by name and only their changed cells rewritten: rebuilding the table four times
// a second kept the browser's main thread (which also takes the socket's messages) busy.
let shownNames = "", rowCells = new Map();
function renderVars() {
  const f = $("filter").value.trim(), t = now();
  const rows = [...fb.vars.values()].filter((v) => matches(v.name, f)).sort((a, b) => a.name < b.name ? -1 : 1).slice(0, 400);
  $("var-count").textContent = rows.length + " of " + fb.vars.size;
  const names = rows.map((v) => v.name).join("\n");
  const body = $("vars").tBodies[0];
  if (names !== shownNames) {
    shownNames = names;
    body.replaceChildren();
    rowCells = new Map();
    for (const v of rows) {
      const tr = body.insertRow();
      const cells = [];
      for (let i = 0; i < 7; ++i) cells.push(tr.insertCell());
      cells[0].className = "name"; cells[0].textContent = v.name; cells[0].onclick = () => addSeries(v.name);
      cells[2].className = "val"; cells[3].className = "num"; cells[4].className = "num";
      rowCells.set(v.name, { cells, last: [] });
    }
  }
  for (const v of rows) {
    const r = rowCells.get(v.name), val = v.summary || (v.seq ? fmt(v.value) : "(unset)");
    const text = [v.name, v.type, val, v.seq ? ((t - v.at) / 1000).toFixed(1) + " s" : "–", fmt(v.rate, 1),
                  v.writer || "", v.link ? "← " + v.link : ""];
    for (let i = 1; i < 7; ++i) if (r.last[i] !== text[i]) { r.cells[i].textContent = text[i]; if (i === 2) r.cells[i].title = text[i]; }
    r.last = text;
  }
  const opts = [];
  for (const v of fb.vars.values()) {
    if (v.type === "double" || v.type === "int" || v.type === "bool") opts.push(v.name);
    if (v.type === "vector" && Array.isArray(v.value)) v.value.forEach((_, i) => opts.push(`${v.name}[${i}]`));
  }
  const dl = $("numeric");
  if (dl.childElementCount !== opts.length) dl.replaceChildren(...opts.map((o) => h("option", { value: o })));
}
$("filter").oninput = renderVars;

// --- plots ----------------------------------------------------------------------------------
function addSeries(spec) {
  const m = /^(.*)\[(\d+)\]$/.exec(spec);
  const name = m ? m[1] : spec, idx = m ? Number(m[2]) : null;
  if (fb.series.some((s) => s.name === name && s.idx === idx)) return;
  fb.series.push({ name, idx, label: spec, color: COLORS[fb.series.length % COLORS.length], points: [] });
  askHistory([name]);
}
$("plot-add").onchange = () => { const v = $("plot-add").value.trim(); if (v) addSeries(v); $("plot-add").value = ""; };
function renderPlot() {
  const cv = $("plot"), g = cv.getContext("2d"), W = cv.width, H = cv.height, t1 = now(), t0 = t1 - WINDOW_MS;
  g.clearRect(0, 0, W, H);
  let lo = Infinity, hi = -Infinity;
  for (const s of fb.series) {
    while (s.points.length && s.points[0][0] < t0) s.points.shift();
    for (const [, y] of s.points) { lo = Math.min(lo, y); hi = Math.max(hi, y); }
  }
  if (!(hi >= lo)) { lo = -1; hi = 1; }
  if (hi - lo < 1e-9) { lo -= 0.5; hi += 0.5; }
  const pad = (hi - lo) * 0.08; lo -= pad; hi += pad;
  const X = (t) => 44 + (W - 52) * (t - t0) / WINDOW_MS, Y = (y) => 8 + (H - 26) * (hi - y) / (hi - lo);
  g.strokeStyle = "#2c323c"; g.fillStyle = "#8a93a3"; g.font = "11px sans-serif"; g.lineWidth = 1;
  for (let i = 0; i <= 4; ++i) {
    const y = lo + (hi - lo) * i / 4;
    g.beginPath(); g.moveTo(44, Y(y)); g.lineTo(W - 8, Y(y)); g.stroke();
    g.fillText(y.toPrecision(3), 2, Y(y) + 4);
  }
  for (let s = 0; s <= 30; s += 5) g.fillText("-" + (30 - s) + "s", X(t0 + s * 1000) - 10, H - 4);
  for (const s of fb.series) {
    g.strokeStyle = s.color; g.lineWidth = 1.5; g.beginPath();
    s.points.forEach(([t, y], i) => i ? g.lineTo(X(t), Y(y)) : g.moveTo(X(t), Y(y)));
    g.stroke();
  }
  $("legend").replaceChildren(...fb.series.map((s, i) => {
    const sp = h("span", { title: "click to remove", onclick: () => fb.series.splice(i, 1) }, "■ " + s.label + " (" + s.points.length + ")");
    sp.style.color = s.color;
    return sp;
  }));
}

// --- camera with the percept ----------------------------------------------------------------
let frameBusy = false;
function onFrame(buf) {
  if (frameBusy) return; // still drawing the last one: this one is skipped, the next comes
  const dv = new DataView(buf), n = dv.getUint32(0, true);
  const meta = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
  frameBusy = true;
  createImageBitmap(new Blob([new Uint8Array(buf, 4 + n)], { type: "image/jpeg" })).then((img) => {
    if (shown && shown.img.close) shown.img.close();
    shown = { img, meta, matched: false };
    paint();
    fb.frames++;
    fb.lastFrame = meta;
    frameBusy = false;
  }, () => { frameBusy = false; });
}
function paint() {
  const { img, meta } = shown, cv = $("camera"), g = cv.getContext("2d");
  if (cv.width !== img.width || cv.height !== img.height) { cv.width = img.width; cv.height = img.height; }
  g.drawImage(img, 0, 0);
  drawPercept(g, img.width, img.height, meta);
}
// BallPerception/ball = [x, y, n, seen, frame]: the centroid in [-1, 1] (x right, y down), the
// blob's pixel count and the Camera/image seq it was found in. The percept of this very image
// if it came (it usually follows the image by a step), else the latest, marked as such.
function drawPercept(g, W, H, meta) {
  const own = percepts.get(meta.seq), b = fb.vars.get("BallPerception/ball");
  const v = own || (b && Array.isArray(b.value) ? b.value : null);
  shown.matched = !!own;
  const active = fb.vars.get("Camera/active");
  $("cam-info").textContent = `${meta.width}×${meta.height} ${meta.format}, frame ${meta.frame}` +
    (meta.camera || (active && active.value) ? ` · ${meta.camera || active.value} camera` : "");
  if (!v || v.length < 5) { $("percept").textContent = "no BallPerception percept"; fb.overlay = null; return; }
  const [x, y, n, seen, frame] = v;
  const cx = (x + 1) / 2 * W, cy = (y + 1) / 2 * H, r = Math.max(4, Math.sqrt(n / Math.PI));
  g.lineWidth = 2;
  g.strokeStyle = seen ? "#39ff88" : "#ef6b6b";
  g.font = "bold 15px sans-serif";
  g.fillStyle = g.strokeStyle;
  if (seen) {
    g.beginPath(); g.arc(cx, cy, r, 0, 2 * Math.PI); g.stroke();
    g.beginPath(); g.moveTo(cx - r - 8, cy); g.lineTo(cx + r + 8, cy); g.moveTo(cx, cy - r - 8); g.lineTo(cx, cy + r + 8); g.stroke();
    g.fillText(`ball n=${n}`, Math.min(cx + r + 6, W - 90), Math.max(cy - r - 6, 16));
  }
  g.fillText(seen ? "SEEN" : "NOT SEEN", 8, 20);
  const lag = meta.seq - frame, of = lag === 0 ? "this image" : Math.abs(lag) + " frame" +
    (Math.abs(lag) === 1 ? "" : "s") + (lag > 0 ? " before" : " after") + " this image";
  $("percept").textContent = `BallPerception: ${seen ? "seen" : "not seen"} x=${x.toFixed(3)} y=${y.toFixed(3)} ` +
    `n=${n}, found in frame seq ${frame} (${of})`;
  fb.overlay = { seen: !!seen, x, y, n, frame, image_seq: meta.seq };
}

// --- field ----------------------------------------------------------------------------------
function renderField() {
  const robot = fb.vars.get("sim/robot"), ball = fb.vars.get("sim/ball");
  const have = robot && Array.isArray(robot.value) && robot.value.length >= 3;
  $("field-panel").hidden = !have;
  if (!have) return;
  const [rx, ry, th] = robot.value, b = ball && Array.isArray(ball.value) ? ball.value : null;
  const pts = trail.concat([[rx, ry]], b ? [[b[0], b[1]]] : []);
  let x0 = Math.min(...pts.map((p) => p[0])) - 1, x1 = Math.max(...pts.map((p) => p[0])) + 1;
  let y0 = Math.min(...pts.map((p) => p[1])) - 1, y1 = Math.max(...pts.map((p) => p[1])) + 1;
  const cv = $("field"), g = cv.getContext("2d"), W = cv.width, H = cv.height;
  const s = Math.min(W / (x1 - x0), H / (y1 - y0));
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const P = (x, y) => [W / 2 + (x - cx) * s, H / 2 - (y - cy) * s]; // x right, y up
  g.fillStyle = "#173a22"; g.fillRect(0, 0, W, H);
  g.strokeStyle = "#2f5a3b"; g.lineWidth = 1;
  for (let gx = Math.ceil((cx - W / 2 / s) * 2) / 2; gx < cx + W / 2 / s; gx += 0.5) {
    const [px] = P(gx, 0); g.beginPath(); g.moveTo(px, 0); g.lineTo(px, H); g.stroke(); }
  for (let gy = Math.ceil((cy - H / 2 / s) * 2) / 2; gy < cy + H / 2 / s; gy += 0.5) {
    const [, py] = P(0, gy); g.beginPath(); g.moveTo(0, py); g.lineTo(W, py); g.stroke(); }
  g.strokeStyle = "#9ad0ff"; g.lineWidth = 1.5; g.beginPath();
  trail.forEach(([x, y], i) => { const [px, py] = P(x, y); i ? g.lineTo(px, py) : g.moveTo(px, py); });
  g.stroke();
  const [px, py] = P(rx, ry);
  g.fillStyle = "#d8dee9"; g.beginPath(); g.arc(px, py, 7, 0, 2 * Math.PI); g.fill();
  g.strokeStyle = "#d8dee9"; g.lineWidth = 3; g.beginPath(); g.moveTo(px, py);
  g.lineTo(px + 20 * Math.cos(th), py - 20 * Math.sin(th)); g.stroke();
  if (b) { const [bx, by] = P(b[0], b[1]); g.fillStyle = "#ff8c1a"; g.beginPath(); g.arc(bx, by, 6, 0, 2 * Math.PI); g.fill(); }
  const d = fb.vars.get("sim/ball_distance");
  $("field-info").textContent = `robot (${rx.toFixed(2)}, ${ry.toFixed(2)}) m, heading ${(th * 57.2958).toFixed(0)}°` +
    (d && typeof d.value === "number" ? ` · ball ${d.value.toFixed(2)} m away` : "") + " · grid 0.5 m";
}

// --- the latency probe (?probe=NAME: a variable whose value is the wall time of its write, ms) --
function renderLatency() {
  if (!fb.probe || !fb.latency.length) return;
  const s = fb.latency.slice(-2000).sort((a, b) => a - b), q = (p) => s[Math.min(s.length - 1, Math.floor(p * s.length))];
  $("lat").textContent = `write→page ${q(0.5).toFixed(1)} ms p50, ${q(0.99).toFixed(1)} ms p99 (${fb.probe})`;
}

for (const p of (params.get("plot") || "").split(",").filter(Boolean)) addSeries(p);
setInterval(() => { renderVars(); renderField(); renderLatency(); }, 250);
// 10 frames a second are plenty for 30 s of history, and leave the browser's main thread (which
// also takes the socket's messages) mostly idle: at 60 it was busy painting most of the time.
setInterval(() => { if (!document.hidden) renderPlot(); }, 100);
connect();
