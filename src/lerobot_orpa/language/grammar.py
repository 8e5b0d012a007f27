"""The clause rules: items from the phrase table -> one feedback word, arm and size, or a refusal with its reason.

An utterance splits into clauses at punctuation and conjunctions; a clause into predicates where a new verb,
copula or subject follows a direction. Each direction takes its polarity from its predicate's cues: describing
the error ("too", "you're", a past motion, "not so", "less") names its own word, asking for a correction
(a verb, "more", a comparative or adverb of motion, "should") names the opposite word. Arm, size and hedge are
read over the whole utterance. Whatever is ambiguous is refused, never guessed (docs/language.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_orpa.core.feedback import ARMS, DIRECTIONS, OPPOSITE, ROTATIONS, VECTOR_DIM
from lerobot_orpa.language import lexicon as lx
from lerobot_orpa.language.lexicon import Item
from lerobot_orpa.language.tokens import prepare, quantities, words

_SEPARATOR_WORDS = frozenset(lx.SEPARATORS)
_CONTENT = frozenset({lx.DIR, lx.ARM, lx.PRAISE, lx.SIZE, lx.HEDGE, lx.NEARLY})
_PREDICATE_START = frozenset({lx.SUBJECT, lx.MODAL, lx.VERB, lx.KEEP, lx.COPULA})
_VERB_FORMS = frozenset({lx.BASE, lx.PAST, lx.ING, lx.THIRD})
_MAX_SIZE = 1e6  # metres or radians: anything larger is no correction (and far above it no float32)


@dataclass(frozen=True)
class Reading:
    """What `read` made of an utterance: the Feedback's fields, whether it was understood, and why."""

    token: str
    vector: np.ndarray
    arm: int
    understood: bool
    reason: str


class _Refusal(Exception):
    """Raised inside the rules to stop at the first reason an utterance cannot be read; never leaves `read`."""


def match(tokens: list[str | Item]) -> list[Item]:
    """Greedy longest match against the phrase table; a word it does not know becomes an UNKNOWN item."""
    out: list[Item] = []
    i, n = 0, len(tokens)
    while i < n:
        tok = tokens[i]
        if isinstance(tok, Item):
            out.append(tok)
            i += 1
            continue
        for length in range(min(lx.MAX_PHRASE, n - i), 0, -1):
            entries = lx.PHRASES.get(tuple(tokens[i : i + length]))
            if entries is None:
                continue
            nxt = tokens[i + length] if i + length < n else ""
            nxt = "" if isinstance(nxt, str) and nxt in _SEPARATOR_WORDS else nxt
            entry = next((e for e in entries if e.follow is None or (isinstance(nxt, str) and nxt in e.follow)), None)
            if entry is not None:
                out.extend(entry.items)
                i += length
                break
        else:
            past = tok.endswith("ed") and len(tok) > 4 and out and out[-1].kind == lx.SUBJECT  # "you jumped up"
            out.append(Item(lx.VERB, None, lx.PAST, word=tok) if past else Item(lx.UNKNOWN, word=tok))
            i += 1
    return out


def _clauses(items: list[Item]) -> list[list[Item]]:
    """Split at separators; drop interjections ("no,", "stop,", "look,"); a clause with cues but nothing to read
    ("you're, uh, left") joins the next one."""
    clauses, current = [], []
    for item in items:
        if item.kind == lx.SEP:
            clauses.append(current)
            current = []
        else:
            current.append(item)
    clauses.append(current)
    out: list[list[Item]] = []
    carry: list[Item] = []
    carry_cues = False
    for k, clause in enumerate(clauses):
        if len(clause) == 1 and clause[0].word in ("no", "stop", "look") and k < len(clauses) - 1:
            continue
        cues = carry_cues or any(it.kind != lx.UNKNOWN for it in clause)
        carry.extend(clause)
        if carry and cues and not any(it.kind in _CONTENT for it in clause):
            carry_cues = True
            continue
        if carry:
            out.append(carry)
        carry, carry_cues = [], False
    if carry:
        out.append(carry)
    return out


