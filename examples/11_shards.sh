#!/usr/bin/env bash
# One run cut into shards, then joined: sim-record's demos in 2 shards, merged by lerobot-orpa-merge into the
# dataset one unsharded run writes. Each shard could run on its own machine. docs/sharding.md
source "$(dirname "$0")/_common.sh"
for i in 0 1; do
    $BIN/lerobot-orpa-sim-record --task=AlohaTransferCube-v0 --repo_id=local/example_demos_sharded \
        --root="$OUT/demos_shard_$i" --num_episodes=2 --seed=0 --num_workers=1 --shard.index=$i --shard.count=2 &
done
wait
$BIN/lerobot-orpa-merge --shards="[$OUT/demos_shard_0,$OUT/demos_shard_1]" --repo_id=local/example_demos_merged \
    --root="$OUT/demos_merged"
