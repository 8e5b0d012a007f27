"""lerobot-orpa-record: lerobot-record with an operator-feedback channel (--feedback.*).

lerobot's record() takes nothing from its caller but the three processors, so its session is written here
again around lerobot's own record_loop, which runs every episode unchanged. It differs from
lerobot's record() only where lerobot has no seam (docs/human_in_the_loop.md):
  - dataset features: record() makes them from the processors, which give a float state vector and cameras
    only; ours add the int64 feedback columns and a sim's observation.environment_state (session/dataset.py),
    which record_loop writes through SessionFrames (session/frames.py), and lerobot's language_events column
    with what the operator said (session/interjections.py);
  - per-episode resets: record() has only its timed reset phase; a robot/teleop with reset_episode(i)
    (aloha_sim, aloha_sim_scripted) starts episode i of its seed instead, so the dataset is reproducible;
  - the output folder: record() writes into --dataset.root directly; ours is staged (session/dataset.py) so
    a killed run leaves no dataset, and is pushed only once whole;
  - one key reader: with the keyboard device, lerobot's recording keys (n / r / q) come through our device.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from pprint import pformat

from lerobot.datasets import VideoEncodingManager, aggregate_pipeline_dataset_features, create_initial_features
from lerobot.processor import make_default_processors
from lerobot.robots import make_robot_from_config
from lerobot.scripts.lerobot_record import RecordConfig, record_loop
from lerobot.teleoperators import make_teleoperator_from_config
from lerobot.utils.feature_utils import combine_feature_dicts
from lerobot.utils.keyboard_input import init_keyboard_listener
from lerobot.utils.utils import log_say
from lerobot.utils.visualization_utils import init_visualization, shutdown_visualization

from lerobot_orpa.data.staging import push
from lerobot_orpa.devices import FeedbackDeviceConfig, KeyboardFeedbackDeviceConfig, make_feedback_device
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.session.dataset import dataset_root, session_dataset, session_root
from lerobot_orpa.session.frames import SessionFrames, session_columns
from lerobot_orpa.teleoperators import AlohaSimScriptedTeleopConfig


@dataclass
class OrpaRecordConfig(RecordConfig):
    feedback: FeedbackDeviceConfig = field(default_factory=KeyboardFeedbackDeviceConfig)

    def __post_init__(self):
        self.feedback.validate()  # a bad events file stops the run before the robot and dataset are set up
        super().__post_init__()
        if self.resume:
            raise ConfigError("--resume is not supported by lerobot-orpa-record; record into a new --dataset.root")
        if self.dataset.repo_id.split("/", 1)[-1].startswith("eval_"):
            raise ConfigError("--dataset.repo_id names starting with 'eval_' are for policy evaluation; pick another")
        if isinstance(self.teleop, AlohaSimScriptedTeleopConfig) and self.robot.type == "aloha_sim":
            # The scripted demo must be planned for the robot's episodes.
            self.teleop.task, self.teleop.seed = self.robot.task, self.robot.seed
            self.teleop.episode_steps = self.robot.episode_steps


def _reset_for_episode(robot, teleop, episode: int) -> bool:
    """Reset devices that can (sim) to episode `episode`; True if the robot could."""
    for device in (teleop, robot):
        if hasattr(device, "reset_episode"):
            device.reset_episode(episode)
    return hasattr(robot, "reset_episode")


def record(cfg: OrpaRecordConfig) -> Path:
    """Record cfg.dataset.num_episodes episodes with operator feedback; returns the dataset's root."""
    logging.info(pformat(asdict(cfg)))
    if cfg.display_data:
        init_visualization(cfg.display_mode, session_name="recording", ip=cfg.display_ip, port=cfg.display_port)
    display_compressed_images = (
        True
        if (cfg.display_data and cfg.display_ip is not None and cfg.display_port is not None)
        else cfg.display_compressed_images
    )
    cfg.dataset.stamp_repo_id()
    with session_root(cfg.dataset) as staging:
        episodes = _session(cfg, staging, display_compressed_images)
    root = dataset_root(cfg.dataset)
    logging.info("dataset with %d episodes written to %s", episodes, root)
    if cfg.dataset.push_to_hub:
        push(
            root, cfg.dataset.repo_id, "--dataset.push_to_hub=true", tags=cfg.dataset.tags, private=cfg.dataset.private
        )
    log_say("Exiting", cfg.play_sounds)
    return root


