"""Evaluates every cell of Table II through lerobot-eval's own rollout code (eval_policy_all).

Per (task, method): the checkpoint is loaded once with lerobot's make_policy / make_pre_post_processors
(pretrained_path); per condition an `aloha_orpa` vector env comes from lerobot's make_env. All cells use the
same seeds, and the operator's reference plans are cached per (task, object pose, arm) in memory and under
<output_dir>/reference_cache, so each is planned once for the whole table. A shard (--shard.*) evaluates its
slice of every cell's episodes; benchmark/merge.py joins the shards' folders.

run_benchmark's stages: the output folder, the conditions and methods to run (every checkpoint read and
checked before the first cell), each method's cells (evaluated, or read back from cells.jsonl), the files.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, replace
from datetime import datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.envs import make_env, make_env_pre_post_processors
from lerobot.envs.utils import NEW_ROLLOUT_OPTION
from lerobot.policies import make_policy, make_pre_post_processors
from lerobot.scripts.lerobot_eval import eval_policy_all
from lerobot.utils.constants import OBS_IMAGES, POLICY_POSTPROCESSOR_DEFAULT_NAME, POLICY_PREPROCESSOR_DEFAULT_NAME
from lerobot.utils.random_utils import set_seed
from tqdm import tqdm

import lerobot_policy_act_orpa  # noqa: F401  (registers act_orpa, act_ik, act_olaf and aloha_orpa)
from lerobot_orpa.benchmark.config import METHODS, TIERS, BenchmarkConfig, Method
from lerobot_orpa.benchmark.report import format_table, method_label, plot_success_vs_magnitude, results_page
from lerobot_orpa.benchmark.stats import success_by_size, wilson_interval
from lerobot_orpa.envs import AlohaOrpaEnv
from lerobot_orpa.envs.failure import OBJECT_SHIFT_DIRECTIONS, FailureConfig, draw_episode
from lerobot_orpa.errors import ConfigError, OrpaError, OutputExistsError
from lerobot_orpa.policies.frozen_base import CheckpointError, check_checkpoint

IMAGE_KEY = f"{OBS_IMAGES}.top"
# What lerobot's make_pre_post_processors reads besides what check_checkpoint checks.
PROCESSOR_FILES = (f"{POLICY_PREPROCESSOR_DEFAULT_NAME}.json", f"{POLICY_POSTPROCESSOR_DEFAULT_NAME}.json")
SAVED_POLICY = "a saved policy folder (lerobot-train writes one in checkpoints/<step>/pretrained_model)"
# What an episode's record takes from the env's info on its last step: the operator's utterances (docs/env.md).
WORDS = "n_feedback"
# The format of a cells.jsonl record, in its fingerprint: a record of an older format is evaluated again.
RECORD_FORMAT = 2


class MethodCheckpointError(OrpaError, ValueError):
    """A checkpoint given as checkpoints.<key> that cannot be evaluated as that method; the message names the key,
    the file and the fix."""


@dataclass
class MethodRun:
    """One (task, method) of the table: its checkpoint folder and config, read and checked before the first cell."""

    task: str
    key: str
    method: Method
    path: str
    policy_cfg: PreTrainedConfig


def _versions() -> dict:
    out = {"python": platform.python_version()}
    for dist in ("lerobot", "torch", "mujoco", "gym-aloha", "mink", "gymnasium", "lerobot_policy_act_orpa"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = None
    try:
        out["git_commit"] = subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=Path(__file__).parent, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        out["git_commit"] = None
    return out


def _write_text(path: Path, text: str) -> None:
    """Written beside the target and moved into place: a killed run never leaves half a file."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def _write_json(path: Path, data) -> None:
    _write_text(path, json.dumps(data, indent=2))


def now() -> str:
    """The local time to the second, with its UTC offset: when a results.json was written."""
    return datetime.now().astimezone().isoformat(timespec="seconds")


def command_line() -> str:
    return shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]])