def _predicates(clause: list[Item]) -> list[list[Item]]:
    """Split a clause where a subject, verb, copula or modal follows a direction: "you went left go right"."""
    parts, current, seen_dir = [], [], False
    for k, item in enumerate(clause):
        starts = item.kind in _PREDICATE_START or (item.kind == lx.DIR and item.form in _VERB_FORMS)
        if item.kind == lx.SUBJECT:  # a subject only before its verb: "lowered it too far" has an object
            nxt = clause[k + 1] if k + 1 < len(clause) else None
            starts = nxt is not None and (nxt.kind in _PREDICATE_START or nxt.kind == lx.NOT or nxt.form in _VERB_FORMS)
        if starts and seen_dir:
            parts.append(current)
            current, seen_dir = [], False
        current.append(item)
        seen_dir = seen_dir or item.kind == lx.DIR
    parts.append(current)
    return parts


def _intensify(part: list[Item]) -> list[Item]:
    """'far' / 'further' / 'closer' right before another direction intensify it: "too far left" is too_left,
    "far left" a large hedge, "further up" and "closer to the left" are "more"; so does 'far' after one ("lowered it
    too far")."""
    out = []
    seen_dir = False
    for k, item in enumerate(part):
        if item.kind == lx.DIR and lx.INTENSIFIER in item.flags:
            j = k + 1
            while j < len(part) and part[j].kind in (lx.ENOUGH, lx.HEDGE):
                j += 1
            after = item.word == "far" and seen_dir  # "moved left too far"
            if after or (j < len(part) and part[j].kind == lx.DIR):
                prev = out[-1].kind if out else ""
                if item.form == lx.COMP:
                    out.append(Item(lx.MORE, word=item.word))
                elif prev not in (lx.TOO, lx.SO):
                    out.append(Item(lx.HEDGE, "large", word=item.word))
                continue
        seen_dir = seen_dir or item.kind == lx.DIR
        out.append(item)
    return out


@dataclass
class _Mention:
    family: str
    describes: bool
    item: Item
    clause: int