def _session(cfg: OrpaRecordConfig, root: Path, display_compressed_images: bool) -> int:
    """lerobot's record() from making the robot to disconnecting it, with the differences above; returns the
    number of episodes saved."""
    robot = make_robot_from_config(cfg.robot)
    teleop = make_teleoperator_from_config(cfg.teleop)
    teleop_action_processor, robot_action_processor, robot_observation_processor = make_default_processors()
    features = combine_feature_dicts(
        aggregate_pipeline_dataset_features(
            pipeline=teleop_action_processor,
            initial_features=create_initial_features(action=robot.action_features),
            use_videos=cfg.dataset.video,
        ),
        aggregate_pipeline_dataset_features(
            pipeline=robot_observation_processor,
            initial_features=create_initial_features(observation=robot.observation_features),
            use_videos=cfg.dataset.video,
        ),
    )
    dataset = session_dataset(cfg.dataset, features, robot, root)
    listener = device = frames = None
    try:
        teleop.connect()
        robot.connect()
        if isinstance(cfg.feedback, KeyboardFeedbackDeviceConfig):
            events = {"exit_early": False, "rerecord_episode": False, "stop_recording": False}
        else:
            listener, events = init_keyboard_listener()
        device = make_feedback_device(cfg.feedback, events)
        device.connect()
        columns = session_columns(robot, device.poll, lambda: device.said)
        frames = SessionFrames(dataset, columns, set(dataset.features) - set(features))

        loop = partial(  # lerobot's record loop, as lerobot's record() runs it for an episode and a reset
            record_loop,
            robot=robot,
            events=events,
            fps=cfg.dataset.fps,
            teleop_action_processor=teleop_action_processor,
            robot_action_processor=robot_action_processor,
            robot_observation_processor=robot_observation_processor,
            teleop=teleop,
            single_task=cfg.dataset.single_task,
            display_data=cfg.display_data,
            display_mode=cfg.display_mode,
        )
        with VideoEncodingManager(frames):
            recorded = 0
            while recorded < cfg.dataset.num_episodes and not events["stop_recording"]:
                episode = dataset.num_episodes
                resettable = _reset_for_episode(robot, teleop, episode)
                device.start_episode(episode)
                log_say(f"Recording episode {episode}", cfg.play_sounds)
                loop(
                    dataset=frames,
                    control_time_s=cfg.dataset.episode_time_s,
                    display_compressed_images=display_compressed_images,
                )
                if (
                    not resettable
                    and not events["stop_recording"]
                    and ((recorded < cfg.dataset.num_episodes - 1) or events["rerecord_episode"])
                ):
                    log_say("Reset the environment", cfg.play_sounds)
                    loop(control_time_s=cfg.dataset.reset_time_s)
                if events["rerecord_episode"]:
                    log_say("Re-record episode", cfg.play_sounds)
                    events["rerecord_episode"] = False
                    events["exit_early"] = False
                    frames.clear_episode_buffer()
                    continue
                frames.save_episode()
                recorded += 1
    finally:
        log_say("Stop recording", cfg.play_sounds, blocking=True)
        (dataset if frames is None else frames).finalize()
        if robot.is_connected:
            robot.disconnect()
        if teleop.is_connected:
            teleop.disconnect()
        for part in (device, listener):
            if part is not None:
                (part.disconnect if hasattr(part, "disconnect") else part.stop)()
        if cfg.display_data:
            shutdown_visualization(cfg.display_mode)
    return dataset.num_episodes
