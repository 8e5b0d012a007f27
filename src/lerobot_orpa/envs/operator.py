"""A simulated operator: watches the true state and speaks before the faulty arm grasps, or once it saw the error.

What it compares: the faulty arm's true grip point (and orientation) against the same arm in a reference
execution, the scripted demo for the episode's true object pose replayed in a shadow sim, at the same
step (frames of a scripted plan align in time, docs: lerobot_orpa.sim). That difference is what a person
sees as "the gripper is too far left of where it should be"; it holds for every condition: an execution
offset, a policy fooled by a displaced perception, or an object outside the demos.

When: `lead_steps` steps before the reference closes that arm's gripper, the operator judges the error; it
speaks `delay_steps` later. The default 40 is where the gripper has ended its approach and hovers before
going in (cube transfer: right arm at step 91, 10 cm above the cube; left arm at 251, 12 cm back of it).
At 20 the gripper is halfway down to the cube, and a correction has 20 steps before the fingers reach it.
With `sight_steps` > 0 (default 40, 0.8 s) the moment comes earlier once the error has been
nameable for that many steps in a row: a person names what they have watched go wrong for a while, not a
blip, and before ACT's next chunk (step 50) has copied the displaced arm (docs/design.md, "The simulated
operator judges 40 steps of error").
The word is the one whose error the operator saw beyond its tolerance in most of those `sight_steps`
steps (ties: the larger mean error along it), `good` if none was; with sight_steps 0 it is
feedback.token_for_error of the error at the moment. Why not the moment's own error: leaving home, the
base's arm sags up to 2.5 cm below the reference, so at one step a sideways fault can be the smaller error
though it has been there all along (insertion, docs/design.md). Gaussian noise is added to what
it sees, one draw per judgement. In `continuous` mode the vector is a direction with a magnitude, from the
mean error over the watched steps (the moment's with sight_steps 0): the word's direction times the error
along it (`vector="named"`, what a person says: "2.3 cm too left", and the form corrective data is labelled
in), or the whole error (`vector="full"`, which also holds the base's own deviations from the reference on
the other axes; docs/design.md).
In `discrete` mode the vector is zeros. In `language` mode it says an English phrase for (word, size along the
word, arm) instead, drawn by envs.phrases from a stream of its own (spawned from the episode rng, so the noise
draws are those of the other modes), and what reaches the policy is lerobot_orpa.language.parse_feedback's
reading of it: a phrase the parser does not understand leaves the policy's feedback as it was, as if nothing had
been said (it still counts as an utterance in info).
The arm is the faulty one.
The env's observation holds the last utterance until the next one (a latched channel, as a key pressed at
deployment): a policy sees the feedback on every following step. Each utterance is numbered (Feedback.utterance:
1 for the first, one more for each new one, the same word again included; 0 before it speaks), so a policy
tells a word said twice from a word heard on two steps.
With `repeat_every` 0 (default) it speaks once: the one-shot operator above. With `repeat_every` > 0 it is the
closed-loop operator: after its first utterance it keeps watching the error it named, and every `repeat_every`
steps it judges it from the errors seen since its last utterance (at most the last `repeat_every` steps: what the
robot did after its word), with one noise draw per judgement. While that error is beyond its tolerance at more
than half of those steps (more than a blip, as for the first word, and not the steps the robot took to answer the
last word) it says the word again, a new utterance; after an overshoot, the opposite word; in `continuous` mode
the vector is the mean error along it over the steps it was beyond tolerance, in `language` mode a new phrase is
drawn. `good` is said once when the error is back within tolerance; it goes on watching, and an error that comes
back is named again. Errors along other axes, which it did not name (the base's own way of moving), it leaves
alone; an episode whose first word was `good` names nothing after. It judges up to the reference's grasp step
for the arm. info["utterances"] lists (step, word) of each one, word being what it meant. Under the `none`
condition it never speaks.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from lerobot_orpa.core.feedback import ARM_ID, DIRECTIONS, NO_FEEDBACK, OPPOSITE, Feedback, token_for_error
from lerobot_orpa.core.robot import GRIPPER
from lerobot_orpa.envs.phrases import Phrase, say
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.language import parse_feedback

OPERATOR_MODES = ("discrete", "continuous", "language")
_WORDS = list(DIRECTIONS)
_AXES = np.stack([DIRECTIONS[w] for w in _WORDS]).astype(np.float64)  # (words, 6)
VECTORS = ("named", "full")


@dataclass
class OperatorConfig:
    """How the simulated operator speaks; tolerances and noise in metres / radians, delays in steps.

    repeat_every: 0, the one-shot operator: one utterance per episode. > 0, the closed-loop operator: after its
        first word it judges the error it named every that many steps, until the reference grasp, and says the
        word again while it persists (the opposite one after an overshoot), or `good` once it is back within
        tolerance (module docstring).
    """

    mode: str = "discrete"
    vector: str = "named"
    tolerance: float = 0.01
    rotation_tolerance: float = 0.1
    lead_steps: int = 40
    sight_steps: int = 40
    delay_steps: int = 0
    noise_std: float = 0.0
    rotation_noise_std: float = 0.0
    repeat_every: int = 0

    def __post_init__(self):
        if self.mode not in OPERATOR_MODES:
            raise ConfigError(f"env.operator.mode={self.mode!r}; use one of {list(OPERATOR_MODES)}")
        if self.vector not in VECTORS:
            raise ConfigError(f"env.operator.vector={self.vector!r}; use one of {list(VECTORS)}")
        if self.mode == "language" and self.vector != "named":
            raise ConfigError(
                f"env.operator.vector={self.vector!r} with env.operator.mode=language: a phrase sizes only the "
                "direction it names; use --env.operator.vector=named, or mode=continuous for the whole error"
            )
        for name in ("tolerance", "rotation_tolerance"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"env.operator.{name}={getattr(self, name)}; give a positive value")
        for name in ("lead_steps", "sight_steps", "delay_steps", "noise_std", "rotation_noise_std", "repeat_every"):
            if getattr(self, name) < 0:
                raise ConfigError(f"env.operator.{name}={getattr(self, name)}; give a value >= 0")


def pose_error(pos, quat, ref_pos, ref_quat) -> np.ndarray:
    """(dx, dy, dz, droll, dpitch, dyaw): translation and world-frame rotation vector from ref to actual."""
    import mink  # the env config importing this module stays light

    rot = (
        mink.SO3(np.asarray(quat, dtype=np.float64)) @ mink.SO3(np.asarray(ref_quat, dtype=np.float64)).inverse()
    ).log()
    return np.concatenate([np.asarray(pos) - np.asarray(ref_pos), rot])


def grasp_step(reference_actions: np.ndarray, arm: str) -> int:
    """Index of the first reference action that closes the arm's gripper (its command starts falling)."""
    g = reference_actions[:, GRIPPER[arm]]
    closing = np.flatnonzero(np.diff(g) < -1e-6)
    return int(closing[0] + 1) if len(closing) else len(g)