def directions_for(cfg: BenchmarkConfig, method: Method, condition: str) -> list[str]:
    words = list(cfg.directions) + (list(cfg.rotation_directions) if method.rotation else [])
    if condition == "object_shift":
        words = [w for w in words if w in OBJECT_SHIFT_DIRECTIONS]
    return words


def failure_config(cfg: BenchmarkConfig, condition: str, method: Method) -> FailureConfig:
    """The faults of one cell: the method's words (translations, plus rotations for a T+R method) and sizes."""
    return FailureConfig(
        condition=condition,
        directions=directions_for(cfg, method, condition),
        magnitude_min=cfg.magnitude_min,
        magnitude_max=cfg.magnitude_max,
        rotation_magnitude_min=cfg.rotation_magnitude_min,
        rotation_magnitude_max=cfg.rotation_magnitude_max,
        arm=cfg.arm,
        seed=cfg.failure_seed,
    )


def env_config(cfg: BenchmarkConfig, task: str, condition: str, method: Method, image_hw, cache_dir: Path):
    failure = failure_config(cfg, condition, method)
    mode = method.operator_mode(cfg.operator.mode)
    height, width = image_hw or (cfg.video_height, cfg.video_width)
    return AlohaOrpaEnv(
        task=task,
        obs_type=TIERS[cfg.tier],
        episode_length=cfg.episode_length,
        observation_height=height,
        observation_width=width,
        render_mode="rgb_array" if (cfg.max_episodes_rendered or cfg.tier == "vision") else None,
        failure=failure,
        operator=replace(cfg.operator, mode=mode),
        reference_cache_dir=str(cache_dir),
    )


def read_method_config(path: str, key: str, method: Method) -> PreTrainedConfig:
    """The checkpoint's config, refused with its path when the folder is missing, a file is missing, truncated or
    unreadable, or the policy is of the wrong type or feedback mode. The one check of the checkpoint on the
    benchmark's load path: run for every checkpoint before the first cell, so a typo costs no evaluation."""
    folder = Path(path)
    if not folder.is_dir():
        raise MethodCheckpointError(f"checkpoints.{key}={path} is no folder; give {SAVED_POLICY}")
    try:
        check_checkpoint(folder, f"save the policy again, or point checkpoints.{key} at {SAVED_POLICY}")
    except CheckpointError as e:
        raise MethodCheckpointError(f"checkpoints.{key}={path}: {e}") from e
    missing = [name for name in PROCESSOR_FILES if not (folder / name).is_file()]
    if missing:
        raise MethodCheckpointError(f"checkpoints.{key}={path} lacks {missing}; give {SAVED_POLICY}")
    try:
        policy_cfg = PreTrainedConfig.from_pretrained(path)
    except Exception as e:  # an unknown type, a field draccus cannot decode
        raise MethodCheckpointError(
            f"checkpoints.{key}: {folder / 'config.json'} is not a readable policy config ({type(e).__name__}: "
            f"{e}); save the policy again or point checkpoints.{key} at another folder"
        ) from e
    if policy_cfg.type not in method.policy_types:
        raise MethodCheckpointError(
            f"checkpoints.{key}={path} is a {policy_cfg.type!r} policy; {key} needs {method.policy_types}"
        )
    mode = getattr(policy_cfg, "feedback_mode", None)
    if method.checks_feedback_mode and mode not in (method.feedback, "both"):
        raise MethodCheckpointError(
            f"checkpoints.{key}={path} reads feedback_mode={mode!r}; {key} gives {method.feedback} feedback"
        )
    return policy_cfg


def load_method(path: str, policy_cfg: PreTrainedConfig, device: str, env_cfg):
    """The checkpoint as lerobot-eval loads it (make_policy, make_pre_post_processors), from the config that
    read_method_config read and checked."""
    policy_cfg.pretrained_path = Path(path)
    policy_cfg.device = device
    policy = make_policy(cfg=policy_cfg, env_cfg=env_cfg)
    policy.eval()
    pre, post = make_pre_post_processors(
        policy_cfg=policy_cfg,
        pretrained_path=path,
        preprocessor_overrides={"device_processor": {"device": device}},
    )
    return policy, pre, post


