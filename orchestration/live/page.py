"""The page of `cosim run --live` and `cosim view`: one Bokeh document per
browser tab, with a figure per plot group (the config's [[plot]] tables or the
default figures of output/plots.py), the latest value of every recorded
variable in its display unit, the run's state and, for a real-time run, its
lateness, overruns and missed HIL replies.

A data provider feeds it (live.py: the ring the step loop writes; view.py:
a results.csv):
    provider.meta       names, display units, groups, realtime (meta.py)
    provider.window(x0, x1, cols)  {column number: array} of the rows in
                        [x0, x1] (None: all), decimated for display; column 0 is time
    provider.poll()     live only: new rows (n x 1+names, display units) or None
    provider.status()   {"text": ..., "latest": row or None, "realtime": {...} or None}
    provider.when_ready(fn)  view only: fn() once the rows are read (they may come
                        after the page, which then fills itself)
"""

import html
import time

from bokeh.layouts import column
from bokeh.models import ColumnDataSource, CustomJS, DataRange1d, Div, Range1d
from bokeh.palettes import Category10_10
from bokeh.plotting import figure

UPDATE_MS = 50  # at most 20 updates a second (the plots and the state line) ...
ACK_TIMEOUT_S = 5.0  # ... each once the browser has drawn the one before (or after this long)
TABLE_S = 0.2  # the tables 5 times a second, as fast as anyone reads numbers
# The browser's answer to update n, sent after the frame that shows it: the server sends no
# update while the last one is not drawn, so a slow browser never queues stale updates (it
# gets fewer, each with every row since the last).
ACK_JS = "const n = cb_obj.tags; requestAnimationFrame(() => setTimeout(() => { ack.tags = n; }, 0));"
ZOOM_SETTLE_MS = 150
TOOLS = "xpan,xwheel_zoom,box_zoom,reset,save"  # time zooms, each y axis fits the span shown


def _key(j):
    return f"c{j}"  # column j of the rows (0: time); Bokeh field names stay plain


def _line(fig, key, source, name, unit, n):
    var = name.partition(".")[2]
    label = f"{name} [{unit}]" if unit else name
    if var.endswith("_raw"):
        style = dict(line_dash="dotted", line_color="gray", line_width=1.0)
    elif var.endswith("_ref") or var == "yd":
        style = dict(line_dash="dashed", line_color="black", line_width=1.2)
    else:
        style = dict(line_color=Category10_10[n % 10], line_width=1.5)
    fig.line("c0", key, source=source, legend_label=label, **style)


def _figures(meta, x_range, sources):
    col = {n: j + 1 for j, n in enumerate(meta["names"])}
    figs = []
    for g, (title, ylabel, names, subplots) in enumerate(meta["groups"]):
        panels = [[n] for n in names] if subplots else [names]
        for panel in panels:
            units = {meta["units"][col[n] - 1] for n in panel}
            label = panel[0].partition(".")[2] if subplots else (ylabel or "")
            if len(units) == 1 and (u := units.pop()):
                label = f"{label} [{u}]" if label else u
            f = figure(title=title if panel is panels[0] else None, height=230, sizing_mode="stretch_width",
                       x_range=x_range, tools=TOOLS, x_axis_label="time [s]", y_axis_label=label,
                       output_backend="canvas", active_scroll="xwheel_zoom", name=f"plot-{title}-{len(figs)}")
            for n, name in enumerate(panel):
                _line(f, _key(col[name]), sources[g], name, meta["units"][col[name] - 1], n)
            f.legend.location = "top_left"
            f.legend.label_text_font_size = "8pt"
            f.legend.click_policy = "hide"
            figs.append(f)
    for f in figs[:-1]:  # one time axis, under the last figure: the others share its range (and each
        f.xaxis.visible = False  # axis's labels are measured again at every redraw)
    return figs


def _group_columns(meta):
    col = {n: j + 1 for j, n in enumerate(meta["names"])}
    return [[0] + [col[n] for n in names] for _, _, names, _ in meta["groups"]]


def values_html(meta, latest):
    """The latest value of every variable, in its display unit: a table the
    tests read by its data-name attributes."""
    cells = []
    for j, (name, unit) in enumerate(zip(meta["names"], meta["units"])):
        v = "-" if latest is None else f"{latest[j + 1]:.6g}"
        cells.append(f'<tr data-name="{html.escape(name)}"><td>{html.escape(name)}</td>'
                     f'<td class="value" style="text-align:right;padding:0 6px">{v}</td>'
                     f'<td class="unit">{html.escape(unit)}</td></tr>')
    return ('<table id="latest" style="font:12px monospace;border-collapse:collapse">'
            '<tr><th>variable</th><th>value</th><th>unit</th></tr>' + "".join(cells) + "</table>")


def realtime_html(rt):
    if rt is None:
        return ""
    lat = rt.get("lateness_ms")
    shown = "-"
    if lat is not None:
        last = f'last <span id="lateness-last">{lat["last"]:.3f}</span> ms, ' if "last" in lat else ""
        shown = (f'{last}p99 of the {"last " if last else ""}{lat["n"]} steps <span id="lateness-p99">'
                 f'{lat["p99"]:.3f}</span> ms, max <span id="lateness-max">{lat["max"]:.3f}</span> ms')
    missed = rt.get("missed")
    missed_text = ", ".join(f"{n} = {v:g}" for n, v in missed.items()) if missed else \
        "- (record a HIL proxy's missed_total to see them)"
    return (f'<div id="realtime" style="font:13px sans-serif"><b>real time</b> (step {rt["step_ms"]:g} ms): '
            f'lateness {shown}; overruns <span id="overruns">{rt["overruns"]}</span> of {rt["steps"]} steps; '
            f'missed HIL replies <span id="missed">{missed_text}</span></div>')


