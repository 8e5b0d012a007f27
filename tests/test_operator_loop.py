"""The closed-loop operator (OperatorConfig.repeat_every > 0) against the error it sees, computed here by FK of the
faulty run against a clean run of the same actions, and the utterance numbers of the env's observations and info."""

from __future__ import annotations

from collections import Counter
from itertools import pairwise

import numpy as np
import pytest

import lerobot_policy_act_orpa  # noqa: F401  (registers the env)
from factories import cancel
from lerobot_orpa.core.feedback import DIRECTIONS, ENV_KEYS, FEEDBACK_UTTERANCE, OPPOSITE, Feedback, token_for_error
from lerobot_orpa.envs import AlohaOrpaEnv
from lerobot_orpa.envs.aloha_orpa import AlohaOrpaGymEnv
from lerobot_orpa.envs.failure import FailureConfig
from lerobot_orpa.envs.operator import OperatorConfig, SimulatedOperator, grasp_step, pose_error
from lerobot_orpa.envs.phrases import Phrase
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.language import parse_feedback
from lerobot_orpa.sim import scripted_trajectory

TRANSFER = "AlohaTransferCube-v0"
UTTERANCE = ENV_KEYS[FEEDBACK_UTTERANCE]
EVERY = 10
# Seed 1's right arm, 2.5 cm too far left: the operator names it at step 40 (sight_steps), the reference grasps at 131.
WORD, ARM, SEED, SIZE = "too_left", "right", 1, 0.025
TOL, ROT_TOL = OperatorConfig().tolerance, OperatorConfig().rotation_tolerance


def _env(condition="action_offset", **operator):
    failure = FailureConfig(condition=condition, directions=[WORD], arm=ARM, magnitude_min=SIZE, magnitude_max=SIZE)
    return AlohaOrpaGymEnv(
        task=TRANSFER, failure=failure, operator=OperatorConfig(**operator), observation_height=48, observation_width=64
    )


@pytest.fixture(scope="module")
def kinematics():
    return AlohaKinematics()


def _run(env, kinematics, command=lambda env, action: action):
    """The episode's scripted demo, each action passed through command(env, action), up to 5 steps past the
    reference grasp, beside the plain demo in a clean env. Returns (grasp, FK errors of the faulty arm against
    the clean run per step (index 0: before the first), observations per step, the last info)."""
    clean = _env("none")
    obs, info = env.reset(seed=SEED)
    clean.reset(seed=SEED)
    actions = scripted_trajectory(TRANSFER, env.episode.object_pose)
    grasp = grasp_step(actions, ARM)
    errors, observations = [None], [obs]
    for action in actions[: grasp + 5]:
        obs, _, _, _, info = env.step(command(env, action))
        ref, *_ = clean.step(action)
        errors.append(pose_error(*kinematics.fk(obs["agent_pos"], ARM), *kinematics.fk(ref["agent_pos"], ARM)))
        observations.append(obs)
    return grasp, errors, observations, info


def _word_since(errors, named: str | None = None) -> str:
    """token_for_error's word (no roll word) at more than half of these steps, else `good`; once a word is named,
    only that error counts: the named word or its opposite, beyond tolerance along its own axis."""
    if named is None:
        words = Counter(token_for_error(e * [1, 1, 1, 0, 1, 1], TOL, ROT_TOL) for e in errors)
        word, n = words.most_common(1)[0]
        return word if word != "good" and n > len(errors) // 2 else "good"
    counts = {w: sum(float(np.asarray(e) @ DIRECTIONS[w]) > TOL for e in errors) for w in (named, OPPOSITE[named])}
    word = max(counts, key=counts.get)
    return word if counts[word] > len(errors) // 2 else "good"


def _check_utterances(grasp, errors, observations, info):
    """Each utterance after the first is the word the FK errors since the previous one call for (at most EVERY
    steps), at least EVERY steps after it and not past the grasp; every check between them had nothing new to
    say; the observation's utterance number counts them; info lists them. Returns the utterances."""
    said = info["utterances"]
    steps = [s for s, _ in said]
    assert info["n_feedback"] == len(said) and said[0] == (40, WORD)
    assert _word_since(errors[1:41]) == WORD  # the first word: what it watched for sight_steps
    assert all(b - a >= EVERY for a, b in pairwise(steps)) and steps[-1] <= grasp
    for (prev, last_word), (step, word) in pairwise(said):
        assert word == _word_since(errors[prev + 1 : step + 1], WORD), (step, word)
        for check in range(prev + EVERY, step, EVERY):  # judged, and stayed silent
            assert _word_since(errors[check - EVERY + 1 : check + 1], WORD) == last_word == "good", check
    numbers = [int(obs[UTTERANCE][0]) for obs in observations]
    assert numbers == [sum(s <= t for s in steps) for t in range(len(observations))]
    return said


