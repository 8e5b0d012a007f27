"""Training speed in lerobot-train, side by side in one run: the base ACT on its demos, then act_orpa on a
corrective dataset in `dataset` and `policy` modes, the same batch size and loader workers.

    MUJOCO_GL=egl .venv/bin/python tools/bench_training.py --demos <root> --corrective <root> [--steps 300]

Prints lerobot-train's own samples/s (batch / (updt_s + data_s), the mean of its log lines) for each run, for
act_orpa in `policy` mode after the corrective dataset's first epoch too (the base runs once per frame, then
its chunks are read back), the wall time of each run, and the seconds per sample lerobot's loader spends on
a demo with ACT's 50-step `action` window and on a corrective frame as act_orpa asks for it. Writes the
numbers to <out>/bench_training.json.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

from lerobot.datasets import LeRobotDataset

BIN = Path(sys.executable).parent
CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "policy"
LOG = re.compile(r"step:(\S+) .*updt_s:([\d.]+) data_s:([\d.]+)")


def train(args: list[str], out: Path) -> tuple[list[tuple[int, float]], float]:
    """Runs lerobot-train; returns (step, samples/s) per log line and the wall seconds."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}
    start = time.perf_counter()
    proc = subprocess.run(
        [str(BIN / "lerobot-train"), *args, f"--output_dir={out}"], env=env, text=True, capture_output=True
    )
    wall = time.perf_counter() - start
    if proc.returncode:
        raise SystemExit(f"lerobot-train failed:\n{proc.stderr[-4000:]}")
    rates = []
    for step, updt, data in LOG.findall(proc.stdout + proc.stderr):
        steps = int(float(step[:-1]) * 1000) if step.endswith("K") else int(step)
        rates.append((steps, float(updt) + float(data)))
    return rates, wall


def mean_rate(rates: list[tuple[int, float]], batch: int, after: int = 0) -> float:
    times = [t for step, t in rates if step > after]
    return batch * len(times) / sum(times)


def seconds_per_sample(root: Path, delta: dict | None, n: int = 64) -> float:
    dataset = LeRobotDataset(root.name, root=root, delta_timestamps=delta)
    dataset[0]
    start = time.perf_counter()
    for i in range(n):
        dataset[(i * 7919) % len(dataset)]
    return (time.perf_counter() - start) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=Path, required=True)
    parser.add_argument("--corrective", type=Path, required=True)
    parser.add_argument("--out", type=Path, default=Path("outputs/bench_training"))
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--batch_size", type=int, default=32)
    parser.add_argument("--num_workers", type=int, default=1)
    a = parser.parse_args()
    common = [
        f"--steps={a.steps}",
        f"--save_freq={a.steps}",
        "--log_freq=20",
        f"--batch_size={a.batch_size}",
        f"--num_workers={a.num_workers}",
    ]
    result = {"batch_size": a.batch_size, "num_workers": a.num_workers, "steps": a.steps}

    act_out = a.out / "act"
    rates, wall = train(
        [
            f"--config_path={CONFIGS / 'act_state.yaml'}",
            f"--dataset.repo_id={a.demos.name}",
            f"--dataset.root={a.demos}",
            *common,
        ],
        act_out,
    )
    result["act"] = {"samples_per_s": mean_rate(rates, a.batch_size), "wall_s": wall}
    print(f"act on demos: {result['act']['samples_per_s']:.0f} samples/s, {wall:.0f} s", flush=True)
    base = act_out / "checkpoints" / "last" / "pretrained_model"
    frames = LeRobotDataset(a.corrective.name, root=a.corrective).num_frames
    for mode in ("dataset", "policy"):
        rates, wall = train(
            [
                f"--config_path={CONFIGS / 'act_orpa_state.yaml'}",
                f"--policy.base_policy_path={base}",
                f"--policy.base_chunk_source={mode}",
                f"--dataset.repo_id={a.corrective.name}",
                f"--dataset.root={a.corrective}",
                *common,
            ],
            a.out / f"orpa_{mode}",
        )
        row = {"samples_per_s": mean_rate(rates, a.batch_size), "wall_s": wall}
        epoch = frames // a.batch_size
        if mode == "policy" and any(step > epoch for step, _ in rates):
            row["samples_per_s_after_first_epoch"] = mean_rate(rates, a.batch_size, after=epoch)
        result[f"orpa_{mode}"] = row
        ratio = row["samples_per_s"] / result["act"]["samples_per_s"]
        print(
            f"act_orpa {mode}: {row['samples_per_s']:.0f} samples/s ({ratio:.1f}x act), {wall:.0f} s"
            + (
                f"; after the first epoch ({epoch} steps) {row['samples_per_s_after_first_epoch']:.0f} samples/s "
                f"({row['samples_per_s_after_first_epoch'] / result['act']['samples_per_s']:.1f}x act)"
                if "samples_per_s_after_first_epoch" in row
                else ""
            ),
            flush=True,
        )
    window = {"action": [i / 50 for i in range(50)]}
    result["load_s_per_sample"] = {
        "demo_with_act_window": seconds_per_sample(a.demos, window),
        "corrective_frame": seconds_per_sample(a.corrective, None),
    }
    print("loader s/sample: " + ", ".join(f"{k} {v * 1000:.2f} ms" for k, v in result["load_s_per_sample"].items()))
    (a.out / "bench_training.json").write_text(json.dumps(result, indent=2))
    print(f"wrote {a.out / 'bench_training.json'}")


if __name__ == "__main__":
    main()
