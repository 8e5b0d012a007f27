"""What the operator said, as lerobot's own language column: `language_events` rows of style `interjection`.

Each sentence is kept as said, on the frame at which it took effect, whether or not it was understood, so
lerobot's language tooling (LeRobotDataset, the chat-template render step, lerobot-annotate) reads it. lerobot
fills its language columns after recording, not while (save_episode stacks each column per frame, which
variable-length row lists are not), so the rows are written when the dataset is finished, as lerobot's
annotation pipeline writes its own: staged per episode, then lerobot's LanguageColumnsWriter rewrites the data
files with both language columns (frames with nothing said get an empty list) and meta/info.json declares them.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from lerobot.annotations.steerable_pipeline.reader import iter_episodes
from lerobot.annotations.steerable_pipeline.staging import EpisodeStaging
from lerobot.annotations.steerable_pipeline.writer import LanguageColumnsWriter
from lerobot.datasets.io_utils import load_info, write_info
from lerobot.datasets.language import language_feature_info

STYLE = "interjection"
ROLE = "user"


def interjection(text: str) -> dict:
    """The language_events row of one sentence (lerobot.datasets.language.EVENT_ROW_FIELDS)."""
    return {"role": ROLE, "content": text, "style": STYLE, "camera": None, "tool_calls": None}


def write_interjections(root: Path, said: dict[int, list[tuple[int, list[dict]]]]) -> None:
    """Add the language columns to the finished dataset at `root`; `said[episode]` holds (frame, rows) pairs."""
    records = list(iter_episodes(root))
    with tempfile.TemporaryDirectory() as staging:
        for record in records:
            timestamps = dict(zip(record.frame_indices, record.frame_timestamps, strict=True))
            rows = [
                {**row, "timestamp": timestamps[frame]}  # the writer puts a row on the frame of this exact time
                for frame, frame_rows in said.get(record.episode_index, [])
                for row in frame_rows
            ]
            EpisodeStaging(Path(staging), record.episode_index).write("interjections", rows)
        LanguageColumnsWriter().write_all(records, Path(staging), root)
    info = load_info(root)
    info.features = {**info.features, **language_feature_info()}
    write_info(info, root)