def test_the_closed_loop_operator_repeats_the_word_every_repeat_every_steps_while_the_error_persists(kinematics):
    """The demo runs under the fault throughout: the same word again every EVERY steps until the grasp, each a new
    utterance whose vector is the error along the word seen since the last one."""
    env = _env(mode="continuous", repeat_every=EVERY)
    grasp, errors, observations, info = _run(env, kinematics)
    said = _check_utterances(grasp, errors, observations, info)
    assert said == tuple((s, WORD) for s in range(40, grasp + 1, EVERY))
    for (prev, _), (step, _) in pairwise(said):
        seen = np.mean([e @ DIRECTIONS[WORD] for e in errors[prev + 1 : step + 1]])
        np.testing.assert_allclose(observations[step]["feedback.vector"], DIRECTIONS[WORD] * seen, atol=1e-6)
        assert seen == pytest.approx(SIZE, abs=0.003)


def test_the_closed_loop_operator_says_good_once_the_correction_has_taken_the_error_away(kinematics):
    """From the first word on, each action is the fault's exact undo: `good` at the next check, then silence, though
    it judges every EVERY steps until the grasp."""
    env = _env(repeat_every=EVERY)
    grasp, errors, observations, info = _run(
        env, kinematics, lambda env, a: cancel(env, a) if env.operator.n_feedback else a
    )
    said = _check_utterances(grasp, errors, observations, info)
    assert said == ((40, WORD), (50, "good"))
    assert all(_word_since(errors[c - EVERY + 1 : c + 1]) == "good" for c in range(60, grasp + 1, EVERY))