def _image_hw(policy_cfg) -> tuple[int, int] | None:
    feature = policy_cfg.input_features.get(IMAGE_KEY)
    return tuple(feature.shape[1:]) if feature is not None else None


class FinalInfo:
    """Per episode that lerobot-eval rolls out on a vector env, its info[key] on the step that ended it.

    Episodes come in lerobot-eval's order: rollout by rollout (each starts with a reset carrying
    NEW_ROLLOUT_OPTION), sub-env by sub-env. The env's step and reset are wrapped on the instance rather than by a
    gymnasium VectorWrapper: eval_policy renders only the needed sub-envs of a SyncVectorEnv, and every sub-env
    of any other type (a frame costs about ten physics steps)."""

    def __init__(self, vec: gym.vector.VectorEnv, key: str):
        self.key = key
        self._rollouts: list[list] = []
        self._ended = np.zeros(vec.num_envs, dtype=bool)
        self._reset, self._step = vec.reset, vec.step
        vec.reset, vec.step = self.reset, self.step

    def reset(self, *, seed=None, options=None):
        obs, info = self._reset(seed=seed, options=options)
        if (options or {}).get(NEW_ROLLOUT_OPTION):
            self._rollouts.append([int(v) for v in info[self.key]])
            self._ended[:] = False
        return obs, info

    def step(self, actions):
        obs, reward, terminated, truncated, info = self._step(actions)
        # Under SAME_STEP autoreset the ending step's own info is in final_info (the top level is the reset's).
        final = info.get("final_info", {})
        ending = final.get(f"_{self.key}", np.zeros_like(self._ended))
        for i in np.flatnonzero(~self._ended):
            self._rollouts[-1][i] = int(final[self.key][i] if ending[i] else info[self.key][i])
        self._ended |= np.asarray(terminated) | np.asarray(truncated)
        return obs, reward, terminated, truncated, info

    def episodes(self, n: int) -> list:
        """The first n episodes' values (the last rollout may hold more sub-envs than episodes asked for)."""
        return [v for rollout in self._rollouts for v in rollout][:n]


def evaluate_cell(
    cfg, task, condition, key, policy, pre, post, env_cfg, videos_dir: Path, episodes: range
) -> tuple[dict, float]:
    """The cell's episodes (seeds cfg.seed + episodes) through lerobot-eval's eval_policy_all: its per-episode
    metrics (with the operator's utterances per episode, `n_feedback`), seconds. The vector env is the
    unsharded run's size, so a shard's batches are the unsharded run's batches (episodes starts on a batch),
    seed for seed and sub-env for sub-env."""
    rendered = max(0, min(episodes.stop, cfg.max_episodes_rendered) - episodes.start)  # the cell's first ones
    set_seed(cfg.seed)
    envs = make_env(env_cfg, n_envs=min(cfg.batch_size, cfg.n_episodes), use_async_envs=cfg.use_async_envs)
    words = FinalInfo(envs[env_cfg.type][0], WORDS)
    env_pre, env_post = make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=policy.config)
    start = time.perf_counter()
    with torch.no_grad():
        info = eval_policy_all(
            envs=envs,
            policy=policy,
            env_preprocessor=env_pre,
            env_postprocessor=env_post,
            preprocessor=pre,
            postprocessor=post,
            n_episodes=len(episodes),
            max_episodes_rendered=rendered,
            videos_dir=videos_dir if rendered else None,
            start_seed=cfg.seed + episodes.start,
        )
    metrics = info["per_task"][0]["metrics"]
    metrics[WORDS] = words.episodes(len(episodes))
    if not len(metrics["successes"]) == len(metrics[WORDS]) == len(episodes):
        raise RuntimeError(
            f"eval_policy_all returned {len(metrics['successes'])} episodes ({len(metrics[WORDS])} with their "
            f"utterances) of {len(episodes)} for {task}/{condition}/{key}"
        )
    return metrics, time.perf_counter() - start