def _polarity(part: list[Item], clause_no: int, sized: bool, notes: list[str]) -> list[_Mention]:
    """The directions of one predicate with the word each names; refusals raise, neutral ones are dropped."""
    kinds = {it.kind for it in part}
    dirs = [(k, it) for k, it in enumerate(part) if it.kind == lx.DIR]
    if not dirs:
        return []
    ctx = {it.value for it in part if it.kind in (lx.VERB, lx.CTX) and it.value}
    verbs = [it for it in part if it.kind == lx.VERB or (it.kind == lx.DIR and it.form in _VERB_FORMS)]
    verb_bases = set().union(*(it.flags for it in part if it.kind == lx.VERB))
    too = any(
        it.kind == lx.TOO and not (k == len(part) - 1 and it.word == "too") for k, it in enumerate(part)
    )  # a last "too" is "also": "the left arm too"
    over, copula, modal = lx.OVER in kinds, lx.COPULA in kinds, lx.MODAL in kinds
    negated, so, enough, less, more = (kind in kinds for kind in (lx.NOT, lx.SO, lx.ENOUGH, lx.LESS, lx.MORE))
    hedges = {it.value for it in part if it.kind == lx.HEDGE}
    keeps = [k for k, it in enumerate(part) if it.kind == lx.KEEP]
    habit = any(part[k].value == "habit" or (k and part[k - 1].kind == lx.SUBJECT) for k in keeps)
    measured = more or too or hedges or lx.SIZE in kinds  # "go back a bit": backwards, not a return
    lows = sum(it.value == "low" for _, it in dirs)
    past = any(it.form in (lx.PAST, lx.THIRD) for it in verbs)
    base = any(it.form == lx.BASE for it in verbs)
    ing = any(it.form == lx.ING for it in verbs)
    if lx.NEARLY in kinds:
        word = next(it.word for it in part if it.kind == lx.NEARLY)
        raise _Refusal(f"{word!r} next to a direction hedges the error away (nearly {dirs[0][1].word!r} is not one)")
    for k, it in enumerate(part):
        speaker = k and part[k - 1].kind == lx.SUBJECT and part[k - 1].value == "i"
        if it.kind == lx.VERB and it.form == lx.PAST and speaker:
            raise _Refusal(f"says what the speaker did ({it.word!r}), not the robot's error")
    first_cue = next((k for k, it in enumerate(part) if it.kind in (lx.COPULA, lx.TOO, lx.OVER, lx.VERB)), None)
    before = part[:first_cue] if first_cue is not None else []
    about_object = any(it.kind == lx.OBJECT for it in before) and not any(
        it.kind in (lx.SUBJECT, lx.ARM) for it in before
    )
    if about_object and (copula or too or over or past):
        obj = next(it.word for it in before if it.kind == lx.OBJECT)
        raise _Refusal(f"describes where the {obj} is, not the gripper; say where the gripper is or should go")

    mentions = []
    for k, item in dirs:
        family, form, flags = item.value, item.form, item.flags
        if "roll" in ctx:
            raise _Refusal(lx.ROLL_REASON)
        if "rotation" in ctx and family not in ("cw", "ccw"):
            raise _Refusal(f"a turn {item.word!r} is not in the vocabulary; say clockwise or counterclockwise")
        if "pitch" in ctx and family in ("high", "low"):
            if form == lx.LOC:
                raise _Refusal(f"a tilt {item.word!r} something says no tilt direction; say tilt up or down")
            family = lx.VERTICAL[family]
        elif "pitch" in ctx:
            raise _Refusal(f"a tilt {item.word!r} is roll or yaw, not in the vocabulary; say tilt up or down")
        nxt = part[k + 1] if k + 1 < len(part) else None
        if lx.RELATIVE in flags and nxt is not None and nxt.kind == lx.PREP:
            raise _Refusal(
                f"{item.word!r} {nxt.word} something is relative to it, not a direction in the operator's frame; "
                "say 'towards me', 'away from me', left, right, up or down"
            )
        if lx.WEAK in flags and not (too or so or less or enough or hedges & {"small", "tiny"}):
            notes.append(
                "'close' alone says nearly there, not which way"
                if family == "close"
                else "'far' alone does not say far from what; say 'too far' or 'away from me'"
            )
            continue
        if item.word == "far" and verbs and (too or enough or negated):
            raise _Refusal("'too far' / 'far enough' after a motion is a distance along no named direction")
        if lx.NEEDS_ANCHOR in flags and not (family == "close" and verb_bases & lx.TOWARD_SPEAKER_VERBS):
            raise _Refusal(
                f"{item.word!r} alone does not say towards what; say 'closer to me' or 'further away from me'"
            )
        if lx.BACK in flags and verb_bases & lx.RETURN_VERBS and not measured:
            raise _Refusal("'back' as in return (go back, put it back) does not say which way; say 'towards me'")
        transitive = nxt is not None and nxt.kind in (lx.SUBJECT, lx.OBJECT)  # "drop it", "drop the cube"
        if lx.DROP in flags and transitive and not sized and lows < 2:  # "drop it down", "drop it 2 cm": down
            raise _Refusal("'drop it' can mean let go; say 'lower it' or 'drop it down', or how far")
        if negated:
            if so:
                describes = True  # "not so high": it is too high
            elif enough:
                describes = False  # "not high enough": it should be higher
            else:
                raise _Refusal(
                    f"a negated direction ('not ... {item.word}') says what not to do, not the error; say the error "
                    "('too left') or the correction ('move right')"
                )
        elif enough:
            continue  # "high enough": that axis is fine
        elif less or too or over:
            describes = True
        elif modal:
            describes = False
        elif keeps:
            describes = habit
        elif past or form in (lx.PAST, lx.THIRD):
            describes = True
        elif base or form == lx.BASE:
            describes = False
        elif ing or form == lx.ING:
            if not copula:
                raise _Refusal(
                    f"{item.word!r} in the -ing form without 'you're' or 'keep' is neither error nor request"
                )
            describes = True
        elif copula:
            describes = True
        elif more:
            describes = False
        elif form == lx.ADJ:
            describes = True
        elif form in (lx.COMP, lx.ADV):
            describes = False
        else:
            raise _Refusal(
                f"{item.word!r} says where, not whether that is the error or the goal; add 'you're' (the error) or "
                "'move' (the correction)"
            )
        mentions.append(_Mention(family, describes, item, clause_no))
    return mentions


def _bare_right(clause: list[Item]) -> bool:
    return bool(clause) and all(it.kind == lx.DIR and lx.BARE_RIGHT in it.flags for it in clause)


