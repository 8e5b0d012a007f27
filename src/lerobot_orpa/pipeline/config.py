"""The pipeline's config: every size of every stage, for both tiers and the quick preset, lives here.

A size left unset (None) on the command line is taken from `PRESETS[(tier, quick)]`, so `--quick=true
--act.steps=100` trains 100 steps of the tiny ACT. Paths left unset go under `output_dir`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from lerobot_orpa import configs
from lerobot_orpa.core.tasks import INSERTION, TRANSFER_CUBE, check_task
from lerobot_orpa.envs.failure import CONDITIONS
from lerobot_orpa.errors import ConfigError

TIERS = ("state", "vision")
FEEDBACK_MODES = ("discrete", "continuous")  # one ORPA / act_ik stage each
SHORT_NAME = {TRANSFER_CUBE: "transfer", INSERTION: "insertion"}

# lerobot-train flags of the quick preset: an ACT / ORPA small enough to train in seconds on a CPU.
TINY_ACT = [
    "--policy.dim_model=32",
    "--policy.dim_feedforward=64",
    "--policy.n_heads=2",
    "--policy.n_encoder_layers=1",
    "--policy.n_decoder_layers=1",
    "--policy.n_vae_encoder_layers=1",
    "--policy.latent_dim=8",
    "--batch_size=4",
    "--num_workers=0",
    "--log_freq=10",
]
TINY_ORPA = [
    "--policy.updater_dim=32",
    "--policy.n_heads=2",
    "--policy.updater_feedforward_dim=64",
    "--batch_size=4",
    "--num_workers=0",
    "--log_freq=10",
]


@dataclass(frozen=True)
class Sizes:
    """What a preset fixes; every field has a matching flag (e.g. demos -> --demos.num_episodes)."""

    demos: int
    image_size: tuple[int, int]  # vision tier: camera height, width in sim-record, perturb and the eval env
    act_steps: int
    act_args: tuple[str, ...]
    corrective_per_demo: int
    orpa_steps: int
    orpa_args: tuple[str, ...]
    benchmark_episodes: int
    videos_per_cell: int  # lerobot-eval videos kept per benchmark cell


PRESETS: dict[tuple[str, bool], Sizes] = {
    # The CPU demo. act/orpa steps are the yamls' (configs/policy/act_state.yaml, act_orpa_state.yaml).
    ("state", False): Sizes(100, (480, 640), 1000, (), 2, 1800, (), 50, 2),
    ("state", True): Sizes(3, (480, 640), 20, tuple(TINY_ACT), 1, 20, tuple(TINY_ORPA), 2, 1),
    # The paper's vision setting (GPU work): steps of act_vision.yaml / act_orpa_vision.yaml.
    ("vision", False): Sizes(50, (480, 640), 100_000, (), 4, 50_000, (), 50, 2),
    ("vision", True): Sizes(3, (96, 128), 10, tuple(TINY_ACT), 1, 10, tuple(TINY_ORPA), 2, 1),
}

# Where a task needs another base than cube transfer's. Insertion, state tier: 1000 steps never insert and
# chunks grasp both objects in half the episodes; 4000 steps with ACT's temporal ensembling do. The ensemble
# leans on the newer chunks (a negative coefficient): on 50 validation seeds the 4000-step base of 100 demos
# inserted 16% at ACT's usual 0.01, 72-74% at -0.02 / -0.03 and 2% at -0.1; on 200 demos, 100% at -0.03
# (docs/design.md, "Insertion's base ensembles its chunks"). act_orpa and act_ik follow an ensembling base step by step.
# The continuous ORPA learns sizes said 7 mm off: the operator's insertion sizes are 0.58 cm off the fault on
# average (its base's path lies off the reference's along y), and with the noise it went from 88% to 98%;
# on cube transfer (0.40 cm) 191 and 189 of 200 without and with, so it stays off there (docs/design.md).
# A discrete ORPA reads no size, and the flag changes nothing in it.
TASK_SIZES: dict[tuple[str, str, bool], dict] = {
    (INSERTION, "state", False): {
        "demos": 200,
        "act_steps": 4000,
        "act_args": ("--policy.n_action_steps=1", "--policy.temporal_ensemble_coeff=-0.03"),
        "orpa_args": ("--policy.feedback_size_noise=[0.007,0.0]",),
    },
}


def _check_size(flag: str, value: int | None) -> None:
    """A size given is at least 1; an unset one (None) is the preset's, resolved later (resolve)."""
    if value is not None and value < 1:
        raise ConfigError(f"--{flag}={value} must be >= 1 (or leave it unset for the preset's value)")


