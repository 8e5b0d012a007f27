"""act_orpa on real lerobot: construction, inference semantics, processors, errors, save/load."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from hypothesis import example, given, settings
from hypothesis import strategies as st
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors

from factories import ENV_DIM, STATE_DIM, act_stats, make_tiny_act
from lerobot_orpa.core.feedback import (
    FEEDBACK_ARM,
    FEEDBACK_TOKEN,
    FEEDBACK_VECTOR,
    PERTURBED_ACTION,
    TOKEN_ID,
    Feedback,
    FeedbackError,
)
from lerobot_orpa.core.robot import ARM_JOINTS
from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig
from lerobot_orpa.policies.act_orpa.modeling_act_orpa import RELATIVE_FLOOR_RAD, ActOrpaPolicy
from lerobot_orpa.policies.act_orpa.processor_act_orpa import make_act_orpa_pre_post_processors
from lerobot_orpa.policies.frozen_base import BasePolicyError, PolicyConfigError, act_config_from_dict, read_feedback


def orpa_config(base, **kw) -> ActOrpaConfig:
    cfg = ActOrpaConfig(base_policy_path=str(base), device="cpu", **kw)
    base_cfg = act_config_from_dict(cfg.base_config)
    cfg.input_features = dict(base_cfg.input_features)
    cfg.output_features = dict(base_cfg.output_features)
    return cfg


def randomize_head(policy: ActOrpaPolicy, scale: float = 1.0) -> None:
    """An untrained updater outputs zero; give it a non-zero head so residuals are visible."""
    gen = torch.Generator().manual_seed(1)
    with torch.no_grad():
        policy.updater.head.weight.copy_(torch.randn(policy.updater.head.weight.shape, generator=gen) * scale)
        policy.updater.head.bias.copy_(torch.randn(policy.updater.head.bias.shape, generator=gen) * scale)


def observations(n: int, seed: int = 0, image_shape=None) -> list[dict]:
    gen = torch.Generator().manual_seed(seed)
    obs = []
    for _ in range(n):
        o = {
            "observation.state": torch.randn(STATE_DIM, generator=gen),
            "observation.environment_state": torch.randn(ENV_DIM, generator=gen) * 0.1,
        }
        if image_shape:
            o["observation.images.top"] = torch.rand(image_shape, generator=gen)
        obs.append(o)
    return obs


def with_feedback(obs: dict, fb: Feedback) -> dict:
    return {**obs, **{k: torch.from_numpy(v) for k, v in fb.as_frame().items()}}


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return make_tiny_act(tmp_path_factory.mktemp("act") / "act")


@pytest.fixture
def orpa(base):
    cfg = orpa_config(base, residual_clamp=[0.05])
    policy = ActOrpaPolicy(cfg)
    randomize_head(policy)
    pre, post = make_act_orpa_pre_post_processors(cfg)
    return policy, pre, post


def run_episode(policy, pre, post, frames):
    policy.reset()
    return [post(policy.select_action(pre(f))) for f in frames]


def own_base(policy: ActOrpaPolicy) -> ACTPolicy:
    """The base ACT act_orpa was built on, loaded on its own and reset: fed act_orpa's preprocessed batches, its
    select_action is the base's own (normalized) action at each step, the one the residual is added to."""
    act = ACTPolicy.from_pretrained(policy.config.base_policy_path)
    act.reset()
    return act


def test_no_feedback_is_bit_identical_to_the_base_over_an_episode(base, orpa):
    policy, pre, post = orpa
    act = ACTPolicy.from_pretrained(base)
    act_pre, act_post = make_pre_post_processors(act.config, pretrained_path=str(base))
    frames = observations(23)
    expected = run_episode(act, act_pre, act_post, frames)
    absent = run_episode(policy, pre, post, frames)
    silent = run_episode(policy, pre, post, [with_feedback(f, Feedback()) for f in frames])
    for e, a, s in zip(expected, absent, silent, strict=True):
        assert torch.equal(e, a)
        assert torch.equal(e, s)