def outcome(successes: list[bool], first_seed: int) -> dict:
    """The counted part of a row: n, successes, rate, Wilson interval, seeds [first, last]."""
    n, k = len(successes), int(sum(successes))
    lo, hi = wilson_interval(k, n)
    return {
        "n_episodes": n,
        "n_success": k,
        "success_rate": k / n,
        "ci95": [lo, hi],
        "seeds": [first_seed, first_seed + n - 1],
    }


def size_ranges(config: dict) -> dict[str, tuple[float, float]]:
    """A benchmark config's (asdict, or run.json's) fault sizes per unit: metres for translation words, radians
    for rotation words."""
    return {
        "m": (config["magnitude_min"], config["magnitude_max"]),
        "rad": (config["rotation_magnitude_min"], config["rotation_magnitude_max"]),
    }


def cell_counts(episodes: list[dict], ranges: dict[str, tuple[float, float]], n_bins: int) -> dict:
    """What a row counts from its episodes (in seed order): the outcome, the operator's mean utterances per
    episode (a person's effort), and under a failure the success per bin of the fault's size, per kind of word."""
    counts = {
        **outcome([e["success"] for e in episodes], episodes[0]["seed"]),
        "words_per_episode": sum(e[WORDS] for e in episodes) / len(episodes),
    }
    if episodes[0]["condition"] != "none":
        counts["by_size"] = success_by_size(episodes, ranges, n_bins)
    return counts


def _cell_row(task, method: Method, condition, cfg) -> dict:
    """A row's settings; cell_counts adds what its episodes count."""
    magnitude = [0.0, 0.0] if condition == "none" else [cfg.magnitude_min, cfg.magnitude_max]
    row = {
        "task": task,
        "method": method.name,
        "feedback": method.feedback,
        "data_type": method.data_type,
        "operator": method.operator_mode(cfg.operator.mode),
        "condition": condition,
        "magnitude": magnitude,
        "tier": cfg.tier,
    }
    if method.rotation and condition != "none":
        row["rotation_magnitude"] = [cfg.rotation_magnitude_min, cfg.rotation_magnitude_max]
    return row


def _cell_episodes(
    run: MethodRun,
    condition: str,
    label: str,
    failure: FailureConfig,
    metrics: dict,
    successes: list[bool],
    first_seed: int,
) -> list[dict]:
    """One record per episode, with the fault it drew (the same draw the env made from its seed) and the
    operator's utterances in it."""
    episodes = []
    for i, success in enumerate(successes):
        ep = draw_episode(failure, run.task, first_seed + i)
        episodes.append(
            {
                "task": run.task,
                "method": run.key,
                "label": label,
                "condition": condition,
                "seed": first_seed + i,
                "success": success,
                "sum_reward": metrics["sum_rewards"][i],
                "max_reward": metrics["max_rewards"][i],
                "direction": ep.fault.word,
                "unit": ep.fault.unit,
                "magnitude": ep.fault.size if condition != "none" else 0.0,
                "arm": ep.fault.arm,
                WORDS: metrics[WORDS][i],
            }
        )
    return episodes


def _done_cells(path: Path) -> dict[str, dict]:
    """Cells finished by an earlier (killed) run into this folder, by fingerprint. A torn last line (a kill
    mid-write) is dropped from the file too, so the next record starts on a line of its own."""
    done, whole = {}, []
    if path.exists():
        text = path.read_text()
        for line in text.splitlines():
            try:
                cell = json.loads(line)
                done[cell["fingerprint"]] = cell
                whole.append(line)
            except (json.JSONDecodeError, KeyError, TypeError):
                continue
        kept = "".join(line + "\n" for line in whole)
        if kept != text:
            _write_text(path, kept)
    return done


