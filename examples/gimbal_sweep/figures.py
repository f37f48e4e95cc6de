"""Figures next to the results: a heatmap of a metric over two axes, a histogram for Monte Carlo.

[figures] in the study file: heatmap = [x, y] (two grid axes), facet = name (one panel per value,
e.g. ff_mode), metric (default "attenuation_db"), histogram = metric (default the same metric;
drawn when the study has [random] draws; study.py checks these names). Cells average the successful runs that share (facet,
x, y); the title says over what when other names vary too.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import ExampleError

LABELS = {"attenuation_db": "attenuation against feedforward off [dB]",
          "rms_err_el": "RMS elevation rate error after the transient [rad/s]",
          "peak_err_el": "peak elevation rate error after the transient [rad/s]",
          "peak_u_el": "peak elevation voltage [V]", "sat_time_el": "elevation time at the voltage limit [s]"}


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    try:
        import matplotlib
    except ImportError as e:
        raise ExampleError("matplotlib is missing: `.venv/bin/pip install -r tests/requirements.txt`") from e
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9,
                         "axes.grid": True, "grid.alpha": 0.3})
    return plt


def save(fig, path: Path) -> Path:
    """Save as PNG, reduced to a 64-colour palette (figures stay small enough to check in)."""
    fig.savefig(path, bbox_inches="tight")
    import matplotlib.pyplot as plt
    plt.close(fig)
    try:
        from PIL import Image
        with Image.open(path) as im:
            small = im.convert("RGB").quantize(colors=64, method=Image.Quantize.MEDIANCUT)
        small.save(path, optimize=True)
    except ImportError:  # pillow comes with matplotlib; without it the full-colour PNG stays
        pass
    print(f"wrote {path} ({Path(path).stat().st_size // 1024} kB)")
    return path


def _label(name: str) -> str:
    return LABELS.get(name, name)


def _fmt(v) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def _ticks(set_ticks, values: list, max_labels: int = 12, **kw) -> None:
    """A label on every cell, or on every k-th one when there are more than max_labels."""
    every = math.ceil(len(values) / max_labels)
    idx = list(range(0, len(values), every))
    set_ticks(idx, [_fmt(values[i]) for i in idx], **kw)


def heatmap(study, rows: list[dict], out: Path, plt, save) -> Path | None:
    fig_cfg = study.figures
    if "heatmap" not in fig_cfg:
        return None
    axes = fig_cfg["heatmap"]
    metric = fig_cfg.get("metric", "attenuation_db")
    facet = fig_cfg.get("facet")
    names = study.axis_names()
    xs, ys = (dict(study.axes)[a] for a in axes)
    facets = dict(study.axes)[facet] if facet else [None]
    others = [n for n in names if n not in (*axes, facet)]
    ok = [r for r in rows if r["role"] == "study" and r["status"] == "ok" and not math.isnan(r[metric])]

    fig, panels = plt.subplots(1, len(facets), figsize=(3.4 * len(facets) + 1.2, 3.6), squeeze=False,
                               sharey=True, layout="constrained")
    grids = []
    for fv in facets:
        z = np.full((len(ys), len(xs)), np.nan)
        for j, yv in enumerate(ys):
            for i, xv in enumerate(xs):
                vals = [r[metric] for r in ok if r[axes[0]] == xv and r[axes[1]] == yv
                        and (facet is None or r[facet] == fv)]
                if vals:
                    z[j, i] = float(np.mean(vals))
        grids.append(z)
    finite = np.concatenate([g[np.isfinite(g)] for g in grids]) if grids else np.array([])
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    for ax, fv, z in zip(panels[0], facets, grids):
        im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax)
        _ticks(ax.set_xticks, xs, rotation=45 if len(xs) > 6 else 0)
        _ticks(ax.set_yticks, ys)
        ax.set_xlabel(axes[0])
        ax.grid(False)
        if len(xs) * len(ys) <= 100:
            for (j, i), v in np.ndenumerate(z):
                if np.isfinite(v):
                    ax.text(i, j, f"{v:.1f}", ha="center", va="center", fontsize=7,
                            color="white" if v < (vmin + vmax) / 2 else "black")
                else:
                    ax.text(i, j, "failed", ha="center", va="center", fontsize=6, color="C3")
        if facet:
            ax.set_title(f"{facet} = {_fmt(fv)}", fontsize=9)
    panels[0][0].set_ylabel(axes[1])
    fig.colorbar(im, ax=panels[0].tolist(), label=_label(metric), shrink=0.9)
    title = f"{study.name}: {_label(metric)}"
    if others:
        title += f"\n(mean over {', '.join(others)})"
    fig.suptitle(title, fontsize=10)
    path = out / f"{study.name}_heatmap.png"
    save(fig, path)
    return path


def histogram(study, rows: list[dict], out: Path, plt, save) -> Path | None:
    if not study.random:
        return None
    metric = study.figures.get("histogram", study.figures.get("metric", "attenuation_db"))
    ok = [r for r in rows if r["role"] == "study" and r["status"] == "ok" and not math.isnan(r[metric])]
    n_failed = sum(r["role"] == "study" and r["status"] != "ok" for r in rows)
    grid_names = [n for n, _ in study.axes]
    groups: dict[tuple, list[float]] = {}
    for r in ok:
        groups.setdefault(tuple(r[n] for n in grid_names), []).append(r[metric])
    if len(groups) > 6:  # too many to overlay: pool them
        groups = {(): [v for vs in groups.values() for v in vs]}
    fig, ax = plt.subplots(figsize=(6.5, 3.4), layout="constrained")
    allv = np.array([v for vs in groups.values() for v in vs]) if ok else np.array([0.0])
    bins = np.histogram_bin_edges(allv, bins=min(40, max(8, int(np.sqrt(len(allv))) * 2)))
    for i, (g, vals) in enumerate(sorted(groups.items())):
        p5, p50, p95 = np.percentile(vals, [5, 50, 95])
        name = ", ".join(f"{n} = {_fmt(v)}" for n, v in zip(grid_names, g)) if g else "all runs"
        ax.hist(vals, bins=bins, histtype="stepfilled" if len(groups) == 1 else "step", lw=1.4,
                color=f"C{i}", alpha=0.8 if len(groups) == 1 else 1.0,
                label=f"{name}: median {p50:.3g}, 5-95 % [{p5:.3g}, {p95:.3g}] ({len(vals)} runs)")
    ax.set_xlabel(_label(metric))
    ax.set_ylabel("runs")
    ax.legend(fontsize=7)
    drawn = ", ".join(f"{n} ~ {d['dist']}" for n, d in study.random.items())
    ax.set_title(f"{study.name}: Monte Carlo, {study.samples} draws per point of {drawn}"
                 + (f"; {n_failed} failed runs not shown" if n_failed else ""), fontsize=9)
    path = out / f"{study.name}_histogram.png"
    save(fig, path)
    return path
