"""parse_feedback latency: p50 / p99 over the development phrases of tests/test_language.py and the simulated
operator's phrases (envs.phrases), each parsed `--repeats` times (pure Python, one core).

    .venv/bin/python tools/bench_parse.py [--repeats 20] [--operator 2000]

Prints the per-call percentiles over all calls, the percentiles over phrases of each phrase's median (what one
phrase costs, with the machine's noise taken out), the slowest phrase, and the one-off import cost (the
phrase table is built at import).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

t0 = time.perf_counter()
from lerobot_orpa.language import parse_feedback  # noqa: E402

IMPORT_S = time.perf_counter() - t0

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import test_language as dev  # noqa: E402
from lerobot_orpa.core.feedback import DIRECTIONS  # noqa: E402
from lerobot_orpa.envs.phrases import say  # noqa: E402


def phrases(n_operator: int) -> list[str]:
    own = [row[0] for table in (dev.DESCRIBE, dev.REQUEST, dev.DEVELOPMENT) for row in table]
    rng = np.random.default_rng(0)
    words = [*DIRECTIONS, "good"]
    spoken = [
        say(words[int(rng.integers(len(words)))], float(rng.uniform(0.005, 0.06)), ("left", "right")[i % 2], rng).text
        for i in range(n_operator)
    ]
    return own + spoken


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--operator", type=int, default=2000, help="how many simulated-operator phrases to add")
    args = parser.parse_args()
    texts = phrases(args.operator)
    for text in texts:  # warm-up
        parse_feedback(text)
    times = np.empty((len(texts), args.repeats))
    for r in range(args.repeats):
        for i, text in enumerate(texts):
            start = time.perf_counter_ns()
            parse_feedback(text)
            times[i, r] = time.perf_counter_ns() - start
    us = times / 1e3
    per_phrase = np.median(us, axis=1)
    slowest = int(np.argmax(per_phrase))
    print(f"{len(texts)} phrases x {args.repeats} repeats; import of lerobot_orpa.language: {IMPORT_S * 1e3:.0f} ms")
    print(f"per call:   p50 {np.percentile(us, 50):.0f} us   p99 {np.percentile(us, 99):.0f} us")
    print(f"per phrase: p50 {np.percentile(per_phrase, 50):.0f} us   p99 {np.percentile(per_phrase, 99):.0f} us")
    print(f"slowest phrase: {per_phrase[slowest]:.0f} us  {texts[slowest]!r}")


if __name__ == "__main__":
    main()
