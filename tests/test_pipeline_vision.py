"""lerobot-orpa-pipeline at the vision tier: the paper's image ACT, same code, other config, at toy sizes.

A file of its own: the longest test of the suite, so that pytest-xdist can run it beside the others.
"""

import json

import pytest
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_orpa.pipeline.config import (
    PRESETS,
    ActConfig,
    BenchmarkConfig,
    DemosConfig,
    OrpaConfig,
    PipelineConfig,
)
from lerobot_orpa.pipeline.run import pipeline


@pytest.mark.slow
def test_vision_tier_quick_runs_end_to_end(tmp_path):
    """Demos with the top camera, a tiny vision ACT, ORPA on it, the pixel env.

    Below the quick preset (2 demos recorded in the main process, 2 training steps, 1 episode a cell): the
    plumbing is what is checked here; the state tier's quick run in test_pipeline.py runs the preset."""
    out = tmp_path / "vision_quick"
    cfg = PipelineConfig(
        tier="vision",
        quick=True,
        output_dir=str(out),
        demos=DemosConfig(num_episodes=2, num_workers=0),
        act=ActConfig(steps=2),
        orpa=OrpaConfig(steps=2),
        benchmark=BenchmarkConfig(n_episodes=1, conditions=["action_offset"]),
    )
    done = pipeline(cfg)
    assert set(done.values()) == {"ran"} and len(done) == 12
    height, width = PRESETS[("vision", True)].image_size
    demos = LeRobotDataset("local/orpa_transfer_demos", root=out / "demos")
    assert demos.features["observation.images.top"]["shape"] == (height, width, 3)
    act = PreTrainedConfig.from_pretrained(out / "act/checkpoints/last/pretrained_model")
    assert set(act.input_features) == {"observation.state", "observation.images.top"}  # no object pose
    for name in ("corrective", "corrective_rot"):
        assert "observation.images.top" in LeRobotDataset(f"local/orpa_transfer_{name}", root=out / name).features
    rows = json.loads((out / "benchmark" / "results.json").read_text())["rows"]
    assert len(rows) == 16 and {r["tier"] for r in rows} == {"vision"}  # 8 methods x (none, action_offset)
