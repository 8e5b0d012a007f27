"""Free-form feedback: an utterance ("a bit more to the left", "right gripper 2 cm higher", "perfect") to the
Feedback a policy reads, offline and deterministic (docs/language.md)."""

from lerobot_orpa.language.parser import ParsedFeedback, parse_feedback, parse_lines

__all__ = ["ParsedFeedback", "parse_feedback", "parse_lines"]
