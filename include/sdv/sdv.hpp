#pragma once
// The whole library in one include, layer by layer (core -> nn -> models, value -> rl -> data,
// envs -> algo). Everything here needs Eigen alone; the optional parts come with it where their
// macro is defined: SDV_WITH_MUJOCO (by linking sdv::mujoco: HalfCheetah, Hopper, Walker2d),
// SDV_WITH_DNNL (by linking sdv::dnnl: the oneDNN matrix backend, used through nn/compute.hpp's
// Backend), SDV_WITH_HDF5 (defined by a target that links HDF5 itself: D4RL and Minari files).
// tests/eigen_only and tests/consumer compile it without any of them.

// core
#include <sdv/core/binary_io.hpp>
#include <sdv/core/checks.hpp>
#include <sdv/core/error.hpp>
#include <sdv/core/parallel.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/core/types.hpp>
// nn
#include <sdv/nn/activation.hpp>
#include <sdv/nn/adam.hpp>
#include <sdv/nn/bf16.hpp>
#include <sdv/nn/compute.hpp>
#include <sdv/nn/gemm.hpp>
#include <sdv/nn/mlp.hpp>
#include <sdv/nn/parameter_file.hpp>
#include <sdv/nn/polyak.hpp>
#include <sdv/nn/transpose.hpp>
#if defined(SDV_WITH_DNNL)
#include <sdv/nn/dnnl_matmul.hpp>
#endif
// models, value
#include <sdv/models/gaussian_mlp.hpp>
#include <sdv/value/expectile_value_learner.hpp>
// rl
#include <sdv/rl/evaluate.hpp>
#include <sdv/rl/online_trainer.hpp>
#include <sdv/rl/policy_file.hpp>
#include <sdv/rl/sac.hpp>
#include <sdv/rl/tanh_gaussian_actor.hpp>
// data
#include <sdv/data/checksum.hpp>
#include <sdv/data/dataset.hpp>
#include <sdv/data/mixed_sampler.hpp>
#include <sdv/data/normalizer.hpp>
#include <sdv/data/replay_buffer.hpp>
#include <sdv/data/toy_datasets.hpp>
#include <sdv/data/transition_batch.hpp>
#if defined(SDV_WITH_HDF5)
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/data/minari_hdf5.hpp>
#endif
// envs (builtin.hpp adds the MuJoCo tasks where SDV_WITH_MUJOCO is defined)
#include <sdv/envs/builtin.hpp>
#include <sdv/envs/environment.hpp>
#include <sdv/envs/pendulum.hpp>
#include <sdv/envs/termination.hpp>
#include <sdv/envs/toy.hpp>
// collect (D4RL-style dataset collection: trains SAC, hence above rl and data)
#include <sdv/collect/d4rl_collect.hpp>
// algo
#include <sdv/algo/behavior_cloning.hpp>
#include <sdv/algo/divergence_guard.hpp>
#include <sdv/algo/guidance_follower.hpp>
#include <sdv/algo/learned_mdp.hpp>
#include <sdv/algo/model_errors.hpp>
#include <sdv/algo/model_trainer.hpp>
#include <sdv/algo/phase1_diagnostics.hpp>
#include <sdv/algo/phase1_stopping.hpp>
#include <sdv/algo/policy.hpp>
#include <sdv/algo/reward_shaper.hpp>
#include <sdv/algo/rollout.hpp>
#include <sdv/algo/sdv.hpp>
#include <sdv/algo/sdv_config.hpp>
#include <sdv/algo/sdv_models.hpp>
#include <sdv/algo/weighted_mle.hpp>
// io: checkpoints, JSON, CSV logs, command lines and progress lines for programs built on sdv
#include <sdv/io/checkpoint.hpp>
#include <sdv/io/cli.hpp>
#include <sdv/io/compute_flags.hpp>
#include <sdv/io/csv_logger.hpp>
#include <sdv/io/json.hpp>
#include <sdv/io/models_file.hpp>
#include <sdv/io/progress.hpp>
