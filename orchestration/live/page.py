"""What the page of `cosim run --live` and `cosim view` shows, made on the
server: the figures (one per plot group: the config's [[plot]] tables or the
default figures of output/plots.py, lines styled as in the PNGs) as a plain
description the page's script (web/page.js) draws with uPlot, and the texts
(the run's state, the real-time figures, the latest values) as HTML.

A data provider feeds the tab (tab.py): live_data.RingData (the ring the step
loop writes) or view.FileData (a results.csv):
    provider.meta       names, display units, groups, realtime (meta.py)
    provider.window(x0, x1, cols)  {column number: array} of the rows in
                        [x0, x1] (None: all), decimated for display; column 0 is time
    provider.poll()     live only: new rows (n x 1+names, display units) or None
    provider.status()   {"text": ..., "latest": row or None, "realtime": {...} or None}
    provider.when_ready(fn)  view only: fn() once the rows are read (they may come
                        after the page, which then fills itself)
"""

import html

# matplotlib's default cycle ("tab10"), as in the PNG plots
COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
          "#17becf")
FIGURE_HEIGHT = 230  # px


def _style(name, n):
    var = name.partition(".")[2]
    if var.endswith("_raw"):
        return {"stroke": "gray", "dash": [2, 3], "width": 1.0}
    if var.endswith("_ref") or var == "yd":
        return {"stroke": "black", "dash": [6, 4], "width": 1.2}
    return {"stroke": COLORS[n % len(COLORS)], "dash": None, "width": 1.5}


def figures(meta):
    """[{name, title, ylabel, group, series: [{col, label, stroke, dash, width}]}]:
    a figure per plot group, or per variable of a group drawn as subplots. Each
    figure's data are its group's columns (group_columns), time first."""
    col = {n: j + 1 for j, n in enumerate(meta["names"])}
    out = []
    for g, (title, ylabel, names, subplots) in enumerate(meta["groups"]):
        panels = [[n] for n in names] if subplots else [names]
        for panel in panels:
            units = {meta["units"][col[n] - 1] for n in panel}
            label = panel[0].partition(".")[2] if subplots else (ylabel or "")
            if len(units) == 1 and (u := units.pop()):
                label = f"{label} [{u}]" if label else u
            series = []
            for n, name in enumerate(panel):
                unit = meta["units"][col[name] - 1]
                series.append({"col": col[name], "label": f"{name} [{unit}]" if unit else name,
                               **_style(name, n)})
            out.append({"name": f"plot-{title}-{len(out)}", "title": title if panel is panels[0] else None,
                        "ylabel": label, "group": g, "series": series, "height": FIGURE_HEIGHT})
    return out


def group_columns(meta):
    """The columns each plot group's figures draw, time (0) first."""
    col = {n: j + 1 for j, n in enumerate(meta["names"])}
    return [[0] + [col[n] for n in names] for _, _, names, _ in meta["groups"]]


def values_html(meta, latest):
    """The latest value of every variable, in its display unit: a table the
    tests read by its data-name attributes."""
    cells = []
    for j, (name, unit) in enumerate(zip(meta["names"], meta["units"])):
        v = "-" if latest is None else f"{latest[j + 1]:.6g}"
        cells.append(f'<tr data-name="{html.escape(name)}"><td>{html.escape(name)}</td>'
                     f'<td class="value">{v}</td><td class="unit">{html.escape(unit)}</td></tr>')
    return ('<table id="latest"><tr><th>variable</th><th>value</th><th>unit</th></tr>' + "".join(cells)
            + "</table>")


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
    return (f'<b>real time</b> (step {rt["step_ms"]:g} ms): lateness {shown}; overruns <span id="overruns">'
            f'{rt["overruns"]}</span> of {rt["steps"]} steps; missed HIL replies <span id="missed">'
            f'{missed_text}</span>')


def texts(meta, state, tables=True):
    """The page's texts for a provider's status(): the state line always, the
    table of values and the real-time line when `tables`."""
    out = {"status": html.escape(state["text"])}
    if tables:
        out["realtime"] = realtime_html(state["realtime"])
        out["values"] = values_html(meta, state["latest"])
    return out