def test_feedback_mid_chunk_corrects_the_very_next_action_without_rerunning_the_base(base, orpa):
    policy, pre, post = orpa
    calls = []
    policy.base.model.register_forward_hook(lambda *a: calls.append(1))
    frames = observations(5)
    fb = Feedback.directional("too_left", 0.02, arm="left")
    batches = [pre(f) for f in (*frames[:2], with_feedback(frames[2], fb), with_feedback(frames[3], Feedback()))]
    policy.reset()
    plain = [policy.select_action(b) for b in batches[:2]]
    base_chunk = policy._chunk.clone()
    assert len(calls) == 1
    corrected = policy.select_action(batches[2])
    assert len(calls) == 1, "the base must not be re-run for a feedback change"
    assert torch.equal(plain[1], base_chunk[:, 1])
    assert not torch.equal(corrected, base_chunk[:, 2])
    # Cleared again: back to the base's own action for the rest of the chunk.
    cleared = policy.select_action(batches[3])
    assert torch.equal(cleared, base_chunk[:, 3])
    own = own_base(policy)
    for t, b in enumerate(batches):  # the chunk corrected is the base's own, step for step
        assert torch.equal(own.select_action(b), base_chunk[:, t])


@pytest.fixture(scope="module")
def ensembling_base(tmp_path_factory):
    return make_tiny_act(tmp_path_factory.mktemp("act_te") / "act", n_action_steps=1, temporal_ensemble_coeff=0.01)


def test_a_base_that_ensembles_its_chunks_is_followed_step_by_step(ensembling_base):
    """Without feedback the base's temporally ensembled actions, bit for bit; with it, that action plus the
    residual's first step, from the step the feedback arrives."""
    cfg = orpa_config(ensembling_base, residual_clamp=[0.05])
    policy = ActOrpaPolicy(cfg)
    randomize_head(policy)
    pre, post = make_act_orpa_pre_post_processors(cfg)
    act = ACTPolicy.from_pretrained(ensembling_base)
    act_pre, act_post = make_pre_post_processors(act.config, pretrained_path=str(ensembling_base))
    frames = observations(15)
    expected = run_episode(act, act_pre, act_post, frames)
    assert not torch.equal(expected[0], expected[5])
    for e, a in zip(expected, run_episode(policy, pre, post, frames), strict=True):
        assert torch.equal(e, a)

    fb = Feedback.directional("too_left", 0.02, arm="left")
    policy.reset()
    own = own_base(policy)
    for t, frame in enumerate(frames):
        batch = pre(with_feedback(frame, fb) if t >= 10 else frame)
        action = policy.select_action(batch)
        base_action = own.select_action(batch)
        assert torch.equal(post(base_action), expected[t])
        if t < 10:
            assert torch.equal(action, base_action)
        else:
            chunk = policy.base.predict_action_chunk(batch)
            residual = policy._residual(read_feedback(batch, 1, chunk.device), chunk, policy._context_of(batch, []))
            assert torch.allclose(action - base_action, residual[:, 0], atol=1e-5)
            assert (action - base_action).abs().max() > 0


def test_n_action_steps_above_one_on_an_ensembling_base_names_the_flag(ensembling_base):
    with pytest.raises(PolicyConfigError, match=r"policy.n_action_steps=5.*temporal_ensemble_coeff"):
        orpa_config(ensembling_base, n_action_steps=5)


def test_base_stays_frozen_and_in_eval_mode_under_train(orpa):
    policy, _, _ = orpa
    policy.train()
    assert policy.training and not policy.base.training
    assert all(not m.training for m in policy.base.modules())
    assert all(not p.requires_grad for p in policy.base.parameters())
    optim_ids = {id(p) for p in policy.get_optim_params()}
    assert optim_ids.isdisjoint({id(p) for p in policy.base.parameters()})
    assert optim_ids == {id(p) for n, p in policy.named_parameters() if not n.startswith("base.")}


@st.composite
def finite_vectors(draw) -> torch.Tensor:
    """6 values finite in their own precision, float32 or float64, of any size it holds (1e300 included)."""
    dtype = draw(st.sampled_from([torch.float32, torch.float64]))
    width = 32 if dtype == torch.float32 else 64
    floats = st.floats(allow_nan=False, allow_infinity=False, width=width)
    return torch.tensor(draw(st.lists(floats, min_size=6, max_size=6)), dtype=dtype)


