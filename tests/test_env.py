"""The aloha_orpa env: gymnasium's checker, seeding, the failure conditions, the simulated operator,
and feedback reaching select_action through real lerobot-eval (sync and async vector envs)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lerobot_policy_act_orpa  # noqa: F401  (registers the env)
from factories import cancel, fault_of
from lerobot_orpa.core.feedback import ARM_ID, DIRECTIONS, ROTATIONS, TOKEN_ID, TRANSLATIONS, VOCAB
from lerobot_orpa.core.tasks import SAMPLING_RANGES
from lerobot_orpa.envs import AlohaOrpaEnv
from lerobot_orpa.envs.aloha_orpa import AlohaOrpaGymEnv
from lerobot_orpa.envs.failure import FailureConfig, draw_episode
from lerobot_orpa.envs.operator import OperatorConfig, SimulatedOperator, pose_error
from lerobot_orpa.envs.phrases import ASK, DESCRIBE, HEDGE_FIT, HEDGES, NUMBER_WORDS, UNITS, hedge_size, say
from lerobot_orpa.errors import OrpaError
from lerobot_orpa.language import parse_feedback
from lerobot_orpa.sim import scripted_trajectory

TRANSFER, INSERTION = "AlohaTransferCube-v0", "AlohaInsertion-v0"
SMALL = {"observation_height": 48, "observation_width": 64}


def make(condition="none", task=TRANSFER, obs_type="state", operator=None, **failure):
    return AlohaOrpaGymEnv(
        task=task, obs_type=obs_type, failure=FailureConfig(condition=condition, **failure), operator=operator, **SMALL
    )


@pytest.mark.parametrize(
    "condition,task,obs_type",
    [
        ("none", TRANSFER, "state"),
        ("action_offset", TRANSFER, "state"),
        ("perception_offset", TRANSFER, "state"),
        ("object_shift", TRANSFER, "pixels_agent_pos"),
    ],
)
def test_check_env_passes(condition, task, obs_type):
    env = gym.make(f"gym_aloha_orpa/{task}", obs_type=obs_type, failure={"condition": condition}, **SMALL)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert set(obs) >= {"agent_pos", "feedback.token", "feedback.vector", "feedback.arm", "feedback.utterance"}
    assert ("environment_state" in obs) == (obs_type == "state")
    assert ("pixels" in obs) == (obs_type != "state")
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8


def test_same_seed_same_episode_and_object_shared_across_conditions():
    cfg = FailureConfig(condition="action_offset", directions=list(TRANSLATIONS), arm="any", seed=3)
    a, b = draw_episode(cfg, INSERTION, 11), draw_episode(cfg, INSERTION, 11)
    assert a.fault == b.fault
    np.testing.assert_array_equal(a.object_pose, b.object_pose)
    drawn = {
        (e.fault.word, round(e.fault.size, 6), e.fault.arm)
        for e in (draw_episode(cfg, INSERTION, s) for s in range(20))
    }
    assert len(drawn) > 10  # parameters vary with the seed
    none = draw_episode(FailureConfig(), INSERTION, 11)
    np.testing.assert_array_equal(none.object_pose, a.object_pose)  # paired across conditions
    assert 0.02 <= a.fault.size <= 0.03

    env1, env2 = make("perception_offset", directions=["too_far"]), make("perception_offset", directions=["too_far"])
    o1, _ = env1.reset(seed=4)
    o2, _ = env2.reset(seed=4)
    action = np.r_[o1["agent_pos"][:7], o1["agent_pos"][7:]]
    for _ in range(5):
        o1, *_ = env1.step(action)
        o2, *_ = env2.step(action)
    for key in o1:
        np.testing.assert_array_equal(o1[key], o2[key])


def test_perception_offset_displaces_only_the_observation():
    env = make(
        "perception_offset", task=INSERTION, directions=["too_left"], arm="left", magnitude_min=0.03, magnitude_max=0.03
    )
    obs, _ = env.reset(seed=2)
    true = env._sim.env_state()
    np.testing.assert_allclose(obs["environment_state"][7:10] - true[7:10], [-0.03, 0, 0], atol=1e-12)  # socket
    np.testing.assert_array_equal(obs["environment_state"][:7], true[:7])  # the peg is the right arm's
    np.testing.assert_array_equal(true, env.episode.object_pose)


@pytest.mark.parametrize("direction", ["too_left", "too_right", "too_far", "too_close"])
def test_object_shift_starts_outside_the_demo_range(direction):
    ep = draw_episode(FailureConfig(condition="object_shift", directions=[direction], arm="right"), INSERTION, 5)
    (x_lo, x_hi), (y_lo, y_hi), _ = SAMPLING_RANGES["peg"]
    x, y = ep.object_pose[:2]
    axis, sign = int(np.flatnonzero(DIRECTIONS[direction][:3])[0]), DIRECTIONS[direction][:3].sum()
    edge = {(0, 1): x_hi, (0, -1): x_lo, (1, 1): y_hi, (1, -1): y_lo}[axis, sign]
    assert (x, y)[axis] == pytest.approx(edge + sign * ep.fault.size)
    assert not (x_lo <= x <= x_hi and y_lo <= y <= y_hi)


def test_bad_configs_name_the_flag():
    with pytest.raises(OrpaError, match="env.failure.condition"):
        FailureConfig(condition="sideways")
    with pytest.raises(OrpaError, match="env.failure.directions"):
        FailureConfig(directions=["too_sideways"])
    with pytest.raises(OrpaError, match="env.failure.directions"):
        FailureConfig(condition="object_shift", directions=["too_high"])
    with pytest.raises(OrpaError, match="magnitude_min"):
        FailureConfig(magnitude_min=0.05, magnitude_max=0.01)
    with pytest.raises(OrpaError, match="env.operator.mode"):
        OperatorConfig(mode="telepathic")
    with pytest.raises(OrpaError, match="obs_type=state"):
        AlohaOrpaEnv(obs_type="pixels_agent_pos", failure=FailureConfig(condition="perception_offset"))
    with pytest.raises(OrpaError, match="env.task"):
        AlohaOrpaEnv(task="AlohaJuggle-v0")


def _run_scripted(env, seed, steps):
    """Executes the episode's own scripted demo; returns the (step, token, vector, arm) of each change."""
    obs, _ = env.reset(seed=seed)
    actions = scripted_trajectory(env.task, env.episode.object_pose)
    changes, last = [], 0
    for t, a in enumerate(actions[:steps], start=1):
        obs, *_ = env.step(a)
        if int(obs["feedback.token"][0]) != last:
            last = int(obs["feedback.token"][0])
            changes.append((t, last, obs["feedback.vector"].copy(), int(obs["feedback.arm"][0])))
    return changes


