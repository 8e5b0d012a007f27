"""Text -> words and sizes: case, Unicode, contractions and number words folded, then quantities ("two
centimetres", "half an inch", "1.5cm", "a quarter turn") read into SIZE items before the phrase table sees them."""

from __future__ import annotations

import math
import re
import unicodedata

from text_to_num import alpha2digit

from lerobot_orpa.language.lexicon import FRACTIONS, NEEDS_NUMBER_UNITS, ORDINAL, SIZE, UNITLESS, UNITS, Item

_FOLD = str.maketrans(
    {
        "’": "'",
        "‘": "'",
        "`": "'",
        "´": "'",
        "ʼ": "'",
        "⁄": "/",
        "−": "-",
        "–": "-",
        "—": ",",
        "_": " ",
        "”": '"',
        "“": '"',
    }
)
_CONTRACTIONS = [
    (re.compile(p), r)
    for p, r in (
        (r"\bcan'?t\b", "can not"),
        (r"\bwon't\b", "will not"),
        (r"\bain'?t\b", "is not"),
        (r"\bshan'?t\b", "shall not"),
        (r"n't\b", " not"),
        (r"\b(do|does|did|is|are|was|were|has|have|had|could|would|should|must|need)nt\b", r"\1 not"),
        (r"\blet'?s\b", "let us"),
        (r"'re\b", " are"),
        (r"'m\b", " am"),
        (r"'ve\b", " have"),
        (r"'ll\b", " will"),
        (r"'d\b", " would"),
        (r"'s\b", " is"),
        (r"\b(you|we|they)re\b", r"\1 are"),
        (r"\b(that|it|there|what|here)s\b", r"\1 is"),
        (r"\bim\b", "i am"),
        (r"\bive\b", "i have"),
    )
]
# "one" as a pronoun is no number: "the left one" is the left arm, "the one on the right" the right one; "right
# one inch" keeps its number.
_UNIT_AHEAD = (
    r"(?!\s+(?:more\s+)?(?:" + "|".join(sorted((u for u in UNITS if u.isalpha()), key=len, reverse=True)) + r")\b)"
)
_CONTRACTIONS += [
    (re.compile(r"\b(left|right)(?:[\s-]+hand(?:ed)?|[\s-]+side)?[\s-]+ones?\b" + _UNIT_AHEAD), r"\1 arm"),
    (re.compile(r"\b(the|that|this|which|each|every|same) ones?\b" + _UNIT_AHEAD), r"\1 arm"),
]
_TOKEN = re.compile(
    r"\d+(?:st|nd|rd|th)s?\b"  # ordinals (alpha2digit writes "a third" as "a 3rd")
    r"|\d{1,3}(?:,\d{3})+(?:\.\d+)?(?![\d,])"  # 1,000
    r"|\d+(?:[.,]\d+)?|\.\d+"  # 2, 1.5, 1,5 (a decimal comma), .5
    r"|[^\W\d_]+|[,;:.!?/°\"~%+-]"
)
_ORDINAL = re.compile(r"(\d+)(?:st|nd|rd|th)s?")
_NUMBER = re.compile(r"\d[\d,]*(?:\.\d+)?|\.\d+")
# "right" meaning "exactly" before a preposition ("right above the cube") is no direction.
_EXACTLY_BEFORE = frozenset(
    {"above", "below", "over", "under", "underneath", "beneath", "next", "beside", "behind",
     "between", "into", "onto", "through", "against", "along", "near"}
)  # fmt: skip
_LEAVERS = frozenset({"you", "i", "we", "he", "she", "they"})  # "you left it too high": the verb leave
_LEAVE_OBJECTS = frozenset({"it", "them", "this", "that", "the", "a", "an", "him", "her"})


def words(text: str) -> list[str]:
    """Lower-case tokens: words, numbers (number words as digits), and the punctuation that splits clauses."""
    s = unicodedata.normalize("NFKC", text).translate(_FOLD).lower()
    for pattern, replacement in _CONTRACTIONS:
        s = pattern.sub(replacement, s)
    s = s.replace("'", " ")
    s = re.sub(r"(?<=[^\W\d_])-(?=[^\W\d_])", " ", s)  # "counter-clockwise", "three-quarters", "left-hand"
    # threshold=0: every number word becomes digits, "one" and "two" included (alpha2digit keeps small ones as
    # words by default, for prose).
    s = alpha2digit(s, "en", threshold=0)
    out = _TOKEN.findall(s)
    # A hyphen joins words ("counter-clockwise", "left-hand") or marks a range / a sign next to numbers.
    return [t for i, t in enumerate(out) if t != "-" or _numeric(out, i + 1) or _numeric(out, i - 1)]


def _numeric(tokens: list[str], i: int) -> bool:
    return 0 <= i < len(tokens) and bool(_NUMBER.fullmatch(tokens[i]))


def _number(token: str) -> float:
    if re.fullmatch(r"\d{1,3}(?:,\d{3})+(?:\.\d+)?", token):
        return float(token.replace(",", ""))
    return float(token.replace(",", "."))


def _denominator(token: str) -> int | None:
    """4 for "quarter" / "4th" / "4ths"; "2nd" is no fraction ("a second" is time)."""
    if token in FRACTIONS:
        return FRACTIONS[token]
    m = _ORDINAL.fullmatch(token)
    return int(m[1]) if m and int(m[1]) >= 3 else None