CLAMP = [0.01 * (i + 1) for i in range(STATE_DIM)]


@pytest.fixture(scope="module")
def clamped(base):
    """An ORPA reading token and vector, its residual clamped per joint; each example gives it its own head."""
    cfg = orpa_config(base, residual_clamp=CLAMP, feedback_mode="both")
    return ActOrpaPolicy(cfg), *make_act_orpa_pre_post_processors(cfg)


@settings(max_examples=25, deadline=None)
@given(
    token=st.integers(0, 11),
    arm=st.integers(0, 2),
    vector=finite_vectors(),
    head_scale=st.floats(0.1, 50),
    seed=st.integers(0, 1000),
)
@example(token=2, arm=1, vector=torch.tensor([1e20, 0, 0, 0, 0, 0]), head_scale=1.0, seed=0)
@example(
    token=8, arm=0, vector=torch.tensor([-1e300, 1e300, 0, 0, 0, 1e300], dtype=torch.float64), head_scale=50.0, seed=1
)
def test_any_finite_feedback_gives_finite_actions_within_the_residual_clamp(
    clamped, token, arm, vector, head_scale, seed
):
    """The vector is clipped to feedback.VECTOR_LIMIT before the encoder, so no size, however large, overflows it;
    token none is the base's own action whatever the vector says."""
    policy, pre, post = clamped
    randomize_head(policy, head_scale)
    obs = observations(1, seed)[0]
    policy.reset()
    plain = post(policy.select_action(pre(obs)))
    fb = {FEEDBACK_TOKEN: torch.tensor([token]), FEEDBACK_VECTOR: vector, FEEDBACK_ARM: torch.tensor([arm])}
    for predict in (policy.select_action, policy.predict_action_chunk):
        policy.reset()
        corrected = post(predict(pre({**obs, **fb})))
        corrected = corrected[:, 0] if corrected.dim() == 3 else corrected
        assert torch.isfinite(corrected).all()
        assert ((corrected - plain).abs() <= torch.tensor(CLAMP) * (1 + 1e-5) + 1e-6).all()
        if token == TOKEN_ID["none"]:
            assert torch.equal(corrected, plain)


@pytest.mark.parametrize("units", ["normalized", "joint"])
def test_the_updater_speaks_the_configured_units(base, units):
    """A head bias of b moves each joint by b radians in joint units, by b of the base's action std in
    normalized units."""
    cfg = orpa_config(base, residual_clamp=[1.0], residual_units=units)
    policy = ActOrpaPolicy(cfg)
    bias = torch.linspace(-0.9, 0.9, STATE_DIM)
    with torch.no_grad():
        policy.updater.head.bias.copy_(bias.repeat(cfg.chunk_steps_per_token))  # each step of a token
    assert not torch.allclose(policy.action_scale, torch.ones(STATE_DIM))
    pre, post = make_act_orpa_pre_post_processors(cfg)
    obs = observations(1)[0]
    policy.reset()
    plain = post(policy.select_action(pre(obs)))
    policy.reset()
    corrected = post(policy.select_action(pre(with_feedback(obs, Feedback.directional("too_left", 0.02)))))
    expected = bias if units == "joint" else (bias * policy.action_scale).clamp(-1.0, 1.0)
    assert torch.allclose(corrected - plain, expected[None], atol=1e-5)


def test_processors_pass_feedback_through_unnormalized_and_batched(orpa):
    _, pre, _ = orpa
    obs = observations(1)[0]
    fb = Feedback.directional("too_high", 0.03, arm="right")
    out = pre(with_feedback(obs, fb))
    assert out[FEEDBACK_TOKEN].dtype == torch.long and out[FEEDBACK_TOKEN].tolist() == [[TOKEN_ID["too_high"]]]
    assert torch.equal(out[FEEDBACK_VECTOR], torch.from_numpy(fb.vector)[None])
    assert out[FEEDBACK_ARM].tolist() == [[2]]
    # lerobot-eval hands env observations over as float
    floats = pre({**obs, FEEDBACK_TOKEN: torch.tensor([[4.0]]), FEEDBACK_ARM: torch.tensor([[1.0]])})
    assert floats[FEEDBACK_TOKEN].dtype == torch.long and floats[FEEDBACK_TOKEN].item() == 4
    # ... and the base's inputs are normalized with the base's statistics, not left raw
    assert not torch.equal(out["observation.state"], obs["observation.state"][None])


