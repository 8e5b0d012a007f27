"""Which part of a run one machine makes: `--shard.index` of `--shard.count` contiguous slices.

Shard i of n takes the i-th contiguous slice of the run's items (episodes, corrective specs, eval batches),
the slices differing in size by at most one, so the shards merged in index order are the unsharded run's
items in the unsharded order. No dependencies: the configs of every CLI import it.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot_orpa.errors import ConfigError, OrpaError


class ShardError(OrpaError, ValueError):
    """A shard that would hold nothing: more shards than items."""


class ShardFolderError(OrpaError, ValueError):
    """A folder given in --shards that is no finished shard of the same run as the others; the message names it
    and the fix."""


@dataclass
class ShardConfig:
    """This machine's part of a run split over `count` machines (a job array: index = the task id)."""

    index: int = 0
    count: int = 1

    def __post_init__(self):
        if self.count < 1:
            raise ConfigError(f"--shard.count={self.count}; give the number of shards the run is split into, 1 or more")
        if not 0 <= self.index < self.count:
            raise ConfigError(
                f"--shard.index={self.index} is outside 0..{self.count - 1} for --shard.count={self.count}; give "
                "the index of this shard, counted from 0 (e.g. --shard.index=$SLURM_ARRAY_TASK_ID with "
                f"#SBATCH --array=0-{self.count - 1})"
            )

    @property
    def sharded(self) -> bool:
        return self.count > 1

    def range(self, n: int, items: str) -> range:
        """This shard's slice of n items; `items` names them and their flag for the error, e.g. "episodes
        (--num_episodes=3)"."""
        return shard_range(n, self.index, self.count, items)

    def take(self, items: list, what: str) -> list:
        """This shard's contiguous slice of the run's items (see range)."""
        part = self.range(len(items), what)
        return items[part.start : part.stop]


def shard_range(n: int, index: int, count: int, items: str = "items") -> range:
    """The index-th of count contiguous slices of range(n), sizes differing by at most one; ShardError when
    a shard would be empty (more shards than items)."""
    if count > n:
        raise ShardError(
            f"--shard.count={count} is more than the {n} {items} there are to split; give --shard.count={n} or less"
        )
    return range(index * n // count, (index + 1) * n // count)
