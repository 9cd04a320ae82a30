#!/usr/bin/env bash
# The expert datasets of the planar task class through the ROS graph: starts
# trajectory_server and two sims with `ros2 run` in a ROS domain of its own, runs
# `ros2 run ilc_expert build_dataset` for the train and the test set (every axis of each
# task at once: datasets/expert-<set>; resumable: a rerun skips what is done), and stops
# every node it started, also on Ctrl-C or failure.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST  # before env.sh: its loopback profile
# shellcheck disable=SC1091
source env.sh
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 200 + $$ % 30 ))}"
mkdir -p log
pids=()
cleanup() { for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done; wait || true; }
trap cleanup EXIT INT TERM
ros2 run trajectory_server server --ros-args -p publish_setpoints:=false > log/datasets-trajectory_server.log 2>&1 & pids+=($!)
ros2 run mmpa_sim sim > log/datasets-mmpa_sim.log 2>&1 & pids+=($!)
ros2 run mmpa_sim sim --ros-args -r __node:=mmpa_sim_2 > log/datasets-mmpa_sim_2.log 2>&1 & pids+=($!)
for set in train test; do
  ros2 run ilc_expert build_dataset --set "$set" --output "datasets/expert-$set" \
      --sims mmpa_sim,mmpa_sim_2 "$@"
done
