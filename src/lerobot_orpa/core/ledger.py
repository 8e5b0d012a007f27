"""What a person has asked for since they last cleared: every correction request, repeats counted.

A policy hears the feedback channel every step; the channel is latched, so most steps repeat the last utterance.
FeedbackLedger turns that stream into requests: a new utterance (its number, FEEDBACK_UTTERANCE, changed) of a
directional word adds one request for that word's correction, on top of what is asked already, so "too left" said
twice asks for twice the correction and "too left" then "too high" for both. `good` holds what is asked. `none`
(the clear key) drops every request: the policy is the base again, exactly. The same utterance heard again changes
nothing. A channel that numbers no utterances (0 throughout: a dataset or client from before the numbers) cannot
say a word twice, so there a new token, vector or arm replaces what is asked instead. A directional word that names
no arm (arm 0) is asked of the arm `unnamed()` gives when it is heard, once per utterance.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lerobot_orpa.core.feedback import GOOD, NONE


@dataclass(frozen=True)
class Request:
    """One asked-for correction: a directional token id, its arm id and its vector (as said; zeros if discrete)."""

    token: int
    arm: int
    vector: tuple[float, ...]


class FeedbackLedger:
    """One feedback channel's requests (one episode of one env): `requests` maps each to how often it was said."""

    def __init__(self):
        self.requests: dict[Request, int] = {}
        self._last: tuple | None = None

    def hear(
        self, token: int, vector: np.ndarray, arm: int, utterance: int, unnamed: Callable[[], int] | None = None
    ) -> bool:
        """One step's feedback; True if the requests changed. unnamed: the arm id a word naming none is asked of
        (0, both, when not given or when it cannot tell)."""
        vector = tuple(float(v) for v in np.asarray(vector, dtype=np.float32).reshape(-1))
        heard = (int(token), vector, int(arm), int(utterance))
        if heard == self._last:
            return False
        self._last = heard
        if token == NONE:
            changed = bool(self.requests)
            self.requests = {}
            return changed
        if token == GOOD:
            return False
        if arm == 0 and unnamed is not None:
            arm = unnamed()
        request = Request(int(token), int(arm), vector)
        if utterance == 0:
            self.requests = {request: 1}
        else:
            self.requests[request] = self.requests.get(request, 0) + 1
        return True
