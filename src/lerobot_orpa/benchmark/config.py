"""`lerobot-orpa-benchmark`'s config: every cell of Table II in one draccus dataclass (one YAML/JSON file).

A cell is (task, method, condition). Each method is a checkpoint per task; a method without one is skipped
and reported as such. `none` is always evaluated besides the listed conditions.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from lerobot_orpa.core.feedback import DIRECTIONS, ROTATIONS, TRANSLATIONS
from lerobot_orpa.core.tasks import TRANSFER_CUBE, check_task
from lerobot_orpa.envs.failure import CONDITIONS, FAILURE_ARMS, OBJECT_SHIFT_DIRECTIONS
from lerobot_orpa.envs.operator import OperatorConfig
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.shard import ShardConfig, ShardError


@dataclass(frozen=True)
class Method:
    """A row of Table II: the display name, the operator's feedback type and the corrective data type."""

    name: str
    # none | discrete | continuous (the policy's feedback_mode, checked) | -- (a policy that reads the words its
    # own way: OLAF's fixed candidate steps)
    feedback: str
    data_type: str  # none | translation | translation+rotation (the failure directions it is tested on)
    policy_types: tuple[str, ...]  # checkpoint types accepted for it
    operator: str | None = None  # the simulated operator's mode; None: `feedback` (none: --operator.mode, unheard)

    @property
    def rotation(self) -> bool:
        return self.data_type == "translation+rotation"

    @property
    def checks_feedback_mode(self) -> bool:
        return self.feedback in ("discrete", "continuous")

    def operator_mode(self, default: str) -> str:
        """The simulated operator's mode for this method's cells (`default`: --operator.mode)."""
        if self.operator is not None:
            return self.operator
        return self.feedback if self.checks_feedback_mode else default


# Keys of `checkpoints:`, in the table's row order.
METHODS: dict[str, Method] = {
    "act": Method("ACT", "none", "none", ("act",)),
    "orpa_discrete": Method("ACT+ORPA", "discrete", "translation", ("act_orpa",)),
    "orpa_continuous": Method("ACT+ORPA", "continuous", "translation", ("act_orpa",)),
    "orpa_rot_discrete": Method("ACT+ORPA", "discrete", "translation+rotation", ("act_orpa",)),
    # Not in the paper's table: a turn's size, said (docs/design.md, "The T+R row's recipe").
    "orpa_rot_continuous": Method("ACT+ORPA", "continuous", "translation+rotation", ("act_orpa",)),
    # The discrete ORPA hearing the language operator: its phrases, read by lerobot_orpa.language (docs/language.md).
    "orpa_spoken": Method("ACT+ORPA", "discrete", "translation", ("act_orpa",), operator="language"),
    "ik_discrete": Method("ACT+IK", "discrete", "translation", ("act_ik",)),
    "ik_continuous": Method("ACT+IK", "continuous", "translation", ("act_ik",)),
    # The paper's adaptation of OLAF: an utterance, read by lerobot_orpa.language in place of OLAF's LLM, picks
    # OLAF's candidate step (act_olaf reads the word and no size, docs/policy.md).
    "olaf": Method("ACT+OLAF", "--", "translation", ("act_olaf",), operator="language"),
}
FAILURE_CONDITIONS = tuple(c for c in CONDITIONS if c != "none")
TIERS = {"state": "state", "vision": "pixels_agent_pos"}  # --tier -> the env's obs_type

QUICK = {"n_episodes": 2, "episode_length": 100, "batch_size": 2, "max_episodes_rendered": 0, "magnitude_bins": 2}


@dataclass
class TaskCheckpoints:
    """One task's checkpoints: method key (see METHODS) -> checkpoint folder."""

    task: str = TRANSFER_CUBE
    checkpoints: dict[str, str] = field(default_factory=dict)


