"""act_olaf: OLAF's verbal correction (Liu et al. 2023) made online, on a frozen ACT (docs/policy.md, "act_olaf").

OLAF's language model picks, for a correction, one of eight candidate end-effector steps: +-x, +-y, +-z, +-yaw
(CANDIDATE_AXES). Here the word arrives already understood (the feedback token; the benchmark's operator or
`lerobot_orpa.language.parse_feedback` made it), so the pick is the candidate opposite the word's error, as OLAF's
keyword ablation picks it without a language model. Each step that candidate is added to the end-effector target
of ACT's action and the result goes back to joints by IK (policies/ee_correction.py). A word with no candidate
(tilted_up / tilted_down: OLAF has no pitch step), `good` and no feedback leave ACT's action bit-identical.
"""

from __future__ import annotations

import numpy as np

from lerobot_orpa.core.feedback import DIRECTIONS, TOKEN_ID
from lerobot_orpa.policies.act_olaf.configuration_act_olaf import ActOlafConfig
from lerobot_orpa.policies.ee_correction import EndEffectorCorrectionPolicy

CANDIDATE_AXES = (0, 1, 2, 5)  # x, y, z, yaw of (dx, dy, dz, droll, dpitch, dyaw)


class ActOlafPolicy(EndEffectorCorrectionPolicy):
    config_class = ActOlafConfig
    name = "act_olaf"

    def __init__(self, config: ActOlafConfig, weights_from_checkpoint: bool = False, **kwargs):
        super().__init__(config, weights_from_checkpoint)
        step = np.array([config.translation_step] * 3 + [0.0, 0.0, config.yaw_step])
        # token -> the candidate opposite the word's error; words off OLAF's axes have none.
        self._candidates = {
            TOKEN_ID[word]: -d.astype(np.float64) * step
            for word, d in DIRECTIONS.items()
            if int(np.flatnonzero(d)[0]) in CANDIDATE_AXES
        }

    def ee_offset(self, token: int, vector: np.ndarray) -> np.ndarray | None:
        """The word's candidate step; the vector is not read (OLAF's steps have fixed sizes)."""
        return self._candidates.get(token)