def _check_modes(flag: str, modes: list[str]) -> None:
    bad = [m for m in modes if m not in FEEDBACK_MODES]
    if bad:
        raise ConfigError(f"--{flag} has {bad}; use discrete and/or continuous")


@dataclass
class DemosConfig:
    root: str | None = None  # a dataset of your own to use (skips recording); default <output_dir>/demos
    repo_id: str | None = None  # default local/orpa_<task>_demos
    num_episodes: int | None = None
    seed: int = 0
    num_workers: int = 2
    args: list[str] = field(default_factory=list)  # more lerobot-orpa-sim-record flags

    def __post_init__(self):
        _check_size("demos.num_episodes", self.num_episodes)


@dataclass
class ActConfig:
    path: str | None = None  # an ACT checkpoint of your own (skips training)
    config_path: str | None = None  # default configs/policy/act_<tier>.yaml
    steps: int | None = None
    args: list[str] = field(default_factory=list)  # more lerobot-train flags, e.g. '[--policy.dim_model=128]'

    def __post_init__(self):
        _check_size("act.steps", self.steps)


# Each error kind of the env's failure conditions, as lerobot-orpa-perturb makes it (docs/perturb.md): an
# execution error (action_offset), a perception error (perception_offset) and an object where no demo put it
# (object_shift; it moves only along the table).
ERROR_KINDS: dict[str, tuple[str, ...]] = {
    "execution": ("--execution_fraction=1.0",),
    "perception": ("--execution_fraction=0", "--perceived_env_state=true"),
    "object": ("--execution_fraction=0", "--object_shift=true"),
}


@dataclass
class CorrectiveConfig:
    """Flags left unset come from config_path (the project's perturb flags), then from lerobot-orpa-perturb."""

    root: str | None = None  # a corrective dataset of your own (skips perturb); default <output_dir>/corrective
    repo_id: str | None = None  # default local/orpa_<task>_corrective
    # default configs/perturb/<task>_<tier>.yaml, else configs/perturb/transfer_state.yaml
    config_path: str | None = None
    episodes_per_demo: int | None = None
    mode: str | None = None
    directions: list[str] | None = None
    magnitude_min: float | None = None
    magnitude_max: float | None = None
    arm: str | None = None
    good_fraction: float | None = None
    seed: int | None = None
    num_workers: int | None = None
    # The error kinds the corrective data holds, one lerobot-orpa-perturb run each, merged into one dataset
    # (ERROR_KINDS). Execution errors only by default: adding the others lowered the action_offset cell without
    # raising the other two (docs/design.md).
    errors: list[str] = field(default_factory=lambda: ["execution"])
    args: list[str] = field(default_factory=list)  # more lerobot-orpa-perturb flags

    def __post_init__(self):
        _check_size("corrective.episodes_per_demo", self.episodes_per_demo)
        bad = [e for e in self.errors if e not in ERROR_KINDS]
        if bad or not self.errors:
            raise ConfigError(f"--corrective.errors={self.errors}; give some of {list(ERROR_KINDS)}")


# lerobot-train flags of the T+R ORPA only. Undoing a turn takes up to 3.14 rad on the wrist joints, so: limits
# per joint from the data (waist, shoulder, elbow, forearm roll, wrist angle, wrist rotate, gripper; each
# arm), a residual in radians, and an L1 loss weighted per sample by its perturbation, so that a 2 cm shift
# counts as much as a turn. Cube transfer: 51% under the T+R fault, 38% with act_orpa's defaults (docs/design.md).
ROTATION_ORPA = (
    "--policy.residual_clamp=[0.6,0.3,0.3,3.2,2.5,3.2,0.3,0.6,0.3,0.3,3.2,2.5,3.2,0.3]",
    "--policy.residual_units=joint",
    "--policy.loss=l1",
    "--policy.loss_weighting=relative",
)


@dataclass
class OrpaConfig:
    feedback_modes: list[str] = field(default_factory=lambda: ["discrete", "continuous"])
    # Also Table II's ACT+ORPA (T+R, discrete): a second corrective dataset, made with the --corrective.* flags
    # plus the four rotation words at the benchmark's rotation sizes, and a discrete ORPA trained on it.
    rotation: bool = True
    rotation_args: list[str] = field(default_factory=lambda: list(ROTATION_ORPA))  # its lerobot-train flags
    config_path: str | None = None  # default configs/policy/act_orpa_<tier>.yaml
    steps: int | None = None
    args: list[str] = field(default_factory=list)  # more lerobot-train flags

    def __post_init__(self):
        _check_modes("orpa.feedback_modes", self.feedback_modes)
        _check_size("orpa.steps", self.steps)


