"""Success rates with Wilson 95% intervals, and their binning by perturbation magnitude."""

from __future__ import annotations

import math

import numpy as np

Z95 = 1.959963984540054  # the standard normal's 97.5% quantile


def wilson_interval(n_success: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion: sane at 0/n and n/n, unlike the normal one."""
    if n <= 0:
        raise ValueError(f"n={n}: a success rate needs at least one episode")
    if not 0 <= n_success <= n:
        raise ValueError(f"n_success={n_success} is outside 0..n={n}")
    p = n_success / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def magnitude_bins(low: float, high: float, n_bins: int) -> np.ndarray:
    """n_bins + 1 edges spanning [low, high] (a single degenerate bin if low == high)."""
    return np.linspace(low, high, n_bins + 1) if high > low else np.array([low, high])


def binned_rates(magnitudes, successes, edges: np.ndarray) -> list[dict]:
    """Per bin: its [low, high], the episodes that fell in it, their successes and Wilson interval."""
    magnitudes, successes = np.asarray(magnitudes, dtype=float), np.asarray(successes, dtype=bool)
    index = np.clip(np.searchsorted(edges, magnitudes, side="right") - 1, 0, len(edges) - 2)
    out = []
    for b in range(len(edges) - 1):
        hit = successes[index == b]
        row = {
            "magnitude": [float(edges[b]), float(edges[b + 1])],
            "n_episodes": int(hit.size),
            "n_success": int(hit.sum()),
        }
        if hit.size:
            row["success_rate"] = row["n_success"] / hit.size
            row["ci95"] = list(wilson_interval(row["n_success"], hit.size))
        out.append(row)
    return out


# The kinds of failure word, by the unit of their size (Fault.unit).
SIZE_KINDS = {"m": "translation", "rad": "rotation"}


def success_by_size(episodes: list[dict], ranges: dict[str, tuple[float, float]], n_bins: int) -> dict:
    """Per kind of word the episodes drew: its unit, the n_bins + 1 edges of ranges[unit] and binned_rates of
    the episodes' fault sizes (each kind in its own unit: metres and radians do not share a bin)."""
    out = {}
    for unit, kind in SIZE_KINDS.items():
        sel = [e for e in episodes if e["unit"] == unit]
        if sel:
            edges = magnitude_bins(*ranges[unit], n_bins)
            bins = binned_rates([e["magnitude"] for e in sel], [e["success"] for e in sel], edges)
            out[kind] = {"unit": unit, "edges": edges.tolist(), "bins": bins}
    return out
