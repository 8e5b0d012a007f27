"""Utterance -> Feedback: what a person says about the robot's error, read by the rule grammar in
lerobot_orpa.language.grammar (offline, deterministic; docs/language.md)."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

from lerobot_orpa.core.feedback import TOKEN_ID, Feedback, FeedbackError
from lerobot_orpa.language.grammar import read


@dataclass
class ParsedFeedback(Feedback):
    """A Feedback with the utterance it came from: `understood` is False (and the token `none`) for anything the
    grammar cannot read, with `reason` saying why in one line; when understood, `reason` says how it was read."""

    text: str = ""
    understood: bool = True
    reason: str = ""

    def as_json(self) -> dict:
        """The line `lerobot-orpa-parse` prints."""
        return {
            "text": self.text,
            "word": self.token,
            "token": TOKEN_ID[self.token],
            "arm": self.arm,
            "vector": [float(v) for v in self.vector],
            "understood": self.understood,
            "reason": self.reason,
        }


def parse_feedback(text: str) -> ParsedFeedback:
    """ "move left 2 cm" -> too_right, vector (0.02, 0, ...); anything it cannot read is `none`, never a guess."""
    if not isinstance(text, str):
        raise FeedbackError(
            f"parse_feedback reads what a person said as a str, got a {type(text).__name__}; pass the text "
            "(decode bytes first)"
        )
    r = read(text)
    return ParsedFeedback(
        token=r.token, vector=r.vector, arm=r.arm, text=text, understood=r.understood, reason=r.reason
    )


def parse_lines(lines: Iterable[str]) -> Iterator[dict]:
    """One `as_json()` dict per utterance, a trailing newline dropped: what `lerobot-orpa-parse` prints."""
    for line in lines:
        yield parse_feedback(line.removesuffix("\n").removesuffix("\r")).as_json()
