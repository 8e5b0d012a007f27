"""lerobot-orpa-rollout: lerobot-rollout of an act_orpa checkpoint with live operator feedback.

lerobot-rollout's flags (--policy.path, --robot.*, --strategy.type=base|episodic, --dataset.*, --fps,
--duration, ...) plus --feedback.* (the device). lerobot builds everything (build_rollout_context) and
runs its own strategy loop; the seams used, see docs/human_in_the_loop.md:
  - the inference engine: lerobot's sync engine wrapped in FeedbackInference, which polls the device at
    every control step and adds the feedback to the policy's observation, so the next action sent after
    a key press reflects it; a device failure is logged and the policy runs on as plain ACT;
  - recording (--strategy.type=episodic): the dataset is made here with the feedback columns, written
    through SessionFrames (with a sim's observation.environment_state), in a temporary folder moved into place when the session ends normally;
  - keys: with the keyboard device one terminal reader serves feedback and lerobot's n/r/q controls.
The residual clamp is the policy's (act_orpa's residual_clamp); it applies to every corrected action.

    lerobot-orpa-rollout --policy.path=outputs/orpa/checkpoints/last/pretrained_model \\
        --robot.type=aloha_sim --robot.cameras='[]' --feedback.type=keyboard --fps=50 --duration=30
"""

import logging
import os
import time
from copy import copy
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import parser
from lerobot.datasets import LeRobotDataset
from lerobot.rollout import RolloutConfig, build_rollout_context
from lerobot.rollout.configs import BaseStrategyConfig, EpisodicStrategyConfig
from lerobot.rollout.inference import SyncInferenceConfig
from lerobot.rollout.strategies.base import BaseStrategy
from lerobot.rollout.strategies.episodic import EpisodicStrategy
from lerobot.utils.constants import HF_LEROBOT_HOME
from lerobot.utils.import_utils import register_third_party_plugins
from lerobot.utils.process import ProcessSignalHandler
from lerobot.utils.utils import init_logging

from lerobot_orpa.devices import FeedbackDeviceConfig, KeyboardFeedbackDeviceConfig, make_feedback_device
from lerobot_orpa.devices.columns import SessionFrames, session_columns, session_features
from lerobot_orpa.devices.inference import FeedbackInference
from lerobot_orpa.policies.act_orpa import processor_act_orpa  # noqa: F401  registers act_orpa's processor steps

logger = logging.getLogger(__name__)


@dataclass
class OrpaRolloutConfig(RolloutConfig):
    feedback: FeedbackDeviceConfig = field(default_factory=KeyboardFeedbackDeviceConfig)

    def __post_init__(self):
        self.feedback.validate()  # a bad events file stops the run before the policy is loaded, the robot built
        super().__post_init__()
        if not isinstance(self.inference, SyncInferenceConfig):
            raise ValueError("--inference.type must be sync: feedback reaches act_orpa through select_action")
        if not isinstance(self.strategy, (BaseStrategyConfig, EpisodicStrategyConfig)):
            raise ValueError(
                f"--strategy.type={self.strategy.type} is not supported; use base (no recording) or episodic"
            )
        if self.resume:
            raise ValueError("--resume is not supported by lerobot-orpa-rollout; record into a new --dataset.root")


class FeedbackEpisodicStrategy(EpisodicStrategy):
    """lerobot's episodic recording, with the recording keys read by our device (one stdin reader)."""

    def __init__(self, config, events: dict):
        super().__init__(config)
        self._shared_events = events

    def setup(self, ctx) -> None:
        self._init_engine(ctx)
        self._listener, self._events = None, self._shared_events


def _create_dataset(cfg: OrpaRolloutConfig, features: dict, robot, root: Path) -> LeRobotDataset:
    ds = cfg.dataset
    repo_name = ds.repo_id.split("/", 1)[-1]
    if not repo_name.startswith("rollout_"):
        raise ValueError("--dataset.repo_id must be <user>/rollout_<name> for policy deployment datasets")
    return LeRobotDataset.create(
        ds.repo_id,
        ds.fps,
        root=root,
        robot_type=robot.name,
        features=session_features(features, robot),
        use_videos=ds.video,
        image_writer_processes=ds.num_image_writer_processes,
        image_writer_threads=ds.num_image_writer_threads_per_camera * len(getattr(robot, "cameras", {})),
        batch_encoding_size=ds.video_encoding_batch_size,
        rgb_encoder=ds.rgb_encoder,
        depth_encoder=ds.depth_encoder,
        streaming_encoding=ds.streaming_encoding,
        encoder_queue_maxsize=ds.encoder_queue_maxsize,
        encoder_threads=ds.encoder_threads,
    )