def status_html(text):
    return f'<div id="status" style="font:13px sans-serif">{html.escape(text)}</div>'


# the page's roots side by side: the figures, and the table of values on their right
PAGE = """{% block contents %}
<div style="display:flex;flex-direction:column;width:100%">
{{ embed(roots.title) }}{{ embed(roots.status) }}{{ embed(roots.realtime) }}
<div style="display:flex;align-items:flex-start;width:100%"><div style="flex:1;min-width:0">
{{ embed(roots.plots) }}</div><div>{{ embed(roots.values) }}</div></div>
<div style="display:none">{% for r in roots if r.name in ("tick", "ack") %}{{ embed(r) }}{% endfor %}</div>
</div>
{% endblock %}"""


def build(doc, provider, live):
    meta = provider.meta
    groups = _group_columns(meta)
    sources = [ColumnDataSource({_key(j): v for j, v in provider.window(None, None, cols).items()},
                                name=f"source-{g}") for g, cols in enumerate(groups)]
    if live:
        x_range = DataRange1d(follow="end", follow_interval=meta.get("follow_s", 30.0), range_padding=0.0)
    else:
        x_range = Range1d(*meta["span"])
    figs = _figures(meta, x_range, sources)
    state = provider.status()
    # each text its own root (PAGE): new text lays out only its own Div, never the figures again
    status = Div(text=status_html(state["text"]), sizing_mode="stretch_width", height=22, name="status")
    realtime = Div(text=realtime_html(state["realtime"]), sizing_mode="stretch_width",
                   height=40 if state["realtime"] is not None else 0)
    values = Div(text=values_html(meta, state["latest"]), width=360, height=20 + 16 * len(meta["names"]))
    title = Div(text=f'<h2 style="margin:4px 0;font-family:sans-serif">{html.escape(meta["title"])}</h2>')
    doc.title = meta["title"]
    doc.template = PAGE
    for name, model in (("title", title), ("status", status), ("realtime", realtime), ("values", values),
                        ("plots", column(*figs, sizing_mode="stretch_width"))):
        model.name = name
        doc.add_root(model)

    if live:
        rollover = meta["window"]
        tick, ack = Div(visible=False, name="tick"), Div(visible=False, name="ack")
        doc.add_root(tick)
        doc.add_root(ack)
        tick.js_on_change("tags", CustomJS(args=dict(ack=ack), code=ACK_JS))
        sent = {"n": 0, "acked": 0, "at": 0.0, "tables": 0.0, "ended": False}
        ack.on_change("tags", lambda attr, old, new: sent.update(acked=new[0] if new else 0))

        def update():
            now = time.monotonic()
            if sent["ended"] or (sent["acked"] < sent["n"] and now - sent["at"] < ACK_TIMEOUT_S):
                return
            rows = provider.poll()
            s = provider.status()
            running = s["text"].startswith("running")
            sent.update(n=sent["n"] + 1, at=now, ended=not running and rows is None)  # every row sent
            doc.hold("combine")  # one message to the browser per update
            try:
                if rows is not None and len(rows):
                    for src, cols in zip(sources, groups):
                        src.stream({_key(j): rows[:, j] for j in cols}, rollover=rollover)
                status.text = status_html(s["text"])
                if now - sent["tables"] >= TABLE_S or not running:
                    sent["tables"] = now
                    realtime.text = realtime_html(s["realtime"])
                    values.text = values_html(meta, s["latest"])
                tick.tags = [sent["n"]]
            finally:
                doc.unhold()

        doc.add_periodic_callback(update, UPDATE_MS)
    else:
        shown, pending = [None], [False]

        def load():  # the rows of the span now shown, every one once few enough
            pending[0] = False
            span = (x_range.start, x_range.end)
            if span == shown[0]:
                return
            shown[0] = span
            for src, cols in zip(sources, groups):
                src.data = {_key(j): v for j, v in provider.window(span[0], span[1], cols).items()}

        def changed(attr, old, new):  # once per zoom or pan, not at every frame of it
            if not pending[0]:
                pending[0] = True
                doc.add_timeout_callback(load, ZOOM_SETTLE_MS)

        x_range.on_change("start", changed)
        x_range.on_change("end", changed)

        def fill():  # the rows, once read (the provider reads them while the browser loads the page)
            s = provider.status()
            shown[0] = span = meta["span"]
            x_range.update(start=span[0], end=span[1])
            for src, cols in zip(sources, groups):
                src.data = {_key(j): v for j, v in provider.window(None, None, cols).items()}
            status.text = status_html(s["text"])
            realtime.text = realtime_html(s["realtime"])
            values.text = values_html(meta, s["latest"])

        if hasattr(provider, "when_ready"):
            provider.when_ready(lambda: doc.add_next_tick_callback(fill))
