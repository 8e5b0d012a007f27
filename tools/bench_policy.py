"""act_orpa's overhead over plain ACT, measured in one run (ratios are what to read; the machine is noisy).

    MUJOCO_GL=egl .venv/bin/python tools/bench_policy.py [--repeats 200]

Prints trainable vs frozen parameter counts; select_action cost at B=1 on CPU for plain ACT, act_orpa with
no feedback, act_orpa with feedback, and a mid-chunk feedback change; and training samples/s of one
optimizer step for ACT and for act_orpa in `policy` and `dataset` modes. State tier: the README's ACT
recipe (dim 256, ffn 1024, 2 encoder layers, chunk 50); vision tier: ACT's defaults with one 480x640 camera.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import fields
from pathlib import Path

import torch
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from factories import TINY_SIZES, make_tiny_act  # noqa: E402
from lerobot_orpa.core.feedback import PERTURBED_ACTION, Feedback  # noqa: E402
from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig  # noqa: E402
from lerobot_orpa.policies.act_orpa.modeling_act_orpa import ActOrpaPolicy  # noqa: E402
from lerobot_orpa.policies.act_orpa.processor_act_orpa import make_act_orpa_pre_post_processors  # noqa: E402

TIERS = {
    "state": dict(dim_model=256, dim_feedforward=1024, n_encoder_layers=2, chunk_size=50, n_action_steps=50),
    "vision": dict(chunk_size=100, n_action_steps=100),
}
ACT_SIZES = {f.name: f.default for f in fields(ACTConfig) if f.name in TINY_SIZES}  # lerobot's ACT defaults


def make_base(path: Path, tier: str) -> Path:
    sizes = ACT_SIZES | TIERS[tier]
    chunk = {name: sizes.pop(name) for name in ("chunk_size", "n_action_steps")}
    if tier == "vision":
        return make_tiny_act(path, image_shape=(3, 480, 640), env_dim=0, sizes=sizes, **chunk)
    return make_tiny_act(path, env_dim=7, sizes=sizes, **chunk)


def observation(tier: str) -> dict:
    obs = {"observation.state": torch.randn(14)}
    if tier == "vision":
        obs["observation.images.top"] = torch.rand(3, 480, 640)
    else:
        obs["observation.environment_state"] = torch.randn(7) * 0.1
    return obs


def per_call_ms(fn, repeats: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats * 1e3


def orpa_for(base: Path, **kw) -> tuple[ActOrpaPolicy, object]:
    cfg = ActOrpaConfig(base_policy_path=str(base), device="cpu", **kw)
    base_cfg = ACTPolicy.from_pretrained(base).config
    cfg.input_features, cfg.output_features = dict(base_cfg.input_features), dict(base_cfg.output_features)
    policy = ActOrpaPolicy(cfg)
    with torch.no_grad():
        policy.updater.head.weight.normal_(0, 0.01)
    return policy, make_act_orpa_pre_post_processors(cfg)[0]


def inference(base: Path, tier: str, repeats: int) -> None:
    act = ACTPolicy.from_pretrained(base)
    act_pre, _ = make_pre_post_processors(act.config, pretrained_path=str(base))
    orpa, pre = orpa_for(base)
    obs = observation(tier)
    fb = {k: torch.from_numpy(v) for k, v in Feedback.directional("too_left", 0.02, 1).as_frame().items()}
    plain_batch, orpa_batch, fb_batch = act_pre(obs), pre(obs), pre({**obs, **fb})
    alt = {k: torch.from_numpy(v) for k, v in Feedback.directional("too_far", 0.02, 1).as_frame().items()}
    alt_batch = pre({**obs, **alt})

    def chunk_start(policy, batch):
        def call():
            policy.reset()
            policy.select_action(batch)

        return call

    n = max(repeats // (10 if tier == "vision" else 1), 3)
    rows = {
        "ACT, chunk start": per_call_ms(chunk_start(act, plain_batch), n),
        "act_orpa no feedback, chunk start": per_call_ms(chunk_start(orpa, orpa_batch), n),
        "act_orpa with feedback, chunk start": per_call_ms(chunk_start(orpa, fb_batch), n),
    }
    orpa.reset()
    orpa.select_action(fb_batch)
    flip = [fb_batch, alt_batch]
    state = {"i": 0}

    def mid_chunk_update():
        state["i"] += 1
        orpa._step = 1  # stay inside the chunk: measure the re-correction alone, never a base call
        orpa.select_action(flip[state["i"] % 2])

    rows["act_orpa feedback change mid-chunk"] = per_call_ms(mid_chunk_update, repeats)
    ref = rows["ACT, chunk start"]
    print(f"\n[{tier}] select_action, B=1, CPU ({n} calls each)")
    for name, ms in rows.items():
        print(f"  {name:40s} {ms:8.2f} ms   x{ms / ref:5.2f} of ACT")


def training(base: Path, tier: str, steps: int, batch_size: int) -> None:
    act = ACTPolicy.from_pretrained(base)
    act.train()
    k = act.config.chunk_size
    batch = {k_: torch.stack([v] * batch_size) for k_, v in observation(tier).items()}
    batch["action"] = torch.randn(batch_size, k, 14)
    batch["action_is_pad"] = torch.zeros(batch_size, k, dtype=torch.bool)
    fb = Feedback.directional("too_left", 0.02, 1).as_frame()
    fb_batch = {**batch, **{k_: torch.from_numpy(v).expand(batch_size, -1) for k_, v in fb.items()}}
    fb_batch[PERTURBED_ACTION] = torch.randn(batch_size, k, 14)

    def step_of(policy, b, params):
        opt = torch.optim.Adam(params, lr=1e-5)

        def call():
            loss, _ = policy.forward(b)
            loss.backward()
            opt.step()
            opt.zero_grad()

        return call

    rows = {"ACT": batch_size / per_call_ms(step_of(act, batch, act.parameters()), steps) * 1e3}
    for mode in ("policy", "dataset"):
        orpa, _ = orpa_for(base, base_chunk_source=mode)
        orpa.train()
        rows[f"act_orpa ({mode} mode)"] = (
            batch_size / per_call_ms(step_of(orpa, fb_batch, orpa.get_optim_params()), steps) * 1e3
        )
    orpa, _ = orpa_for(base)
    trainable = sum(p.numel() for p in orpa.get_optim_params())
    frozen = sum(p.numel() for p in orpa.base.parameters())
    print(f"\n[{tier}] parameters: trainable {trainable:,}  frozen base {frozen:,}")
    print(f"[{tier}] training, batch {batch_size}, samples/s ({steps} steps each)")
    for name, sps in rows.items():
        print(f"  {name:28s} {sps:8.1f} samples/s   x{sps / rows['ACT']:5.2f} of ACT")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--tiers", nargs="+", default=["state", "vision"])
    args = parser.parse_args()
    torch.manual_seed(0)
    with tempfile.TemporaryDirectory() as tmp:
        for tier in args.tiers:
            base = make_base(Path(tmp) / tier, tier)
            inference(base, tier, args.repeats)
            training(base, tier, steps=20 if tier == "state" else 2, batch_size=32 if tier == "state" else 8)


if __name__ == "__main__":
    main()