def test_operator_names_the_injected_direction_and_stays_silent_without_failure():
    """A perfectly executed demo + an action_offset: the operator's word is the offset's own word (at the
    grasp moment: sight_steps 0; the earlier moment is the next test's)."""
    env = make("none", operator=OperatorConfig(mode="continuous", delay_steps=3, sight_steps=0))
    env.reset(seed=1)
    judge = None
    assert _run_scripted(env, seed=1, steps=160) == []  # `none`: silent
    for word in (*TRANSLATIONS, *ROTATIONS):
        size = 0.15 if word in ROTATIONS else 0.025
        env.failure = FailureConfig(
            condition="action_offset", directions=[word], arm="right", magnitude_min=size, magnitude_max=size
        )
        changes = _run_scripted(env, seed=1, steps=env.operator.judge_step + 4 if judge else 160)
        judge = env.operator.judge_step
        assert len(changes) == 1, (word, changes)
        step, token, vector, arm = changes[0]
        assert (token, arm) == (TOKEN_ID[word], 2), word
        assert step == judge + 3  # spoken delay_steps after the judging moment
        expected = DIRECTIONS[word] * size
        # within the fault's IK accuracy (3 mm, 0.03 rad) and tracking; a translation fault leaves the
        # orientation free (the smallest joint change), which turns the gripper by less than the operator's
        # rotation tolerance, so it is seen but never named
        np.testing.assert_allclose(vector[:3], expected[:3], atol=0.006, err_msg=word)
        rotation_atol = 0.035 if word in ROTATIONS else 0.1
        np.testing.assert_allclose(vector[3:], expected[3:], atol=rotation_atol, err_msg=word)


