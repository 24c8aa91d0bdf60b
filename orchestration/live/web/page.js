// The page of `cosim run --live` and `cosim view`: figures drawn with uPlot from
// what the server sends over the websocket /data (orchestration/live/tab.py says
// what each message holds). window.cosim is what the tests and the bench read.
"use strict";
(() => {
  // shownAt (view): the time (ms since the epoch) of the first frame that shows every figure's rows
  const cosim = (window.cosim = { drawn: 0, plots: [], columns: null, meta: null, shownAt: null });
  const $ = (id) => document.getElementById(id);
  const plots = []; // {u, f}: a uPlot and its figure's description
  let meta = null;
  let cols = []; // live: every column's shown window, time first (plain arrays, gaps as null)
  const groups = []; // view: per plot group, {cols, data} of the span last loaded
  let quiet = false; // true while the page itself sets a scale (no span request, no sync)
  let pending = null;
  const socket = new WebSocket(`ws://${location.host}/data`);
  socket.binaryType = "arraybuffer";

  const send = (m) => socket.readyState === WebSocket.OPEN && socket.send(JSON.stringify(m));
  const gaps = (f64) => Array.from(f64, (v) => (Number.isNaN(v) ? null : v));

  function decode(buf) {
    const n = new DataView(buf).getUint32(0, true);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
    const start = 4 + n + ((8 - ((4 + n) % 8)) % 8);
    const rows = header.n || 0;
    const columns = (header.cols || []).map((_, i) => new Float64Array(buf, start + i * rows * 8, rows));
    return [header, columns];
  }

  function setTexts(texts) {
    for (const [id, html] of Object.entries(texts || {})) $(id).innerHTML = html;
  }

  function plotData(p) {
    if (meta.live) return [cols[0], ...p.f.series.map((s) => cols[s.col])];
    const g = groups[p.f.group];
    if (!g) return [[], ...p.f.series.map(() => [])];
    return [g.data[0], ...p.f.series.map((s) => g.data[g.cols.indexOf(s.col)])];
  }

  // view: all figures show the same time span; a settled zoom or pan asks the server for its rows
  function synced(src) {
    if (quiet || meta.live) return;
    const { min, max } = src.scales.x;
    quiet = true;
    for (const p of plots) if (p.u !== src) p.u.setScale("x", { min, max });
    quiet = false;
    clearTimeout(pending);
    pending = setTimeout(() => send({ span: [min, max] }), 150);
  }

  function showSpan(lo, hi) {
    const [s0, s1] = meta.span;
    const w = Math.min(hi - lo, s1 - s0);
    if (lo < s0) [lo, hi] = [s0, s0 + w];
    if (hi > s1) [lo, hi] = [s1 - w, s1];
    plots[0].u.setScale("x", { min: lo, max: hi }); // synced() moves the others
  }

  function onWheel(u, e) {
    // wheel: zoom in time about the pointer; shift + wheel (or a sideways wheel): pan
    e.preventDefault();
    const { min, max } = u.scales.x;
    if (min == null || max <= min) return;
    if (e.shiftKey || Math.abs(e.deltaX) > Math.abs(e.deltaY)) {
      const d = (max - min) * 0.1 * Math.sign(e.deltaX || e.deltaY);
      showSpan(min + d, max + d);
    } else {
      const x = u.posToVal(e.clientX - u.over.getBoundingClientRect().left, "x");
      const f = e.deltaY < 0 ? 0.75 : 1 / 0.75;
      showSpan(x - (x - min) * f, x + (max - x) * f);
    }
  }

  function build(m) {
    meta = cosim.meta = m;
    document.title = m.title;
    $("title").textContent = m.title;
    $("help").textContent = m.live
      ? `the last ${m.follow_s} s of the run`
      : "wheel: zoom in time; shift + wheel: pan; drag: zoom to a span; double-click: the whole run";
    const width = $("plots").clientWidth;
    m.figures.forEach((f, i) => {
      const div = document.createElement("div");
      div.dataset.name = f.name;
      $("plots").appendChild(div);
      const last = i === m.figures.length - 1; // one time axis, under the last figure
      const opts = {
        title: f.title || undefined,
        width,
        height: f.height,
        scales: { x: { time: false } },
        series: [
          { label: "time [s]" },
          ...f.series.map((s) => ({ label: s.label, stroke: s.stroke, width: s.width, dash: s.dash || undefined,
                                    points: { show: false } })),
        ],
        axes: [{ show: last, label: last ? "time [s]" : undefined }, { label: f.ylabel, size: 70 }],
        legend: { live: false },
        cursor: {
          sync: { key: "cosim" },
          drag: { x: !m.live, y: false },
          bind: { dblclick: () => () => { if (!m.live) showSpan(...m.span); return null; } },
        },
        hooks: { setScale: [(u, key) => key === "x" && synced(u)] },
      };
      const u = new uPlot(opts, [[], ...f.series.map(() => [])], div);
      if (!m.live) u.over.addEventListener("wheel", (e) => onWheel(u, e), { passive: false });
      plots.push({ u, f });
    });
    cosim.plots = m.figures.map((f) => f.name);
    addEventListener("resize", () => {
      for (const p of plots) p.u.setSize({ width: $("plots").clientWidth, height: p.f.height });
    });
  }

  function onRows(header, columns) {
    if (columns.length && columns[0].length) {
      if (!cols.length) cols = columns.map(() => []);
      columns.forEach((c, j) => {
        const a = cols[j];
        for (let i = 0; i < c.length; i++) a.push(Number.isNaN(c[i]) ? null : c[i]);
      });
      const drop = cols[0].length - meta.window; // the plots hold the last window only
      if (drop > 0) for (const a of cols) a.splice(0, drop);
      for (const p of plots) p.u.setData(plotData(p));
    }
    // drawn: answered after the frame that shows it, so the server never runs ahead of the page
    requestAnimationFrame(() => setTimeout(() => { cosim.drawn++; send({ ack: header.rows }); }, 0));
  }

  function onWindow(header, columns) {
    groups[header.window] = { cols: header.cols, data: columns.map(gaps) };
    quiet = true;
    for (const p of plots) {
      if (p.f.group !== header.window) continue;
      const { min, max } = p.u.scales.x;
      p.u.setData(plotData(p), header.span == null);
      if (header.span != null && min != null) p.u.setScale("x", { min, max }); // y fits the new rows
    }
    quiet = false;
    if (cosim.shownAt == null && plots.every((p) => groups[p.f.group])) {
      requestAnimationFrame(() => { cosim.shownAt = cosim.shownAt || Date.now(); });
    }
  }

  cosim.columns = (g) => {
    // {c0: time, c<j>: column j} of plot group g as shown now
    const out = {};
    const shown = meta.live ? { cols: [0, ...meta.figures.filter((f) => f.group === g)
      .flatMap((f) => f.series.map((s) => s.col))], data: null } : groups[g];
    if (!shown) return out;
    shown.cols.forEach((c, i) => { out[`c${c}`] = Array.from(meta.live ? cols[c] || [] : shown.data[i]); });
    return out;
  };

  socket.onmessage = (e) => {
    const [h, columns] = decode(e.data);
    if (h.meta) build(h.meta);
    if (h.run_span) meta.span = h.run_span;
    setTexts(h.texts);
    if (h.rows != null) onRows(h, columns);
    if (h.window != null) onWindow(h, columns);
  };
  socket.onclose = () => {
    $("help").textContent = "the server has stopped: what is shown stays";
  };
})();