def test_batched_inference_corrects_only_the_samples_with_feedback(orpa):
    policy, pre, _ = orpa
    frames = observations(2)
    batch = {k: torch.stack([f[k] for f in frames]) for k in frames[0]}
    batch[FEEDBACK_TOKEN] = torch.tensor([[0], [TOKEN_ID["too_far"]]])
    batch[FEEDBACK_ARM] = torch.tensor([[0], [1]])
    policy.reset()
    chunk = policy.predict_action_chunk(pre(batch))
    base_chunk, _ = policy._base_chunk(pre(batch))
    assert torch.equal(chunk[0], base_chunk[0])
    assert not torch.equal(chunk[1], base_chunk[1])


def test_save_load_gives_the_same_actions_without_the_base_folder(tmp_path, orpa, base):
    import shutil

    policy, pre, post = orpa
    out = tmp_path / "orpa"
    policy.save_pretrained(out)
    pre.save_pretrained(out)
    post.save_pretrained(out)
    moved = tmp_path / "gone"
    shutil.copytree(base, moved)
    cfg = json.loads((out / "config.json").read_text())
    cfg["base_policy_path"] = str(moved)
    (out / "config.json").write_text(json.dumps(cfg))
    shutil.rmtree(moved)
    loaded = ActOrpaPolicy.from_pretrained(out)
    lpre, lpost = make_pre_post_processors(loaded.config, pretrained_path=str(out))
    fb = Feedback.directional("too_close", 0.02, arm="left")
    frames = [with_feedback(f, fb) for f in observations(8)]
    for a, b in zip(run_episode(policy, pre, post, frames), run_episode(loaded, lpre, lpost, frames), strict=True):
        assert torch.equal(a, b)


# --- errors a user can act on -------------------------------------------------------------------------


def test_missing_base_policy_path_names_the_flag():
    with pytest.raises(PolicyConfigError, match="policy.base_policy_path"):
        ActOrpaConfig(device="cpu")


def test_a_base_that_is_not_act_is_refused(tmp_path):
    from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig

    DiffusionConfig(device="cpu")._save_pretrained(tmp_path)
    with pytest.raises(BasePolicyError, match="not an ACT"):
        ActOrpaConfig(base_policy_path=str(tmp_path), device="cpu")


def test_a_folder_without_a_checkpoint_is_refused(tmp_path):
    with pytest.raises(BasePolicyError, match="base_policy_path"):
        ActOrpaConfig(base_policy_path=str(tmp_path / "nothing"), device="cpu")


@pytest.mark.parametrize("key", ["action", "observation.state"])
def test_dataset_dimensions_that_differ_from_the_base_are_refused(base, key):
    cfg = orpa_config(base)
    features = {**cfg.input_features, **cfg.output_features}
    features[key] = PolicyFeature(features[key].type, (7,))
    cfg.input_features = {k: v for k, v in features.items() if v.type is not FeatureType.ACTION}
    cfg.output_features = {k: v for k, v in features.items() if v.type is FeatureType.ACTION}
    with pytest.raises(PolicyConfigError, match=f"'{key}' has shape \\(7,\\).*\\(14,\\)"):
        ActOrpaPolicy(cfg)


