"""How much of its own training targets act_orpa has learned: its loss over the plain perturbed chunk's.

    .venv/bin/python tools/residual_fit.py --policy <act_orpa checkpoint> [--frames 256] \
        [--root <another corrective dataset> --repo_id <its id>]

Runs `forward` (the training loss, dropout off) on random frames of the corrective dataset the checkpoint
was trained on, and on the same frames with a zero residual (lerobot-train's `base_loss`). The ratio is the
share of the perturbation's error left after the residual (squared; absolute for a `--policy.loss=l1`
checkpoint; unweighted, whatever its `loss_weighting`): 0 undoes every perturbation exactly. With discrete
words the size is not given, so a residual that learned the typical size still leaves the size's spread
(MSE): for sizes uniform in [a, b], var / E[size²] ((b - a)² / 12 over (a² + ab + b²) / 3), 1.3% for the
2-3 cm of configs/perturb/transfer_state.yaml. A continuous vector gives the size, so its floor is near 0. A ratio
well above the floor says the residual is under-trained, not short of information. `--root` measures it on
another corrective dataset made the same way from other demos: a ratio far above the training data's says the
residual learned its episodes rather than the correction.
"""

from __future__ import annotations

import argparse

import torch
from lerobot.configs.train import TrainPipelineConfig
from lerobot.datasets.factory import make_dataset
from lerobot.policies.factory import make_pre_post_processors

from lerobot_orpa.policies.act_orpa.modeling_act_orpa import ActOrpaPolicy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", required=True, help="a lerobot-train act_orpa folder (with train_config.json)")
    parser.add_argument("--frames", type=int, default=256)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--root", help="another corrective dataset (default: the one trained on)")
    parser.add_argument("--repo_id", help="its repo id")
    args = parser.parse_args()

    train_cfg = TrainPipelineConfig.from_pretrained(args.policy)
    if args.root:
        train_cfg.dataset.root, train_cfg.dataset.repo_id = args.root, args.repo_id or train_cfg.dataset.repo_id
    dataset = make_dataset(train_cfg)
    policy = ActOrpaPolicy.from_pretrained(args.policy, dataset_meta=dataset.meta).eval()  # its chunks' source
    policy.config.loss_weighting = "none"  # the plain loss, comparable with base_loss
    pre, _ = make_pre_post_processors(policy.config, pretrained_path=args.policy)
    frames = torch.randint(0, len(dataset), (args.frames,), generator=torch.Generator().manual_seed(args.seed))
    loader = torch.utils.data.DataLoader(torch.utils.data.Subset(dataset, frames.tolist()), batch_size=32)
    loss = base = 0.0
    with torch.no_grad():
        for batch in loader:
            batch_loss, info = policy.forward(pre(batch))
            loss += batch_loss.item()
            base += info["base_loss"]
    print(
        f"{args.policy} on {train_cfg.dataset.root}: loss {loss / len(loader):.3g}, "
        f"plain chunk {base / len(loader):.3g}, ratio {loss / base:.2%} ({args.frames} frames, seed {args.seed})"
    )


if __name__ == "__main__":
    main()