@dataclass
class BenchmarkConfig:
    """Table II: tasks x methods x conditions, `n_episodes` per cell on seeds seed .. seed + n_episodes - 1.

    Every method sees the same seeds, so the same objects and faults (paired comparison). Eval seeds must be
    disjoint from training seeds (sim-record demos use 0 upward), hence the default 100000.
    directions / rotation_directions: failure words; translation+rotation methods get both lists (object_shift
        keeps only the words that can move an object on the table). Magnitudes are metres for translation
        words and radians (rotation_magnitude_*) for rotation words.
    magnitude_bins: bins of the per-episode magnitude for the plot.
    batch_size: lerobot's SyncVectorEnv size (rollouts run through lerobot-eval's eval_policy_all).
    max_episodes_rendered: lerobot-eval videos kept per cell (the first episodes), top camera at
        video_height x video_width on the state tier; 0 = none.
    output_dir: results.json, table.txt, success_vs_magnitude.png, episodes.json (per episode), run.json
        (timing, skipped methods), videos/<task>/<condition>/<method>/, reference_cache/.
    quick: a CI preset (QUICK) for the fields left at their defaults: 2 episodes per cell, 100-step
        episodes, batch 2, no videos, 2 magnitude bins.
    use_async_envs: lerobot's AsyncVectorEnv (one process per sub-env) instead of SyncVectorEnv.
    shard: this machine's part of every cell: a contiguous run of whole batches of batch_size episodes, which
        hold the seeds and sub-env slots they hold unsharded; lerobot-orpa-merge joins the shards' folders
        (docs/sharding.md).
    """

    tasks: list[TaskCheckpoints] = field(default_factory=list)
    conditions: list[str] = field(default_factory=lambda: list(FAILURE_CONDITIONS))
    n_episodes: int = 200
    seed: int = 100_000
    directions: list[str] = field(default_factory=lambda: ["too_left", "too_right", "too_far", "too_close"])
    rotation_directions: list[str] = field(default_factory=lambda: list(ROTATIONS))
    magnitude_min: float = 0.02
    magnitude_max: float = 0.03
    rotation_magnitude_min: float = 0.15
    rotation_magnitude_max: float = 0.3
    magnitude_bins: int = 4
    arm: str = "any"
    failure_seed: int = 0
    operator: OperatorConfig = field(default_factory=OperatorConfig)
    batch_size: int = 10
    use_async_envs: bool = False
    episode_length: int = 400
    tier: str = "state"
    max_episodes_rendered: int = 2
    video_height: int = 240
    video_width: int = 320
    device: str = "cpu"
    num_threads: int = 1  # torch CPU threads for inference
    output_dir: str | None = None
    quick: bool = False
    shard: ShardConfig = field(default_factory=ShardConfig)

    def __post_init__(self):
        if self.quick:  # only fields left at their defaults take the preset's value
            defaults = {f.name: f.default for f in fields(self)}
            for name, value in QUICK.items():
                if getattr(self, name) == defaults[name]:
                    setattr(self, name, value)
        self._check_tasks()
        self._check_faults()
        self._check_sizes()

    def episodes(self) -> range:
        """The episodes (0..n_episodes-1 of every cell) this shard evaluates: its slice of the cell's batches."""
        batches = -(-self.n_episodes // self.batch_size)
        part = self.shard.range(
            batches, f"batches of a cell (--n_episodes={self.n_episodes} in batches of --batch_size={self.batch_size})"
        )
        return range(part.start * self.batch_size, min(part.stop * self.batch_size, self.n_episodes))

    def _check_tasks(self) -> None:
        """An empty list is allowed here (the settings every cell shares, read without checkpoints); a run
        refuses it."""
        for i, t in enumerate(self.tasks):
            check_task(t.task, f"tasks[{i}].task")
            unknown = sorted(set(t.checkpoints) - set(METHODS))
            if unknown:
                raise ConfigError(f"tasks[{i}].checkpoints has unknown methods {unknown}; use some of {list(METHODS)}")
        if len({t.task for t in self.tasks}) != len(self.tasks):
            raise ConfigError("--tasks lists a task twice; give each task once with all its checkpoints")

    def _check_faults(self) -> None:
        bad = [c for c in self.conditions if c not in FAILURE_CONDITIONS]
        if bad:
            raise ConfigError(f"--conditions has {bad}; use some of {list(FAILURE_CONDITIONS)} (`none` is always run)")
        for name, words, allowed in (
            ("directions", self.directions, TRANSLATIONS),
            ("rotation_directions", self.rotation_directions, ROTATIONS),
        ):
            wrong = [w for w in words if w not in allowed]
            if wrong:
                raise ConfigError(f"--{name} has {wrong}; use some of {list(allowed)}")
        if not self.directions:
            raise ConfigError("--directions is empty; give at least one translation word, e.g. '[too_left]'")
        if "object_shift" in self.conditions and not set(self.directions) & set(OBJECT_SHIFT_DIRECTIONS):
            raise ConfigError(
                f"--directions={self.directions} cannot shift an object on the table (object_shift); "
                f"include some of {[w for w in OBJECT_SHIFT_DIRECTIONS if w in DIRECTIONS and w in TRANSLATIONS]}"
            )
        for lo, hi in (("magnitude_min", "magnitude_max"), ("rotation_magnitude_min", "rotation_magnitude_max")):
            if not 0 <= getattr(self, lo) <= getattr(self, hi):
                raise ConfigError(f"--{lo}={getattr(self, lo)}, --{hi}={getattr(self, hi)}; need 0 <= {lo} <= {hi}")
        if self.arm not in FAILURE_ARMS:
            raise ConfigError(f"--arm={self.arm!r}; use one of {list(FAILURE_ARMS)}")

    def _check_sizes(self) -> None:
        for name in ("n_episodes", "batch_size", "episode_length", "magnitude_bins", "video_height", "video_width"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"--{name}={getattr(self, name)}; give a positive number")
        if self.max_episodes_rendered < 0:
            raise ConfigError(f"--max_episodes_rendered={self.max_episodes_rendered}; give 0 or more")
        if self.seed < 1000:
            raise ConfigError(
                f"--seed={self.seed}: eval seeds must not overlap the demos' training seeds (0 upward); "
                "use the default 100000 or any seed >= 1000"
            )
        if self.tier not in TIERS:
            raise ConfigError(f"--tier={self.tier!r}; use one of {list(TIERS)}")
        try:
            self.episodes()
        except ShardError as e:  # more shards than a cell has batches: a flag, printed as one by lerobot's parser
            raise ConfigError(str(e)) from e