class SimulatedOperator:
    """Deterministic given (config, episode rng): call reset() per episode, then observe() after each step."""

    def __init__(self, config: OperatorConfig):
        self.config = config
        self.feedback = NO_FEEDBACK
        self.intent = NO_FEEDBACK  # what it meant; in language mode `feedback` is the parser's reading of `phrase`
        self.phrase: Phrase | None = None
        self.utterances: list[tuple[int, str]] = []  # (step, word meant) of each utterance of the episode
        self._silent = True

    @property
    def n_feedback(self) -> int:
        """How many utterances the episode has had so far: the number of the latest one."""
        return len(self.utterances)

    def reset(self, arm: str | None, reference: np.ndarray | None, grasp: int, rng: np.random.Generator):
        """reference: (grasp + 1, 7) grip pos+quat of the arm per step of the reference; None = stay silent."""
        self.feedback, self.intent, self.phrase, self.utterances = NO_FEEDBACK, NO_FEEDBACK, None, []
        self._silent = reference is None
        self._arm, self._reference, self._grasp, self._rng = arm, reference, grasp, rng
        # Spawning leaves rng's own stream, the noise's, as in the other modes.
        self._phrase_rng = rng.spawn(1)[0] if self.config.mode == "language" else None
        self.judge_step = max(1, grasp - self.config.lead_steps)
        self._visible_for = 0
        self._watched: deque[np.ndarray] = deque(maxlen=self.config.sight_steps)
        self._pending: tuple[int, Feedback, Phrase | None] | None = None
        self._next_check: int | None = None
        # The last repeat_every errors: at each check, those since the last utterance (or the last check).
        self._since: deque[np.ndarray] = deque(maxlen=self.config.repeat_every)

    def error(self, t: int, pos, quat) -> np.ndarray | None:
        """The faulty arm's true pose error against the reference at step t (the reference's grasp pose after
        it); None when the operator is silent (condition `none`)."""
        if self._silent:
            return None
        ref = self._reference[min(t, len(self._reference) - 1)]
        return pose_error(pos, quat, ref[:3], ref[3:])

    def _seen(self, errors: np.ndarray) -> np.ndarray:
        """errors (T, 6) as the operator sees them: one noise draw per judgement, added to every step."""
        c = self.config
        noise = np.concatenate(
            [
                self._rng.normal(0, c.noise_std, 3) if c.noise_std else np.zeros(3),
                self._rng.normal(0, c.rotation_noise_std, 3) if c.rotation_noise_std else np.zeros(3),
            ]
        )
        return errors + noise

    def _judge(self, t: int, pos, quat) -> tuple[str, np.ndarray]:
        """The first judgement, (word, error): from the watched steps, their mean error; with sight_steps 0, the
        moment's."""
        seen = self._seen(np.stack(self._watched) if self._watched else self.error(t, pos, quat)[None])
        word, _ = self._lasting_word(seen)
        return word, seen.mean(axis=0)

    def _rejudge(self) -> tuple[str, np.ndarray]:
        """A closed-loop judgement, (word, error), of the error it named: its word (or the opposite one, after an
        overshoot) if beyond tolerance at more than half the steps since the last utterance, with the mean error
        over the steps it was; `good` and the mean error otherwise. Errors along other axes, which it did not
        name (the base's own way of moving), it leaves alone."""
        seen = self._seen(np.stack(self._since))
        named = self._named
        word, beyond = self._lasting_word(seen, more_than=len(seen) // 2, words=(named, OPPOSITE[named]))
        return word, (seen[beyond] if word != "good" else seen).mean(axis=0)

    @property
    def _named(self) -> str:
        """The error the operator named: the first word it said of the episode."""
        return next(word for _, word in self.utterances if word in DIRECTIONS)

    def _lasting_word(
        self, errors: np.ndarray, more_than: int = 0, words: tuple[str, ...] | None = None
    ) -> tuple[str, np.ndarray]:
        """(word, the steps it is beyond tolerance at): the word beyond its tolerance at the most of `errors`
        (T, 6) (ties: the larger mean), if at more than `more_than` of them, else `good`. For one error it is
        token_for_error's word (no roll word)."""
        tolerances = np.repeat([self.config.tolerance, self.config.rotation_tolerance], 3)
        along = (errors / tolerances) @ _AXES.T  # (T, words)
        seen = (along > 1.0).sum(axis=0)
        if words is not None:  # only these words may be said
            seen = np.where(np.isin(_WORDS, words), seen, 0)
        if seen.max() <= more_than:
            return "good", np.zeros(len(errors), dtype=bool)
        ties = np.flatnonzero(seen == seen.max())
        word = ties[np.argmax(along.mean(axis=0)[ties])]
        return _WORDS[word], along[:, word] > 1.0

    def _utterance(self, token: str, error: np.ndarray) -> tuple[Feedback, Phrase | None]:
        """(what the policy gets, the phrase said in language mode)."""
        arm = ARM_ID[self._arm]
        if self.config.mode == "language":
            size = float(error @ DIRECTIONS[token]) if token in DIRECTIONS else 0.0
            phrase = say(token, size, self._arm, self._phrase_rng)
            return parse_feedback(phrase.text), phrase
        if self.config.mode == "discrete" or token == "good":
            return Feedback(token, np.zeros(6), arm), None
        if self.config.vector == "full":
            return Feedback(token, error, arm), None
        return Feedback.directional(token, float(error @ DIRECTIONS[token]), arm), None

    def _word(self, error: np.ndarray) -> str:
        # The vocabulary has no roll word: a person names the largest error they have a word for.
        nameable = error.copy()
        nameable[3] = 0.0
        return token_for_error(nameable, self.config.tolerance, self.config.rotation_tolerance)

    def _watch(self, t: int, pos, quat) -> None:
        """Keeps the last sight_steps errors; moves the moment up to t once the error has been nameable (not
        `good`) for sight_steps steps in a row."""
        error = self.error(t, pos, quat)
        self._watched.append(error)
        if t >= self.judge_step:
            return
        self._visible_for = self._visible_for + 1 if self._word(error) != "good" else 0
        if self._visible_for >= self.config.sight_steps:
            self.judge_step = t

    def observe(self, t: int, pos, quat) -> Feedback:
        """The latched feedback after step t, given the faulty arm's true grip pose at t."""
        if self._silent:
            return self.feedback
        c = self.config
        if c.sight_steps and t <= self.judge_step:
            self._watch(t, pos, quat)
        if self.utterances and c.repeat_every and t <= self._grasp:
            self._since.append(self.error(t, pos, quat))
        if t == self.judge_step:
            self._pending = (t + c.delay_steps, *self._utterance(*self._judge(t, pos, quat)))
        elif (
            self._pending is None
            and self._next_check is not None
            and self._next_check <= t <= self._grasp
            and any(word in DIRECTIONS for _, word in self.utterances)
        ):
            word, error = self._rejudge()
            if word == "good" and self.intent.token == "good":
                self._next_check = t + c.repeat_every  # nothing new to say: it goes on watching
            else:
                self._pending = (t + c.delay_steps, *self._utterance(word, error))
                self._next_check = None
        if self._pending is not None and t >= self._pending[0]:
            self._speak(t)
        return self.feedback

    def _speak(self, t: int) -> None:
        """Latches the pending utterance at step t, with its number; the closed loop checks again repeat_every later."""
        _, feedback, phrase = self._pending
        self._pending = None
        number = len(self.utterances) + 1
        if getattr(feedback, "understood", True):
            # A phrase the parser cannot read reaches no policy: what it hears stays as it was, as if nothing had
            # been said (a device does the same), so a misheard repeat cannot clear a correction.
            self.feedback = replace(feedback, utterance=number)
        self.phrase = None if phrase is None else replace(phrase, intent=replace(phrase.intent, utterance=number))
        self.intent = self.feedback if self.phrase is None else self.phrase.intent
        self.utterances.append((t, self.intent.token))
        self._next_check = t + self.config.repeat_every if self.config.repeat_every else None
