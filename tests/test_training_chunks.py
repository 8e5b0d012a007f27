"""act_orpa's training chunks: lerobot loads frame t only, the policy cuts the chunks by lerobot's own window rule,
and in `policy` mode runs the frozen base once per frame."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from lerobot.datasets import LeRobotDataset, LeRobotDatasetMetadata
from torch.utils.data import DataLoader

from factories import ENV_DIM, STATE_DIM, dataset_features, feedback_frame, make_tiny_act, write_dataset
from lerobot_orpa.core.feedback import PERTURBED_ACTION
from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig
from lerobot_orpa.policies.act_orpa.episode_chunks import EpisodeChunks
from lerobot_orpa.policies.act_orpa.modeling_act_orpa import ActOrpaPolicy
from lerobot_orpa.policies.act_orpa.processor_act_orpa import make_act_orpa_pre_post_processors
from lerobot_orpa.policies.frozen_base import BatchError, PolicyConfigError, act_config_from_dict

CHUNK = 10
LENGTHS = (13, 4, 21)  # one episode shorter than a chunk
WORDS = ("too_left", "good", "too_high")


def frames(rng, n: int, word: str) -> list[dict]:
    return [
        {
            "observation.state": rng.normal(size=STATE_DIM).astype(np.float32),
            "observation.environment_state": rng.normal(size=ENV_DIM).astype(np.float32),
            "action": rng.normal(size=STATE_DIM).astype(np.float32),
            PERTURBED_ACTION: rng.normal(size=STATE_DIM).astype(np.float32),
            **feedback_frame(word),
        }
        for _ in range(n)
    ]


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    root = tmp_path_factory.mktemp("chunks")
    rng = np.random.default_rng(0)
    episodes = [frames(rng, n, w) for n, w in zip(LENGTHS, WORDS, strict=True)]
    write_dataset(root / "ds", "toy/orpa", dataset_features(perturbed=True), episodes)
    return {"base": make_tiny_act(root / "act", chunk_size=CHUNK), "ds": root / "ds"}


def meta(made) -> LeRobotDatasetMetadata:
    return LeRobotDatasetMetadata("toy/orpa", root=made["ds"])


def orpa(made, **kw) -> tuple[ActOrpaPolicy, object]:
    cfg = ActOrpaConfig(base_policy_path=str(made["base"]), device="cpu", dropout=0.0, **kw)
    base_cfg = act_config_from_dict(cfg.base_config)
    cfg.input_features, cfg.output_features = dict(base_cfg.input_features), dict(base_cfg.output_features)
    torch.manual_seed(0)  # the same updater weights in every policy made here
    policy = ActOrpaPolicy(cfg, dataset_meta=meta(made))
    gen = torch.Generator().manual_seed(1)
    with torch.no_grad():  # a non-zero head, so that the residual shows in the loss
        policy.updater.head.weight.copy_(torch.randn(policy.updater.head.weight.shape, generator=gen) * 0.1)
    return policy.train(), make_act_orpa_pre_post_processors(cfg)[0]


def whole_batch(made, windows: bool) -> dict:
    """Every frame of the dataset in one batch, as lerobot's loader gives it: frame t only, or with lerobot's own
    delta-timestamp windows over `action` and the perturbed action."""
    delta = {key: [j / 50 for j in range(CHUNK)] for key in ("action", PERTURBED_ACTION)} if windows else None
    dataset = LeRobotDataset("toy/orpa", root=made["ds"], delta_timestamps=delta)
    return next(iter(DataLoader(dataset, batch_size=len(dataset), shuffle=False)))


def test_chunks_are_cut_as_lerobots_own_delta_timestamp_window_cuts_them(made):
    chunks = EpisodeChunks(meta(made), ["action", PERTURBED_ACTION], CHUNK)
    lerobot = whole_batch(made, windows=True)
    columns, is_pad = chunks.window(lerobot["index"])
    for key in ("action", PERTURBED_ACTION):
        assert torch.equal(columns[key], lerobot[key]), key
        assert torch.equal(is_pad, lerobot[f"{key}_is_pad"]), key
    assert is_pad[sum(LENGTHS[:1]) + 3].sum() == CHUNK - 1  # frame 3 of the 4-frame episode: 1 step valid


@pytest.mark.parametrize("mode", ["dataset", "policy"])
def test_the_loss_on_frames_equals_the_loss_on_lerobots_windows(made, mode):
    policy, pre = orpa(made, base_chunk_source=mode)
    on_frames, _ = policy.forward(pre(whole_batch(made, windows=False)))
    on_windows, _ = policy.forward(pre(whole_batch(made, windows=True)))
    assert on_frames.item() > 0
    torch.testing.assert_close(on_frames, on_windows)


def base_runs(policy: ActOrpaPolicy) -> list[int]:
    """A list that grows by the batch size each time the frozen base's model runs."""
    runs: list[int] = []
    policy.base.model.register_forward_hook(lambda module, inputs, output: runs.append(len(output[0])))
    return runs


def test_policy_mode_runs_the_base_once_per_frame_and_again_for_a_frame_seen_with_another_observation(made):
    policy, pre = orpa(made, base_chunk_source="policy")
    runs = base_runs(policy)
    batch = pre(whole_batch(made, windows=False))
    first, _ = policy.forward(batch)
    second, _ = policy.forward(batch)
    assert runs == [sum(LENGTHS)]  # the second epoch reads the cache
    assert torch.equal(first, second)

    augmented = {**batch, "observation.state": batch["observation.state"].clone()}
    augmented["observation.state"][5] += 0.5
    cached, _ = policy.forward(augmented)
    fresh, _ = orpa(made, base_chunk_source="policy")[0].forward(augmented)
    assert len(runs) == 2
    torch.testing.assert_close(cached, fresh)


def test_a_dataset_with_a_chunk_a_frame_is_refused_with_how_to_regenerate_it(made, tmp_path):
    features = dataset_features()
    features[PERTURBED_ACTION] = {"dtype": "float32", "shape": (CHUNK, STATE_DIM), "names": None}
    old = [
        {**f, PERTURBED_ACTION: np.zeros((CHUNK, STATE_DIM), np.float32)}
        for f in frames(np.random.default_rng(1), 3, "too_left")
    ]
    write_dataset(tmp_path / "old", "toy/old", features, [old])
    with pytest.raises(PolicyConfigError) as error:
        orpa({**made, "ds": tmp_path / "old"}, base_chunk_source="dataset")
    expected = f"'{PERTURBED_ACTION}' in {tmp_path / 'old'} has shape ({CHUNK}, {STATE_DIM}): a chunk a frame"
    assert expected in str(error.value)
    assert "regenerate the dataset with lerobot-orpa-perturb" in str(error.value)


def test_a_batch_without_its_chunks_says_what_to_give(made):
    cfg = ActOrpaConfig(base_policy_path=str(made["base"]), device="cpu")
    base_cfg = act_config_from_dict(cfg.base_config)
    cfg.input_features, cfg.output_features = dict(base_cfg.input_features), dict(base_cfg.output_features)
    policy = ActOrpaPolicy(cfg)  # no dataset_meta: nothing to cut chunks from
    pre = make_act_orpa_pre_post_processors(cfg)[0]
    with pytest.raises(BatchError, match="build it with dataset_meta=<the training dataset's LeRobotDatasetMetadata>"):
        policy.forward(pre(whole_batch(made, windows=False)))