def _amount(t: list[str], i: int) -> tuple[float, int, bool] | None:
    """(value, index after it, whether it is a bare "a"/"an") of a quantity starting at t[i], or None."""
    n = len(t)

    def at(j: int) -> str:
        return t[j] if j < n else ""

    def skip(j: int, *words: str) -> int:
        while at(j) in words:
            j += 1
        return j

    word = at(i)
    if word in ("a", "an"):
        nxt = at(i + 1)
        if (den := _denominator(nxt)) is not None:  # a quarter (of an) inch, a 3rd of a turn
            return 1 / den, skip(skip(i + 2, "of"), "a", "an"), False
        if nxt == "couple":
            return 2.0, skip(i + 2, "of"), False
        if nxt == "few":
            return 3.0, i + 2, False
        if _NUMBER.fullmatch(nxt):  # alpha2digit: "a hundred" -> "a 100"
            return _amount(t, i + 1)
        return 1.0, i + 1, True
    if word in ("half", "quarter"):  # half a centimetre, half an inch, quarter inch
        return 1 / FRACTIONS[word], skip(skip(i + 1, "of"), "a", "an"), False
    if word == "point" and re.fullmatch(r"\d+", at(i + 1)):  # "point five" -> "point 5"
        return float("0." + at(i + 1)), i + 2, False
    if not _NUMBER.fullmatch(word):
        return None
    value, j = _number(word), i + 1
    if at(j) == "/" and re.fullmatch(r"\d+", at(j + 1)):  # 1/2
        den = float(at(j + 1))
        return (value / den if den else math.inf), j + 2, False
    if re.fullmatch(r"\d+", at(j)) and at(j + 1) == "/" and re.fullmatch(r"\d+", at(j + 2)):  # 1 1/2
        den = float(at(j + 2))
        return (value + _number(at(j)) / den if den else math.inf), j + 3, False
    if (den := _denominator(at(j))) is not None:  # 3 quarters of an inch, 2 3rds of a turn
        return value / den, skip(skip(j + 1, "of"), "a", "an"), False
    if at(j) == "and" and at(j + 1) in ("a", "an") and (den := _denominator(at(j + 2))) is not None:
        return value + 1 / den, j + 3, False  # 1 and a half
    return value, j, False


def _unit(t: list[str], j: int, bare_article: bool) -> str | None:
    """The unit at t[j] (after "more" / "extra": "2 more cm"), or None."""
    while j < len(t) and t[j] in ("more", "extra", "additional", "further"):
        j += 1
    unit = t[j] if j < len(t) else ""
    if unit not in UNITS:
        return None
    if unit == "in" and j + 1 < len(t) and t[j + 1] in ("front", "the", "a", "an", "this", "that", "it", "x", "y"):
        return None
    if bare_article and unit in NEEDS_NUMBER_UNITS:  # "a turn" is a verb's object, not one revolution
        return None
    return unit


def _unit_end(t: list[str], j: int) -> int:
    while t[j] in ("more", "extra", "additional", "further"):
        j += 1
    return j + 1


def quantities(t: list[str]) -> list[str | Item]:
    """Replace each quantity with a SIZE item (SI value, kind "length" / "angle"), a number without a unit with
    UNITLESS, and a negative one with a SIZE of value -1 (refused later); words and other tokens pass."""
    out: list[str | Item] = []
    i, n = 0, len(t)
    while i < n:
        negative = t[i] in ("-", "minus", "negative") and _amount(t, i + 1) is not None and not _numeric(t, i - 1)
        start = i + 1 if negative else i
        found = _amount(t, start)
        if found is None:
            if _ORDINAL.fullmatch(t[i]):
                out.append(Item(ORDINAL, word=t[i]))
            else:
                out.append(t[i])
            i += 1
            continue
        value, j, bare = found
        # A range: "2 to 3 cm", "5-10 mm", "2 or 3 degrees", "between 1 and 2 cm" -> its middle.
        if j < n and t[j] in ("to", "or", "-", "and") and not bare:
            second = _amount(t, j + 1)
            if second is not None and not second[2] and _unit(t, second[1], False):
                value, j = (value + second[0]) / 2, second[1]
        unit = _unit(t, j, bare)
        if unit is None:
            if t[start] in ("a", "an", "half", "quarter", "point"):  # an article ("a couple more"), a word here
                out.append(t[i])
                i += 1
                continue
            out.append(Item(UNITLESS, value, word=" ".join(t[i:j])))
            i = j
            continue
        kind, one = UNITS[unit]
        end = _unit_end(t, j)
        if t[end : end + 3] == ["and", "a", "half"]:  # "a centimetre and a half"
            value, end = value + 0.5, end + 3
        elif end + 1 < n and t[end] == "or" and re.fullmatch(r"\d+", t[end + 1]) and _unit(t, end + 2, False) is None:
            value, end = (value + _number(t[end + 1])) / 2, end + 2  # "an inch or two"
        said = " ".join(t[i:end])
        out.append(Item(SIZE, -1.0 if negative else value * one, kind, word=said))
        i = end
    return out


def prepare(tokens: list[str | Item]) -> list[str | Item]:
    """Word-level fixes before the phrase table: "right above" (exactly above), "you left it" (the verb leave)."""
    out: list[str | Item] = []
    for i, tok in enumerate(tokens):
        nxt = tokens[i + 1] if i + 1 < len(tokens) else ""
        prev = tokens[i - 1] if i else ""
        after = tokens[i + 2] if i + 2 < len(tokens) else ""
        if tok == "right" and isinstance(nxt, str) and nxt in _EXACTLY_BEFORE:
            continue
        if tok == "right" and nxt in ("in", "at", "by") and isinstance(after, str) and after.isalpha():
            continue  # "right in front of", "right by the cube"; not "right by 2 cm"
        if tok == "right" and nxt == "on" and i + 2 < len(tokens) and tokens[i + 2] == "top":
            continue
        if tok == "left" and prev in _LEAVERS and isinstance(nxt, str) and nxt in _LEAVE_OBJECTS:
            continue
        out.append(tok)
    return out