@dataclass
class ActIkConfig:
    feedback_modes: list[str] = field(default_factory=lambda: ["discrete", "continuous"])
    # The centre of the benchmark's 2-3 cm faults: the size ORPA's corrective data teaches a word too.
    offset_size: float = 0.025
    rotation_size: float = 0.1
    joint_offset: str = "fixed"  # the paper's baseline; `tracking` re-solves it as the arm moves (docs/env.md)

    def __post_init__(self):
        _check_modes("act_ik.feedback_modes", self.feedback_modes)


@dataclass
class BenchmarkConfig:
    # lerobot-orpa-benchmark's failure conditions; it always runs `none` besides them.
    conditions: list[str] = field(default_factory=lambda: [c for c in CONDITIONS if c != "none"])
    n_episodes: int | None = None
    seed: int = 100_000  # eval seeds, disjoint from the demos' (0 upward)
    device: str | None = None  # default cpu on the state tier, cuda when available on the vision tier
    args: list[str] = field(default_factory=list)  # more lerobot-orpa-benchmark flags

    def __post_init__(self):
        _check_size("benchmark.n_episodes", self.n_episodes)
        faults = [c for c in CONDITIONS if c != "none"]
        bad = [c for c in self.conditions if c not in faults]
        if bad:
            raise ConfigError(f"--benchmark.conditions has {bad}; use some of {faults} (`none` is always run)")


@dataclass
class PipelineConfig:
    task: str = TRANSFER_CUBE
    tier: str = "state"
    quick: bool = False  # tiny sizes: the whole pipeline in a few minutes (CI)
    output_dir: str | None = None  # default outputs/pipeline/<tier>/<task short name>[_quick]
    stop_after: str | None = None  # run the stages up to and including this one
    demos: DemosConfig = field(default_factory=DemosConfig)
    act: ActConfig = field(default_factory=ActConfig)
    corrective: CorrectiveConfig = field(default_factory=CorrectiveConfig)
    orpa: OrpaConfig = field(default_factory=OrpaConfig)
    act_ik: ActIkConfig = field(default_factory=ActIkConfig)
    # Table II's ACT+OLAF: an act_olaf checkpoint on the base ACT with OLAF's own step sizes (nothing is trained).
    olaf: bool = True
    benchmark: BenchmarkConfig = field(default_factory=BenchmarkConfig)

    def __post_init__(self):
        """The settings alone; the sections check their own while draccus builds them, and the folders given
        (--demos.root, --act.path, --corrective.root) are checked when the run starts (pipeline.run)."""
        check_task(self.task)
        if self.tier not in TIERS:
            raise ConfigError(f"unknown --tier={self.tier!r}; use one of {list(TIERS)}")

    @property
    def sizes(self) -> Sizes:
        return replace(PRESETS[(self.tier, self.quick)], **TASK_SIZES.get((self.task, self.tier, self.quick), {}))

    @property
    def out(self) -> Path:
        if self.output_dir:
            return Path(self.output_dir)
        return Path("outputs/pipeline") / self.tier / (SHORT_NAME[self.task] + ("_quick" if self.quick else ""))

    @property
    def short(self) -> str:
        return SHORT_NAME[self.task]


def resolve(cfg: PipelineConfig) -> PipelineConfig:
    """A copy with every None size filled from the preset (the values the stages run with)."""
    s = cfg.sizes
    fill = {
        "demos": {"num_episodes": s.demos},
        "act": {"steps": s.act_steps},
        "corrective": {"episodes_per_demo": s.corrective_per_demo},
        "orpa": {"steps": s.orpa_steps},
        "benchmark": {"n_episodes": s.benchmark_episodes},
    }
    out = replace(cfg)
    for section, values in fill.items():
        sub = getattr(cfg, section)
        setattr(out, section, replace(sub, **{k: v for k, v in values.items() if getattr(sub, k) is None}))
    return out


def config_file(path: str | None, default: str) -> str:
    """A yaml path as given; a relative `configs/...` one not in the working directory is the packaged config of
    that name (a checkout's configs/ links to the package's, so the docs' paths work from any folder)."""
    p = Path(path or default)
    if not p.is_absolute() and not p.exists() and p.parts[:1] == ("configs",):
        packaged = configs.root().joinpath(*p.parts[1:])
        if packaged.is_file():
            p = packaged
    if not p.exists():
        raise ConfigError(
            f"config file {p} not found; pass an existing yaml (--act.config_path / --orpa.config_path / "
            "--corrective.config_path)"
        )
    return str(p)
