"""A fault: one feedback word, its size and the arm at fault, and what it does to the world.

The same type describes a corrective episode's perturbation (data/), an aloha_orpa episode's failure condition
(envs/) and the scripted planner's end-effector offset (sim/): the offset is the error a person sees, the
feedback the word they say, and the correction its opposite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lerobot_orpa.core import rotation
from lerobot_orpa.core.feedback import DIRECTIONS, OPPOSITE, TRANSLATIONS, Feedback
from lerobot_orpa.core.robot import ARMS
from lerobot_orpa.core.tasks import object_range, object_slice
from lerobot_orpa.errors import OrpaError

GOOD = "good"  # the word of an unperturbed episode; it names no arm ("both")


class FaultError(OrpaError, ValueError):
    """A fault that cannot be applied; the message names the field and the fix."""


@dataclass(frozen=True)
class Fault:
    """`word` (a direction of core.feedback, or `good`), `size` (metres for translation words, radians for
    rotation words) on `arm`."""

    word: str
    size: float
    arm: str

    def __post_init__(self):
        if self.word != GOOD and self.word not in DIRECTIONS:
            raise FaultError(f"fault word {self.word!r}; use {GOOD!r} or one of {list(DIRECTIONS)}")
        if not (isinstance(self.size, (int, float, np.floating)) and math.isfinite(self.size) and self.size >= 0):
            raise FaultError(f"fault size {self.size!r}; give a finite size >= 0 (metres, or radians for turns)")
        arms = ("both",) if self.word == GOOD else ARMS
        if self.arm not in arms:
            raise FaultError(f"fault arm {self.arm!r} for word {self.word!r}; use one of {list(arms)}")

    @property
    def good(self) -> bool:
        return self.word == GOOD

    @property
    def offset(self) -> np.ndarray:
        """World-frame offset of the arm's grip point (dx, dy, dz, droll, dpitch, dyaw): the error seen."""
        if self.good:
            return np.zeros(6)
        return DIRECTIONS[self.word].astype(np.float64) * self.size

    def inverse(self) -> Fault:
        """The same size the other way: what undoes this fault."""
        return self if self.good else Fault(OPPOSITE[self.word], self.size, self.arm)

    @property
    def unit(self) -> str:
        return "m" if self.word in TRANSLATIONS else "rad"

    def feedback(self) -> Feedback:
        """What a person says first about this fault (utterance 1)."""
        if self.good:
            return Feedback(GOOD, utterance=1)
        return Feedback.directional(self.word, self.size, self.arm, utterance=1)

    def displace(self, env_state: np.ndarray, task: str) -> np.ndarray:
        """environment_state (one (d,) row or a (T, d) sequence) with the arm's object moved by the offset:
        translated, then turned in place about the world axes. What a perception fault reports."""
        out = np.array(env_state, dtype=np.float64)
        if self.good:
            return out
        rows = out.reshape(-1, out.shape[-1])
        s, offset = object_slice(task, self.arm), self.offset
        turn = rotation.from_rpy(*offset[3:])
        for row in rows:
            row[s.start : s.start + 3] += offset[:3]
            row[s.start + 3 : s.stop] = rotation.quat_mul(turn, row[s.start + 3 : s.stop])
        return out

    def beyond_range(self, pose: np.ndarray, task: str) -> np.ndarray:
        """The object pose with the arm's object `size` beyond the edge of the demos' sampling range that the
        word points to (turn words: turned by `size`, since no demo's object is turned)."""
        out = np.array(pose, dtype=np.float64)
        s, vec = object_slice(task, self.arm), DIRECTIONS[self.word]
        if self.word in TRANSLATIONS:
            axis = int(np.flatnonzero(vec[:3])[0])
            low, high = object_range(task, self.arm)[axis]
            out[s.start + axis] = (high + self.size) if vec[axis] > 0 else (low - self.size)
        else:
            out[s.start + 3 : s.stop] = rotation.rotate(out[s.start + 3 : s.stop], vec[3:] * self.size)
        return out
