"""Failure conditions of the aloha_orpa env (docs/CONVENTIONS.md), drawn per episode from the reset seed.

Every condition is one 6-d vector `DIRECTIONS[word] * magnitude` on one arm's side of the task:
- action_offset: the executed actions move that arm's grip point by the vector (a miscalibration, through
  IK); the policy still observes the true state.
- perception_offset: the policy perceives that arm's object displaced by the vector (state tier).
- object_shift: that arm's object starts beyond the edge of the demos' sampling range, by the vector.
- none: nothing is changed.
The object pose comes from the reset seed alone, so the same seed gives the same object under every
condition (paired comparisons); direction, magnitude and arm come from (failure.seed, reset seed).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_orpa.core.fault import Fault
from lerobot_orpa.core.feedback import DIRECTIONS, TRANSLATIONS, rotation_range
from lerobot_orpa.core.robot import ARMS
from lerobot_orpa.core.tasks import sample_object_pose
from lerobot_orpa.errors import ConfigError

CONDITIONS = ("none", "action_offset", "perception_offset", "object_shift")
FAILURE_ARMS = (*ARMS, "any")
# An object on the table can be shifted sideways or turned about z, not lifted or tilted.
OBJECT_SHIFT_DIRECTIONS = ("too_left", "too_right", "too_far", "too_close", "too_cw", "too_ccw")


@dataclass
class FailureConfig:
    """What goes wrong in each episode.

    directions: words of docs/CONVENTIONS.md; one is drawn per episode.
    magnitude_min/max: the vector's length, metres for translation words (and for rotation words, in
        radians, unless rotation_magnitude_min/max are given).
    rotation_magnitude_min/max: radians for rotation words, so one config can mix cm and tenths of a radian.
    arm: the arm at fault, or `any` to draw it per episode.
    seed: varies direction/magnitude/arm independently of the object pose (which follows the reset seed).
    """

    condition: str = "none"
    directions: list[str] = field(default_factory=lambda: ["too_left", "too_right", "too_far", "too_close"])
    magnitude_min: float = 0.02
    magnitude_max: float = 0.03
    rotation_magnitude_min: float | None = None
    rotation_magnitude_max: float | None = None
    arm: str = "any"
    seed: int = 0

    def __post_init__(self):
        if self.condition not in CONDITIONS:
            raise ConfigError(f"env.failure.condition={self.condition!r}; use one of {list(CONDITIONS)}")
        if not self.directions:
            raise ConfigError("env.failure.directions is empty; give at least one word, e.g. '[too_left]'")
        unknown = [d for d in self.directions if d not in DIRECTIONS]
        if unknown:
            raise ConfigError(f"env.failure.directions has unknown words {unknown}; use some of {list(DIRECTIONS)}")
        if self.condition == "object_shift":
            bad = [d for d in self.directions if d not in OBJECT_SHIFT_DIRECTIONS]
            if bad:
                raise ConfigError(
                    f"env.failure.directions {bad} cannot shift an object lying on the table; with "
                    f"condition=object_shift use some of {list(OBJECT_SHIFT_DIRECTIONS)}"
                )
        if not 0 <= self.magnitude_min <= self.magnitude_max:
            raise ConfigError(
                f"env.failure.magnitude_min={self.magnitude_min}, magnitude_max={self.magnitude_max}; "
                "need 0 <= magnitude_min <= magnitude_max"
            )
        rot_min, rot_max = self.rotation_range
        if not 0 <= rot_min <= rot_max:
            raise ConfigError(
                f"env.failure.rotation_magnitude_min={rot_min}, rotation_magnitude_max={rot_max}; "
                "need 0 <= rotation_magnitude_min <= rotation_magnitude_max"
            )
        if self.arm not in FAILURE_ARMS:
            raise ConfigError(f"env.failure.arm={self.arm!r}; use one of {list(FAILURE_ARMS)}")

    @property
    def rotation_range(self) -> tuple[float, float]:
        return rotation_range(
            self.magnitude_min, self.magnitude_max, self.rotation_magnitude_min, self.rotation_magnitude_max
        )


@dataclass
class FailureEpisode:
    """The drawn parameters of one episode; `object_pose` is where the objects really start.

    The fault is drawn under every condition (so each draw is the same whatever the condition); under `none` it
    changes nothing.
    """

    condition: str
    fault: Fault
    object_pose: np.ndarray
    seed: int

    @property
    def offset(self) -> np.ndarray:
        """The condition's 6-d vector (dx, dy, dz, droll, dpitch, dyaw); zeros under `none`."""
        return np.zeros(6) if self.condition == "none" else self.fault.offset


def draw_episode(config: FailureConfig, task: str, seed: int) -> FailureEpisode:
    """The episode for a reset seed: same (config, task, seed) -> same episode."""
    pose = sample_object_pose(task, np.random.default_rng(seed))
    rng = np.random.default_rng([config.seed, seed])
    direction = config.directions[int(rng.integers(len(config.directions)))]
    low, high = (config.magnitude_min, config.magnitude_max) if direction in TRANSLATIONS else config.rotation_range
    magnitude = float(rng.uniform(low, high))
    arm = ARMS[int(rng.integers(2))] if config.arm == "any" else config.arm
    fault = Fault(direction, magnitude, arm)
    if config.condition == "object_shift":
        pose = fault.beyond_range(pose, task)
    return FailureEpisode(config.condition, fault, pose, seed)


class ActionOffset:
    """Executes actions with one arm's grip point offset by a constant world-frame vector (via IK).

    The joint change is kinematics.StreamShift's: the smallest one from each commanded action (a translation
    leaves the orientation free), re-solved only when the arm has moved. Seeding each solve with the last
    solution let forearm roll and wrist rotate drift apart by up to 2.5 rad (200 demo stds) for a 2.6 cm
    sideways fault, and the base ACT then saw a state no demo holds.
    """

    def __init__(self, kinematics, arm: str, offset: np.ndarray):
        from lerobot_orpa.kinematics.shift import StreamShift  # mink: the env config importing this stays light

        self._shift = StreamShift(kinematics, arm, offset)

    def __call__(self, action: np.ndarray) -> np.ndarray:
        action = np.asarray(action, dtype=np.float64)
        return action + self._shift.delta(action)

    @property
    def applied(self) -> np.ndarray:
        """(14,) the joint change added to the last action executed."""
        return self._shift.applied