def test_the_faults_undo_runs_the_arm_where_the_command_alone_would():
    """The fault's exact undo (oracle_correction.py --cancel): from step 30 the faulty arm is commanded the demo's
    action undone through the fault's own solver, and runs the clean run's joints; subtracting the fault's
    last change alone leaves a 0.2 rad turn's gripper 2 cm and 0.1 rad off."""
    actions = scripted_trajectory(TRANSFER, draw_episode(FailureConfig(), TRANSFER, 3).object_pose)
    assert fault_of(make("none")) is None
    runs = {}
    for rule in ("undo", "subtract"):
        clean = make("none")
        faulty = make(
            "action_offset", directions=["too_cw"], arm="right", rotation_magnitude_min=0.2, rotation_magnitude_max=0.2
        )
        clean.reset(seed=3)
        faulty.reset(seed=3)
        for t, a in enumerate(actions[:60]):
            clean.step(a)
            if t < 30:
                faulty.step(a)
            else:
                faulty.step(cancel(faulty, a) if rule == "undo" else a - fault_of(faulty).applied)
            if t == 29:
                assert np.abs(fault_of(faulty).applied[7:13]).max() > 0.1  # the turn is a large wrist change
                np.testing.assert_array_equal(fault_of(faulty).applied[np.r_[0:7, 13]], np.zeros(8))
        runs[rule] = pose_error(*faulty._sim.gripper_pose("right"), *clean._sim.gripper_pose("right"))
        if rule == "undo":
            np.testing.assert_allclose(faulty._sim.qpos(), clean._sim.qpos(), atol=2e-3)
    assert np.linalg.norm(runs["undo"][:3]) < 1e-3 and np.linalg.norm(runs["undo"][3:]) < 5e-3
    assert np.linalg.norm(runs["subtract"][:3]) > 0.01 and np.linalg.norm(runs["subtract"][3:]) > 0.05


def test_operator_discrete_mode_noise_and_repeat():
    """The closed-loop operator says the fault's word again every repeat_every steps while it persists, until the
    grasp; going in, the arm pushed 2.9 cm close is also seen 2-3 cm left, and named so (test_operator_loop.py)."""
    op = OperatorConfig(mode="discrete", repeat_every=5, noise_std=0.001)
    env = make("action_offset", directions=["too_close"], arm="right", operator=op)
    changes = _run_scripted(env, seed=1, steps=160)
    assert changes[0][1] == TOKEN_ID["too_close"]
    np.testing.assert_array_equal(changes[0][2], np.zeros(6))  # discrete: no vector
    said = env.operator.utterances
    assert [w for s, w in said if s < 120] == ["too_close"] * 16 and said[-1][0] <= 131  # every 5 steps from 40