def _arm(arms_of: list[set[int]], floating: set[int]) -> int:
    named = set().union(*arms_of) if arms_of else set()
    if named and floating - named:
        raise _Refusal(f"names two arms ({_arm_names(named | floating)}); give one, or 'both'")
    named = named or floating
    if len(named) > 1:
        raise _Refusal(f"names more than one arm ({_arm_names(named)}); give one, or 'both'")
    return next(iter(named), 0)


def _arm_names(arms: set[int]) -> str:
    return ", ".join(ARMS[a] for a in sorted(arms))


def _size(items: list[Item], token: str) -> tuple[float, str]:
    """The magnitude along the word's direction and how it was given ("" for none)."""
    kind = "angle" if token in ROTATIONS else "length"
    sizes = [it for it in items if it.kind == lx.SIZE]
    values = {round(it.value, 12) for it in sizes}
    if len(values) > 1:
        raise _Refusal(f"gives two sizes ({_some(it.word for it in sizes)}); give one")
    if sizes:
        size = sizes[0]
        if size.form != kind:
            what = "rotation" if kind == "angle" else "translation"
            unit = "cm / mm / inches" if kind == "length" else "degrees / radians"
            raise _Refusal(f"a {what} ({token}) sized in {size.word[:40]!r}; give it in {unit}")
        return size.value, size.word[:40]
    levels = {it.value for it in items if it.kind == lx.HEDGE}
    if len(levels) > 1:
        raise _Refusal(f"hedges two ways ({_some(it.word for it in items if it.kind == lx.HEDGE)}); give one")
    if levels:
        level = levels.pop()
        hedge = next(it.word for it in items if it.kind == lx.HEDGE)
        value = lx.HEDGE_STEPS[level] * lx.WORD_STEP[kind]
        return value, f"{hedge!r} = {value:g} {'rad' if kind == 'angle' else 'm'}"
    return 0.0, ""


def _some(words) -> str:
    """The first three distinct words, for a reason that stays one short line."""
    distinct = list(dict.fromkeys(words))
    return ", ".join(distinct[:3]) + (", ..." if len(distinct) > 3 else "")


def _check_tokens(items: list[Item], has_question: bool) -> None:
    for it in items:
        if it.kind == lx.BLOCK:
            raise _Refusal(f"{it.word!r}: {it.value}")
        if it.kind == lx.SIZE and not 0 < it.value < _MAX_SIZE:  # also NaN and inf
            raise _Refusal(f"size {it.word[:40]!r} is not a positive amount; give the error's size, such as '2 cm'")
        if it.kind == lx.UNITLESS:
            raise _Refusal(f"a number without a unit ({it.word[:40]!r}); say cm, mm, inches or degrees")
    content = [it for it in items if it.kind not in (lx.UNKNOWN, lx.SEP)]
    opener = content[0] if content else None
    if has_question and (opener is None or opener.kind != lx.MODAL or opener.word not in lx.QUESTION_OPENERS):
        raise _Refusal("a question, not feedback; say the error or the correction")
    if len(content) > 1 and opener.kind == lx.COPULA and content[1].kind == lx.SUBJECT:  # "is it too high"
        raise _Refusal("a question, not feedback; say the error or the correction")


