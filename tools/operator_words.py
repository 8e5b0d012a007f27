"""How often the simulated operator names the fault's own word: the benchmark's faults, on the base policy.

    MUJOCO_GL=egl .venv/bin/python tools/operator_words.py --policy <ACT checkpoint> [--task <gym-aloha id>] \
        [--episodes 200] [--sight_steps 40] [--lead_steps 40] [--rotations]

A wrong word is a correction the wrong way whatever the residual learned, so this bounds every feedback row of
the benchmark. Each episode runs the base policy under the benchmark's `action_offset` draws (seeds 100000
upward; `--rotations`: the T+R cell's) until the operator has spoken; before it speaks, ACT+ORPA and ACT+IK
act as the base does. One line per wrong word (seed, arm, fault, size, moment, word), then the count per
(arm, fault word).
"""

from __future__ import annotations

from collections import Counter

from _policy import fault_run, until_spoken


def main() -> None:
    args, policy, pre, post, env = fault_run(__doc__, 200)
    right, total = Counter(), Counter()
    for seed in range(args.seed, args.seed + args.episodes):
        word, ep = until_spoken(policy, pre, post, env, seed).token, env.episode
        key = f"{ep.fault.arm}/{ep.fault.word}"
        total[key] += 1
        right[key] += word == ep.fault.word
        if word != ep.fault.word:
            print(seed, key, f"{ep.fault.size:.3f}", f"moment {env.operator.judge_step}", "said", word)
    per_word = ", ".join(f"{k} {right[k]}/{n}" for k, n in sorted(total.items()))
    print(
        f"sight_steps={args.sight_steps} lead_steps={args.lead_steps}: the fault's word in "
        f"{sum(right.values())}/{args.episodes}; {per_word}"
    )


if __name__ == "__main__":
    main()
