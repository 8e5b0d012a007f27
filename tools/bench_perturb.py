"""Corrective-data speed: episodes/s of lerobot-orpa-perturb and where its time goes (IK / physics / writing).

Each `--src` (a folder holding the lerobot_orpa package, e.g. an older checkout's src/) is measured in its
own process, one after the other, so two versions can be compared side by side on one noisy machine;
without `--src` the installed package is measured.

    MUJOCO_GL=egl HF_HUB_OFFLINE=1 python tools/bench_perturb.py --source_root=<demos> \
        --out=/tmp/bench_perturb --mode=resim --num_workers=2 --src=/tmp/old/src --src=src

The flags come from configs/perturb/transfer_state.yaml (state tier, --images=false). For each version:
1. episodes/s with --num_workers as perturb prints it (from dataset creation to finalize), the median of
   --repeat runs taken in turn with the other versions, the wall time of the whole perturb() call (the
   source's loading included) and its CPU time an episode, workers included (what other users' load on the
   machine changes least);
2. the time split, one run in the main process (--num_workers=0) with timers around
   AlohaKinematics.offset_trajectory (IK), AlohaSim's reset/step/qpos/env_state (physics) and the writer
   (write_episode and the dataset's finalize); `other` is the rest of that run (job set-up, records).
"""

import argparse
import functools
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import time
from contextlib import redirect_stdout
from io import StringIO
from pathlib import Path

import yaml

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "perturb" / "transfer_state.yaml"


def _config(args, root: Path, num_workers: int):
    from lerobot_orpa.data.generate import PerturbConfig, SourceConfig

    values = yaml.safe_load(CONFIG.read_text())
    values.update(mode=args.mode, num_workers=num_workers, images=False, overwrite=True)
    if args.mode == "kinematic":
        values["action_only_fraction"] = 0.0  # every kinematic episode is action-only already
    if args.episodes_per_demo is not None:
        values["episodes_per_demo"] = args.episodes_per_demo
    return PerturbConfig(
        source=SourceConfig(args.source_repo_id, args.source_root), repo_id="local/bench", root=str(root), **values
    )


def _timed(owner, name: str, totals: dict, key: str, depth: dict) -> None:
    """Adds the time of owner.name's calls to totals[key]; a call inside another timed one of the same key
    counts once."""
    original = getattr(owner, name)

    @functools.wraps(original)
    def wrapper(*a, **kw):
        depth[key] += 1
        start = time.perf_counter()
        try:
            return original(*a, **kw)
        finally:
            depth[key] -= 1
            if not depth[key]:
                totals[key] += time.perf_counter() - start

    setattr(owner, name, wrapper)


