"""The perturbed execution of one corrective episode, computed in a worker process.

resim: the failing execution, re-simulated from the demo's initial object pose, so states, images and
actions are its own. An execution error (the default) replays the demo's actions with the arm shifted
through IK, the same smallest joint change as the aloha_orpa env's action_offset fault
(AlohaKinematics.shift_joints), so these are the states the base meets under that fault. A perception error
(`replan`, with --perceived_env_state) re-plans the scripted demo toward the displaced target
(sim.scripted_trajectory + EEPerturbation), as a policy fooled by its perception would move.
kinematic: offset the demo's own actions through IK (any ALOHA dataset); observations stay the source's.
Camera frames go to a .npy file beside the output instead of through the pipe.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_orpa.core.robot import JOINT_DIM
from lerobot_orpa.data.perturbation import EpisodeSpec
from lerobot_orpa.errors import OrpaError
from lerobot_orpa.kinematics import AlohaKinematics, KinematicsError
from lerobot_orpa.sim import AlohaSim, EEPerturbation, scripted_trajectory


class ExecutionError(OrpaError, ValueError):
    """A demo whose perturbed execution cannot be computed; the message names the episode and the fix."""


@dataclass
class Job:
    spec: EpisodeSpec  # its mode says how the execution is computed
    task: str | None
    reference: np.ndarray  # (T, 14) the demo's actions
    object_pose: np.ndarray | None
    cameras: tuple[str, ...] = ()
    height: int = 480
    width: int = 640
    render_quality: str = "fast"
    image_dir: Path | None = None
    replan: bool = False  # resim: re-plan toward a displaced target instead of shifting the demo's actions
    object_shift: bool = False  # the arm's object starts where the demo misses it by the offset


@dataclass
class Execution:
    perturbed: np.ndarray  # (T, 14) what the base's chunk holds: the executed actions (an execution error: the demo's)
    state: np.ndarray | None = None  # resim only
    env_state: np.ndarray | None = None
    image_files: dict[str, Path] = field(default_factory=dict)
    # execution errors only: (T, 14) the commands whose shifted execution is the demo (the residual's target)
    target: np.ndarray | None = None


_cache: dict = {}  # per-process AlohaKinematics / AlohaSim, built once


def _kinematics() -> AlohaKinematics:
    if "kin" not in _cache:
        _cache["kin"] = AlohaKinematics()
    return _cache["kin"]


def _sim(job: Job) -> AlohaSim:
    key = (job.task, job.cameras, job.height, job.width, job.render_quality)
    if key not in _cache:
        _cache[key] = AlohaSim(job.task, job.cameras, job.height, job.width, job.render_quality)
    return _cache[key]


def run(job: Job) -> Execution:
    spec, fault = job.spec, job.spec.fault
    try:
        if job.object_shift and not fault.good:
            return _object_shift(job)
        if not spec.execution:
            return Execution(_kinematic(job)) if spec.mode == "kinematic" else _resim(job)
        # An execution error: the base commands the demo (its chunk), the arm runs it shifted (resim states).
        execution = _resim(job) if spec.mode == "resim" else Execution(job.reference)
        execution.perturbed = job.reference.copy()
        execution.target = _kinematics().offset_trajectory(
            job.reference, fault.arm, -fault.offset, start=spec.start_step
        )
        return execution
    except KinematicsError as e:
        raise KinematicsError(
            f"corrective episode {spec.episode_index} (source episode {spec.source_episode}, {fault.word} "
            f"{fault.size:.3f} on the {fault.arm} arm): {e}; lower --magnitude_max (--rotation_magnitude_max "
            "for a rotation word)"
        ) from e


def _kinematic(job: Job, frame_by_frame: bool = False) -> np.ndarray:
    spec, fault = job.spec, job.spec.fault
    if fault.good:
        return job.reference.copy()
    return _kinematics().offset_trajectory(
        job.reference, fault.arm, fault.offset, start=spec.start_step, frame_by_frame=frame_by_frame
    )


def _object_shift(job: Job) -> Execution:
    """The object_shift fault: the arm's object lies displaced against the offset, so the demo's actions (what a
    base that knows only the demos' poses commands) miss it by the offset, and the target is the demo re-planned
    for where it lies. Action-only episodes observe the re-planned demo run instead: the arm once corrected."""
    pose = job.spec.fault.inverse().displace(job.object_pose, job.task)
    target = _same_length(job, scripted_trajectory(job.task, pose))
    execution = _simulate(job, target if job.spec.mode == "kinematic" else job.reference, pose)
    execution.perturbed, execution.target = job.reference.copy(), target
    return execution


def _same_length(job: Job, actions: np.ndarray) -> np.ndarray:
    if len(actions) != len(job.reference):
        raise ExecutionError(
            f"source episode {job.spec.source_episode} has {len(job.reference)} frames but the re-planned demo has "
            f"{len(actions)}; --mode=resim needs demos from lerobot-orpa-sim-record (or use --mode=kinematic)"
        )
    return actions


def _resim(job: Job) -> Execution:
    spec = job.spec
    if spec.fault.good:
        actions = job.reference.copy()
    elif job.replan:
        perturbation = EEPerturbation(spec.fault, start_step=spec.start_step)
        actions = scripted_trajectory(job.task, job.object_pose, perturbation)
    else:
        actions = _kinematic(job, frame_by_frame=True)  # MuJoCo runs them: shift_joints' own bits
    return _simulate(job, _same_length(job, actions), job.object_pose)


def _simulate(job: Job, actions: np.ndarray, object_pose: np.ndarray) -> Execution:
    """The sim run of `actions` from `object_pose`: states, object poses and camera frames a step."""
    spec = job.spec
    sim = _sim(job)
    sim.reset(object_pose)
    n = len(actions)
    state, env = np.zeros((n, JOINT_DIM), np.float32), None
    frames = {}
    for cam in job.cameras:
        path = Path(job.image_dir) / f"episode_{spec.episode_index:06d}_{cam}.npy"
        frames[cam] = (path, np.lib.format.open_memmap(path, "w+", np.uint8, (n, job.height, job.width, 3)))
    for t, action in enumerate(actions):
        state[t] = sim.qpos()
        e = sim.env_state()
        env = np.zeros((n, len(e)), np.float32) if env is None else env
        env[t] = e
        if frames:
            for cam, image in sim.render().items():
                frames[cam][1][t] = image
        sim.step(action)
    for _, array in frames.values():
        array.flush()
    return Execution(actions, state, env, {cam: path for cam, (path, _) in frames.items()})
