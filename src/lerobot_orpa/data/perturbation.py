"""What one corrective episode is (EpisodeSpec) and how its perturbed execution is computed.

All randomness is drawn up front in the main process from --seed (sample_specs), so results do not depend
on the number of workers or their scheduling; workers only run the deterministic computations here.

Time alignment: frame t of a corrective episode pairs the perturbed execution at step t (its observation
in resim mode, the perturbed action at t) with the reference demo's action at the same t.
EEPerturbation keeps every phase's timing, so step t of both executions is the same moment of the task.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mink
import numpy as np

from lerobot_orpa.feedback import DIRECTIONS, ROTATIONS, Feedback, rotation_range
from lerobot_orpa.kinematics import rotation_from_rpy
from lerobot_orpa.sim import INSERTION, PHASES

MODES = ("resim", "kinematic")
ARM_CHOICES = ("left", "right", "both")
START = "start"


@dataclass
class EpisodeSpec:
    """One corrective episode: which demo, which error, from when. word 'good' = unperturbed."""

    episode_index: int
    source_episode: int  # position of the demo in the source dataset
    word: str
    magnitude: float
    arm: str
    start_phase: str
    start_step: int
    seed: int
    mode: str = "resim"  # how the perturbed execution is computed (lerobot_orpa.data.execution)
    # Where the error lives. False: in the base's chunk (a policy that plans wrong; the target is the demo).
    # True: in the execution (the action_offset fault): the base's chunk is the demo's own, and the target
    # is the command that makes the shifted arm execute the demo.
    execution: bool = False

    @property
    def good(self) -> bool:
        return self.word == "good"

    @property
    def offset(self) -> np.ndarray:
        """World-frame offset of the arm's grip point (dx, dy, dz, droll, dpitch, dyaw): the error seen."""
        if self.good:
            return np.zeros(6)
        return DIRECTIONS[self.word].astype(np.float64) * self.magnitude

    def feedback(self) -> Feedback:
        if self.good:
            return Feedback("good")
        return Feedback.directional(self.word, self.magnitude, self.arm)

    def record(self) -> dict:
        return {**asdict(self), "offset": self.offset.tolist()}


def start_step(task: str | None, phase: str) -> int:
    if phase == START:
        return 0
    if task is None:
        raise ValueError(
            f"--start_phase={phase!r} needs the sim task to look up its phases, and it could not be inferred "
            "from the source; pass --task or use --start_phase=start"
        )
    phases = dict(PHASES[task])
    if phase not in phases:
        raise ValueError(f"unknown --start_phase={phase!r} for {task}; use 'start' or one of {list(phases)}")
    return phases[phase]


def sample_specs(
    num_source_episodes: int,
    episodes_per_demo: int,
    directions: list[str],
    magnitude_min: float,
    magnitude_max: float,
    arm: str,
    start_phase: str,
    first_step: int,
    good_fraction: float,
    seed: int,
    mode: str = "resim",
    action_only_fraction: float = 0.0,
    execution_fraction: float = 0.0,
    rotation_min: float | None = None,
    rotation_max: float | None = None,
) -> list[EpisodeSpec]:
    """episodes_per_demo corrective episodes per demo; round(good_fraction * n) of them `good`.

    Translation words draw their metres from [magnitude_min, magnitude_max], rotation words their radians
    from feedback.rotation_range (rotation_min/max, each defaulting to the translation bound).

    With mode resim, round(action_only_fraction * perturbed) of the perturbed episodes are made the
    kinematic way (action perturbation only: observations stay the demo's); round(execution_fraction *
    perturbed) are execution errors (EpisodeSpec.execution). Each share is drawn from its own stream, so
    every other draw is the same as without it.
    """
    rotations = rotation_range(magnitude_min, magnitude_max, rotation_min, rotation_max)
    rng = np.random.default_rng(seed)
    n = num_source_episodes * episodes_per_demo
    good = set(rng.permutation(n)[: round(good_fraction * n)].tolist())
    perturbed = [i for i in range(n) if i not in good]
    chosen = np.random.default_rng([seed, 1]).permutation(perturbed)[: round(action_only_fraction * len(perturbed))]
    action_only = set(chosen.tolist())
    chosen = np.random.default_rng([seed, 2]).permutation(perturbed)[: round(execution_fraction * len(perturbed))]
    execution = set(chosen.tolist())
    specs = []
    for i in range(n):
        word = "good" if i in good else str(rng.choice(directions))
        low, high = rotations if word in ROTATIONS else (magnitude_min, magnitude_max)
        magnitude = 0.0 if i in good else float(rng.uniform(low, high))
        side = str(rng.choice(("left", "right"))) if arm == "both" else arm
        side = "both" if i in good else side  # `good` names no arm
        specs.append(
            EpisodeSpec(
                episode_index=i,
                source_episode=i // episodes_per_demo,
                word=word,
                magnitude=magnitude,
                arm=side,
                start_phase=start_phase,
                start_step=first_step,
                seed=int(rng.integers(2**31)),
                mode="kinematic" if i in action_only else mode,
                execution=i in execution,
            )
        )
    return specs


def perceived(env_state: np.ndarray, task: str, spec: EpisodeSpec) -> np.ndarray:
    """The object pose(s) as a perception failure would report them: the arm's target moved by the offset.

    The target is the object the arm grasps (transfer: the cube; insertion: left = socket, right = peg),
    translated by the offset and rotated about the world axes by its rotation, from the start step on.
    """
    out = np.array(env_state, dtype=np.float64, copy=True)
    base = 7 if (task == INSERTION and spec.arm == "left") else 0
    offset = spec.offset
    rot = rotation_from_rpy(*offset[3:])
    for t in range(spec.start_step, len(out)):
        out[t, base : base + 3] += offset[:3]
        out[t, base + 3 : base + 7] = (rot @ mink.SO3(out[t, base + 3 : base + 7]).normalize()).wxyz
    return out