def test_operator_with_sight_steps_speaks_once_an_error_has_lasted_that_long():
    """A blip shorter than sight_steps is not named; a lasting error is, that many steps after it showed,
    well before the grasp moment; an arm that stays on its reference is judged `good` at the grasp moment."""
    from lerobot_orpa.envs.operator import SimulatedOperator

    reference = np.tile([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (100, 1))
    quat = reference[0, 3:]
    op = SimulatedOperator(OperatorConfig(lead_steps=40, sight_steps=5))
    op.reset("right", reference, 99, np.random.default_rng(0))
    assert op.judge_step == 59
    said = {}
    for t in range(1, 100):
        off = 0.02 if (3 <= t <= 5 or t >= 10) else 0.0  # a 3-step blip, then a lasting error from step 10
        fb = op.observe(t, np.array([off, 0.0, 0.0]), quat)
        said.setdefault(fb.token, t)
    assert said == {"none": 1, "too_right": 14} and op.judge_step == 14 and op.n_feedback == 1

    op.reset("right", reference, 99, np.random.default_rng(0))
    spoken = [op.observe(t, np.zeros(3), quat).token for t in range(1, 100)]
    assert spoken.index("good") + 1 == 59


def test_operator_names_the_error_it_watched_not_the_last_steps_sag():
    """Seen too far left for all 5 watched steps and too low (by more) for the last 2: the word is too_left,
    where the moment's own error says too_low. Two errors seen as often: the larger one on average."""
    from lerobot_orpa.envs.operator import SimulatedOperator

    reference = np.tile([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (100, 1))
    quat = reference[0, 3:]
    op = SimulatedOperator(OperatorConfig(lead_steps=40, sight_steps=5))
    for sag, word in ((lambda t: -0.03 if t >= 4 else 0.0, "too_left"), (lambda t: -0.03, "too_low")):
        op.reset("left", reference, 99, np.random.default_rng(0))
        for t in range(1, 8):
            fb = op.observe(t, np.array([-0.02, 0.0, sag(t)]), quat)
        assert op.judge_step == 5 and fb.token == word
        assert op._word(np.array([-0.02, 0.0, sag(5), 0, 0, 0])) == "too_low"  # the moment alone


def test_continuous_operator_sizes_the_error_it_watched():
    """2 cm left for 3 watched steps, 3 cm for the last 2: "2.4 cm too left", not the moment's 3 cm."""
    from lerobot_orpa.envs.operator import SimulatedOperator

    reference = np.tile([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (100, 1))
    op = SimulatedOperator(OperatorConfig(mode="continuous", lead_steps=40, sight_steps=5))
    op.reset("left", reference, 99, np.random.default_rng(0))
    for t in range(1, 7):
        fb = op.observe(t, np.array([-0.02 if t <= 3 else -0.03, 0.0, 0.0]), reference[0, 3:])
    assert fb.token == "too_left"
    np.testing.assert_allclose(fb.vector, [-0.024, 0, 0, 0, 0, 0], atol=1e-7)


@pytest.mark.parametrize("vector, expected", [("named", [-0.02, 0, 0]), ("full", [-0.02, 0.006, -0.008])])
def test_continuous_operator_gives_the_word_with_its_size_or_the_whole_error(vector, expected):
    """`named`: the word's direction times the error along it (the other axes are within tolerance, as a
    person saying "2 cm too left" leaves them out); `full`: the whole error the operator sees."""
    from lerobot_orpa.envs.operator import SimulatedOperator

    reference = np.tile([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (60, 1))
    op = SimulatedOperator(OperatorConfig(mode="continuous", vector=vector, lead_steps=10, sight_steps=0))
    op.reset("left", reference, 59, np.random.default_rng(0))
    for t in range(1, 60):
        fb = op.observe(t, np.array([-0.02, 0.006, -0.008]), reference[0, 3:])
    assert fb.token == "too_left" and fb.arm == 1
    np.testing.assert_allclose(fb.vector, [*expected, 0, 0, 0], atol=1e-7)
    with pytest.raises(OrpaError, match="env.operator.vector"):
        OperatorConfig(vector="loud")


def _spoken(seed: int, n: int):
    """n phrases for random (word or `good`, size, arm), from one seeded rng: [(word, size, arm, Phrase)]."""
    rng = np.random.default_rng(seed)
    words = [*DIRECTIONS, "good"]
    said = []
    for _ in range(n):
        word, arm = words[int(rng.integers(len(words)))], ("left", "right")[int(rng.integers(2))]
        size = float(rng.uniform(0.05, 0.6) if word in ROTATIONS else rng.uniform(0.005, 0.06))
        said.append((word, size, arm, say(word, size, arm, rng)))
    return said


def _opposite(word: str) -> str:
    return next(w for w, d in DIRECTIONS.items() if (d == -DIRECTIONS[word]).all())


def test_language_phrases_are_seeded_and_varied():
    """Same rng, same phrases; another seed, others. They describe and ask, name the arm or not, give sizes in
    digits and number words in cm, mm, inches and degrees, hedge, and praise."""
    texts = [p.text for *_, p in _spoken(0, 1500)]
    assert texts == [p.text for *_, p in _spoken(0, 1500)]
    assert texts != [p.text for *_, p in _spoken(1, 1500)]
    assert len(set(texts)) > 1000
    joined = "\n".join(texts)
    for piece in (
        "too far left",
        "move right",
        "left arm",
        "right gripper",
        " cm",
        " mm",
        " inch",
        " degrees",
        "two ",
        "a bit",
        "slightly",
        "a lot",
        "perfect",
        "looks good",
        "that's it",
        ", about ",
    ):
        assert piece in joined, piece


def test_each_phrase_means_the_word_size_and_arm_the_operator_saw():
    """The generator's bookkeeping: the intent is the word; the arm when the text names it, else 0; the size said
    (a number and unit in the text) as the vector along the word, within half a rounding step of what was seen,
    or a hedge's size, within HEDGE_FIT of it unless beyond all hedges; zeros without either. A description
    names the error's direction, a request the opposite one."""
    for word, size, arm, phrase in _spoken(2, 3000):
        intent, text = phrase.intent, phrase.text
        assert intent.token == word, text
        named = re.search(r"\b(left|right) (arm|gripper|hand)\b", text)
        assert intent.arm == (ARM_ID[arm] if named else 0) and (not named or named[1] == arm), text
        hedges = {level: [h for (_, lv), hs in HEDGES.items() if lv == level for h in hs] for _, level in HEDGES}
        plain = text.replace("too much", "too")  # "tilted up too much" is no hedge
        found = {level for level, hs in hedges.items() if any(re.search(rf"\b{h}\b", plain) for h in hs)}
        assert phrase.hedge in found if phrase.hedge else not found, text
        if phrase.hedge is not None:
            meant = hedge_size(word, phrase.hedge)
            np.testing.assert_allclose(intent.vector, DIRECTIONS[word] * meant, rtol=1e-6, err_msg=text)
            sizes = [hedge_size(word, level) for level in ("tiny", "small", "large")]
            assert 1 / HEDGE_FIT <= size / meant <= HEDGE_FIT or not min(sizes) < size < max(sizes), text
        if phrase.said is None:
            assert not re.search(r"\d|\b(cm|mm|inch|inches|deg|degrees?)\b", text), text
            if phrase.hedge is None:
                np.testing.assert_array_equal(intent.vector, np.zeros(6), err_msg=text)
            continue
        assert phrase.hedge is None, text
        value, unit = phrase.said
        one, spellings, steps = UNITS[unit]
        number = rf"({value:g}|{NUMBER_WORDS[int(value)]})" if value == int(value) and value <= 20 else f"{value:g}"
        units = "|".join(re.escape(s) for pair in spellings for s in pair)
        assert re.search(rf"\b{number} ({units})\b", text), text
        np.testing.assert_allclose(intent.vector, DIRECTIONS[word] * value * one, rtol=1e-6, err_msg=text)
        assert abs(value * one - size) <= max(steps) * one / 2 + 1e-9, text
    keys = {
        "too_left": r"\bleft\b",
        "too_right": r"\bright\b",
        "too_far": r"far|away|further",
        "too_close": r"close|near|toward",
        "too_high": r"high|\bup\b|raise",
        "too_low": r"low|down",
        "too_cw": r"(?<!counter)(?<!counter-)(?<!anti)clockwise",
        "too_ccw": r"counter-?clockwise|anticlockwise",
        "tilted_up": r"\bup\b",
        "tilted_down": r"\bdown\b",
    }
    for word in DIRECTIONS:
        for text in DESCRIBE[word]:
            assert re.search(keys[word], text) and not re.search(keys[_opposite(word)], text), (word, text)
        for text in ASK[word]:
            assert re.search(keys[_opposite(word)], text) and not re.search(keys[word], text), (word, text)


def _language_operator(noise_std=0.0, seed=0):
    reference = np.tile([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (100, 1))
    op = SimulatedOperator(OperatorConfig(mode="language", lead_steps=40, sight_steps=5, noise_std=noise_std))
    op.reset("left", reference, 99, np.random.default_rng(seed))
    return op, reference[0, 3:]


def test_language_operator_gives_the_policy_the_parsers_reading_of_its_phrase():
    """What reaches the policy is parse_feedback(phrase), whatever the parser makes of it; the operator's own
    intent is the word it saw, with the arm and size as phrased."""
    for seed in range(20):
        op, quat = _language_operator(seed=seed)
        for t in range(1, 8):
            fb = op.observe(t, np.array([-0.025, 0.0, 0.0]), quat)
            assert (op.phrase is None) == (t < 5) and (fb.token == "none") == (t < 5 or not fb.understood)
        parsed = parse_feedback(op.phrase.text)
        assert fb.as_json() == parsed.as_json() and fb is op.feedback
        assert op.intent == op.phrase.intent and op.intent.token == "too_left" and op.intent.arm in (0, 1)


def test_language_mode_draws_the_noise_as_the_other_modes():
    """The phrase has a stream of its own: the noisy word and size seen are continuous mode's, and the episode
    rng has been drawn from exactly as much."""
    for seed in range(10):
        op, quat = _language_operator(noise_std=0.01, seed=seed)
        reference = np.tile([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (100, 1))
        cont = SimulatedOperator(OperatorConfig(mode="continuous", lead_steps=40, sight_steps=5, noise_std=0.01))
        cont.reset("left", reference, 99, np.random.default_rng(seed))
        for t in range(1, 8):
            op.observe(t, np.array([-0.025, 0.0, 0.0]), quat)
            cont.observe(t, np.array([-0.025, 0.0, 0.0]), quat)
        assert op._rng.bit_generator.state == cont._rng.bit_generator.state
        assert op.intent.token == cont.feedback.token, seed
        if op.phrase.said is not None:
            value, unit = op.phrase.said
            one, _, steps = UNITS[unit]
            seen = float(cont.feedback.vector @ DIRECTIONS[cont.feedback.token])
            assert abs(value * one - seen) <= max(steps) * one / 2 + 1e-6, (op.phrase.text, seen)
    with pytest.raises(OrpaError, match="env.operator.vector='full' with env.operator.mode=language"):
        OperatorConfig(mode="language", vector="full")


def test_language_env_puts_the_phrase_and_its_reading_in_info():
    env = make("action_offset", directions=["too_high"], arm="right", operator=OperatorConfig(mode="language"))
    _, info = env.reset(seed=0)
    assert info["feedback_text"] == "" and info["feedback_parse"] == {}
    actions = scripted_trajectory(env.task, env.episode.object_pose)
    for a in actions[: env.operator.judge_step]:
        obs, _, _, _, info = env.step(a)
    parsed = parse_feedback(info["feedback_text"])
    assert info["feedback_text"] and info["feedback_parse"] == parsed.as_json()
    assert env.operator.intent.token == "too_high" and info["feedback_token"] == TOKEN_ID[parsed.token]
    np.testing.assert_array_equal(obs["feedback.vector"], parsed.vector)
    assert int(obs["feedback.arm"][0]) == parsed.arm
    assert "failure_direction" in info and "n_feedback" in info


@pytest.mark.skipif(
    not parse_feedback("move left").understood, reason="the placeholder parser knows only the vocabulary's words"
)
def test_the_parser_reads_the_operators_phrases_as_meant():
    """The grammar against the generator: at least 95% of the phrases parse to what the operator meant."""
    said = _spoken(3, 3000)
    wrong = []
    for *_, phrase in said:
        parsed = parse_feedback(phrase.text)
        meant = phrase.intent
        same = (parsed.token, parsed.arm) == (meant.token, meant.arm) and np.allclose(
            parsed.vector, meant.vector, rtol=1e-5, atol=1e-7
        )
        if not same:
            wrong.append(
                f"{phrase.text!r}: meant {meant.token} arm {meant.arm} {meant.vector.tolist()}, "
                f"read {parsed.token} arm {parsed.arm} {parsed.vector.tolist()} ({parsed.reason})"
            )
    share = 1 - len(wrong) / len(said)
    print(f"agreement {share:.4f} ({len(said) - len(wrong)}/{len(said)})", *wrong[:100], sep="\n")
    assert share >= 0.95


def test_a_physics_blow_up_ends_the_episode_as_a_failure():
    """MuJoCo's PhysicsError ends that episode (a failure, on its last valid observation), not the run."""
    env = make(
        "action_offset", directions=["too_cw"], arm="right", rotation_magnitude_min=0.15, rotation_magnitude_max=0.3
    )
    obs, _ = env.reset(seed=3)
    action = scripted_trajectory(TRANSFER, env.episode.object_pose)[0]
    obs, *_ = env.step(action)
    env._sim.physics.data.qvel[8] = 1e12  # what a ~3 rad joint-target flip at 50 Hz did to the right waist
    after, reward, terminated, truncated, info = env.step(action)
    assert (terminated, truncated, reward, info["is_success"], info["physics_error"]) == (True, False, 0.0, False, True)
    np.testing.assert_array_equal(after["agent_pos"], obs["agent_pos"])
    assert env.render().shape == (48, 64, 3)
    obs, info = env.reset(seed=3)
    assert np.isfinite(obs["agent_pos"]).all() and not info["physics_error"]
    assert not env.step(action)[4]["physics_error"]


def test_render_overlays_the_feedback():
    env = make("action_offset", directions=["too_left"], arm="right")
    env.reset(seed=1)
    before = env.render()
    _run_scripted(env, seed=1, steps=env.operator.judge_step + 1)
    after = env.render()
    assert env.operator.feedback.token == "too_left"
    yellow = lambda f: int(((f[..., 0] > 200) & (f[..., 1] > 200) & (f[..., 2] < 80)).sum())  # noqa: E731
    assert yellow(before) > 0 and yellow(after) != yellow(before)


def test_make_policy_from_the_env_features():
    from lerobot.policies.act.configuration_act import ACTConfig
    from lerobot.policies.factory import make_policy

    policy = make_policy(
        ACTConfig(device="cpu", pretrained_backbone_weights=None), env_cfg=AlohaOrpaEnv(task=INSERTION)
    )
    assert policy.config.input_features["observation.environment_state"].shape == (14,)
    assert policy.config.input_features["observation.state"].shape == (14,)
    assert AlohaOrpaEnv(obs_type="pixels_agent_pos").features["pixels/top"].shape == (480, 640, 3)


SPY = textwrap.dedent(
    """
    import json, sys
    if __name__ == "__main__":  # forkserver workers re-import this file
        import gymnasium as gym
        import lerobot_orpa.policies.act_ik.modeling_act_ik as m
        path = sys.argv.pop(1)
        log, infos = open(path, "w"), open(path + ".info", "w")
        select = m.ActIkPolicy.select_action
        def spy(self, batch):
            log.write(json.dumps({k: batch[k].tolist() for k in batch if "feedback" in k}) + "\\n")
            return select(self, batch)
        m.ActIkPolicy.select_action = spy
        def spy_vector(step):  # the merged info lerobot-eval's rollout gets from the vector env
            def spied(self, actions):
                out = step(self, actions)
                infos.write(json.dumps({k: out[4][k].tolist() for k in ("utterances", "n_feedback")}) + "\\n")
                return out
            return spied
        for cls in (gym.vector.SyncVectorEnv, gym.vector.AsyncVectorEnv):
            cls.step = spy_vector(cls.step)
        from lerobot.scripts.lerobot_eval import main
        main()
    """
)


@pytest.fixture(scope="module")
def act_ik_checkpoint(tmp_path_factory):
    from factories import make_tiny_act
    from lerobot_orpa.policies.act_ik.make_checkpoint import MakeCheckpointConfig, make_checkpoint

    root = tmp_path_factory.mktemp("ckpt")
    return make_checkpoint(MakeCheckpointConfig(base=str(make_tiny_act(root / "act")), out=str(root / "act_ik")))


@pytest.mark.parametrize(
    ("flag", "message"),
    [
        ("--env.failure.condition=sideways", "env.failure.condition='sideways'; use one of"),
        ("--env.operator.mode=loud", "env.operator.mode='loud'; use one of"),
        ("--env.task=AlohaJuggle-v0", "--env.task='AlohaJuggle-v0' is an unknown task"),
    ],
)
def test_lerobot_eval_prints_a_bad_env_flag_and_its_fix(tmp_path, flag, message):
    lerobot_eval = Path(sys.executable).parent / "lerobot-eval"
    cmd = [str(lerobot_eval), "--policy.type=act", "--env.type=aloha_orpa", flag, f"--output_dir={tmp_path / 'eval'}"]
    out = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "HF_HUB_OFFLINE": "1"}, timeout=300)
    assert f"error: {message}" in out.stderr + out.stdout
    assert "Traceback" not in out.stderr and not (tmp_path / "eval").exists()


@pytest.mark.slow
@pytest.mark.parametrize("use_async", ["false", "true"])
def test_feedback_reaches_select_action_through_lerobot_eval(act_ik_checkpoint, tmp_path, use_async):
    spy, log = tmp_path / "spy.py", tmp_path / "batches.jsonl"
    spy.write_text(SPY)
    cmd = [
        sys.executable,
        str(spy),
        str(log),
        f"--policy.path={act_ik_checkpoint}",
        "--policy.device=cpu",
        "--env.type=aloha_orpa",
        f"--env.task={TRANSFER}",
        "--env.failure.condition=action_offset",
        "--env.failure.directions=[too_left]",
        "--env.failure.magnitude_min=0.02",
        "--env.failure.magnitude_max=0.03",
        "--env.failure.arm=right",
        "--env.failure.seed=0",
        "--env.operator.mode=discrete",
        "--env.episode_length=115",
        "--env.observation_height=32",
        "--env.observation_width=48",
        "--eval.n_episodes=2",
        "--eval.batch_size=2",
        f"--eval.use_async_envs={use_async}",
        f"--output_dir={tmp_path / 'eval'}",
    ]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    result = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2
    batches = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(batches) == 115
    tokens = np.array([b["observation.feedback.token"] for b in batches])[..., 0]  # (steps, envs)
    arms = np.array([b["observation.feedback.arm"] for b in batches])[..., 0]
    assert tokens.shape == (115, 2) and (tokens[0] == 0).all()
    # The operator speaks once, on every env, and the word is latched in every later batch.
    spoken = tokens[-1]
    assert (spoken != 0).all() and (arms[-1] == 2).all()
    first = (tokens != 0).argmax(axis=0)
    for e in range(2):
        assert (tokens[first[e] :, e] == spoken[e]).all() and (tokens[: first[e], e] == 0).all()
    assert np.array(batches[-1]["observation.feedback.vector"]).shape == (2, 6)
    # Utterance 1, numbered in the observation; info's (step, word) survives the vector env and the rollout. The
    # batch before step k + 1 holds the observation after step k.
    numbers = np.array([b["observation.feedback.utterance"] for b in batches])[..., 0]
    infos = [json.loads(line) for line in Path(f"{log}.info").read_text().splitlines()]
    assert len(infos) == 115
    for e in range(2):
        assert (numbers[: first[e], e] == 0).all() and (numbers[first[e] :, e] == 1).all()
        assert infos[-1]["utterances"][e] == [[int(first[e]), VOCAB[spoken[e]]]] and infos[-1]["n_feedback"][e] == 1
        assert infos[first[e] - 2]["utterances"][e] == []  # infos[k] is step k + 1's


SAID_SPY = textwrap.dedent(
    """
    import json, sys
    import lerobot_orpa.envs.aloha_orpa as e
    import lerobot_orpa.policies.act_ik.modeling_act_ik as m
    from lerobot_orpa.sim import scripted_trajectory
    batches, said = open(sys.argv.pop(1), "w"), open(sys.argv.pop(1), "w")
    select, step = m.ActIkPolicy.select_action, e.AlohaOrpaGymEnv.step
    def spy(self, batch):
        batches.write(json.dumps({k: batch[k].tolist() for k in batch if "feedback" in k}) + "\\n")
        return select(self, batch)
    def spy_step(self, action):  # the episode's scripted demo runs instead, so the operator sees the fault alone
        if self._t == 0:
            self.demo = scripted_trajectory(self.task, self.episode.object_pose)
        out = step(self, self.demo[self._t])
        said.write(json.dumps({"seed": self._seed, "t": self._t, "text": out[4]["feedback_text"]}) + "\\n")
        return out
    m.ActIkPolicy.select_action, e.AlohaOrpaGymEnv.step = spy, spy_step
    from lerobot.scripts.lerobot_eval import main
    main()
    """
)


@pytest.mark.slow
def test_the_parsed_phrase_reaches_select_action_through_lerobot_eval(act_ik_checkpoint, tmp_path):
    """--env.operator.mode=language: at every step the batch's feedback is parse_feedback of the phrase the env
    said. The envs run their scripted demos under the fault (the spy's env step), and failure seed 100 has the
    first one say "too left", which any parser reads, the second "move to the right by 1 inch"."""
    spy, batches_log, said_log = tmp_path / "spy.py", tmp_path / "batches.jsonl", tmp_path / "said.jsonl"
    spy.write_text(SAID_SPY)
    cmd = [
        sys.executable,
        str(spy),
        str(batches_log),
        str(said_log),
        f"--policy.path={act_ik_checkpoint}",
        "--policy.device=cpu",
        "--env.type=aloha_orpa",
        f"--env.task={TRANSFER}",
        "--env.failure.condition=action_offset",
        "--env.failure.directions=[too_left]",
        "--env.failure.magnitude_min=0.02",
        "--env.failure.magnitude_max=0.03",
        "--env.failure.arm=right",
        "--env.failure.seed=100",
        "--env.operator.mode=language",
        "--env.episode_length=60",
        "--env.observation_height=32",
        "--env.observation_width=48",
        "--eval.n_episodes=2",
        "--eval.batch_size=2",
        "--eval.use_async_envs=false",
        "--seed=1000",
        f"--output_dir={tmp_path / 'eval'}",
    ]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    result = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    batches = [json.loads(line) for line in batches_log.read_text().splitlines()]
    said = [json.loads(line) for line in said_log.read_text().splitlines()]
    texts = {seed: [s["text"] for s in said if s["seed"] == seed] for seed in (1000, 1001)}
    assert len(batches) == 60 and [len(t) for t in texts.values()] == [60, 60]
    assert (texts[1000][-1], texts[1001][-1]) == ("too left", "move to the right by 1 inch")
    for k in range(1, 60):  # the batch before step k+1 holds the observation after step k
        for e, seed in enumerate((1000, 1001)):
            text = texts[seed][k - 1]
            meant = parse_feedback(text) if text else None
            assert batches[k]["observation.feedback.token"][e] == [TOKEN_ID[meant.token] if meant else 0], (k, text)
            if meant:
                assert batches[k]["observation.feedback.arm"][e] == [meant.arm]
                np.testing.assert_array_equal(batches[k]["observation.feedback.vector"][e], meant.vector)
    assert batches[-1]["observation.feedback.token"][0] == [TOKEN_ID["too_left"]]


@pytest.mark.parametrize("name", ["transfer_action_offset.json", "insertion_perception_offset.json"])
def test_example_configs_parse(name):
    import draccus
    from lerobot.configs.eval import EvalPipelineConfig

    path = Path(__file__).parents[1] / "configs" / "env" / name
    cfg = draccus.parse(EvalPipelineConfig, config_path=str(path), args=["--env.failure.seed=7"])
    assert isinstance(cfg.env, AlohaOrpaEnv) and cfg.env.failure.seed == 7
    assert cfg.env.failure.condition == json.loads(path.read_text())["env"]["failure"]["condition"]