def _reading(items: list[Item], has_question: bool) -> Reading:
    _check_tokens(items, has_question)
    clauses = _clauses(items)
    # "right" alone: the direction or "correct". As the opening interjection ("right, now higher") it is dropped
    # when the rest says no left / right; anywhere else it is refused.
    rest = [it for clause in clauses if not _bare_right(clause) for it in clause]
    if any(_bare_right(c) for c in clauses):
        sideways = any(it.kind == lx.DIR and it.value in ("left", "right") for it in rest)
        if sideways:
            raise _Refusal("contradicts itself ('right' next to 'left') unless 'right' means 'correct'; give one")
        if not (_bare_right(clauses[0]) and rest) or any(_bare_right(c) for c in clauses[1:]):
            raise _Refusal("'right' alone could be the direction or 'correct'; say 'to the right' or 'that's right'")
        clauses = clauses[1:]
    clauses = [_intensify(clause) for clause in clauses]
    sized = any(it.kind in (lx.SIZE, lx.HEDGE) for it in items)
    notes: list[str] = []
    mentions: list[_Mention] = []
    for c, clause in enumerate(clauses):
        for part in _predicates(clause):
            mentions += _polarity(part, c, sized, notes)
    flat = [it for clause in clauses for it in clause]
    arms = [{it.value for it in clause if it.kind == lx.ARM} for clause in clauses]
    if mentions:
        tokens = {}
        for m in mentions:
            token = lx.FAMILY_TOKEN[m.family]
            tokens.setdefault(token if m.describes else OPPOSITE[token], m)
        if len(tokens) > 1:
            names = sorted(tokens, key=list(DIRECTIONS).index)
            opposite = any(DIRECTIONS[a] @ DIRECTIONS[b] < 0 for a in names for b in names)
            what = "contradicts itself" if opposite else "names two corrections"
            raise _Refusal(f"{what} ({' and '.join(names)}); give one")
        (token, first), *_ = tokens.items()
        dir_clauses = {m.clause for m in mentions}
        floating = set().union(*(arms[c] for c in range(len(clauses)) if not _has(clauses[c], lx.DIR, lx.PRAISE)))
        arm = _arm([arms[c] for c in dir_clauses if arms[c]], floating)
        size, said = _size(flat, token)
        why = (
            f"describes the error: {first.item.word!r}"
            if first.describes
            else f"asks for a correction {lx.SAID[first.family]} ({first.item.word!r}): the error is {token}"
        )
        vector = DIRECTIONS[token].astype(np.float64) * size if size else np.zeros(VECTOR_DIM)
        parts = [why, *([f"{ARMS[arm]} arm"] if arm else []), *([said] if said else [])]
        return Reading(token, vector, arm, True, "; ".join(parts))
    if notes:
        raise _Refusal(notes[0])
    praise = [c for c, clause in enumerate(clauses) if _has(clause, lx.PRAISE)]
    if praise:
        if _has(flat, lx.NEARLY) or any(_has(clauses[c], lx.NOT) for c in praise):
            raise _Refusal("praise hedged or negated ('not quite', 'almost') says something is off, not which way")
        cue = next((it for it in flat if it.kind in (lx.MORE, lx.LESS, lx.TOO, lx.SIZE, lx.VERB, lx.KEEP)), None)
        if cue is None:
            floating = set().union(*(arms[c] for c in range(len(clauses)) if c not in praise))
            arm = _arm([arms[c] for c in praise if arms[c]], floating)
            word = next(it.word for it in flat if it.kind == lx.PRAISE)
            return Reading(
                "good", np.zeros(VECTOR_DIM), arm, True, f"praise ({word!r})" + (f"; {ARMS[arm]} arm" if arm else "")
            )
    raise _Refusal(_why_nothing(flat))


def _has(clause: list[Item], *kinds: str) -> bool:
    return any(it.kind in kinds for it in clause)


def _why_nothing(flat: list[Item]) -> str:
    kinds = {it.kind for it in flat}
    if lx.NEARLY in kinds:
        return "says it is close or wrong, not which way"
    if lx.NOT in kinds:
        return "a negation without a direction it corrects"
    if any(it.kind in (lx.VERB, lx.CTX) and it.value == "rotation" for it in flat):
        return "a turn without a direction; say clockwise or counterclockwise"
    if any(it.kind in (lx.VERB, lx.CTX) and it.value == "pitch" for it in flat):
        return "a tilt without a direction; say tilt up or tilt down"
    if lx.SIZE in kinds:
        return "a size without a direction"
    if kinds & {lx.MORE, lx.LESS, lx.HEDGE, lx.TOO, lx.VERB, lx.KEEP}:
        return "asks for a change but names no direction"
    if lx.PRAISE in kinds:
        return "praise next to a request without a direction"
    unknown = [it.word for it in flat if it.kind == lx.UNKNOWN]
    if unknown:
        return f"no feedback words recognised in {' '.join(unknown)[:60]!r}"
    return "only filler words, no feedback"


def read(text: str) -> Reading:
    """The reading of one utterance; never raises for a str."""
    tokens = words(text)
    items = match(prepare(quantities(tokens)))
    try:
        return _reading(items, "?" in tokens)
    except _Refusal as refusal:
        return Reading("none", np.zeros(VECTOR_DIM), 0, False, str(refusal))
