"""What one corrective episode is (EpisodeSpec: a core Fault on one demo, from a step on) and how they are drawn.

All randomness is drawn up front in the main process from --seed (sample_specs), so results do not depend
on the number of workers or their scheduling; workers only run the deterministic computations here.

Time alignment: frame t of a corrective episode pairs the perturbed execution at step t (its observation
in resim mode, the perturbed action at t) with the reference demo's action at the same t.
EEPerturbation keeps every phase's timing, so step t of both executions is the same moment of the task.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_orpa.core.fault import GOOD, Fault
from lerobot_orpa.core.feedback import ROTATIONS, rotation_range
from lerobot_orpa.core.robot import ARMS

MODES = ("resim", "kinematic")
ARM_CHOICES = (*ARMS, "both")


@dataclass
class EpisodeSpec:
    """One corrective episode: which demo, which fault, from when. A `good` fault leaves the demo as it is."""

    episode_index: int
    source_episode: int  # position of the demo in the source dataset
    fault: Fault
    start_phase: str
    start_step: int
    seed: int
    mode: str = "resim"  # how the perturbed execution is computed (lerobot_orpa.data.execution)
    # Where the error lives. False: in the base's chunk (a policy that plans wrong; the target is the demo).
    # True: in the execution (the action_offset fault): the base's chunk is the demo's own, and the target
    # is the command that makes the shifted arm execute the demo.
    execution: bool = False

    def record(self) -> dict:
        """The episode's line of meta/orpa_episodes.jsonl."""
        return {
            "episode_index": self.episode_index,
            "source_episode": self.source_episode,
            "word": self.fault.word,
            "magnitude": self.fault.size,
            "arm": self.fault.arm,
            "start_phase": self.start_phase,
            "start_step": self.start_step,
            "seed": self.seed,
            "mode": self.mode,
            "execution": self.execution,
            "offset": self.fault.offset.tolist(),
        }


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
        word = GOOD if i in good else str(rng.choice(directions))
        low, high = rotations if word in ROTATIONS else (magnitude_min, magnitude_max)
        magnitude = 0.0 if i in good else float(rng.uniform(low, high))
        side = str(rng.choice(("left", "right"))) if arm == "both" else arm
        side = "both" if i in good else side  # `good` names no arm
        specs.append(
            EpisodeSpec(
                episode_index=i,
                source_episode=i // episodes_per_demo,
                fault=Fault(word, magnitude, side),
                start_phase=start_phase,
                start_step=first_step,
                seed=int(rng.integers(2**31)),
                mode="kinematic" if i in action_only else mode,
                execution=i in execution,
            )
        )
    return specs


def perceived(env_state: np.ndarray, task: str, spec: EpisodeSpec) -> np.ndarray:
    """The (T, d) object poses as a perception failure reports them: the fault's displacement of the arm's object
    (Fault.displace) from the start step on."""
    out = np.array(env_state, dtype=np.float64, copy=True)
    out[spec.start_step :] = spec.fault.displace(out[spec.start_step :], task)
    return out
