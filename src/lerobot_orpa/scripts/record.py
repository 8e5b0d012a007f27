"""lerobot-orpa-record: lerobot-record with an operator-feedback channel.

Same flags as lerobot-record (--robot.*, --teleop.*, --dataset.*, --display_data, ...) plus
--feedback.* (the device, lerobot_orpa.devices). Every frame also gets observation.feedback.token /
.vector / .arm. lerobot's record_loop runs each episode unchanged; this file owns only the episode loop
around it, which is where lerobot has no seam for what we add (see docs/human_in_the_loop.md):
  - the feedback columns, and a sim robot's observation.environment_state (a SessionFrames stand-in
    for the dataset, lerobot_orpa.devices.columns);
  - per-episode resets: a robot/teleop with reset_episode(i) (aloha_sim, aloha_sim_scripted) starts
    episode i of its seed, so episode i of the dataset is reproducible; other robots get lerobot's
    timed reset phase as in lerobot-record;
  - writing into a temporary folder beside --dataset.root, moved into place only when the session ends
    normally, so a crashed or killed run never leaves a dataset that loads as if whole.
Keys: lerobot's n/right, r/left, q/esc keep their meaning; the feedback keys are in devices/keymap.py.

    lerobot-orpa-record --robot.type=aloha_sim --teleop.type=aloha_sim_scripted \\
        --feedback.type=keyboard --dataset.repo_id=local/orpa_feedback --dataset.root=data/orpa_feedback \\
        --dataset.fps=50 --dataset.num_episodes=2 --dataset.episode_time_s=8 --dataset.single_task=transfer \\
        --dataset.push_to_hub=false --display_data=false
"""


import logging
import os
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path
from pprint import pformat

from lerobot.configs import parser
from lerobot.datasets import (
    LeRobotDataset,
    VideoEncodingManager,
    aggregate_pipeline_dataset_features,
    create_initial_features,
)
from lerobot.processor import make_default_processors
from lerobot.robots import make_robot_from_config
from lerobot.scripts.lerobot_record import RecordConfig, record_loop
from lerobot.teleoperators import make_teleoperator_from_config
from lerobot.utils.constants import HF_LEROBOT_HOME
from lerobot.utils.feature_utils import combine_feature_dicts
from lerobot.utils.import_utils import register_third_party_plugins
from lerobot.utils.keyboard_input import init_keyboard_listener
from lerobot.utils.utils import init_logging, log_say
from lerobot.utils.visualization_utils import init_visualization, shutdown_visualization

from lerobot_orpa.devices import (
    FeedbackDeviceConfig,
    KeyboardFeedbackDeviceConfig,
    make_feedback_device,
)
from lerobot_orpa.devices.columns import SessionFrames, session_columns, session_features
from lerobot_orpa.teleoperators import AlohaSimScriptedTeleopConfig

logger = logging.getLogger(__name__)


@dataclass
class OrpaRecordConfig(RecordConfig):
    feedback: FeedbackDeviceConfig = field(default_factory=KeyboardFeedbackDeviceConfig)

    def __post_init__(self):
        self.feedback.validate()  # a bad events file stops the run before the robot and dataset are set up
        super().__post_init__()
        if self.resume:
            raise ValueError("--resume is not supported by lerobot-orpa-record; record into a new --dataset.root")
        if isinstance(self.teleop, AlohaSimScriptedTeleopConfig) and self.robot.type == "aloha_sim":
            # The scripted demo must be planned for the robot's episodes.
            self.teleop.task, self.teleop.seed = self.robot.task, self.robot.seed
            self.teleop.episode_steps = self.robot.episode_steps


def _target_root(cfg: OrpaRecordConfig) -> Path:
    root = Path(cfg.dataset.root) if cfg.dataset.root is not None else HF_LEROBOT_HOME / cfg.dataset.repo_id
    if root.exists():
        raise FileExistsError(f"--dataset.root={root} already exists; pick a new folder (or delete it)")
    return root


def _reset_for_episode(robot, teleop, episode: int) -> bool:
    """Reset devices that can (sim) to episode `episode`; True if the robot could."""
    for device in (teleop, robot):
        if device is not None and hasattr(device, "reset_episode"):
            device.reset_episode(episode)
    return hasattr(robot, "reset_episode")


