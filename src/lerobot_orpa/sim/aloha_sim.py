"""gym-aloha's joint-space tasks without the gym wrapper's costs and globals.

The stock env renders three 480x640 cameras with shadows and MSAA on every step and reads the object
pose from a module-level BOX_POSE. AlohaSim passes the pose in, renders only the cameras asked for, and
keeps gym-aloha's action/qpos conventions (normalized grippers) by reusing its task code.
"""

from __future__ import annotations

import numpy as np
from dm_control import mujoco as dm_mujoco
from gym_aloha.constants import DT, START_ARM_POSE

from lerobot_orpa.core.robot import ARMS, GRIP_POINT
from lerobot_orpa.core.tasks import check_object_pose, check_task
from lerobot_orpa.sim.tasks import ASSETS, SimError, cube_held_by_left, gym_task, reward

RENDER_QUALITIES = ("fast", "faithful")


def load_physics(xml_path, render_quality: str = "faithful") -> dm_mujoco.Physics:
    """A fresh Physics (its own model copy); "fast" turns off shadows and MSAA before any rendering."""
    if render_quality not in RENDER_QUALITIES:
        raise SimError(f"unknown render_quality {render_quality!r}; use one of {list(RENDER_QUALITIES)}")
    physics = dm_mujoco.Physics.from_xml_path(str(xml_path))
    if render_quality == "fast":
        physics.model.light_castshadow[:] = 0
        physics.model.vis.quality.offsamples = 0
    return physics


def grip_pose(physics, arm: str) -> tuple[np.ndarray, np.ndarray]:
    """World pose (pos, quat wxyz) of an arm's grip point."""
    if arm not in ARMS:
        raise SimError(f"unknown arm {arm!r}; use one of {list(ARMS)}")
    body = f"vx300s_{arm}/gripper_link"
    rot = physics.named.data.xmat[body].reshape(3, 3)
    pos = physics.named.data.xpos[body] + rot @ np.asarray(GRIP_POINT)
    return pos.copy(), physics.named.data.xquat[body].copy()


class AlohaSim:
    """One gym-aloha joint-control episode: reset(object_pose), step(action14), qpos(), reward(), render()."""

    def __init__(
        self,
        task: str,
        cameras: tuple[str, ...] = (),
        height: int = 480,
        width: int = 640,
        render_quality: str = "fast",
    ):
        self.task = check_task(task)
        if height <= 0 or width <= 0:
            raise SimError(f"height and width must be positive, got height={height} width={width}")
        self.physics = load_physics(ASSETS[task][0], render_quality)
        names = {self.physics.model.id2name(i, "camera") for i in range(self.physics.model.ncam)}
        unknown = [c for c in cameras if c not in names]
        if unknown:
            raise SimError(f"unknown cameras {unknown}; use some of {sorted(names)}")
        self.cameras = tuple(cameras)
        self.height, self.width = height, width
        self.n_substeps = round(DT / self.physics.model.opt.timestep)
        self._gym_task = gym_task(task)
        self._reset_done = False

    def reset(self, object_pose) -> None:
        pose = check_object_pose(self.task, object_pose)
        with self.physics.reset_context():
            self.physics.data.qpos[:16] = START_ARM_POSE
            self.physics.data.ctrl[:] = START_ARM_POSE
            self.physics.data.qpos[16:] = pose
        self._reset_done = True

    def step(self, action) -> None:
        if not self._reset_done:
            raise SimError("call AlohaSim.reset(object_pose) before step()")
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape != (14,):
            raise SimError(f"action has {action.shape[0]} values; give 14 (6 joints + gripper per arm)")
        self._gym_task.before_step(action, self.physics)
        self.physics.step(self.n_substeps)

    def qpos(self) -> np.ndarray:
        """observation.state: 6 joints + normalized gripper (0 closed, 1 open) per arm, left first."""
        return self._gym_task.get_qpos(self.physics)

    def qvel(self) -> np.ndarray:
        return self._gym_task.get_qvel(self.physics)

    def env_state(self) -> np.ndarray:
        """Object pose(s): cube (7,) or peg then socket (14,)."""
        return self.physics.data.qpos[16:].copy()

    def reward(self) -> int:
        return reward(self.task, self.physics)

    def is_success(self) -> bool:
        return self.reward() == 4

    def cube_held_by_left(self) -> bool:
        return cube_held_by_left(self.physics)

    def gripper_pose(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        return grip_pose(self.physics, arm)

    def render(self) -> dict[str, np.ndarray]:
        return {cam: self.physics.render(height=self.height, width=self.width, camera_id=cam) for cam in self.cameras}
