"""The `aloha_sim` robot and `aloha_sim_scripted` teleoperator, alone and under lerobot's own CLIs."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot.robots.utils import make_robot_from_config
from lerobot.teleoperators.utils import make_teleoperator_from_config

from lerobot_orpa.errors import OrpaError
from lerobot_orpa.robots import AlohaSimRobotConfig
from lerobot_orpa.robots.aloha_sim import ACTION_KEYS, episode_object_pose
from lerobot_orpa.sim import scripted_trajectory
from lerobot_orpa.teleoperators import AlohaSimScriptedTeleopConfig

BIN = Path(sys.executable).parent
TASK = "AlohaTransferCube-v0"


@pytest.fixture
def robot():
    robot = make_robot_from_config(AlohaSimRobotConfig(cameras=["top"], camera_height=24, camera_width=32, seed=3))
    robot.connect()
    yield robot
    robot.disconnect()


def test_features_name_fourteen_motors_and_the_asked_cameras_only(robot):
    assert list(robot.action_features) == list(ACTION_KEYS)
    assert len(ACTION_KEYS) == 14 and ACTION_KEYS[0] == "left_waist.pos" and ACTION_KEYS[-1] == "right_gripper.pos"
    assert robot.observation_features["top"] == (24, 32, 3)
    obs = robot.get_observation()
    assert set(obs) == set(ACTION_KEYS) | {"top"}
    assert obs["top"].shape == (24, 32, 3) and obs["top"].dtype == np.uint8
    assert robot.observed_environment_state.shape == (7,)
    assert robot.environment_features["observation.environment_state"]["shape"] == (7,)


def test_episodes_are_seeded_and_reproducible(robot):
    np.testing.assert_array_equal(robot.object_pose, episode_object_pose(TASK, 3, 0))
    robot.get_observation()
    np.testing.assert_allclose(robot.observed_environment_state, robot.object_pose, atol=1e-5)
    robot.reset_episode(5)
    np.testing.assert_array_equal(robot.object_pose, episode_object_pose(TASK, 3, 5))
    assert not np.allclose(episode_object_pose(TASK, 3, 5), episode_object_pose(TASK, 3, 6))
    assert not np.allclose(episode_object_pose(TASK, 3, 5), episode_object_pose(TASK, 4, 5))


def test_an_incomplete_action_is_refused_by_name(robot):
    action = dict.fromkeys(ACTION_KEYS, 0.0)
    del action["right_elbow.pos"]
    with pytest.raises(ValueError, match="right_elbow.pos"):
        robot.send_action(action)


def test_the_sim_starts_its_next_episode_after_episode_steps():
    robot = make_robot_from_config(AlohaSimRobotConfig(cameras=[], episode_steps=3))
    robot.connect()
    action = dict(robot.get_observation())
    for _ in range(3):
        robot.send_action(action)
    assert (robot.episode, robot.step_index) == (1, 0)
    np.testing.assert_array_equal(robot.object_pose, episode_object_pose(TASK, 0, 1))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"cameras": ["roof"]}, "unknown cameras \\['roof'\\]"),
        ({"task": "AlohaCook-v0"}, "robot.task"),
        ({"fps": 30}, "robot.fps must be 50"),
        ({"camera_height": 0}, "camera_height"),
    ],
)
def test_bad_robot_config_names_the_flag(kwargs, message):
    with pytest.raises(OrpaError, match=message):
        AlohaSimRobotConfig(**kwargs)


def test_scripted_teleop_replays_the_demo_of_the_robots_episode():
    teleop = make_teleoperator_from_config(AlohaSimScriptedTeleopConfig(seed=3, episode_steps=5))
    teleop.connect()
    demo = scripted_trajectory(TASK, episode_object_pose(TASK, 3, 0))

    def vector(action):
        return [action[k] for k in ACTION_KEYS]

    np.testing.assert_allclose([vector(teleop.get_action()) for _ in range(4)], demo[:4])
    teleop.get_action()  # step 5 ends episode 0
    assert teleop.episode == 1
    np.testing.assert_allclose(
        vector(teleop.get_action()), scripted_trajectory(TASK, episode_object_pose(TASK, 3, 1))[0]
    )


@pytest.mark.slow
def test_stock_lerobot_teleoperate_finds_and_drives_the_sim_headless():
    """lerobot discovers our types through the lerobot_policy_act_orpa distribution, in a fresh process."""
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "DISPLAY": ""}
    out = subprocess.run(
        [
            str(BIN / "lerobot-teleoperate"),
            "--robot.type=aloha_sim",
            "--robot.cameras=[]",
            "--teleop.type=aloha_sim_scripted",
            "--fps=50",
            "--teleop_time_s=1",
            "--display_data=false",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        stdin=subprocess.DEVNULL,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Teleop loop time" in out.stdout + out.stderr
