"""lerobot-orpa-rollout: lerobot-rollout of an act_orpa checkpoint with live operator feedback (--feedback.*).

lerobot builds policy, processors, robot and its sync inference engine (build_rollout_context) and runs its
own strategy loop; this is lerobot's rollout() with three seams filled (docs/human_in_the_loop.md):
  - the inference engine: lerobot's sync engine wrapped in FeedbackInference (session/inference.py), which
    polls the device at every control step and adds the feedback to the policy's observation;
  - the dataset (--strategy.type=episodic): lerobot is given the base strategy to build with, for which it
    makes no dataset, and ours is made with the feedback columns (session/dataset.py) and what the operator
    said in lerobot's language_events column (session/interjections.py), staged so a killed session leaves
    no dataset;
  - keys: with the keyboard device one terminal reader serves feedback and lerobot's n / r / q controls.
The residual clamp is the policy's (act_orpa's residual_clamp); it applies to every corrected action.
"""

from __future__ import annotations

import logging
import time
from copy import copy
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.rollout import RolloutConfig, build_rollout_context
from lerobot.rollout.configs import BaseStrategyConfig, EpisodicStrategyConfig
from lerobot.rollout.inference import SyncInferenceConfig
from lerobot.rollout.strategies.base import BaseStrategy
from lerobot.rollout.strategies.episodic import EpisodicStrategy
from lerobot.utils.process import ProcessSignalHandler
from lerobot.utils.visualization_utils import init_visualization, shutdown_visualization

from lerobot_orpa.devices import (
    FeedbackDevice,
    FeedbackDeviceConfig,
    KeyboardFeedbackDeviceConfig,
    make_feedback_device,
)
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.policies.act_orpa import processor_act_orpa  # noqa: F401  registers act_orpa's processor steps
from lerobot_orpa.session.dataset import session_dataset, session_root
from lerobot_orpa.session.frames import SessionFrames, session_columns
from lerobot_orpa.session.inference import FeedbackInference

logger = logging.getLogger(__name__)


@dataclass
class OrpaRolloutConfig(RolloutConfig):
    feedback: FeedbackDeviceConfig = field(default_factory=KeyboardFeedbackDeviceConfig)

    def __post_init__(self):
        self.feedback.validate()  # a bad events file stops the run before the policy is loaded, the robot built
        super().__post_init__()
        if not isinstance(self.inference, SyncInferenceConfig):
            raise ConfigError("--inference.type must be sync: feedback reaches act_orpa through select_action")
        if not isinstance(self.strategy, (BaseStrategyConfig, EpisodicStrategyConfig)):
            raise ConfigError(
                f"--strategy.type={self.strategy.type} is not supported; use base (no recording) or episodic"
            )
        if self.resume:
            raise ConfigError("--resume is not supported by lerobot-orpa-rollout; record into a new --dataset.root")
        if self.dataset is not None and not self.dataset.repo_id.split("/", 1)[-1].startswith("rollout_"):
            raise ConfigError("--dataset.repo_id must be <user>/rollout_<name> for policy deployment datasets")


class FeedbackEpisodicStrategy(EpisodicStrategy):
    """lerobot's episodic recording, with the recording keys read by our device (one stdin reader)."""

    def __init__(self, config, events: dict):
        super().__init__(config)
        self._shared_events = events

    def setup(self, ctx) -> None:
        self._init_engine(ctx)
        self._listener, self._events = None, self._shared_events


def rollout(cfg: OrpaRolloutConfig, device: FeedbackDevice | None = None) -> FeedbackInference:
    """The session; `device` overrides --feedback (a FeedbackDevice object, for other front ends)."""
    if cfg.display_data:
        init_visualization(cfg.display_mode, session_name="rollout", ip=cfg.display_ip, port=cfg.display_port)
    shutdown_event = ProcessSignalHandler(use_threads=True, display_pid=False).shutdown_event
    events = {"exit_early": False, "rerecord_episode": False, "stop_recording": False}
    if device is None:
        device = make_feedback_device(cfg.feedback, events)
    else:
        device.events = events
    if not isinstance(cfg.strategy, EpisodicStrategyConfig):
        return _run(cfg, device, events, shutdown_event)
    cfg.dataset.stamp_repo_id()
    with session_root(cfg.dataset) as staging:
        return _run(cfg, device, events, shutdown_event, staging)


def _run(
    cfg: OrpaRolloutConfig, device: FeedbackDevice, events: dict, shutdown_event, root: Path | None = None
) -> FeedbackInference:
    """lerobot's rollout() from building the context on; records into root when given."""
    build_cfg = copy(cfg)
    build_cfg.strategy = BaseStrategyConfig()  # lerobot makes no dataset for it: ours has the feedback columns
    ctx = build_rollout_context(build_cfg, shutdown_event)
    ctx.runtime.cfg = cfg
    robot = ctx.hardware.robot_wrapper.inner
    engine = FeedbackInference(ctx.policy.inference, device, robot, ctx.policy.policy.config.input_features)
    ctx.policy.inference = engine
    if root is None:
        strategy = BaseStrategy(cfg.strategy)
    else:
        features = ctx.data.dataset_features
        dataset = session_dataset(
            cfg.dataset,
            features,
            robot,
            root,
            video_files_size_in_mb=getattr(cfg.strategy, "target_video_file_size_mb", None),
        )
        columns = session_columns(robot, engine.feedback_at, lambda: engine.said)
        ctx.data.dataset = SessionFrames(dataset, columns, set(dataset.features) - set(features))
        strategy = FeedbackEpisodicStrategy(cfg.strategy, events)
    device.connect()
    start = time.perf_counter()
    try:
        strategy.setup(ctx)
        strategy.run(ctx)
    except KeyboardInterrupt:
        logger.info("Interrupted by user")
    finally:
        strategy.teardown(ctx)
        device.disconnect()
        if cfg.display_data:
            shutdown_visualization(cfg.display_mode)
        summarize(engine, time.perf_counter() - start)
    return engine


def summarize(engine: FeedbackInference, wall_s: float) -> None:
    if engine.device.failed:
        logger.error("the feedback device failed during the session; the policy ran on as plain ACT")
    if engine.latencies:
        ms = sorted(x["ms"] for x in engine.latencies)
        missed = max(x["missed_steps"] for x in engine.latencies)
        logger.info(
            "operator feedback latency over %d utterances: max %d control steps missed, median %.1f ms, max %.1f ms",
            len(ms),
            missed,
            ms[len(ms) // 2],
            ms[-1],
        )
    logger.info("rollout ran %d control steps in %.1f s", engine.step, wall_s)
