"""Human feedback as data: the vocabulary, the feature keys, and the frame of the words.

Everything that writes or reads feedback (datasets, env observations, the policy, the operator, the
keyboard device) goes through this module, so the token order and the meaning of "left" cannot drift
apart between producers and consumers. See docs/CONVENTIONS.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Integral

import numpy as np

from lerobot_orpa.errors import OrpaError

FEEDBACK_TOKEN = "observation.feedback.token"
FEEDBACK_VECTOR = "observation.feedback.vector"
FEEDBACK_ARM = "observation.feedback.arm"
# Which utterance of the episode the feedback is: 1 for the first thing said, one more for each new one, even
# the same word again; 0 while nothing has been said. A latched channel repeats its last value every step, so
# this is how a policy tells "too left" said twice from "too left" heard on two steps (docs/CONVENTIONS.md).
FEEDBACK_UTTERANCE = "observation.feedback.utterance"
FEEDBACK_KEYS = (FEEDBACK_TOKEN, FEEDBACK_VECTOR, FEEDBACK_ARM, FEEDBACK_UTTERANCE)
# Each feature's key in the aloha_orpa env's observations, which lerobot-eval's preprocess_observation maps back.
ENV_KEYS = {key: key.removeprefix("observation.") for key in FEEDBACK_KEYS}
# The perturbed ("bad") action chunk of a corrective dataset, read by act_orpa's `dataset` training mode.
PERTURBED_ACTION = "observation.perturbed_action"

VECTOR_DIM = 6
# The largest error a policy reads per vector component: 0.5 m for dx, dy, dz (25 times a word's 2 cm step), pi rad
# for droll, dpitch, dyaw (any larger turn is a smaller one the other way). act_orpa and act_ik clip the vector to
# it before their networks and solvers, so no finite value, however large, can overflow them (docs/CONVENTIONS.md).
VECTOR_LIMIT = (0.5, 0.5, 0.5, math.pi, math.pi, math.pi)
VOCAB = (
    "none",
    "good",
    "too_left",
    "too_right",
    "too_high",
    "too_low",
    "too_far",
    "too_close",
    "too_cw",
    "too_ccw",
    "tilted_up",
    "tilted_down",
)
TOKEN_ID = {name: i for i, name in enumerate(VOCAB)}
NONE = TOKEN_ID["none"]
GOOD = TOKEN_ID["good"]

ARMS = ("both", "left", "right")
ARM_ID = {name: i for i, name in enumerate(ARMS)}

# World-frame error axis of each directional word (gym-aloha frame seen from the front of the table):
# left = -x, right = +x, far = +y, close = -y, high = +z, low = -z; cw/ccw is yaw about +z seen from
# above (cw = -yaw); tilted_up/down is pitch about +y (up = -pitch, the tip rises for the left arm).
# The vector is the error the person sees; the correction is its opposite.
DIRECTIONS: dict[str, np.ndarray] = {
    name: np.asarray(v, dtype=np.float32)
    for name, v in {
        "too_left": (-1, 0, 0, 0, 0, 0),
        "too_right": (1, 0, 0, 0, 0, 0),
        "too_far": (0, 1, 0, 0, 0, 0),
        "too_close": (0, -1, 0, 0, 0, 0),
        "too_high": (0, 0, 1, 0, 0, 0),
        "too_low": (0, 0, -1, 0, 0, 0),
        "too_cw": (0, 0, 0, 0, 0, -1),
        "too_ccw": (0, 0, 0, 0, 0, 1),
        "tilted_up": (0, 0, 0, 0, -1, 0),
        "tilted_down": (0, 0, 0, 0, 1, 0),
    }.items()
}
# Each word's opposite: the error the other way along the same axis.
OPPOSITE = {
    word: next(other for other, d in DIRECTIONS.items() if np.array_equal(d, -v)) for word, v in DIRECTIONS.items()
}
TRANSLATIONS = ("too_left", "too_right", "too_far", "too_close", "too_high", "too_low")
ROTATIONS = ("too_cw", "too_ccw", "tilted_up", "tilted_down")


def rotation_range(
    magnitude_min: float, magnitude_max: float, rotation_min: float | None, rotation_max: float | None
) -> tuple[float, float]:
    """The radians rotation words are drawn from: their own bounds where given, else the shared (translation)
    range, so one config can mix cm and rad or give one range to all words."""
    return (
        magnitude_min if rotation_min is None else rotation_min,
        magnitude_max if rotation_max is None else rotation_max,
    )


# Features to add to LeRobotDataset.create(features=...).
DATASET_FEATURES = {
    FEEDBACK_TOKEN: {"dtype": "int64", "shape": (1,), "names": None},
    FEEDBACK_VECTOR: {
        "dtype": "float32",
        "shape": (VECTOR_DIM,),
        "names": ["dx", "dy", "dz", "droll", "dpitch", "dyaw"],
    },
    FEEDBACK_ARM: {"dtype": "int64", "shape": (1,), "names": None},
    FEEDBACK_UTTERANCE: {"dtype": "int64", "shape": (1,), "names": None},
}


class FeedbackError(OrpaError, ValueError):
    """Feedback that the policy cannot read; the message names the field and the fix."""


def token_id(name: str) -> int:
    if not isinstance(name, str):
        raise FeedbackError(f"feedback token {name!r} is a {type(name).__name__}; give a word, one of {list(VOCAB)}")
    if name not in TOKEN_ID:
        raise FeedbackError(f"unknown feedback token {name!r}; use one of {list(VOCAB)}")
    return TOKEN_ID[name]


def arm_id(name: str | int) -> int:
    if isinstance(name, Integral) and not isinstance(name, (bool, np.bool_)):
        if name not in range(len(ARMS)):
            raise FeedbackError(f"unknown feedback arm {name}; use 0 (both), 1 (left) or 2 (right)")
        return int(name)
    if not isinstance(name, str):
        raise FeedbackError(f"feedback arm {name!r} is a {type(name).__name__}; give 0 (both), 1 (left) or 2 (right)")
    if name not in ARM_ID:
        raise FeedbackError(f"unknown feedback arm {name!r}; use one of {list(ARMS)}")
    return ARM_ID[name]


def token_for_error(error: np.ndarray, tolerance: float, rotation_tolerance: float | None = None) -> str:
    """The word a person would say for a 6-d error: the dominant axis above its tolerance, else `good`.

    Translations are compared in metres, rotations in radians, each against its own tolerance; a
    rotation is chosen only if it is the larger error relative to its tolerance.
    """
    error = np.asarray(error, dtype=np.float64).reshape(VECTOR_DIM)
    rot_tol = tolerance * 10 if rotation_tolerance is None else rotation_tolerance
    scores = np.concatenate([np.abs(error[:3]) / tolerance, np.abs(error[3:]) / rot_tol])
    axis = int(np.argmax(scores))
    if scores[axis] <= 1.0:
        return "good"
    sign = np.sign(error[axis])
    for name, d in DIRECTIONS.items():
        if d[axis] == sign:
            return name
    raise AssertionError("every axis and sign has a word")


@dataclass
class Feedback:
    """One piece of feedback: a token, the error vector the person sees, the arm at fault, and which utterance of
    the episode it is (FEEDBACK_UTTERANCE; the channel that carries it numbers it)."""

    token: str = "none"
    vector: np.ndarray = field(default_factory=lambda: np.zeros(VECTOR_DIM, dtype=np.float32))
    arm: int = 0
    utterance: int = 0

    def __post_init__(self):
        token_id(self.token)
        self.arm = arm_id(self.arm)
        if (
            not isinstance(self.utterance, Integral)
            or isinstance(self.utterance, (bool, np.bool_))
            or self.utterance < 0
        ):
            raise FeedbackError(
                f"feedback utterance {self.utterance!r}; give the utterance's number in the episode, an int >= 0"
            )
        self.utterance = int(self.utterance)
        vector = np.asarray(self.vector)
        if vector.dtype.kind not in "iuf":  # text, bools, None or mixed objects
            raise FeedbackError(
                f"feedback vector {self.vector!r} is not {VECTOR_DIM} numbers; give dx, dy, dz [m], droll, dpitch, "
                "dyaw [rad]"
            )
        if vector.shape != (VECTOR_DIM,):
            raise FeedbackError(
                f"feedback vector has shape {vector.shape}; give {VECTOR_DIM} values, shape ({VECTOR_DIM},): "
                "dx, dy, dz [m], droll, dpitch, dyaw [rad]"
            )
        vector = vector.astype(np.float64)
        if not np.isfinite(vector).all():
            raise FeedbackError(f"feedback vector {vector.tolist()} is not finite; give finite values")
        if (np.abs(vector) > np.finfo(np.float32).max).any():
            raise FeedbackError(
                f"feedback vector {vector.tolist()} does not fit float32; give metres and radians (a policy reads "
                f"at most {VECTOR_LIMIT[0]} m and {VECTOR_LIMIT[3]:.4g} rad a component)"
            )
        self.vector = vector.astype(np.float32)

    @classmethod
    def directional(cls, token: str, magnitude: float, arm: int | str = 0, utterance: int = 0) -> Feedback:
        """`too_left` with magnitude 0.02 → vector (-0.02, 0, 0, 0, 0, 0)."""
        if token not in DIRECTIONS:
            raise FeedbackError(f"{token!r} has no direction; use one of {list(DIRECTIONS)}")
        return cls(token=token, vector=DIRECTIONS[token] * float(magnitude), arm=arm, utterance=utterance)

    def as_frame(self) -> dict[str, np.ndarray]:
        """The four feature values of one dataset frame or env observation."""
        return {
            FEEDBACK_TOKEN: np.array([TOKEN_ID[self.token]], dtype=np.int64),
            FEEDBACK_VECTOR: self.vector.astype(np.float32),
            FEEDBACK_ARM: np.array([self.arm], dtype=np.int64),
            FEEDBACK_UTTERANCE: np.array([self.utterance], dtype=np.int64),
        }


NO_FEEDBACK = Feedback()
