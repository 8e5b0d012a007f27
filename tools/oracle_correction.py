"""The most a correction that only undoes the fault can reach: an oracle that knows the fault exactly.

    MUJOCO_GL=egl .venv/bin/python tools/oracle_correction.py --policy <ACT checkpoint> [--task <gym-aloha id>] \
        [--episodes 50] [--earlier 0] [--scale 1.0] [--n_action_steps 50] [--sight_steps 25] [--takeover] \
        [--rotations] [--word_size | --said_size | --cancel] [--condition action_offset]

Under `action_offset`, from `--earlier` steps before the simulated operator's moment, every action of the
policy is shifted by `-scale` times the true fault through the same IK as the fault (envs.ActionOffset), so
the arm executes the policy's own action plus (1 - scale) times the fault. `scale` 1 cancels a translation to
within the IK's tolerance: what act_ik and a residual that learned "undo the word" approach at best (for a
turn, see --cancel). What is left is the
base's own response to the states the fault led it to before the moment (ACT copies a displaced arm into its
next chunks). `--earlier` large (e.g. 1000) removes the fault from the first step; `--sight_steps 0` puts the
moment at the grasp (see envs.operator). `--takeover` makes the faulty arm replay the scripted demo of the
episode's object pose from the moment instead (the fault cancelled too): what a residual that brings the arm
back onto the demo could reach. `--rotations` draws the faults of the benchmark's T+R cell (its translation
and rotation words and sizes) instead of its translation ones. `--word_size` corrects by the middle of the
word's size range instead of the true size: all that a discrete word, which carries no size, tells a correction.
`--said_size` corrects by what a continuous operator says (its `named` vector), from the step after it speaks:
all that continuous feedback tells a correction.
`--cancel` commands, instead, the action whose execution under the fault is the policy's own
(_oracle.cancel, through the fault's own solver state): the arm runs what the policy commands. For a
turn, the opposite turn's fresh solve can land on another wrist branch than the one the fault's solves have
followed since the first step (docs/env.md). No feedback carries what --cancel reads.
`--condition perception_offset` shifts the policy's actions the same way under that condition: the arm goes
where the object really is, not where it is perceived. Under `object_shift` no fault vector says how far the
policy misses (it partly follows the object it sees), so `--takeover` is that condition's bound.
`--both_arms` shifts both arms' actions by the fault (not only the faulty arm's): on cube transfer both arms act
on the one cube, so a perception fault on either side misleads both.
Seeds 100000 upward, the benchmark's; one line per episode (arm, word, size, success), then the counts per arm.
"""

from __future__ import annotations

import argparse
from collections import Counter
from functools import partial

import numpy as np

from _oracle import cancel
from _policy import action, add_fault_args, fault_env, load
from lerobot_orpa.core.feedback import ROTATIONS
from lerobot_orpa.core.robot import ARMS
from lerobot_orpa.envs.failure import ActionOffset
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES
from lerobot_orpa.sim.scripted import scripted_trajectory

OTHER_ARM = {ARMS[0]: ARMS[1], ARMS[1]: ARMS[0]}


def shift_both(first: ActionOffset, second: ActionOffset, action: np.ndarray) -> np.ndarray:
    return second(first(action))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", required=True, help="a saved act folder")
    add_fault_args(parser, episodes=50)
    parser.add_argument("--earlier", type=int, default=0, help="steps before the operator's moment")
    parser.add_argument("--scale", type=float, default=1.0, help="correction / fault")
    parser.add_argument("--n_action_steps", type=int, default=None, help="the policy's, unless given")
    parser.add_argument(
        "--takeover",
        action="store_true",
        help="the faulty arm replays the scripted demo (fault cancelled) instead of the policy",
    )
    parser.add_argument(
        "--word_size",
        action="store_true",
        help="correct by the middle of the word's size range, not the fault's own size",
    )
    parser.add_argument(
        "--said_size", action="store_true", help="correct by the continuous operator's vector, from when it speaks"
    )
    parser.add_argument("--both_arms", action="store_true", help="shift both arms' actions, not the faulty one's")
    parser.add_argument(
        "--cancel", action="store_true", help="command what the fault executes as the policy's action (no --scale)"
    )
    args = parser.parse_args()
    if args.cancel and (args.word_size or args.said_size or args.scale != 1.0):
        parser.error("--cancel undoes the fault itself; drop --word_size, --said_size and --scale")
    if args.both_arms and (args.cancel or args.said_size or args.takeover):
        parser.error("--both_arms shifts by the fault; drop --cancel, --said_size and --takeover")
    if args.cancel and args.condition != "action_offset":
        parser.error("--cancel undoes an action_offset fault; give --condition action_offset")
    if args.said_size and (args.word_size or args.takeover or args.earlier):
        parser.error(
            "--said_size corrects from when the operator speaks, by what it says; drop --word_size, "
            "--takeover and --earlier"
        )

    policy, pre, post = load(args.policy, args.n_action_steps)
    env = fault_env(args, mode="continuous") if args.said_size else fault_env(args)
    failure = env.failure
    middle = {False: (failure.magnitude_min + failure.magnitude_max) / 2, True: sum(failure.rotation_range) / 2}
    kinematics = AlohaKinematics(*SHIFT_TOLERANCES)
    counts = Counter()
    for seed in range(args.seed, args.seed + args.episodes):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        ep, fault = env.episode, env.episode.fault
        offset = ep.offset
        if args.word_size:
            offset = offset / fault.size * middle[fault.word in ROTATIONS]
        if args.cancel:
            correct = partial(cancel, env)
        else:
            correct = None if args.said_size else ActionOffset(kinematics, fault.arm, -args.scale * offset)
            if args.both_arms:
                correct = partial(
                    shift_both, correct, ActionOffset(kinematics, OTHER_ARM[fault.arm], -args.scale * offset)
                )
        demo = scripted_trajectory(env.task, ep.object_pose) if args.takeover else None
        arm = slice(0, 7) if fault.arm == "left" else slice(7, 14)  # its joints and gripper
        success = False
        for t in range(400):
            a = action(policy, pre, post, env, obs)
            if correct is None and env.operator.n_feedback:
                said = env.operator.feedback.vector.astype(np.float64)
                correct = ActionOffset(kinematics, fault.arm, -args.scale * said)
            start = env.operator.judge_step - args.earlier  # the operator may move its moment up (sight_steps)
            if demo is not None and t >= start:
                a[arm] = demo[t, arm]
            obs, _, success, _, _ = env.step(correct(a) if correct is not None and t >= start else a)
            if success:
                break
        counts[fault.arm, success] += 1
        size = f"{fault.size:.3f} rad" if fault.word in ROTATIONS else f"{fault.size * 100:.1f} cm"
        print(seed, fault.arm, fault.word, size, "success" if success else "failure")
    total = sum(n for (_, s), n in counts.items() if s)
    print(
        f"earlier={args.earlier} scale={args.scale} word_size={args.word_size} said_size={args.said_size} "
        f"cancel={args.cancel} both_arms={args.both_arms} condition={args.condition}: "
        f"{total}/{args.episodes}; "
        + ", ".join(f"{arm} {counts[arm, True]}/{counts[arm, True] + counts[arm, False]}" for arm in ("left", "right"))
    )


if __name__ == "__main__":
    main()