def test_the_closed_loop_operator_names_an_error_that_comes_back(kinematics):
    """The fault is undone while the latest word names it and comes back once `good` is said: the word and
    `good` take turns."""

    def correct_until_good(env, action):
        said = env.operator.utterances
        return cancel(env, action) if said and said[-1][1] != "good" else action

    env = _env(repeat_every=EVERY)
    grasp, errors, observations, info = _run(env, kinematics, correct_until_good)
    said = _check_utterances(grasp, errors, observations, info)
    assert [w for _, w in said] == [WORD, "good"] * (len(said) // 2) + [WORD] * (len(said) % 2)
    assert len(said) >= 6 and [s for s, _ in said] == list(range(40, grasp + 1, EVERY))


def test_the_closed_loop_operator_names_the_opposite_word_after_an_overshoot(kinematics):
    """After the first word the correction is applied twice over: the arm ends up as far right as it was left,
    and the operator says too_right, sized as it sees it."""
    env = _env(mode="continuous", repeat_every=EVERY)
    grasp, errors, observations, info = _run(
        env, kinematics, lambda env, a: a + 2 * (cancel(env, a) - a) if env.operator.n_feedback else a
    )
    said = _check_utterances(grasp, errors, observations, info)
    assert said[1:] == tuple((s, "too_right") for s in range(50, grasp + 1, EVERY))
    size = observations[50]["feedback.vector"] @ DIRECTIONS["too_right"]
    assert size == pytest.approx(SIZE, abs=0.005)


def test_the_one_shot_operator_says_exactly_one_word_utterance_number_one(kinematics):
    env = _env()
    grasp, errors, observations, info = _run(env, kinematics)
    assert info["utterances"] == ((40, WORD),) and info["n_feedback"] == 1
    assert [int(obs[UTTERANCE][0]) for obs in observations] == [0] * 40 + [1] * (len(observations) - 40)
    assert env.operator.feedback.utterance == 1


def test_without_a_failure_the_closed_loop_operator_never_speaks(kinematics):
    env = _env("none", repeat_every=EVERY)
    _, _, observations, info = _run(env, kinematics)
    assert info["utterances"] == () and info["n_feedback"] == 0
    assert all(int(obs[UTTERANCE][0]) == 0 for obs in observations)


def _loop(mode, seed, noise_std=0.005, steps=60):
    """A closed-loop operator watching a constant 2 cm left error; its (step, feedback, phrase) per utterance."""
    reference = np.tile([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (100, 1))
    op = SimulatedOperator(OperatorConfig(mode=mode, sight_steps=5, repeat_every=7, noise_std=noise_std))
    op.reset("left", reference, 99, np.random.default_rng(seed))
    out = []
    for t in range(1, steps):
        fb = op.observe(t, np.array([-0.02, 0.0, 0.0]), reference[0, 3:])
        if not out or fb.utterance != out[-1][1].utterance:
            out.append((t, fb, op.phrase))
    return op, out[1:]


@pytest.mark.parametrize("mode", ["continuous", "language"])
def test_the_closed_loop_operator_is_seeded(mode):
    """Same config and seed, the same utterances (noise, sizes, phrases); another seed, other sizes. In language
    mode each utterance is a new phrase, numbered as the feedback the policy gets."""
    op, said = _loop(mode, seed=0)
    _, again = _loop(mode, seed=0)
    _, other = _loop(mode, seed=1)
    assert [t for t, *_ in said] == [5, 12, 19, 26, 33, 40, 47, 54] and op.n_feedback == len(said)
    assert [fb.utterance for _, fb, _ in said] == list(range(1, len(said) + 1))
    for (t, fb, phrase), (t2, fb2, phrase2) in zip(said, again, strict=True):
        assert t == t2 and fb.as_frame().keys() == fb2.as_frame().keys()
        for key, value in fb.as_frame().items():
            np.testing.assert_array_equal(value, fb2.as_frame()[key])
        assert (phrase is None and phrase2 is None) or phrase.text == phrase2.text
    if mode == "continuous":
        assert not np.allclose([fb.vector for _, fb, _ in said], [fb.vector for _, fb, _ in other])
    else:
        assert all(p.intent.token == "too_left" and p.intent.utterance == fb.utterance for _, fb, p in said)
        assert len({p.text for _, _, p in said}) > 1


def test_utterances_survive_the_vector_envs_info_merging():
    """SyncVectorEnv (the env config's create_envs) keeps each env's (step, word) tuple; the features declare the
    utterance number."""
    cfg = AlohaOrpaEnv(
        failure=FailureConfig(condition="action_offset", directions=[WORD], arm=ARM),
        operator=OperatorConfig(repeat_every=EVERY),
        observation_height=48,
        observation_width=64,
    )
    assert cfg.features[UTTERANCE].shape == (1,)
    vec = cfg.create_envs(2)[cfg.type][0]
    obs, info = vec.reset(seed=[SEED, SEED + 1])
    assert list(info["utterances"]) == [(), ()] and obs[UTTERANCE].shape == (2, 1)
    envs = [e.unwrapped for e in vec.envs]
    demos = [scripted_trajectory(TRANSFER, e.episode.object_pose) for e in envs]
    for t in range(55):
        obs, _, _, _, info = vec.step(np.stack([d[t] for d in demos]))
    vec.close()
    for i, e in enumerate(envs):
        assert info["utterances"][i] == tuple(e.operator.utterances) and len(info["utterances"][i]) >= 2
        assert info["n_feedback"][i] == obs[UTTERANCE][i, 0] == e.operator.n_feedback


def test_a_phrase_the_parser_cannot_read_leaves_what_the_policy_hears_as_it_was():
    """In language mode a misheard repeat must not clear the correction: the latched feedback keeps the last
    understood utterance (and its number), while info still counts the phrase."""
    operator = SimulatedOperator(OperatorConfig(mode="language", repeat_every=EVERY))
    operator.reset(ARM, np.zeros((2, 7)), 1, np.random.default_rng(0))
    said = Feedback.directional(WORD, SIZE, ARM)
    operator._pending = (5, parse_feedback("too far left"), Phrase("too far left", said))
    operator._speak(5)
    heard = operator.feedback
    assert (heard.token, heard.utterance) == ("too_left", 1)
    operator._pending = (25, parse_feedback("mumble grumble"), Phrase("mumble grumble", said))
    operator._speak(25)
    assert operator.feedback is heard and operator.n_feedback == 2
    assert operator.phrase.text == "mumble grumble" and operator.utterances[-1] == (25, WORD)