@pytest.mark.parametrize(
    ("fb", "match"),
    [
        ({FEEDBACK_TOKEN: torch.tensor([[12]])}, "observation.feedback.token.*outside 0..11"),
        ({FEEDBACK_TOKEN: torch.tensor([[-1]])}, "observation.feedback.token.*outside"),
        ({FEEDBACK_TOKEN: torch.tensor([[2.5]])}, "observation.feedback.token.*not an integer"),
        ({FEEDBACK_TOKEN: torch.tensor([[2]]), FEEDBACK_ARM: torch.tensor([[3]])}, "observation.feedback.arm"),
        (
            {FEEDBACK_TOKEN: torch.tensor([[2]]), FEEDBACK_VECTOR: torch.tensor([[float("nan")] + [0.0] * 5])},
            "observation.feedback.vector holds NaN or inf",
        ),
        (
            {FEEDBACK_TOKEN: torch.tensor([[2]]), FEEDBACK_VECTOR: torch.tensor([[float("inf")] * 6])},
            "NaN or inf",
        ),
        (
            {FEEDBACK_TOKEN: torch.tensor([[2]]), FEEDBACK_VECTOR: torch.zeros(1, 3)},
            "shape \\(1, 3\\); give \\(1, 6\\)",
        ),
    ],
)
def test_bad_feedback_is_a_clear_error(orpa, fb, match):
    policy, pre, _ = orpa
    policy.reset()
    with pytest.raises(FeedbackError, match=match):
        policy.select_action(pre({**observations(1)[0], **fb}))


