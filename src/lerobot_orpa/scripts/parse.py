"""lerobot-orpa-parse: what a person said -> the feedback a policy reads, one JSON object per utterance.

    lerobot-orpa-parse "a bit more to the left" "right gripper 2 cm higher" "perfect"
    printf 'too high\nmove left\n' | lerobot-orpa-parse

Each line: {"text", "word", "token", "arm", "vector", "understood", "reason"}. Utterances are the arguments, or
one per line on stdin when none are given (blank lines skipped). A phrase that is not understood is a line with
"understood": false and the reason, not an error: the exit status is 0. The grammar is lerobot_orpa.language;
see docs/language.md. Positional free text does not fit lerobot's draccus parser, hence argparse.
"""

import argparse
import json
import sys

from lerobot_orpa.errors import run_cli
from lerobot_orpa.language import parse_lines


def _cli() -> None:
    parser = argparse.ArgumentParser(prog="lerobot-orpa-parse", description=__doc__.splitlines()[0])
    parser.add_argument("utterances", nargs="*", help="what the person said; none: read one per line from stdin")
    args = parser.parse_args()
    lines = args.utterances or (line for line in sys.stdin if line.strip())
    for obj in parse_lines(lines):
        print(json.dumps(obj, ensure_ascii=False), flush=True)


def main() -> None:
    run_cli("lerobot-orpa-parse", _cli)


if __name__ == "__main__":
    main()
