"""The booth comparison's chart: mean ΔE00 against Mitsuba versus wall time, every lighting.

One row of panels per results file (the booth's two area lights, the environment, the
environment with our ``--sampling mis``), one panel per scene, each drawn from its stored
results file (``bench/results/booth_compare*.json``):
every panel's two curves come from one run, so ours and Mitsuba's times are comparable
within a panel. Redraw without rendering: ``python -m bench.accuracy.booth_chart``.
"""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "bench" / "results"
#: row name -> results file with ladders (booth_compare's runs)
FILES = {"booth": RESULTS / "booth_compare.json",
         "environment": RESULTS / "booth_compare_environment.json",
         "environment_mis": RESULTS / "booth_compare_environment_mis.json"}
CHART = ROOT / "docs" / "bench" / "booth_compare.png"
TITLES = {"booth": "booth (D65 + A area lights)", "environment": "environment (sky + window)",
          "environment_mis": "environment, ours with MIS"}


def load_results(files: dict = FILES) -> dict:
    """Row name -> results of the files that exist and hold ladders."""
    out = {}
    for lighting, path in files.items():
        if Path(path).is_file():
            res = json.loads(Path(path).read_text())
            if all(s.get("ladder", {}).get("ours") for s in res["scenes"].values()):
                out[lighting] = res
    return out


def _panel(ax, name: str, res: dict, lighting: str) -> None:
    for who, colour in (("ours", "tab:blue"), ("mitsuba", "tab:orange")):
        pts = res["ladder"][who]
        ax.loglog([p["ms"] for p in pts], [p["dE00_mean"] for p in pts], "o-", c=colour,
                  label=f"{who} mean")
        ax.loglog([p["ms"] for p in pts], [p["dE00_p95"] for p in pts], "x:", c=colour,
                  alpha=0.6, label=f"{who} p95")
        for p in pts:
            ax.annotate(str(p["spp"]), (p["ms"], p["dE00_mean"]), fontsize=7,
                        textcoords="offset points", xytext=(3, 3))
    ax.axhline(1.0, c="grey", lw=0.8, ls="--")
    ax.axhline(res["mitsuba_noise_dE00"]["mean"], c="tab:orange", lw=0.8, ls="-.",
               label="Mitsuba reference noise")
    w, h = res["size"]
    ax.set(title=f"{name}, {TITLES.get(lighting, lighting)}, {w}×{h}\n"
                 f"ΔE00 vs Mitsuba {res['spp_mitsuba_ref']} spp",
           xlabel="wall time (ms)", ylabel="ΔE00 (part + floor)")
    ax.title.set_fontsize(9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def chart(results: dict, path: Path = CHART) -> None:
    """``results``: row name -> booth_compare results (with ladders); log-log panels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(results.items())
    cols = max(len(res["scenes"]) for _, res in rows)
    fig, axes = plt.subplots(len(rows), cols, figsize=(5.2 * cols, 4.4 * len(rows)), squeeze=False)
    for r, (lighting, res) in enumerate(rows):
        for c, (name, scene) in enumerate(res["scenes"].items()):
            _panel(axes[r][c], name, scene, lighting)
        for c in range(len(res["scenes"]), cols):
            axes[r][c].set_visible(False)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    results = load_results()
    chart(results)
    print(f"wrote {CHART} ({', '.join(results)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
