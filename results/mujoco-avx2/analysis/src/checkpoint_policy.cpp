// scratch: the policy of a phase-2 checkpoint of a running (or finished) SDV run, as a policy.bin
// (actor and the normaliser of the states it was trained on, as sdv_train writes at the end), so
// that the policy of a given epoch can be studied while the run goes on. Checkpoints are written
// every 10 epochs by an atomic rename, so reading one while the run writes the next is safe.
//   checkpoint_policy ENV PRESET DATASET RUN_SEED_DIR SEED CHECKPOINT OUT
// (CHECKPOINT e.g. RUN_SEED_DIR/checkpoint.bin; prints the checkpoint's epoch)
#include <sdv/algo/policy.hpp>
#include <sdv/algo/sdv.hpp>
#include <sdv/data/d4rl_hdf5.hpp>
#include <sdv/envs/mujoco.hpp>
#include <sdv/io/checkpoint.hpp>

#include "fallable_env.hpp"
#include "run_config.hpp"

#include <cstdio>

using namespace sdv;

template <class Env>
int run(char** argv) {
  Env env;
  algo::SdvConfig cfg = run_config(argv[4], env.obs_dim(), env.act_dim(), argv[2], std::strtoull(argv[5], nullptr, 10));
  const data::Dataset ds = data::load_d4rl_hdf5(argv[3]);
  algo::SdvPipeline<Env, typename Env::Termination> pipe(cfg, ds, Env{}, env.termination());
  io::load_checkpoint(argv[6], pipe);
  if (pipe.epochs_done() == 0) throw std::runtime_error(std::string(argv[6]) + ": a phase-1 checkpoint (no policy yet)");
  algo::save_policy(argv[7], algo::Policy(pipe.sac().actor(), pipe.policy_normalizer()));
  std::printf("%s: epoch %lld, model step %lld -> %s\n", argv[6], static_cast<long long>(pipe.epochs_done()),
              static_cast<long long>(pipe.model_steps_done()), argv[7]);
  return 0;
}

int main(int argc, char** argv) {
  return with_fallable_env("checkpoint_policy", "ENV PRESET DATASET RUN_SEED_DIR SEED CHECKPOINT OUT", argc, argv, 8,
                           [&](auto env) { return run<decltype(env)>(argv); });
}
