"""Table II as text (rows = methods, columns = task x condition) and the success-vs-magnitude plot."""

from __future__ import annotations

import itertools
from pathlib import Path

from matplotlib.figure import Figure

from lerobot_orpa.benchmark.stats import binned_rates, magnitude_bins
from lerobot_orpa.core.tasks import INSERTION, TRANSFER_CUBE

TASK_SHORT = {TRANSFER_CUBE: "Transfer", INSERTION: "Insertion"}


def method_label(row: dict) -> str:
    if row["feedback"] in ("none", "--"):  # ACT; ACT+OLAF, which reads words its own way
        return row["method"]
    data = "T+R" if row["data_type"] == "translation+rotation" else "T"
    spoken = ", spoken" if row.get("operator") == "language" else ""
    return f"{row['method']} ({data}, {row['feedback']}{spoken})"


def format_table(rows: list[dict], skipped: list[tuple[str, str, str]] = ()) -> str:
    """Success % with the Wilson 95% interval per cell; `-` where a method was not evaluated."""
    columns = list(dict.fromkeys((r["task"], r["condition"]) for r in rows))
    labels = list(dict.fromkeys(method_label(r) for r in rows))
    cells = {(method_label(r), r["task"], r["condition"]): r for r in rows}
    headers = [f"{TASK_SHORT.get(t, t)}/{c}" for t, c in columns]
    width = max([len(h) for h in headers] + [16])
    first = max([len(x) for x in labels] + [6])
    lines = ["Method".ljust(first) + " | " + " | ".join(h.center(width) for h in headers)]
    lines.append("-" * len(lines[0]))
    for label in labels:
        text = []
        for task, cond in columns:
            r = cells.get((label, task, cond))
            if r is None:
                text.append("-".center(width))
            else:
                lo, hi = r["ci95"]
                text.append(f"{100 * r['success_rate']:.0f}% [{100 * lo:.0f},{100 * hi:.0f}]".center(width))
        lines.append(label.ljust(first) + " | " + " | ".join(text))
    n = sorted({r["n_episodes"] for r in rows})
    lines.append(f"success % [Wilson 95% CI], n = {', '.join(map(str, n))} episodes per cell")
    for task, method, why in skipped:
        lines.append(f"skipped: {method} on {task} ({why})")
    return "\n".join(lines)


def plot_success_vs_magnitude(
    episodes: list[dict], ranges: dict[str, tuple[float, float]], n_bins: int, path: Path
) -> dict:
    """Success rate per magnitude bin, per method, one panel per (task, failure condition).

    Only translation-word episodes are plotted (metres); the binned numbers are returned for the log.
    ranges: unit ("m" / "rad") -> the configured magnitude range.
    """
    eps = [e for e in episodes if e["condition"] != "none" and e["unit"] == "m"]
    tasks = list(dict.fromkeys(e["task"] for e in eps)) or ["no failure episodes"]
    conditions = list(dict.fromkeys(e["condition"] for e in eps)) or [""]
    labels = list(dict.fromkeys(e["label"] for e in eps))
    edges = magnitude_bins(*ranges["m"], n_bins)
    fig = Figure(figsize=(4 * len(conditions), 3 * len(tasks) + 0.8))  # no pyplot: no global backend or state
    axes = fig.subplots(len(tasks), len(conditions), squeeze=False)
    binned = {}
    for (i, task), (j, cond) in itertools.product(enumerate(tasks), enumerate(conditions)):
        ax = axes[i][j]
        for n, label in enumerate(labels):  # styles differ so that identical curves stay visible
            sel = [e for e in eps if e["task"] == task and e["condition"] == cond and e["label"] == label]
            if not sel:
                continue
            bins = binned_rates([e["magnitude"] for e in sel], [e["success"] for e in sel], edges)
            binned[f"{task}/{cond}/{label}"] = bins
            xs = [100 * sum(b["magnitude"]) / 2 for b in bins if b["n_episodes"]]
            ys = [100 * b["success_rate"] for b in bins if b["n_episodes"]]
            ax.plot(xs, ys, marker="osD^v<"[n % 6], linestyle=("-", "--", ":", "-.")[n % 4], label=label)
        ax.set_title(f"{TASK_SHORT.get(task, task)} / {cond}", fontsize=9)
        ax.set_xlabel("perturbation magnitude (cm)", fontsize=8)
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
        if j == 0:
            ax.set_ylabel("success rate (%)", fontsize=8)
    handles, names = axes[0][0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, names, loc="lower center", ncol=min(3, len(names)), fontsize=8)
    fig.tight_layout(rect=(0, 0.8 / fig.get_figheight(), 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return binned
