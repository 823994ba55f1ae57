"""Charts: time against ΔE00 for one knob, with the Pareto front and the default marked."""

from __future__ import annotations

from pathlib import Path

COLOURS = ("tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:cyan", "tab:olive")


def pareto_front(points) -> list[int]:
    """Indices of the points no other point of the same group beats on both time and mean ΔE."""
    front = []
    for group in dict.fromkeys(p.group for p in points):
        idx = sorted((i for i, p in enumerate(points) if p.group == group),
                     key=lambda i: (points[i].ms, points[i].mean))
        best = float("inf")
        for i in idx:
            if points[i].mean < best:
                front.append(i)
                best = points[i].mean
    return front


def _series(ax, points, front, group, colour) -> None:
    mine = [p for p in points if p.group == group]
    tag = f" ({group})" if group else ""
    ax.scatter([p.ms for p in mine], [p.mean for p in mine], c=colour, label=f"mean{tag}", zorder=3)
    ax.scatter([p.ms for p in mine], [p.p95 for p in mine], c=colour, marker="x", alpha=0.6,
               label=f"p95{tag}", zorder=3)
    fr = [points[i] for i in front if points[i].group == group]
    ax.plot([p.ms for p in fr], [p.mean for p in fr], "-", c=colour, lw=1.2, alpha=0.8, zorder=2)
    for p in mine:
        ax.annotate(p.label, (p.ms, p.mean), textcoords="offset points", xytext=(4, 4), fontsize=7)


def plot_knob(points, front: list[int], title: str, xlabel: str, path: Path) -> None:
    """Write one chart: mean ΔE00 (dots) and p95 (crosses) against time, log-log; a line per
    group joins its Pareto front (mean); red rings mark the default."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    fig, ax = plt.subplots(figsize=(8.0, 5.2), dpi=110)
    for k, group in enumerate(dict.fromkeys(p.group for p in points)):
        _series(ax, points, front, group, COLOURS[k % len(COLOURS)])
    defaults = [p for p in points if p.default]
    ax.scatter([p.ms for p in defaults], [p.mean for p in defaults], s=240, facecolors="none",
               edgecolors="red", lw=2, label="default", zorder=4)
    ax.plot([], [], "-", c="grey", label="Pareto front (mean)")
    ax.axhline(1.0, c="grey", ls=":", lw=1, label="ΔE00 = 1 target")
    ms = [p.ms for p in points]
    if max(ms) > 20 * min(ms) > 0:  # log only where it spans decades: labelled major ticks
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
    if min(min(p.mean, p.p95) for p in points) > 0:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("ΔE00 against the ground truth")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best", ncol=2)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