def run_rollout(cfg: OrpaRolloutConfig, device=None) -> FeedbackInference:
    """The session; `device` overrides --feedback (a FeedbackDevice object, for other front ends)."""
    signal_handler = ProcessSignalHandler(use_threads=True, display_pid=False)
    recording = isinstance(cfg.strategy, EpisodicStrategyConfig)
    target = partial = None
    if recording:
        cfg.dataset.stamp_repo_id()
        target = Path(cfg.dataset.root) if cfg.dataset.root else HF_LEROBOT_HOME / cfg.dataset.repo_id
        if target.exists():
            raise FileExistsError(f"--dataset.root={target} already exists; pick a new folder (or delete it)")
        partial = target.with_name(f".{target.name}.partial-{os.getpid()}")
    events = {"exit_early": False, "rerecord_episode": False, "stop_recording": False}
    if device is None:
        device = make_feedback_device(cfg.feedback, events)
    else:
        device.events = events

    # lerobot builds policy, processors, robot and engine; the dataset (with feedback columns) is ours.
    build_cfg = copy(cfg)
    build_cfg.dataset = None
    ctx = build_rollout_context(build_cfg, signal_handler.shutdown_event)
    ctx.runtime.cfg = cfg
    robot = ctx.hardware.robot_wrapper.inner
    engine = FeedbackInference(ctx.policy.inference, device, robot, ctx.policy.policy.config.input_features)
    ctx.policy.inference = engine
    if recording:
        dataset = _create_dataset(cfg, ctx.data.dataset_features, robot, partial)
        ours = set(dataset.features) - set(ctx.data.dataset_features)
        ctx.data.dataset = SessionFrames(dataset, session_columns(robot, engine.feedback_at), ours)
        strategy = FeedbackEpisodicStrategy(cfg.strategy, events)
        frames = ctx.data.dataset
        # Each recorded episode's feedback steps count from its first frame.
        engine_reset = engine.reset

        def reset_all():
            engine_reset()
            frames.start_episode()

        engine.reset = reset_all
    else:
        strategy = BaseStrategy(cfg.strategy)

    completed = False
    device.connect()
    start = time.perf_counter()
    try:
        strategy.setup(ctx)
        strategy.run(ctx)
        completed = True
    except KeyboardInterrupt:
        logger.info("Interrupted by user")
    finally:
        strategy.teardown(ctx)
        device.disconnect()
        summarize(engine, time.perf_counter() - start)
    if recording:
        if completed and ctx.data.dataset.num_episodes > 0:
            partial.rename(target)
            logger.info("rollout dataset with %d episodes written to %s", ctx.data.dataset.num_episodes, target)
        else:
            logger.error("rollout recording did not finish; what was saved is in %s (not moved to %s)",
                         partial, target)
    return engine


def summarize(engine: FeedbackInference, wall_s: float) -> None:
    if engine.device.failed:
        logger.error("the feedback device failed during the session; the policy ran on as plain ACT")
    if engine.latencies:
        ms = sorted(x["ms"] for x in engine.latencies)
        missed = max(x["missed_steps"] for x in engine.latencies)
        logger.info(
            "operator feedback latency over %d changes: max %d control steps missed, median %.1f ms, max %.1f ms",
            len(ms), missed, ms[len(ms) // 2], ms[-1],
        )
    logger.info("rollout ran %d control steps in %.1f s", engine.step, wall_s)


@parser.wrap()
def rollout(cfg: OrpaRolloutConfig) -> FeedbackInference:
    init_logging()
    return run_rollout(cfg)


def main():
    register_third_party_plugins()
    rollout()


if __name__ == "__main__":
    main()
