"""What act_ik and act_olaf share: a frozen ACT whose every action is corrected by a rule, with nothing trained.

Each request the operator made since they last cleared (core.ledger) gives a 6-d end-effector offset (the
subclass's `ee_offset`), as many times as it was said; their sum per arm is the offset, and the joint change that
moves that arm's grip point by it at that action is solved by IK (kinematics.StreamShift, the env fault's own
solver) and added. Without an offset (nothing asked, a clear, and whatever else the rule leaves alone) the action
is ACT's own tensor, bit-identical. `write_checkpoint` saves such a policy for `lerobot-eval --policy.path`.
"""

from __future__ import annotations

import abc
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from lerobot_orpa.core.feedback import ARMS, VECTOR_LIMIT
from lerobot_orpa.errors import OutputExistsError
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES, StreamShift
from lerobot_orpa.policies.frozen_base import (
    FrozenACTConfig,
    FrozenACTPolicy,
    Ledgers,
    PolicyConfigError,
    act_config_from_dict,
    action_affine,
    read_feedback,
)

LIMIT = np.asarray(VECTOR_LIMIT)


def nothing_to_train(policy_type: str) -> str:
    return (
        f"{policy_type} has nothing to train: make a checkpoint with `python -m "
        f"lerobot_orpa.policies.{policy_type}.make_checkpoint` and evaluate it with lerobot-eval"
    )


@dataclass
class EndEffectorCorrectionConfig(FrozenACTConfig):
    """A frozen ACT and a correction rule: lerobot-train is refused with the command that makes a checkpoint."""

    def get_optimizer_preset(self):
        raise PolicyConfigError(nothing_to_train(self.type))

    @property
    def action_delta_indices(self) -> None:
        return None


class EndEffectorCorrectionPolicy(FrozenACTPolicy):
    """ACT's next action (its own chunk queue, untouched) -> the feedback's end-effector offset -> the joint change
    that moves the arm's grip point by it, by IK at that action -> added.

    resolve_rad: StreamShift's re-solve threshold (None: re-solve as the arm moves, within 1.7 mm of a 2.5 cm
    offset; math.inf: solve once per offset, when it first applies, and hold that joint change).
    """

    def __init__(
        self, config: FrozenACTConfig, weights_from_checkpoint: bool = False, resolve_rad: float | None = None
    ):
        super().__init__(config, weights_from_checkpoint)
        self.register_buffer("action_offset", action_affine(self.base.config, self.base_stats)[0])
        self.kinematics = AlohaKinematics(*SHIFT_TOLERANCES)  # the env fault's accuracy: 3 mm
        self._resolve_rad = resolve_rad
        self.reset()

    def reset(self):
        super().reset()
        self._shifts: dict[tuple[int, str], StreamShift] = {}  # (sample, arm) -> its current offset's shift
        self._ledgers = Ledgers()  # what each env's operator asked for since they last cleared
        self._offsets: list[dict[str, np.ndarray]] | None = None  # per sample, the ledger's offset per arm

    def forward(self, batch):
        raise PolicyConfigError(nothing_to_train(self.name))

    @abc.abstractmethod
    def ee_offset(self, token: int, vector: np.ndarray) -> np.ndarray | None:
        """The 6-d end-effector correction (dx, dy, dz [m], droll, dpitch, dyaw [rad]) for one sample's feedback,
        None where the rule makes none."""

    def _joint_delta(self, i: int, q: np.ndarray, arm: str, offset: np.ndarray) -> np.ndarray:
        """The joint change moving that arm's grip point by offset at q; a new offset starts a new stream."""
        shift = self._shifts.get((i, arm))
        if shift is None or not np.array_equal(shift.offset, offset):
            shift = self._shifts[i, arm] = StreamShift(self.kinematics, arm, offset, self._resolve_rad)
        return shift.delta(q)

    def _arm_offsets(self, i: int) -> dict[str, np.ndarray]:
        """Sample i's end-effector offset per arm: every request's ee_offset, times it was said, summed (a request
        for `both` arms counts for each)."""
        totals: dict[str, np.ndarray] = {}
        for request, times in self._ledgers.ledgers[i].requests.items():
            offset = self.ee_offset(request.token, np.asarray(request.vector, dtype=np.float32))
            if offset is None:
                continue
            for arm in ("left", "right") if request.arm == 0 else (ARMS[request.arm],):
                totals[arm] = totals.get(arm, 0.0) + times * offset
        # However often a word was said, no arm is asked to move further than a vector may say at once.
        return {arm: np.clip(total, -LIMIT, LIMIT) for arm, total in totals.items()}

    def correct(self, actions: Tensor, batch: dict[str, Tensor]) -> Tensor:
        """(B, A) normalized actions + what the operators asked for so far -> corrected; the same tensor if
        nothing applies."""
        if (
            self._ledgers.hear(read_feedback(batch, actions.shape[0], actions.device), self._unnamed_arm)
            or self._offsets is None
        ):
            self._offsets = [self._arm_offsets(i) for i in range(actions.shape[0])]  # once per utterance
        offsets = self._offsets
        if not any(offsets):
            return actions
        joints = (self.action_offset + self.action_scale * actions).double().cpu().numpy()
        delta = np.zeros_like(joints)
        for i, arms in enumerate(offsets):
            for arm, offset in arms.items():
                delta[i] += self._joint_delta(i, joints[i], arm, offset)
        step = torch.as_tensor(delta, dtype=actions.dtype, device=actions.device) / self.action_scale
        return actions + step

    def _predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        """The base's chunk, checked finite before the IK sees it, each step corrected, checked again."""
        chunk = self._finite(self.base.predict_action_chunk(batch), batch)
        corrected = torch.stack([self.correct(chunk[:, t], batch) for t in range(chunk.shape[1])], dim=1)
        return self._finite(corrected, batch)

    def _select_action(self, batch: dict[str, Tensor]) -> Tensor:
        """ACT's own chunk queue, each action corrected, checked finite before and after the IK."""
        action = self._finite(self.base.select_action(batch), batch)
        return self._finite(self.correct(action, batch), batch)


def write_checkpoint(
    out: str | Path,
    config: EndEffectorCorrectionConfig,
    policy_cls: type[EndEffectorCorrectionPolicy],
    make_processors: Callable,
) -> Path:
    """The policy on config's base, with its processors, as a checkpoint folder at `out` (refused if `out` holds
    anything). Written beside `out` and moved into place at the end, so a failed run leaves no half-checkpoint."""
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise OutputExistsError(f"--out={out} exists and is not empty; give a new folder or remove it")
    base = act_config_from_dict(config.base_config)
    config.input_features, config.output_features = base.input_features, base.output_features
    policy = policy_cls(config)
    pre, post = make_processors(config)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        policy.save_pretrained(tmp)
        pre.save_pretrained(tmp)
        post.save_pretrained(tmp)
        if out.exists():
            out.rmdir()
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out
