// rbt report: the page's behaviour. The data (rbt-data) holds the tree drawings, laid out once in
// Python, and compact arrays per tick; each drawing is built into SVG the first time a tick needs it
// and then only recoloured. No libraries, no network.
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("rbt-data").textContent);
  const N = D.tick.length;
  const SYMBOLS = ["\u2192", "?", "\u21c9", "\u25c7"];
  const STATUS_NAME = { S: "SUCCESS", F: "FAILURE", R: "RUNNING", ".": "not ticked", U: "not recorded" };
  const treeBox = document.getElementById("tree");
  const svg = document.getElementById("tree-svg");
  const NS = svg.namespaceURI; // the SVG namespace, from the parsed page (no URL in this file)
  const slider = document.getElementById("tick");
  const label = document.getElementById("tick-label");
  const playBtn = document.getElementById("play");
  const speedSel = document.getElementById("speed");
  const chartCursor = document.getElementById("chart-cursor");
  const timelineCursor = document.getElementById("timeline-cursor");
  const info = document.getElementById("info");
  const tickEvents = document.getElementById("tick-events");
  const bars = document.getElementById("bars");
  const scene = document.getElementById("scene");
  const built = []; // drawing index -> {g, nodes: [g], edges: [line]}
  let shown = -1; // the drawing on screen
  let current = -1;
  let timer = null;

  function el(name, attrs, parent) {
    const e = document.createElementNS(NS, name);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }

  function text(parent, x, y, s, cls) {
    const t = el("text", { x: x, y: y }, parent);
    if (cls) t.setAttribute("class", cls);
    t.textContent = s;
    return t;
  }

  function build(index) {
    const d = D.drawings[index];
    const g = el("g", { "class": "drawing", "data-drawing": index });
    const edgeLayer = el("g", { "class": "edges" }, g);
    const nodeLayer = el("g", { "class": "nodes" }, g);
    const nodes = [];
    const edges = [];
    if (d.dyn) {
      const [x, y, w, h] = d.dyn;
      el("rect", { "class": "dyn-box", x: x, y: y, width: w, height: h, rx: 10 }, g);
      text(g, x + w - 8, y + h - 7, d.dynLabel, "dyn-label");
    }
    d.nodes.forEach(function (n, i) {
      const [x, y, w, h, kind, lines, parent, path, dyn, ltm] = n;
      const cx = x + w / 2;
      const cy = y + h / 2;
      if (parent >= 0) {
        const p = d.nodes[parent];
        edges.push(el("line", { "class": "edge", x1: p[0] + p[2] / 2, y1: p[1] + p[3], x2: cx, y2: y }, edgeLayer));
      } else {
        edges.push(null);
      }
      const ng = el("g", { "class": "node k-" + kind, "data-path": path, "data-index": i }, nodeLayer);
      if (dyn) ng.setAttribute("data-dynamic", "1");
      const title = el("title", {}, ng);
      title.textContent = path;
      if (kind === 4) {
        el("ellipse", { "class": "shape", cx: cx, cy: cy, rx: w / 2, ry: h / 2 }, ng);
      } else if (kind === 3) {
        el("polygon", { "class": "shape", points: [cx, y, x + w, cy, cx, y + h, x, cy].join(" ") }, ng);
      } else {
        el("rect", { "class": "shape", x: x, y: y, width: w, height: h, rx: kind === 5 ? 2 : 4 }, ng);
      }
      if (kind <= 3) {
        if (lines.length > 1) {
          text(ng, cx, y + (kind === 3 ? 17 : 14), lines[0], "sym");
          text(ng, cx, y + h - (kind === 3 ? 17 : 10), lines[1], "nm");
        } else {
          text(ng, cx, cy + 1, lines[0], "sym");
        }
      } else {
        const top = cy - (lines.length - 1) * 7.5;
        lines.forEach(function (line, k) { text(ng, cx, top + k * 15, line); });
      }
      nodes.push(ng);
    });
    return { g: g, nodes: nodes, edges: edges, d: d };
  }

  // One scale for every drawing (so the tree does not jump when a subtree is loaded): the widest fits
  // the panel, up to 1.3x; "1:1" shows them at their size, the panel scrolls.
  const maxW = Math.max.apply(null, D.drawings.map(function (d) { return d.w; }));
  const maxH = Math.max.apply(null, D.drawings.map(function (d) { return d.h; }));
  let fit = true;

  function scale() {
    if (!fit) return 1;
    const avail = Math.max(200, treeBox.clientWidth - 4);
    return Math.min(1.3, avail / maxW);
  }

  function size() {
    if (shown < 0) return;
    const d = D.drawings[shown];
    const k = scale();
    svg.setAttribute("width", (d.w * k).toFixed(1));
    svg.setAttribute("height", (d.h * k).toFixed(1));
    treeBox.style.height = fit ? (maxH * k + 8).toFixed(0) + "px" : "";
  }

  function showDrawing(index) {
    if (index === shown) return built[index];
    if (!built[index]) built[index] = build(index);
    const b = built[index];
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    svg.appendChild(b.g);
    svg.setAttribute("viewBox", "0 0 " + b.d.w + " " + b.d.h);
    svg.setAttribute("data-drawing", index);
    shown = index;
    size();
    return b;
  }

  function colour(b, i) {
    const si = D.statuses[i];
    const chars = si >= 0 ? D.statusTable[si] : null;
    b.nodes.forEach(function (ng, j) {
      let c;
      if (chars !== null) c = chars[j] === "." ? "N" : chars[j];
      else c = j === 0 ? D.status[i].replace(".", "N") : "U";
      const cls = ng.getAttribute("class").replace(/ s-\w/g, "") + " s-" + c;
      ng.setAttribute("class", cls);
      ng.setAttribute("data-status", STATUS_NAME[c === "N" ? "." : c]);
      const e = b.edges[j];
      if (e) e.setAttribute("class", c === "N" || c === "U" ? "edge" : "edge on");
    });
  }

  function xOf(i) {
    return N <= 1 ? D.chart.x0 : D.chart.x0 + (D.chart.x1 - D.chart.x0) * i / (N - 1);
  }

  function fmt(v, digits) {
    return v === null || v === undefined ? "\u2013" : Number(v).toFixed(digits);
  }

  function row(dl, k, v) {
    const dt = document.createElement("dt");
    dt.textContent = k;
    const dd = document.createElement("dd");
    dd.textContent = v;
    dl.appendChild(dt);
    dl.appendChild(dd);
  }

  function frameAt(frames, tick) {
    let lo = 0, hi = frames.ticks.length - 1, best = -1;
    while (lo <= hi) { // the last frame at or before tick
      const mid = (lo + hi) >> 1;
      if (frames.ticks[mid] <= tick) { best = mid; lo = mid + 1; } else { hi = mid - 1; }
    }
    return best < 0 ? 0 : best;
  }

  const figures = D.frames.map(function (f) {
    const fig = document.createElement("figure");
    const img = document.createElement("img");
    img.alt = f.source === "video" ? "video frame" : "snapshot";
    const cap = document.createElement("figcaption");
    fig.appendChild(img);
    fig.appendChild(cap);
    scene.appendChild(fig);
    return { f: f, img: img, cap: cap, at: -1 };
  });
  if (!figures.length) {
    const h = document.createElement("h2");
    h.textContent = "Scene";
    const p = document.createElement("p");
    p.className = "muted";
    p.textContent = "No scene frames. A sim run's pictures show here: rbt report --snapshots DIR and/or --video FILE.gif (from rbt run --snapshots / --video).";
    scene.appendChild(h);
    scene.appendChild(p);
  }

  const barRows = D.subtasks.map(function (name, k) {
    const n = document.createElement("span");
    n.textContent = name;
    const bar = document.createElement("span");
    bar.className = "bar";
    const fill = document.createElement("span");
    fill.style.background = D.colours[k];
    bar.appendChild(fill);
    const v = document.createElement("span");
    v.className = "v";
    bars.appendChild(n);
    bars.appendChild(bar);
    bars.appendChild(v);
    return { n: n, fill: fill, v: v };
  });
  let top = 1;
  D.priorities.forEach(function (s) { s.forEach(function (v) { if (v !== null && v > top) top = v; }); });

  const eventItems = Array.prototype.slice.call(document.querySelectorAll("#event-list .event"));
  const marks = Array.prototype.slice.call(document.querySelectorAll("#timeline .mark"));

  function go(i) {
    i = Math.max(0, Math.min(N - 1, i | 0));
    if (i === current) return;
    current = i;
    slider.value = i;
    const b = showDrawing(D.drawing[i]);
    colour(b, i);
    const tick = D.tick[i];
    label.textContent = "tick " + tick + " / " + D.tick[N - 1] + " \u00b7 t = " + fmt(D.time[i], 2) + " s";
    document.body.setAttribute("data-tick", tick);
    const x = xOf(i);
    chartCursor.setAttribute("x1", x);
    chartCursor.setAttribute("x2", x);
    timelineCursor.setAttribute("x1", x);
    timelineCursor.setAttribute("x2", x);
    info.textContent = "";
    const li = D.loaded[i];
    row(info, "tick", tick + " of " + D.tick[N - 1]);
    row(info, "sim time", fmt(D.time[i], 3) + " s");
    row(info, "root", STATUS_NAME[D.status[i]] === "not ticked" ? "INVALID" : STATUS_NAME[D.status[i]]);
    row(info, "loaded", li >= 0 ? D.subtasks[li] : "\u2013");
    if (D.nodes[i] !== null && D.nodes[i] !== undefined) row(info, "nodes", D.nodes[i]);
    const world = D.skills[D.skill[i]];
    if (world) row(info, "world", world);
    tickEvents.textContent = "";
    (D.events[i] || []).forEach(function (e) {
      const div = document.createElement("div");
      div.textContent = "\u2022 " + e[1];
      tickEvents.appendChild(div);
    });
    barRows.forEach(function (r, k) {
      const v = D.priorities[k][i];
      r.fill.style.width = v === null ? "0" : (100 * v / top).toFixed(1) + "%";
      r.v.textContent = fmt(v, 3);
      r.n.className = k === li ? "on" : "";
    });
    figures.forEach(function (fg) {
      const k = frameAt(fg.f, tick);
      if (k === fg.at) return;
      fg.at = k;
      fg.img.src = fg.f.uris[fg.f.images[k]];
      fg.cap.textContent = fg.f.labels[k];
    });
    eventItems.forEach(function (e) { e.classList.toggle("now", Number(e.dataset.index) === i); });
    marks.forEach(function (m) { m.classList.toggle("now", Number(m.dataset.index) === i); });
    try { history.replaceState(null, "", "#tick=" + tick); } catch (err) { /* file: URLs may refuse */ }
  }

  function indexOfTick(tick) {
    let lo = 0, hi = N - 1;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (D.tick[mid] < tick) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

  function stop() {
    if (timer !== null) clearInterval(timer);
    timer = null;
    playBtn.textContent = "\u25b6 play";
    playBtn.setAttribute("aria-pressed", "false");
  }

  function play() {
    if (timer !== null) { stop(); return; }
    if (current >= N - 1) go(0);
    const rate = Number(speedSel.value) || 30;
    const stepTicks = Math.max(1, Math.round(rate / 30));
    timer = setInterval(function () {
      if (current >= N - 1) { stop(); return; }
      go(current + stepTicks);
    }, 1000 / Math.min(rate, 30));
    playBtn.textContent = "\u23f8 pause";
    playBtn.setAttribute("aria-pressed", "true");
  }

  slider.addEventListener("input", function () { go(Number(slider.value)); });
  playBtn.addEventListener("click", play);
  speedSel.addEventListener("change", function () { if (timer !== null) { stop(); play(); } });
  document.getElementById("first").addEventListener("click", function () { stop(); go(0); });
  document.getElementById("last").addEventListener("click", function () { stop(); go(N - 1); });
  document.getElementById("prev").addEventListener("click", function () { go(current - 1); });
  document.getElementById("next").addEventListener("click", function () { go(current + 1); });
  document.getElementById("zoom").addEventListener("click", function (ev) {
    fit = !fit;
    treeBox.classList.toggle("fit", fit);
    ev.target.textContent = fit ? "1:1" : "fit";
    size();
  });
  window.addEventListener("resize", size);
  document.addEventListener("keydown", function (ev) {
    const tag = ev.target && ev.target.tagName;
    if (tag === "SELECT" || tag === "TEXTAREA" || (tag === "INPUT" && ev.target !== slider)) return;
    const big = ev.shiftKey ? 10 : 1;
    if (ev.key === "ArrowRight") { go(current + big); }
    else if (ev.key === "ArrowLeft") { go(current - big); }
    else if (ev.key === "Home") { go(0); }
    else if (ev.key === "End") { go(N - 1); }
    else if (ev.key === " " && tag !== "BUTTON") { play(); }
    else return;
    ev.preventDefault();
  });
  function jumpFrom(ev) {
    const t = ev.target.closest("[data-index]");
    if (t) { stop(); go(Number(t.dataset.index)); }
  }
  document.getElementById("timeline").addEventListener("click", jumpFrom);
  const list = document.getElementById("event-list");
  if (list) {
    list.addEventListener("click", jumpFrom);
    list.addEventListener("keydown", function (ev) { if (ev.key === "Enter") jumpFrom(ev); });
  }
  const chart = document.getElementById("chart");
  chart.addEventListener("click", function (ev) {
    const r = chart.getBoundingClientRect();
    const x = (ev.clientX - r.left) * D.chart.w / r.width;
    stop();
    go(Math.round((x - D.chart.x0) / (D.chart.x1 - D.chart.x0) * (N - 1)));
  });
  document.querySelectorAll("button.legend-item[data-subtask]").forEach(function (btn) {
    btn.addEventListener("click", function () {
      const off = btn.classList.toggle("off");
      const s = chart.querySelector('.series[data-subtask="' + btn.dataset.subtask + '"]');
      if (s) s.classList.toggle("off", off);
    });
  });

  const m = /tick=(\d+)/.exec(location.hash);
  go(m ? indexOfTick(Number(m[1])) : 0);
  document.body.setAttribute("data-ready", "1");
})();
