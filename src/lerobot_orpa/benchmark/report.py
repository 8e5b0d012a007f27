"""Table II as text (rows = methods, columns = task x condition), the success-vs-magnitude plot, and the results
page: a benchmark folder as markdown, and the pages of several folders as one document (docs/results.md).

    python -m lerobot_orpa.benchmark.report <benchmark folder>... > docs/results.md
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

from matplotlib.figure import Figure

from lerobot_orpa.benchmark.stats import binned_rates, magnitude_bins
from lerobot_orpa.core.tasks import INSERTION, TRANSFER_CUBE
from lerobot_orpa.errors import OrpaError, run_cli

TASK_SHORT = {TRANSFER_CUBE: "Transfer", INSERTION: "Insertion"}


def method_label(row: dict) -> str:
    if row["feedback"] in ("none", "--"):  # ACT; ACT+OLAF, which reads words its own way
        return row["method"]
    data = "T+R" if row["data_type"] == "translation+rotation" else "T"
    spoken = ", spoken" if row.get("operator") == "language" else ""
    return f"{row['method']} ({data}, {row['feedback']}{spoken})"


def _grid(rows: list[dict], text, corner: str = "Method") -> list[str]:
    """Rows = methods, columns = task x condition, text(row) per cell; `-` where a method was not evaluated."""
    columns = list(dict.fromkeys((r["task"], r["condition"]) for r in rows))
    labels = list(dict.fromkeys(method_label(r) for r in rows))
    cells = {(method_label(r), r["task"], r["condition"]): r for r in rows}
    headers = [f"{TASK_SHORT.get(t, t)}/{c}" for t, c in columns]
    width = max([len(h) for h in headers] + [16])
    first = max([len(x) for x in labels] + [len(corner)])
    lines = [corner.ljust(first) + " | " + " | ".join(h.center(width) for h in headers)]
    lines.append("-" * len(lines[0]))
    for label in labels:
        texts = [cells.get((label, task, cond)) for task, cond in columns]
        lines.append(
            label.ljust(first) + " | " + " | ".join(("-" if r is None else text(r)).center(width) for r in texts)
        )
    return lines


def _success(row: dict) -> str:
    lo, hi = row["ci95"]
    return f"{100 * row['success_rate']:.0f}% [{100 * lo:.0f},{100 * hi:.0f}]"


def format_table(rows: list[dict], skipped: list[tuple[str, str, str]] = ()) -> str:
    """Success % with the Wilson 95% interval per cell, then the operator's words per episode per cell (what
    each method asks of a person); `-` where a method was not evaluated."""
    n = sorted({r["n_episodes"] for r in rows})
    lines = _grid(rows, _success)
    lines.append(f"success % [Wilson 95% CI], n = {', '.join(map(str, n))} episodes per cell")
    lines += ["", *_grid(rows, lambda r: f"{r['words_per_episode']:.2f}", "Words per episode")]
    lines.append("words per episode: the operator's utterances, mean over the cell's episodes")
    for task, method, why in skipped:
        lines.append(f"skipped: {method} on {task} ({why})")
    return "\n".join(lines)


def success_vs_magnitude_figure(
    episodes: list[dict], ranges: dict[str, tuple[float, float]], n_bins: int
) -> tuple[Figure, dict]:
    """Success rate per magnitude bin, per method, one panel per (task, failure condition), the legend below
    the panels (saved with bbox_inches="tight", so no method name is cut off).

    Only translation-word episodes are plotted (metres); the binned numbers are returned for the log.
    ranges: unit ("m" / "rad") -> the configured magnitude range.
    """
    eps = [e for e in episodes if e["condition"] != "none" and e["unit"] == "m"]
    tasks = list(dict.fromkeys(e["task"] for e in eps)) or ["no failure episodes"]
    conditions = list(dict.fromkeys(e["condition"] for e in eps)) or [""]
    labels = list(dict.fromkeys(e["label"] for e in eps))
    edges = magnitude_bins(*ranges["m"], n_bins)
    fig = Figure(figsize=(4 * len(conditions), 3 * len(tasks)))  # no pyplot: no global backend or state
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
    fig.tight_layout()
    legend = {}  # every method once, also one plotted in some panels only
    for ax in axes.flat:
        for handle, name in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(name, handle)
    names, handles = list(legend), list(legend.values())
    if handles:  # ~2.5 in per column of names like "ACT+ORPA (T+R, continuous)"
        ncol = max(1, min(len(names), int(fig.get_figwidth() // 2.5)))
        fig.legend(handles, names, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=ncol, fontsize=8)
    return fig, binned


def plot_success_vs_magnitude(
    episodes: list[dict], ranges: dict[str, tuple[float, float]], n_bins: int, path: Path
) -> dict:
    """success_vs_magnitude_figure saved to path (png); the binned numbers."""
    fig, binned = success_vs_magnitude_figure(episodes, ranges, n_bins)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    return binned


# What a folder's page is rendered from; the benchmark writes results.json last, so a folder with it is finished.
PAGE_FILES = ("results.json", "run.json", "table.txt")
HEADER = (
    "# Benchmark results\n\n"
    "Written by `python -m lerobot_orpa.benchmark.report <benchmark folder>...` (`make table` runs it on its two) "
    "from each folder's results.json, run.json and table.txt; regenerate it, never edit it.\n"
)
EMPTY = "No benchmark folder was given: this page holds no results yet.\n"


class ResultsFolderError(OrpaError, FileNotFoundError):
    """A folder given to the results page that is not a finished lerobot-orpa-benchmark output folder."""


def _span(pairs) -> str:
    return ", ".join(f"{lo}-{hi}" for lo, hi in dict.fromkeys(tuple(p) for p in pairs))


def results_page(results: dict, config: dict, table: str) -> str:
    """One benchmark run as markdown: the task, table.txt's text byte for byte, the episodes and seeds, the fault
    sizes and the operator, the command, the library versions and the date. results: results.json; config:
    run.json's `config`; table: table.txt's text (format_table's output and its newline)."""
    rows = results["rows"]
    operator = " ".join(f"--operator.{k}={v}" for k, v in config["operator"].items())
    versions = ", ".join(f"{name} {v}" for name, v in results["versions"].items())
    return "\n".join(
        [
            f"## {', '.join(dict.fromkeys(r['task'] for r in rows))}",
            "",
            "```",
            table + "```",
            "",
            f"- episodes per cell: {', '.join(str(n) for n in sorted({r['n_episodes'] for r in rows}))}; "
            f"seeds {_span(r['seeds'] for r in rows)}; {config['episode_length']} steps an episode; "
            f"tier {config['tier']}",
            f"- fault sizes: {config['magnitude_min']}-{config['magnitude_max']} m, turns "
            f"{config['rotation_magnitude_min']}-{config['rotation_magnitude_max']} rad",
            f"- operator (its mode is each row's): `{operator}`",
            f"- versions: {versions}",
            f"- date: {results.get('date', 'not recorded')}",
            "- command:",
            "",
            "```bash",
            results["command"],
            "```",
            "",
        ]
    )


def folder_page(folder: str | Path) -> str:
    """results_page of a finished benchmark output folder (or a merge of shards), from its files."""
    folder = Path(folder)
    missing = [name for name in PAGE_FILES if not (folder / name).is_file()]
    if missing:
        raise ResultsFolderError(
            f"{folder} has no {', '.join(missing)}; give the --output_dir of a finished lerobot-orpa-benchmark run "
            "(or of lerobot-orpa-merge)"
        )
    results = json.loads((folder / "results.json").read_text())
    config = json.loads((folder / "run.json").read_text())["config"]
    return results_page(results, config, (folder / "table.txt").read_text())


def joined_pages(pages: list[str]) -> str:
    """The results document: HEADER, then the pages in the order given (EMPTY where there are none)."""
    return "\n".join([HEADER, *(pages or [EMPTY])])


def main(argv: list[str] | None = None) -> None:
    """Print joined_pages of the folders' pages (docs/results.md is this output)."""
    parser = argparse.ArgumentParser(prog="python -m lerobot_orpa.benchmark.report", description=main.__doc__)
    parser.add_argument("folders", nargs="*", help="benchmark output folders, one page each, in this order")
    args = parser.parse_args(argv)
    run_cli(parser.prog, lambda: print(joined_pages([folder_page(f) for f in args.folders]), end=""))


if __name__ == "__main__":
    main()