def _cpu_s() -> float:
    """CPU seconds of this process and its finished children (the workers, once perturb has joined them)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _perturb(cfg) -> tuple[float, float, int, float]:
    """(episodes/s as perturb prints it, wall s of the call, episodes, CPU s of the call)."""
    from lerobot_orpa.data.generate import perturb

    out = StringIO()
    start, cpu = time.perf_counter(), _cpu_s()
    with redirect_stdout(out):
        perturb(cfg)
    wall, cpu = time.perf_counter() - start, _cpu_s() - cpu
    match = re.search(r"wrote (\d+) corrective episodes .* \(([\d.]+) episodes/s\)", out.getvalue())
    return float(match.group(2)), wall, int(match.group(1)), cpu


def throughput(args) -> dict:
    """perturb with --num_workers, as the CLI runs it."""
    rate, wall, n, cpu = _perturb(_config(args, Path(args.out) / f"v{args.index}" / "throughput", args.num_workers))
    return {"episodes": n, "episodes_per_s": rate, "wall_s": wall, "cpu_s": cpu}


def split(args) -> dict:
    """perturb in this process (--num_workers=0) with timers around IK, physics and writing."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    import lerobot_orpa.data.generate as perturb_script
    from lerobot_orpa.kinematics import AlohaKinematics
    from lerobot_orpa.sim import AlohaSim

    totals = dict.fromkeys(("ik", "physics", "writing"), 0.0)
    depth = dict.fromkeys(totals, 0)
    _timed(AlohaKinematics, "offset_trajectory", totals, "ik", depth)
    for name in ("reset", "step", "qpos", "env_state"):
        _timed(AlohaSim, name, totals, "physics", depth)
    _timed(perturb_script, "write_episode", totals, "writing", depth)
    _timed(LeRobotDataset, "finalize", totals, "writing", depth)
    create, began = LeRobotDataset.create, []

    def create_timed(*a, **kw):  # perturb's own timer starts here, after the source is read
        began.append(time.perf_counter())
        return create(*a, **kw)

    LeRobotDataset.create = create_timed
    rate, _, n, _ = _perturb(_config(args, Path(args.out) / f"v{args.index}" / "split", 0))
    per_episode = {k: v / n for k, v in totals.items()}
    per_episode["other"] = (time.perf_counter() - began[0]) / n - sum(per_episode.values())
    return {"episodes_per_s": rate, "s_per_episode": per_episode}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source_root", required=True, help="demo LeRobotDataset (lerobot-orpa-sim-record)")
    ap.add_argument("--source_repo_id", default="local/demos")
    ap.add_argument("--out", required=True, help="scratch folder; its v*/ subfolders are overwritten")
    ap.add_argument("--mode", default="resim", choices=("resim", "kinematic"))
    ap.add_argument("--num_workers", type=int, default=2)
    ap.add_argument("--episodes_per_demo", type=int, default=None, help="default: the config's")
    ap.add_argument("--repeat", type=int, default=1, help="throughput runs a version, interleaved; the median")
    ap.add_argument("--src", action="append", default=[], help="a lerobot_orpa source folder to measure")
    ap.add_argument("--child", choices=("throughput", "split"), help=argparse.SUPPRESS)
    ap.add_argument("--index", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps((throughput if args.child == "throughput" else split)(args)))
        return
    argv, skip = [], False
    for a in sys.argv[1:]:
        if not skip and not a.startswith("--src"):
            argv.append(a)
        skip = a == "--src"
    versions = args.src or [None]

    def child(what: str, i: int) -> dict:
        env = dict(os.environ)
        if versions[i] is not None:
            env["PYTHONPATH"] = os.pathsep.join([str(Path(versions[i]).resolve()), env.get("PYTHONPATH", "")])
        run = subprocess.run(
            [sys.executable, __file__, *argv, "--child", what, "--index", str(i)],
            env=env,
            check=True,
            capture_output=True,
            text=True,
        )
        return json.loads(run.stdout.strip().splitlines()[-1])

    rates, walls, cpus, episodes = [[] for _ in versions], [[] for _ in versions], [[] for _ in versions], 0
    for _ in range(args.repeat):
        for i in range(len(versions)):
            r = child("throughput", i)
            rates[i].append(r["episodes_per_s"])
            walls[i].append(r["wall_s"])
            cpus[i].append(r["cpu_s"] / r["episodes"])
            episodes = r["episodes"]
    for i, src in enumerate(versions):
        s = child("split", i)
        t = s["s_per_episode"]
        print(
            f"{src or 'installed'} ({args.mode}, {episodes} episodes): "
            f"{statistics.median(rates[i]):.2f} episodes/s with --num_workers={args.num_workers} "
            f"(runs: {', '.join(f'{x:.2f}' for x in rates[i])}; perturb() call {statistics.median(walls[i]):.1f} s, "
            f"{statistics.median(cpus[i]) * 1e3:.0f} ms CPU an episode, workers included); "
            f"in-process {s['episodes_per_s']:.2f} episodes/s, per episode IK {t['ik'] * 1e3:.0f} ms, "
            f"physics {t['physics'] * 1e3:.0f} ms, writing {t['writing'] * 1e3:.0f} ms, "
            f"other {t['other'] * 1e3:.0f} ms",
            flush=True,
        )


if __name__ == "__main__":
    main()