def _append_cell(path: Path, record: dict) -> None:
    """One whole line per finished cell, on disk before the next cell starts."""
    with path.open("a") as f:
        f.write(json.dumps(record) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _checkpoint_digest(path: str) -> str:
    """sha1 of every file in a saved policy folder: a checkpoint retrained into the same folder is another
    policy (an act_orpa folder holds its frozen base's weights too)."""
    root = Path(path)
    files = {}
    for file in sorted(p for p in root.rglob("*") if p.is_file()):
        with open(file, "rb") as f:
            files[str(file.relative_to(root))] = hashlib.file_digest(f, "sha1").hexdigest()
    return hashlib.sha1(json.dumps(files, sort_keys=True).encode()).hexdigest()


def _fingerprint(cfg: BenchmarkConfig, path: str, digest: str, env_cfg, episodes: range | None = None) -> str:
    """What a cell's result depends on: rerunning with any of it changed evaluates the cell again. Not where the
    plans are cached (the output folder), so a merge of shards can name the unsharded cell; a shard's part of
    a cell (episodes) is another result."""
    env = {k: v for k, v in asdict(env_cfg).items() if k not in ("features", "reference_cache_dir")}
    spec = {
        "checkpoint": str(Path(path).resolve()),
        "weights": digest,
        "n_episodes": cfg.n_episodes,
        "seed": cfg.seed,
        "batch_size": cfg.batch_size,
        "env": env,
        "record": RECORD_FORMAT,
    }
    if episodes is not None:
        spec["episodes"] = [episodes.start, episodes.stop]
    return hashlib.sha1(json.dumps(spec, sort_keys=True, default=str).encode()).hexdigest()


def _output_dir(cfg: BenchmarkConfig) -> Path:
    """The run's folder, made; refused when a finished run is there (an unfinished one is resumed)."""
    out = Path(cfg.output_dir or f"outputs/benchmark/{datetime.now():%Y-%m-%d_%H-%M-%S}")
    if (out / "results.json").exists():
        raise OutputExistsError(f"--output_dir={out} already holds a results.json; give a new folder or remove it")
    out.mkdir(parents=True, exist_ok=True)
    return out


def _conditions(cfg: BenchmarkConfig) -> tuple[list[str], list[tuple[str, str, str]]]:
    """The columns run (`none` first) and those left out, as (task, condition, why)."""
    vision = cfg.tier == "vision"
    conditions = ["none"] + [c for c in cfg.conditions if not (vision and c == "perception_offset")]
    skipped = []
    if vision and "perception_offset" in cfg.conditions:
        skipped.append(("all tasks", "perception_offset", "state tier only, see docs/env.md"))
    return conditions, skipped


def _methods(cfg: BenchmarkConfig) -> tuple[list[MethodRun], list[tuple[str, str, str]]]:
    """The (task, method) pairs with a checkpoint, each read and checked, and those without, as (task, key, why)."""
    runs, skipped = [], []
    for t in cfg.tasks:
        for key, method in METHODS.items():
            path = t.checkpoints.get(key)
            if path:
                runs.append(MethodRun(t.task, key, method, path, read_method_config(path, key, method)))
            else:
                skipped.append((t.task, key, "no checkpoint given"))
    return runs, skipped


def _evaluate(
    cfg: BenchmarkConfig, run: MethodRun, condition: str, policy, pre, post, env_cfg, part: range, out: Path
) -> dict:
    """One cell evaluated: its row, its episodes and its timing."""
    videos = out / "videos" / run.task / condition / run.key
    metrics, seconds = evaluate_cell(cfg, run.task, condition, run.key, policy, pre, post, env_cfg, videos, part)
    successes = [bool(s) for s in metrics["successes"]]
    first_seed = cfg.seed + part.start
    row = _cell_row(run.task, run.method, condition, cfg)
    episodes = _cell_episodes(run, condition, method_label(row), env_cfg.failure, metrics, successes, first_seed)
    row.update(cell_counts(episodes, size_ranges(asdict(cfg)), cfg.magnitude_bins))
    timing = {
        "task": run.task,
        "method": run.key,
        "condition": condition,
        "seconds": seconds,
        "seconds_per_episode": seconds / len(part),
    }
    return {"row": row, "episodes": episodes, "timing": timing}


def _method_cells(
    cfg: BenchmarkConfig,
    run: MethodRun,
    conditions: list[str],
    part: range,
    out: Path,
    done: dict[str, dict],
    progress: tqdm,
) -> list[tuple[str, dict]]:
    """The method's cells, one per condition, as (the unsharded cell's fingerprint, its record): read back when an
    earlier run into this folder finished it, else evaluated and appended to cells.jsonl. The policy is loaded
    once for them all."""
    cache = out / "reference_cache"
    probe = env_config(cfg, run.task, "none", run.method, None, cache)
    policy, pre, post = load_method(run.path, run.policy_cfg, cfg.device, probe)
    digest = _checkpoint_digest(run.path)
    cells = []
    for condition in conditions:
        progress.set_postfix_str(f"{run.task} {run.key} {condition}")
        env_cfg = env_config(cfg, run.task, condition, run.method, _image_hw(run.policy_cfg), cache)
        cell_id = _fingerprint(cfg, run.path, digest, env_cfg)
        fingerprint = _fingerprint(cfg, run.path, digest, env_cfg, part) if cfg.shard.sharded else cell_id
        record = done.get(fingerprint)
        if record is None:
            record = {
                "fingerprint": fingerprint,
                **_evaluate(cfg, run, condition, policy, pre, post, env_cfg, part, out),
            }
            _append_cell(out / "cells.jsonl", record)
        cells.append((cell_id, record))
        progress.update()
    return cells


def _write_results(
    cfg: BenchmarkConfig, out: Path, cells: list[tuple[str, dict]], skipped: list[tuple[str, str, str]], part: range
) -> None:
    """The table (printed too), the plot, episodes.json, run.json, results.md (report.results_page), and
    results.json last (a finished run)."""
    ranges = size_ranges(asdict(cfg))
    # Counted again: a resumed cell's bins are those of this run's --magnitude_bins (not in the fingerprint).
    rows = [{**record["row"], **cell_counts(record["episodes"], ranges, cfg.magnitude_bins)} for _, record in cells]
    episodes = [e for _, record in cells for e in record["episodes"]]
    timing = [record["timing"] for _, record in cells]
    table = format_table(rows, skipped)
    print(table)
    binned = plot_success_vs_magnitude(episodes, ranges, cfg.magnitude_bins, out / "success_vs_magnitude.png")
    (out / "table.txt").write_text(table + "\n")
    _write_json(out / "episodes.json", episodes)
    _write_json(
        out / "run.json",
        {
            "config": asdict(cfg),
            "skipped": [{"task": t, "method": m, "reason": why} for t, m, why in skipped],
            "timing": timing,
            "total_seconds": sum(t["seconds"] for t in timing),
            "by_magnitude": binned,
        },
    )
    results = {"rows": rows, "command": command_line(), "versions": _versions(), "date": now()}
    if cfg.shard.sharded:  # what a merge needs: where this part lies, and each cell's unsharded fingerprint
        results["shard"] = {
            **asdict(cfg.shard),
            "episodes": [part.start, part.stop],
            "cells": [cell_id for cell_id, _ in cells],
        }
    _write_text(out / "results.md", results_page(results, asdict(cfg), table + "\n"))
    _write_json(out / "results.json", results)
    print(f"results: {out / 'results.json'}  plot: {out / 'success_vs_magnitude.png'}")


def run_benchmark(cfg: BenchmarkConfig) -> Path:
    """Every cell of cfg into its output folder (resuming the cells an earlier run there finished); the folder."""
    if not cfg.tasks:  # a config without tasks is valid (the shared settings), but there is nothing to run
        raise ConfigError(
            "--tasks is empty; give e.g. tasks: [{task: AlohaTransferCube-v0, checkpoints: {act: <folder>}}] "
            "in --config_path"
        )
    out = _output_dir(cfg)
    torch.set_num_threads(max(1, cfg.num_threads))
    conditions, skipped = _conditions(cfg)
    runs, no_checkpoint = _methods(cfg)
    part = cfg.episodes()
    done = _done_cells(out / "cells.jsonl")
    cells = []
    with tqdm(total=len(runs) * len(conditions), desc="benchmark cells", unit="cell") as progress:
        for run in runs:
            cells += _method_cells(cfg, run, conditions, part, out, done, progress)
    _write_results(cfg, out, cells, skipped + no_checkpoint, part)
    return out