@parser.wrap()
def record(cfg: OrpaRecordConfig) -> Path:
    init_logging()
    logging.info(pformat(asdict(cfg)))
    if cfg.display_data:
        init_visualization(cfg.display_mode, session_name="recording", ip=cfg.display_ip, port=cfg.display_port)

    repo_name = cfg.dataset.repo_id.split("/", 1)[-1]
    if repo_name.startswith("eval_"):
        raise ValueError("--dataset.repo_id names starting with 'eval_' are for policy evaluation; pick another")
    cfg.dataset.stamp_repo_id()
    target = _target_root(cfg)
    partial = target.with_name(f".{target.name}.partial-{os.getpid()}")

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
    num_cameras = len(getattr(robot, "cameras", {}))
    dataset = LeRobotDataset.create(
        cfg.dataset.repo_id,
        cfg.dataset.fps,
        root=partial,
        robot_type=robot.name,
        features=session_features(features, robot),
        use_videos=cfg.dataset.video,
        image_writer_processes=cfg.dataset.num_image_writer_processes,
        image_writer_threads=cfg.dataset.num_image_writer_threads_per_camera * num_cameras,
        batch_encoding_size=cfg.dataset.video_encoding_batch_size,
        rgb_encoder=cfg.dataset.rgb_encoder,
        depth_encoder=cfg.dataset.depth_encoder,
        encoder_threads=cfg.dataset.encoder_threads,
        streaming_encoding=cfg.dataset.streaming_encoding,
        encoder_queue_maxsize=cfg.dataset.encoder_queue_maxsize,
    )

    listener = device = None
    completed = False
    try:
        teleop.connect()
        robot.connect()
        if isinstance(cfg.feedback, KeyboardFeedbackDeviceConfig):
            # One key reader for both: the device routes lerobot's recording keys into `events`.
            events = {"exit_early": False, "rerecord_episode": False, "stop_recording": False}
        else:
            listener, events = init_keyboard_listener()
        device = make_feedback_device(cfg.feedback, events)
        device.connect()
        frames = SessionFrames(dataset, session_columns(robot, device.poll), set(dataset.features) - set(features))

        with VideoEncodingManager(dataset):
            recorded = 0
            while recorded < cfg.dataset.num_episodes and not events["stop_recording"]:
                episode = dataset.num_episodes
                resettable = _reset_for_episode(robot, teleop, episode)
                device.start_episode(episode)
                frames.start_episode()
                log_say(f"Recording episode {episode}", cfg.play_sounds)
                record_loop(
                    robot=robot,
                    events=events,
                    fps=cfg.dataset.fps,
                    teleop_action_processor=teleop_action_processor,
                    robot_action_processor=robot_action_processor,
                    robot_observation_processor=robot_observation_processor,
                    dataset=frames,
                    teleop=teleop,
                    control_time_s=cfg.dataset.episode_time_s,
                    single_task=cfg.dataset.single_task,
                    display_data=cfg.display_data,
                    display_mode=cfg.display_mode,
                )
                last = recorded >= cfg.dataset.num_episodes - 1 and not events["rerecord_episode"]
                if not resettable and not events["stop_recording"] and not last:
                    log_say("Reset the environment", cfg.play_sounds)
                    record_loop(
                        robot=robot,
                        events=events,
                        fps=cfg.dataset.fps,
                        teleop_action_processor=teleop_action_processor,
                        robot_action_processor=robot_action_processor,
                        robot_observation_processor=robot_observation_processor,
                        teleop=teleop,
                        control_time_s=cfg.dataset.reset_time_s,
                        single_task=cfg.dataset.single_task,
                        display_data=cfg.display_data,
                        display_mode=cfg.display_mode,
                    )
                if events["rerecord_episode"]:
                    log_say("Re-record episode", cfg.play_sounds)
                    events["rerecord_episode"] = False
                    events["exit_early"] = False
                    dataset.clear_episode_buffer()
                    continue
                dataset.save_episode()
                recorded += 1
        completed = True
    finally:
        log_say("Stop recording", cfg.play_sounds, blocking=True)
        dataset.finalize()
        for part in (device, listener):
            if part is not None:
                (part.disconnect if hasattr(part, "disconnect") else part.stop)()
        if robot.is_connected:
            robot.disconnect()
        if teleop.is_connected:
            teleop.disconnect()
        if cfg.display_data:
            shutdown_visualization(cfg.display_mode)
        if not completed and dataset.num_episodes == 0:
            shutil.rmtree(partial, ignore_errors=True)
        elif not completed:
            logger.error("recording failed; the episodes saved so far are in %s (not moved to %s)", partial, target)

    if dataset.num_episodes == 0:
        shutil.rmtree(partial, ignore_errors=True)
        raise RuntimeError("no episode was saved (stopped before the first one ended); nothing written")
    target.parent.mkdir(parents=True, exist_ok=True)
    partial.rename(target)
    logger.info("dataset with %d episodes written to %s", dataset.num_episodes, target)
    if cfg.dataset.push_to_hub:
        LeRobotDataset(cfg.dataset.repo_id, root=target).push_to_hub(tags=cfg.dataset.tags, private=cfg.dataset.private)
    log_say("Exiting", cfg.play_sounds)
    return target


def main():
    register_third_party_plugins()
    record()


if __name__ == "__main__":
    main()
