#!/usr/bin/env bash
# The MuJoCo equivalence check (issue 6's bar) against Gym's own model files.
#   usage: tests/mujoco_equivalence.sh GYM_ASSET_DIR [BUILD_DIR]
# GYM_ASSET_DIR holds Gym's half_cheetah.xml, hopper.xml and walker2d.xml (Gym v3 / gym 0.26.2,
# gym/envs/mujoco/assets; not shipped with sdv). BUILD_DIR (default: build) is a CMake build of sdv
# with MuJoCo found. Loads each Gym file and the bundled one into the same environment class and
# compares 1000-step trajectories to 1e-6; also compares the classes with an independent
# re-implementation of the Gym v3 definitions on raw mjModel/mjData. Exit code 0 when all agree.
set -euo pipefail
if [ $# -lt 1 ] || [ ! -d "$1" ]; then
  echo "usage: $0 GYM_ASSET_DIR [BUILD_DIR]" >&2
  exit 2
fi
gym_dir=$1
build=${2:-build}
bin="$build/tests/sdv_mujoco_equivalence"
if [ ! -x "$bin" ]; then
  echo "$0: $bin not found: build sdv with MuJoCo (target sdv_mujoco_equivalence) first" >&2
  exit 2
fi
exec "$bin" --gym-dir "$gym_dir" --steps 1000 --tol 1e-6
