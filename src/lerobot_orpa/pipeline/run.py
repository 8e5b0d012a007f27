"""Run the stages in order: skip the complete ones, run the others as subprocesses, log and mark each success.

`pipeline` is lerobot-orpa-pipeline: the config resolved, the stages built and run, the benchmark's results shown."""

from __future__ import annotations

import json
import os
import select
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

from lerobot_orpa.errors import ConfigError, OrpaError
from lerobot_orpa.pipeline.config import PipelineConfig, resolve
from lerobot_orpa.pipeline.stages import Stage, build

MARKERS = ".pipeline"  # <output_dir>/.pipeline/<stage>.json: written only after a stage succeeded


class StageError(OrpaError, RuntimeError):
    """A stage failed or its output cannot be used; the message names the stage, its log and the fix."""


def pipeline(cfg: PipelineConfig) -> dict[str, str]:
    """The whole pipeline for cfg (sizes left unset take the preset's); returns stage name -> "ran" | "skipped"."""
    _check_given(cfg)
    cfg = resolve(cfg)
    print(f"ORPA pipeline: {cfg.task}, {cfg.tier} tier{' (quick)' if cfg.quick else ''} -> {cfg.out}", flush=True)
    done = run_pipeline(cfg, build(cfg))
    if "benchmark" in done:
        report(cfg.out / "benchmark", print_table=done["benchmark"] == "skipped")
    return done


def _check_given(cfg: PipelineConfig) -> None:
    """The folders given instead of a stage's output exist, before any stage runs (a typo in --act.path must
    not wait for the demos to be recorded)."""
    for flag, given in (
        ("demos.root", cfg.demos.root),
        ("act.path", cfg.act.path),
        ("corrective.root", cfg.corrective.root),
    ):
        if given and not Path(given).exists():
            raise ConfigError(f"--{flag}={given} does not exist; give an existing folder or leave it unset")


def report(bench: Path, print_table: bool) -> None:
    """The benchmark's table (when it was not just printed), the results' paths and one video per method."""
    table = bench / "table.txt"
    if print_table and table.is_file():
        print("\n" + table.read_text(), end="")
    print(f"\nresults: {bench / 'results.json'}")
    for plot in sorted(bench.glob("*.png")):
        print(f"plot:    {plot}")
    # videos/<task>/<condition>/<method>/...: a failure condition's first episode of each method
    for method in sorted(p for p in bench.glob("videos/*/*/*") if p.parent.name != "none"):
        video = next(iter(sorted(method.rglob("*.mp4"))), None)
        if video is not None:
            print(f"video:   {video}")


def run_pipeline(cfg: PipelineConfig, stages: list[Stage]) -> dict[str, str]:
    """Run (or skip) every stage up to cfg.stop_after; returns stage name -> "ran" | "skipped"."""
    names = [s.name for s in stages]
    if cfg.stop_after is not None and cfg.stop_after not in names:
        raise ConfigError(f"--stop_after={cfg.stop_after!r} is no stage; use one of {names}")
    if cfg.stop_after is not None:
        stages = stages[: names.index(cfg.stop_after) + 1]
    out = cfg.out
    (out / "logs").mkdir(parents=True, exist_ok=True)
    (out / MARKERS).mkdir(exist_ok=True)
    done = {}
    for i, stage in enumerate(stages, 1):
        head = f"[{i}/{len(stages)}] {stage.name}"
        problem = stage.problem()
        if problem is None:
            origin = "" if (out / MARKERS / f"{stage.name}.json").exists() else ", made outside the pipeline"
            print(f"{head}: complete{origin}, skipped ({stage.output})", flush=True)
            done[stage.name] = "skipped"
            continue
        if stage.command is None:
            raise StageError(f"{stage.name}: the output you gave cannot be used: {problem}")
        if stage.final is not None and stage.final.exists():
            raise StageError(
                f"{stage.name}: {stage.final} exists but is not complete ({problem}); remove it to rebuild it, "
                "or point the pipeline elsewhere (--output_dir, or the stage's own path flag)"
            )
        _run(stage, head, out)
        problem = stage.problem()
        if problem is not None:
            raise StageError(f"{stage.name}: the command succeeded but its output is not complete: {problem}")
        done[stage.name] = "ran"
    return done


def _run(stage: Stage, head: str, out: Path) -> None:
    command = [str(c) for c in stage.command()]
    log = out / "logs" / f"{stage.name}.log"
    print(f"{head}: {shlex.join(command)}\n{' ' * len(head)}  log: {log}", flush=True)
    if stage.staging is not None and stage.staging.exists():
        shutil.rmtree(stage.staging)  # a killed earlier try; nothing else writes there
    start = time.perf_counter()
    env = {**os.environ, "HF_HUB_OFFLINE": os.environ.get("HF_HUB_OFFLINE", "1")}
    env.setdefault("MUJOCO_GL", "egl")
    env.setdefault("WANDB_MODE", "disabled")
    # Small CPU models: one torch thread beside one loader worker beats two threads on 2 cores
    # (configs/policy/act_state.yaml); a user's own setting wins.
    env.setdefault("OMP_NUM_THREADS", "1")
    with open(log, "wb") as f:
        proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
        try:
            _tee(proc, f)
            rc = proc.wait()
        except BaseException:
            proc.kill()
            proc.wait()
            raise
    seconds = time.perf_counter() - start
    if rc != 0:
        raise StageError(f"{stage.name} failed (exit {rc}) after {seconds:.0f} s; see {log}")
    if stage.staging is not None:
        stage.staging.rename(stage.final)
    marker = {
        "stage": stage.name,
        "command": command,
        "seconds": round(seconds, 1),
        "output": str(stage.output),
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    (out / MARKERS / f"{stage.name}.json").write_text(json.dumps(marker, indent=2))
    print(f"{head}: done in {seconds:.0f} s", flush=True)


def _tee(proc: subprocess.Popen, log) -> None:
    """Copy the CLI's output to stdout and its log as it comes (its progress bars show live), until it has
    exited: a process it left behind holding the pipe open (a stray worker) must not stall the pipeline."""
    fd = proc.stdout.fileno()
    while True:
        if select.select([fd], [], [], 1.0)[0]:
            chunk = os.read(fd, 65536)
            if not chunk:
                return
            sys.stdout.buffer.write(chunk)
            sys.stdout.buffer.flush()
            log.write(chunk)
        elif proc.poll() is not None:
            return