def test_unknown_words_and_bad_vectors_are_refused_at_the_source():
    with pytest.raises(FeedbackError, match="unknown feedback token 'too_north'"):
        Feedback(token="too_north")
    with pytest.raises(FeedbackError, match="not finite"):
        Feedback(token="too_left", vector=np.array([np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(FeedbackError, match="give 6"):
        Feedback(token="too_left", vector=np.zeros(3))


def test_config_rejects_an_impossible_head_count(base):
    with pytest.raises(PolicyConfigError, match="n_heads=6 does not divide policy.updater_dim=128"):
        ActOrpaConfig(base_policy_path=str(base), n_heads=6, device="cpu")


@pytest.mark.parametrize("steps", [3, 0])
def test_config_rejects_chunk_tokens_that_do_not_divide_the_bases_chunk(base, steps):
    with pytest.raises(
        PolicyConfigError, match=f"chunk_steps_per_token={steps} does not divide the base's chunk_size 10"
    ):
        ActOrpaConfig(base_policy_path=str(base), chunk_steps_per_token=steps, device="cpu")


def test_vision_tier_reuses_the_base_backbone(tmp_path):
    base = make_tiny_act(tmp_path / "act_vision", image_shape=(3, 32, 32), env_dim=0)
    cfg = orpa_config(base)
    policy = ActOrpaPolicy(cfg)
    randomize_head(policy)
    resnets = [n for n, m in policy.named_modules() if type(m).__name__ == "ResNet" or n.endswith("backbone")]
    assert all(n.startswith("base.") for n in resnets)
    pre, post = make_act_orpa_pre_post_processors(cfg)
    obs = observations(1, image_shape=(3, 32, 32))[0]
    del obs["observation.environment_state"]
    policy.reset()
    plain = policy.select_action(pre(obs))
    policy.reset()
    corrected = policy.select_action(pre(with_feedback(obs, Feedback.directional("too_low", 0.02))))
    assert not torch.equal(plain, corrected)
    assert len(policy._context["image_features"]) == 1


def test_dataset_mode_normalizes_the_recorded_chunk_like_the_base_action(base):
    cfg = orpa_config(base, base_chunk_source="dataset")
    pre, _ = make_act_orpa_pre_post_processors(cfg)
    chunk = torch.randn(10, STATE_DIM)
    out = pre({**observations(1)[0], PERTURBED_ACTION: chunk})
    stats = act_stats()["action"]
    assert torch.allclose(out[PERTURBED_ACTION], (chunk - stats["mean"]) / stats["std"], atol=1e-5)


@pytest.mark.parametrize("loss", ["mse", "l1"])
def test_the_loss_is_in_joint_units_and_follows_the_flag(base, loss):
    cfg = orpa_config(base, base_chunk_source="dataset", loss=loss)
    policy = ActOrpaPolicy(cfg)  # an untrained updater: zero residual, so the loss is the recorded chunk's
    pre, _ = make_act_orpa_pre_post_processors(cfg)
    gen = torch.Generator().manual_seed(3)
    chunk, target = torch.randn(10, STATE_DIM, generator=gen), torch.randn(10, STATE_DIM, generator=gen)
    frame = with_feedback(
        {**observations(1)[0], PERTURBED_ACTION: chunk[None], "action": target[None]},
        Feedback.directional("too_left", 0.02),
    )
    batch = pre(frame)
    batch["action_is_pad"] = torch.zeros(1, 10, dtype=torch.bool)
    value, info = policy.forward(batch)
    err = chunk - target  # raw actions: joint units (the tiny base's action std is not 1)
    expected = err.pow(2).mean() if loss == "mse" else err.abs().mean()
    assert value.item() == pytest.approx(expected.item(), rel=1e-4)
    assert info["base_loss"] == pytest.approx(expected.item(), rel=1e-4)


def test_relative_weighting_counts_every_sample_as_the_share_of_its_perturbation_left(base):
    cfg = orpa_config(base, base_chunk_source="dataset", loss="l1", loss_weighting="relative")
    policy = ActOrpaPolicy(cfg)  # zero residual: every sample has all of its perturbation left
    pre, _ = make_act_orpa_pre_post_processors(cfg)
    gen = torch.Generator().manual_seed(4)
    target = torch.randn(3, 10, STATE_DIM, generator=gen)
    shift = torch.randn(3, 10, STATE_DIM, generator=gen).sign()
    sizes = torch.tensor([1.0, 0.01 * RELATIVE_FLOOR_RAD, 30.0])  # a turn-sized, a sub-floor and a huge shift
    chunk = target + shift * sizes[:, None, None]
    obs = observations(3)
    frames = [
        with_feedback(
            {**obs[i], PERTURBED_ACTION: chunk[i][None], "action": target[i][None]},
            Feedback.directional("too_left", 0.02),
        )
        for i in range(3)
    ]
    batch = pre({k: torch.cat([f[k] if f[k].ndim > 1 else f[k][None] for f in frames]) for k in frames[0]})
    batch["action_is_pad"] = torch.zeros(3, 10, dtype=torch.bool)
    value, info = policy.forward(batch)
    # 1 for each sample above the floor, its size over the floor for the one below
    assert value.item() == pytest.approx((1 + 0.01 + 1) / 3, rel=1e-4)
    assert info["base_loss"] == pytest.approx(sizes.mean().item(), rel=1e-4)
    with pytest.raises(PolicyConfigError, match="policy.loss_weighting='size'; use one of"):
        ActOrpaConfig(base_policy_path=str(base), loss_weighting="size", device="cpu")
    with pytest.raises(PolicyConfigError, match="policy.residual_units='rad'; use one of"):
        ActOrpaConfig(base_policy_path=str(base), residual_units="rad", device="cpu")


def test_an_unknown_loss_names_the_flag(base):
    with pytest.raises(PolicyConfigError, match="policy.loss='huber'; use one of"):
        ActOrpaConfig(base_policy_path=str(base), loss="huber", device="cpu")


def test_size_noise_moves_only_the_said_components_and_only_in_training(base):
    cfg = orpa_config(base, base_chunk_source="dataset", feedback_mode="continuous", feedback_size_noise=[0.01, 0.1])
    policy = ActOrpaPolicy(cfg)
    pre, _ = make_act_orpa_pre_post_processors(cfg)
    said = [Feedback.directional("too_left", 0.02), Feedback.directional("too_cw", 0.2)]
    n = 400
    frames = [
        with_feedback(
            {
                **observations(1)[0],
                PERTURBED_ACTION: torch.zeros(1, 10, STATE_DIM),
                "action": torch.zeros(1, 10, STATE_DIM),
            },
            said[i % 2],
        )
        for i in range(n)
    ]
    batch = pre({k: torch.cat([f[k] if f[k].ndim > 1 else f[k][None] for f in frames]) for k in frames[0]})
    batch["action_is_pad"] = torch.zeros(n, 10, dtype=torch.bool)
    seen = []
    policy.encoder.register_forward_pre_hook(lambda module, args: seen.append(args[1].clone()))
    given = torch.stack([torch.from_numpy(said[i % 2].vector) for i in range(n)])

    policy.train()
    policy.forward(batch)
    noise = seen[-1] - given
    assert torch.count_nonzero(noise[given == 0]) == 0  # the components nobody said stay zero
    assert noise[0::2, 0].std().item() == pytest.approx(0.01, rel=0.2)  # metres on the translation
    assert noise[1::2, 5].std().item() == pytest.approx(0.1, rel=0.2)  # radians on the turn
    policy.eval()
    policy.forward(batch)
    torch.testing.assert_close(seen[-1], given)
    discrete = ActOrpaPolicy(orpa_config(base, base_chunk_source="dataset", feedback_size_noise=[0.01, 0.1]))
    discrete.encoder.register_forward_pre_hook(lambda module, args: seen.append(args[1].clone()))
    discrete.train()
    discrete.forward(batch)
    torch.testing.assert_close(seen[-1], given)  # a discrete encoder reads no size: nothing drawn
    with pytest.raises(PolicyConfigError, match="policy.feedback_size_noise"):
        ActOrpaConfig(base_policy_path=str(base), feedback_size_noise=[0.01], device="cpu")


@pytest.fixture
def wide(base):
    """An ORPA whose residual never reaches its clamp (a small head, a wide clamp), so sums show exactly."""
    cfg = orpa_config(base, residual_clamp=[100.0])
    policy = ActOrpaPolicy(cfg)
    randomize_head(policy, 0.01)
    pre, post = make_act_orpa_pre_post_processors(cfg)
    return policy, pre, post


def said(word: str, utterance: int, arm: str = "left") -> Feedback:
    return (
        Feedback(word, arm=arm, utterance=utterance)
        if word in ("good", "none")
        else Feedback.directional(word, 0.0, arm, utterance)
    )


def offsets_from_base(policy, pre, frames: list[dict], script: dict[int, Feedback]) -> list[torch.Tensor]:
    """Each step's action minus the base's own, in normalized units, the feedback changing at the script's steps
    and latched in between."""
    policy.reset()
    own = own_base(policy)
    out, fb = [], Feedback()
    for t, frame in enumerate(frames):
        fb = script.get(t, fb)
        batch = pre(with_feedback(frame, fb))
        out.append(policy.select_action(batch) - own.select_action(batch))
    return out


def test_a_repeated_word_changes_the_next_action_again_by_as_much_again(wide):
    """The same word said again (a new utterance number) asks for that correction once more on top; heard again
    on later steps (the latched channel) it changes nothing."""
    policy, pre, _ = wide
    frames = observations(5)  # one chunk: steps 1-4 read the same chunk and context
    once = offsets_from_base(policy, pre, frames, {1: said("too_left", 1)})
    twice = offsets_from_base(policy, pre, frames, {1: said("too_left", 1), 3: said("too_left", 2)})
    assert once[1].abs().max() > 1e-4
    torch.testing.assert_close(twice[2], once[2], rtol=0, atol=0)
    torch.testing.assert_close(twice[3], 2 * once[3], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(twice[4], 2 * once[4], rtol=1e-5, atol=1e-6)


def test_another_word_adds_its_own_correction_on_top_of_the_first(wide):
    policy, pre, _ = wide
    frames = observations(5)
    left = offsets_from_base(policy, pre, frames, {1: said("too_left", 1)})
    high = offsets_from_base(policy, pre, frames, {1: said("too_high", 1, arm="right")})
    both = offsets_from_base(policy, pre, frames, {1: said("too_left", 1), 2: said("too_high", 2, arm="right")})
    torch.testing.assert_close(both[3], left[3] + high[3], rtol=1e-5, atol=1e-6)


def test_repeats_stay_within_the_residual_clamp_in_total(orpa):
    policy, pre, post = orpa
    frames = observations(12)
    script = {t: said("too_left", t + 1) for t in range(12)}
    offsets = offsets_from_base(policy, pre, frames, script)
    limit = policy.residual_clamp / policy.action_scale
    for offset in offsets:
        assert (offset.abs() <= limit * (1 + 1e-6)).all()
    assert any(torch.isclose(o.abs(), limit.expand_as(o)).any() for o in offsets)  # the sum did reach it


def test_good_holds_the_correction_and_clear_restores_the_base_exactly(wide):
    policy, pre, _ = wide
    frames = observations(15)
    held = offsets_from_base(policy, pre, frames, {1: said("too_left", 1)})
    script = {1: said("too_left", 1), 3: said("good", 2), 7: said("none", 3)}
    policy.reset()
    own = own_base(policy)
    fb = Feedback()
    for t, frame in enumerate(frames):
        fb = script.get(t, fb)
        batch = pre(with_feedback(frame, fb))
        action, base_action = policy.select_action(batch), own.select_action(batch)
        if 3 <= t < 7:  # `good`: the correction asked so far, unchanged, also on the next chunk (step 5 on)
            torch.testing.assert_close(action - base_action, held[t], rtol=0, atol=0)
            assert held[t].abs().max() > 1e-4
        if t >= 7:  # cleared: the base's own action, bit for bit
            assert torch.equal(action, base_action)


def test_the_correction_is_held_on_every_later_chunk_until_cleared(wide):
    """A request stays asked after its chunk: every later chunk is corrected for it, read on that chunk."""
    policy, pre, _ = wide
    frames = observations(16)
    offsets = offsets_from_base(policy, pre, frames, {0: said("too_far", 1, arm="right")})
    assert all(o.abs().max() > 1e-4 for o in offsets)
    assert not torch.equal(offsets[0], offsets[5])  # re-read on the new chunk, not a frozen vector


def test_each_sample_of_a_batch_keeps_its_own_requests(wide):
    policy, pre, _ = wide
    frames = observations(4)
    one = offsets_from_base(policy, pre, frames, {1: said("too_left", 1), 2: said("too_left", 2)})
    policy.reset()
    own = own_base(policy)
    fb = [Feedback(), Feedback()]
    for t, frame in enumerate(frames):
        if t == 1:
            fb = [said("too_left", 1), Feedback()]
        if t == 2:
            fb = [said("too_left", 2), said("too_left", 1)]
        rows = [with_feedback(frame, f) for f in fb]
        batch = pre({key: torch.stack([torch.as_tensor(r[key]) for r in rows]) for key in rows[0]})
        action = policy.select_action(batch) - own.select_action(batch)
        if t == 3:
            torch.testing.assert_close(action[0], one[3][0], rtol=1e-5, atol=1e-6)  # said twice
            torch.testing.assert_close(action[1], one[3][0] / 2, rtol=1e-4, atol=1e-6)  # said once


def actions_after_a_step_off_command(policy, pre, post, off: str | None, word: Feedback) -> list[torch.Tensor]:
    """Three steps: no feedback, then `word` with the state showing the `off` arm 0.1 rad a joint away from the
    action sent before (an execution error; None: both arms on it), then the word again, latched."""
    policy.reset()
    frames = observations(3)
    actions = [policy.select_action(pre(with_feedback(frames[0], Feedback())))]
    state = post(actions[0])[0].clone()
    if off is not None:
        state[ARM_JOINTS[off]] += 0.1
    for frame in ({**frames[1], "observation.state": state}, frames[2]):
        actions.append(policy.select_action(pre(with_feedback(frame, word))))
    return actions


@pytest.mark.parametrize("off", ["left", "right"])
def test_a_word_naming_no_arm_corrects_the_arm_that_sits_off_its_last_command(wide, off):
    policy, pre, post = wide
    unnamed = actions_after_a_step_off_command(policy, pre, post, off, said("too_left", 1, arm="both"))
    named = actions_after_a_step_off_command(policy, pre, post, off, said("too_left", 1, arm=off))
    for a, b in zip(unnamed, named, strict=True):
        assert torch.equal(a, b)
    assert not torch.equal(unnamed[1], actions_after_a_step_off_command(policy, pre, post, None, Feedback())[1])


def test_a_word_naming_no_arm_stays_with_both_arms_when_neither_is_off_its_command(wide):
    """(`wide`: a residual that never reaches its clamp, where every arm's would look the same.)"""
    policy, pre, post = wide
    both = actions_after_a_step_off_command(policy, pre, post, None, said("too_left", 1, arm="both"))
    for arm in ("left", "right"):
        named = actions_after_a_step_off_command(policy, pre, post, None, said("too_left", 1, arm=arm))
        assert not torch.equal(both[1], named[1])
