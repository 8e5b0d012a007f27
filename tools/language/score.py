"""Score lerobot_orpa.language on a phrase set it was not written against: word and arm right, and the vector
within 1% where a size is said; phrases labelled `none` must get no word. Research tool, not installed.

    .venv/bin/python tools/language/score.py [tools/language/heldout.json]

Each entry: {"text", "word" (`none` = not understood), "arm" (0 both, 1 left, 2 right), "size" (m or rad, or
null when none is said)}.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from lerobot_orpa.core.feedback import DIRECTIONS
from lerobot_orpa.language import parse_feedback


def right(entry: dict, feedback) -> bool:
    if feedback.token != entry["word"]:
        return False
    if entry["word"] in ("none", "good"):
        return True
    if feedback.arm != entry["arm"]:
        return False
    return entry["size"] is None or np.allclose(feedback.vector, DIRECTIONS[entry["word"]] * entry["size"], rtol=0.01)


def main() -> None:
    path = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).with_name("heldout.json"))
    entries = json.loads(path.read_text())
    wrong, seconds = [], []
    for entry in entries:
        start = time.perf_counter()
        feedback = parse_feedback(entry["text"])
        seconds.append(time.perf_counter() - start)
        if not right(entry, feedback):
            wrong.append((entry, feedback))
    refused = [e for e in entries if e["word"] == "none"]
    worded = [e for e, f in wrong if e["word"] == "none"]
    n = len(entries)
    print(
        f"{n - len(wrong)} of {n} right ({100 * (n - len(wrong)) / n:.1f}%); labelled not understood but given a "
        f"word: {len(worded)} of {len(refused)}"
    )
    print(f"latency p50 {1e3 * np.percentile(seconds, 50):.3f} ms, p99 {1e3 * np.percentile(seconds, 99):.3f} ms")
    for entry, feedback in wrong:
        print(
            f"  {entry['text']!r}: expected {entry['word']} arm {entry['arm']} size {entry['size']}; got "
            f"{feedback.token} arm {feedback.arm} vector {np.round(feedback.vector, 4).tolist()} ({feedback.reason})"
        )


if __name__ == "__main__":
    main()
