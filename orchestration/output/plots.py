"""PNG plots in the style of the paper's figures: reference dashed, response
solid, time in s, angles in degrees (each variable's display unit).

Default figures are chosen by variable name; [[plot]] tables in the config
replace them."""


def _pyplot():
    """matplotlib's pyplot, imported on the first figure: `cosim view` needs
    figure_groups only, and pyplot's import is most of its start."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt

# (file, title, y label, variable names in drawing order, subplots?)
PAPER_FIGURES = [
    ("position.png", "Link position", "position", ["theta_ref_raw", "theta_ref", "theta"], False),
    ("stiffness.png", "Stiffness", "stiffness", ["stiffness_ref", "stiffness"], False),
    ("voltages.png", "Motor voltages", "voltage", ["V1", "V2"], False),
    ("control.png", "Control input and voltage difference", "voltage", ["u", "dV"], False),
    ("gains.png", "PID gains", None, ["P", "I", "D", "N"], True),
    ("disturbance.png", "Disturbance force", "force", ["F_dist"], False),
    ("trajectory.png", "Desired trajectory and derivatives", None, ["yd", "yd_d1", "yd_d2", "yd_d3", "yd_d4"], True),
]
MAX_SUBPLOTS = 6


def _style(ax, ylabel):
    ax.grid(True, linestyle=":", linewidth=0.6)
    ax.set_xlabel("time [s]")
    if ylabel:
        ax.set_ylabel(ylabel)


def _line(ax, result, name):
    y, unit = result.in_display_unit(name)
    var = name.partition(".")[2]
    label = f"{name} [{unit}]" if unit else name
    if var.endswith("_raw"):
        ax.plot(result.time, y, ":", linewidth=1.0, color="0.5", label=label)
    elif var.endswith("_ref") or var == "yd":
        ax.plot(result.time, y, "--", linewidth=1.1, color="k", label=label)
    else:
        ax.plot(result.time, y, "-", linewidth=1.3, label=label)
    return unit


def _figure(path, title, names, result, ylabel, subplots):
    n = len(names) if subplots else 1
    plt = _pyplot()
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.2 + 1.6 * n) if subplots else (8, 3.6), sharex=True,
                             squeeze=False)
    for i, name in enumerate(names):
        ax = axes[i if subplots else 0][0]
        unit = _line(ax, result, name)
        if subplots:
            _style(ax, f"{name.partition('.')[2]} [{unit}]" if unit else name.partition(".")[2])
    if not subplots:
        units = {result.in_display_unit(n)[1] for n in names}
        _style(axes[0][0], f"{ylabel} [{units.pop()}]" if ylabel and len(units) == 1 else ylabel)
        axes[0][0].legend(loc="best", fontsize=8)
    for row in axes[:-1]:
        row[0].set_xlabel("")
    axes[0][0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_groups(names, plot_configs):
    """[(file, title, y label, variable names, subplots?)]: the config's
    [[plot]] tables, or else the default figures chosen by variable name.
    names: the recorded variables (without time)."""
    if plot_configs:
        return [(p.file, p.title, p.ylabel, list(p.variables), False) for p in plot_configs]
    groups, used = [], set()
    for file, title, ylabel, wanted, subplots in PAPER_FIGURES:
        found = [n for w in wanted for n in names if n.partition(".")[2] == w]
        if found:
            groups.append((file, title, ylabel, found, subplots))
            used.update(found)
    rest = {}
    for n in names:
        if n not in used:
            rest.setdefault(n.partition(".")[0], []).append(n)
    for comp, left in rest.items():
        for page in range(0, len(left), MAX_SUBPLOTS):
            file = f"{comp}.png" if page == 0 else f"{comp}_{page // MAX_SUBPLOTS + 1}.png"
            groups.append((file, f"Component {comp}", None, left[page:page + MAX_SUBPLOTS], True))
    return groups


def write_plots(out_dir, result, plot_configs):
    """Write the figures; returns the file names written."""
    if result.data.shape[0] < 2:
        return []
    groups = figure_groups(result.names[1:], plot_configs)
    for file, title, ylabel, names, subplots in groups:
        _figure(out_dir / file, title, names, result, ylabel, subplots)
    return [g[0] for g in groups]
