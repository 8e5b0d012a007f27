"""The pipeline's stages: for each, the real CLI it runs, where its output lands and when that output is complete.

One function per stage (or per group of alike stages) builds its Stage from the resolved config; the paths a
stage reads from an earlier one come from the same small helpers that the earlier stage writes to.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch
from lerobot.utils.constants import OBS_IMAGES, OBS_STATE

from lerobot_orpa import configs
from lerobot_orpa.benchmark.config import BenchmarkConfig as TableConfig
from lerobot_orpa.core.feedback import ROTATIONS, TRANSLATIONS
from lerobot_orpa.envs.failure import OBJECT_SHIFT_DIRECTIONS
from lerobot_orpa.pipeline.checks import checkpoint_problem, dataset_problem, results_problem
from lerobot_orpa.pipeline.config import ERROR_KINDS, PipelineConfig, config_file

PRETRAINED = Path("checkpoints") / "last" / "pretrained_model"


@dataclass
class Stage:
    """One step of the pipeline.

    output: what later stages read. problem(): None when output is complete (the stage is then skipped).
    command(): the CLI to run (built late: it may read an earlier stage's output); None for an output
    the user supplied, which is never rebuilt. staging: where the CLI writes when it does not stage its
    own output (lerobot-train); moved to `final` only after the CLI succeeded.
    """

    name: str
    output: Path
    problem: Callable[[], str | None]
    command: Callable[[], list[str]] | None
    staging: Path | None = None
    final: Path | None = None


def cli(name: str) -> str:
    """A console script of this environment (the venv the pipeline runs in), else the one on PATH."""
    local = Path(sys.executable).parent / name
    return str(local) if local.exists() else name


def _flags(**kwargs) -> list[str]:
    return [f"--{k}={_value(v)}" for k, v in kwargs.items() if v is not None]


def _value(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, list | tuple):
        return "[" + ",".join(map(str, v)) + "]"
    return str(v)


def build(cfg: PipelineConfig) -> list[Stage]:
    """The stages in order, for a config whose sizes are resolved (config.resolve)."""
    return [
        _demos_stage(cfg),
        _act_stage(cfg),
        *_corrective_stages(cfg),
        *_orpa_stages(cfg),
        *_act_ik_stages(cfg),
        *_act_olaf_stages(cfg),
        _benchmark_stage(cfg),
    ]


def _demos(cfg: PipelineConfig) -> tuple[Path, str]:
    """The demos' root and repo id: the dataset given (--demos.root), else <output_dir>/demos."""
    root = Path(cfg.demos.root) if cfg.demos.root else cfg.out / "demos"
    return root, cfg.demos.repo_id or f"local/orpa_{cfg.short}_demos"


def _corrective(cfg: PipelineConfig, rotation: bool = False) -> tuple[Path, str]:
    """A corrective dataset's root and repo id: the translation one (given, or <output_dir>/corrective), or the
    one with the rotation words too."""
    if rotation:
        return cfg.out / "corrective_rot", f"local/orpa_{cfg.short}_corrective_rot"
    root = Path(cfg.corrective.root) if cfg.corrective.root else cfg.out / "corrective"
    return root, cfg.corrective.repo_id or f"local/orpa_{cfg.short}_corrective"


def _act_checkpoint(cfg: PipelineConfig) -> Path:
    return Path(cfg.act.path) if cfg.act.path else cfg.out / "act" / PRETRAINED


def _orpa_runs(cfg: PipelineConfig) -> list[tuple[str, str, bool]]:
    """(stage, feedback mode, trained on the rotation data): one ORPA per row of Table II."""
    runs = [(f"orpa_{mode}", mode, False) for mode in cfg.orpa.feedback_modes]
    if cfg.orpa.rotation:
        runs.append(("orpa_rot_discrete", "discrete", True))
    return runs


def _act_ik_dir(cfg: PipelineConfig, mode: str) -> Path:
    return cfg.out / f"act_ik_{mode}"


def _act_olaf_dir(cfg: PipelineConfig) -> Path:
    return cfg.out / "act_olaf"


def _checkpoints(cfg: PipelineConfig) -> dict[str, Path]:
    """lerobot-orpa-benchmark's `checkpoints:` (method key -> folder): what the training stages make."""
    orpa = {name: cfg.out / name / PRETRAINED for name, _, _ in _orpa_runs(cfg)}
    return {
        "act": _act_checkpoint(cfg),
        **orpa,
        **({"orpa_spoken": orpa["orpa_discrete"]} if "orpa_discrete" in orpa else {}),  # heard as phrases
        **{f"ik_{mode}": _act_ik_dir(cfg, mode) for mode in cfg.act_ik.feedback_modes},
        **({"olaf": _act_olaf_dir(cfg)} if cfg.olaf else {}),
    }


def _demos_stage(cfg: PipelineConfig) -> Stage:
    """lerobot-orpa-sim-record's scripted demos (with the top camera on the vision tier)."""
    root, repo_id = _demos(cfg)
    height, width = cfg.sizes.image_size
    vision = cfg.tier == "vision"
    images = ["--images=true", "--cameras=[top]", f"--height={height}", f"--width={width}"] if vision else []
    return Stage(
        "demos",
        root,
        lambda: dataset_problem(root, repo_id),
        None
        if cfg.demos.root
        else lambda: [
            cli("lerobot-orpa-sim-record"),
            *_flags(
                task=cfg.task,
                repo_id=repo_id,
                root=root,
                num_episodes=cfg.demos.num_episodes,
                seed=cfg.demos.seed,
                num_workers=cfg.demos.num_workers,
            ),
            *images,
            *cfg.demos.args,
        ],
    )


def _act_stage(cfg: PipelineConfig) -> Stage:
    """The base ACT, lerobot-train on the demos (or the checkpoint given, never retrained)."""
    demos_root, demos_id = _demos(cfg)
    s = cfg.sizes
    return _train(
        "act",
        cfg.out / "act",
        _act_checkpoint(cfg),
        cfg.act.steps,
        given=cfg.act.path is not None,
        args=lambda staging: [
            cli("lerobot-train"),
            f"--config_path={config_file(cfg.act.config_path, f'configs/policy/act_{cfg.tier}.yaml')}",
            *_flags(
                **{
                    "dataset.repo_id": demos_id,
                    "dataset.root": demos_root,
                    "output_dir": staging,
                    "steps": cfg.act.steps,
                    "save_freq": cfg.act.steps,
                }
            ),
            *(_vision_inputs(*s.image_size) if cfg.tier == "vision" else []),
            *s.act_args,
            *cfg.act.args,
        ],
    )


def _perturb(cfg: PipelineConfig, repo_id: str, root: Path, **overrides) -> list[str]:
    """lerobot-orpa-perturb on the demos with the --corrective.* flags given (the others: its config file's)."""
    demos_root, demos_id = _demos(cfg)
    c = cfg.corrective
    return [
        cli("lerobot-orpa-perturb"),
        f"--config_path={_perturb_config(cfg)}",
        *_flags(
            **{"source.repo_id": demos_id, "source.root": demos_root},
            repo_id=repo_id,
            root=root,
            task=cfg.task,
            mode=c.mode,
            magnitude_min=c.magnitude_min,
            magnitude_max=c.magnitude_max,
            arm=c.arm,
            good_fraction=c.good_fraction,
            episodes_per_demo=c.episodes_per_demo,
            num_workers=c.num_workers,
            images=cfg.tier == "vision",
            **{"directions": c.directions, "seed": c.seed, **overrides},
        ),
        *c.args,
    ]


def _corrective_part(cfg: PipelineConfig, kind: str) -> tuple[Path, str]:
    return cfg.out / "corrective_parts" / kind, f"local/orpa_{cfg.short}_corrective_{kind}"


def _corrective_stages(cfg: PipelineConfig) -> list[Stage]:
    """One perturb run per error kind (--corrective.errors), merged by lerobot-orpa-merge into the corrective
    dataset (or the one given), and with --orpa.rotation the one with the rotation words."""
    root, repo_id = _corrective(cfg)
    stages = []
    if not cfg.corrective.root:
        c = cfg.corrective
        for k, kind in enumerate(c.errors):
            part_root, part_id = _corrective_part(cfg, kind)
            words = [w for w in (c.directions or TRANSLATIONS) if w in OBJECT_SHIFT_DIRECTIONS]
            overrides = {"directions": words} if kind == "object" else {}
            # Each kind draws its own episodes: seed, seed + 1, ... (the perturb config's seed when unset: 0).
            seed = (c.seed or 0) + k
            stages.append(
                Stage(
                    f"corrective_{kind}",
                    part_root,
                    lambda part_root=part_root, part_id=part_id: dataset_problem(part_root, part_id),
                    lambda part_root=part_root, part_id=part_id, kind=kind, overrides=overrides, seed=seed: [
                        *_perturb(cfg, part_id, part_root, seed=seed, **overrides),
                        *ERROR_KINDS[kind],
                    ],
                )
            )
    parts = [_corrective_part(cfg, kind)[0] for kind in cfg.corrective.errors]
    stages.append(
        Stage(
            "corrective",
            root,
            lambda: dataset_problem(root, repo_id),
            None
            if cfg.corrective.root
            else lambda: [
                cli("lerobot-orpa-merge"),
                *_flags(shards=[str(p) for p in parts], root=root, repo_id=repo_id),
            ],
        )
    )
    if cfg.orpa.rotation:
        rot_root, rot_id = _corrective(cfg, rotation=True)
        # The translation data's flags, plus the rotation words at the sizes the benchmark turns a gripper by.
        given = cfg.corrective.directions
        words = [*(given or TRANSLATIONS), *(w for w in ROTATIONS if w not in (given or ()))]
        stages.append(
            Stage(
                "corrective_rot",
                rot_root,
                lambda: dataset_problem(rot_root, rot_id),
                lambda: _perturb(
                    cfg,
                    rot_id,
                    rot_root,
                    directions=words,
                    rotation_magnitude_min=TableConfig.rotation_magnitude_min,
                    rotation_magnitude_max=TableConfig.rotation_magnitude_max,
                ),
            )
        )
    return stages


def _orpa_stages(cfg: PipelineConfig) -> list[Stage]:
    """One lerobot-train of ACT+ORPA per feedback mode on the corrective data, and the T+R one on the rotation
    data with its own flags (--orpa.rotation_args)."""
    act = _act_checkpoint(cfg)
    stages = []
    for name, mode, rotation in _orpa_runs(cfg):
        data_root, data_id = _corrective(cfg, rotation)
        own_args = cfg.orpa.rotation_args if rotation else ()
        run_dir = cfg.out / name
        stages.append(
            _train(
                name,
                run_dir,
                run_dir / PRETRAINED,
                cfg.orpa.steps,
                given=False,
                args=lambda staging, mode=mode, data_id=data_id, data_root=data_root, own_args=own_args: [
                    cli("lerobot-train"),
                    f"--config_path={config_file(cfg.orpa.config_path, f'configs/policy/act_orpa_{cfg.tier}.yaml')}",
                    *_flags(
                        **{
                            "policy.base_policy_path": act,
                            "policy.feedback_mode": mode,
                            "dataset.repo_id": data_id,
                            "dataset.root": data_root,
                            "output_dir": staging,
                            "steps": cfg.orpa.steps,
                            "save_freq": cfg.orpa.steps,
                        }
                    ),
                    *own_args,
                    *cfg.sizes.orpa_args,
                    *cfg.orpa.args,
                ],
            )
        )
    return stages


def _act_ik_stages(cfg: PipelineConfig) -> list[Stage]:
    """One act_ik checkpoint per feedback mode on the base ACT (nothing is trained)."""
    act = _act_checkpoint(cfg)
    stages = []
    for mode in cfg.act_ik.feedback_modes:
        ik_dir = _act_ik_dir(cfg, mode)
        stages.append(
            Stage(  # make_checkpoint writes beside --out and moves into place itself
                f"act_ik_{mode}",
                ik_dir,
                lambda ik_dir=ik_dir: checkpoint_problem(ik_dir),
                lambda ik_dir=ik_dir, mode=mode: [
                    sys.executable,
                    "-m",
                    "lerobot_orpa.policies.act_ik.make_checkpoint",
                    *_flags(
                        base=act,
                        out=ik_dir,
                        offset_size=cfg.act_ik.offset_size,
                        rotation_size=cfg.act_ik.rotation_size,
                        feedback_mode=mode,
                        joint_offset=cfg.act_ik.joint_offset,
                    ),
                ],
            )
        )
    return stages


def _act_olaf_stages(cfg: PipelineConfig) -> list[Stage]:
    """The act_olaf checkpoint on the base ACT (nothing is trained), unless --olaf=false."""
    if not cfg.olaf:
        return []
    olaf_dir = _act_olaf_dir(cfg)
    return [
        Stage(  # make_checkpoint writes beside --out and moves into place itself
            "act_olaf",
            olaf_dir,
            lambda: checkpoint_problem(olaf_dir),
            lambda: [
                sys.executable,
                "-m",
                "lerobot_orpa.policies.act_olaf.make_checkpoint",
                *_flags(base=_act_checkpoint(cfg), out=olaf_dir),
            ],
        )
    ]


def _benchmark_stage(cfg: PipelineConfig) -> Stage:
    """lerobot-orpa-benchmark on every checkpoint above; it writes results.json last, atomically, and resumes
    a folder."""
    bench_dir = cfg.out / "benchmark"
    return Stage(
        "benchmark",
        bench_dir / "results.json",
        lambda: results_problem(bench_dir / "results.json"),
        lambda: [
            cli("lerobot-orpa-benchmark"),
            f"--config_path={_benchmark_config(cfg, _checkpoints(cfg), bench_dir)}",
            *cfg.benchmark.args,
        ],
    )


def _perturb_config(cfg: PipelineConfig) -> str:
    """--corrective.config_path, else the task's perturb flags if the package ships them, else the reference ones
    (cube transfer, state tier)."""
    if cfg.corrective.config_path:
        return config_file(cfg.corrective.config_path, "")
    own = f"perturb/{cfg.short}_{cfg.tier}.yaml"
    return str(configs.path(own if own in configs.names() else "perturb/transfer_state.yaml"))


def _vision_inputs(height: int, width: int) -> list[str]:
    """The vision ACT reads the camera and the joints only: the demos also hold the object pose, which the
    vision env (obs_type=pixels_agent_pos) does not give and a camera-based policy must not be handed."""
    features = {
        OBS_STATE: {"type": "STATE", "shape": [14]},
        f"{OBS_IMAGES}.top": {"type": "VISUAL", "shape": [3, height, width]},
    }
    return [f"--policy.input_features={json.dumps(features)}"]


def _train(name: str, run_dir: Path, ckpt: Path, steps: int, given: bool, args) -> Stage:
    """A lerobot-train stage: it refuses an existing --output_dir, so it trains in a staging folder."""
    staging = run_dir.parent / f".{run_dir.name}.partial"
    return Stage(
        name,
        ckpt,
        lambda: checkpoint_problem(ckpt, None if given else steps),
        None if given else lambda: args(staging),
        staging=staging,
        final=run_dir,
    )


def _benchmark_config(cfg: PipelineConfig, checkpoints: dict[str, Path], bench_dir: Path) -> Path:
    """lerobot-orpa-benchmark's config file for this run's checkpoints (kept beside the outputs)."""
    cpu = cfg.tier == "state" or not torch.cuda.is_available()
    device = cfg.benchmark.device or ("cpu" if cpu else "cuda")
    data = {
        "tasks": [{"task": cfg.task, "checkpoints": {k: str(v) for k, v in checkpoints.items()}}],
        "conditions": cfg.benchmark.conditions,
        "n_episodes": cfg.benchmark.n_episodes,
        "seed": cfg.benchmark.seed,
        "tier": cfg.tier,
        "device": device,
        "max_episodes_rendered": cfg.sizes.videos_per_cell,
        "output_dir": str(bench_dir),
        "quick": cfg.quick,
    }
    path = cfg.out / "benchmark_config.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2))
    return path
