#pragma once
// Minibatches mixing real (dataset) and model-generated transitions, as in MBPO/MOPO: a fixed
// fraction of every batch comes from the real buffer. The split is exact per batch rather than
// drawn per sample, so the real/model ratio does not fluctuate between gradient steps.
#include <sdv/core/error.hpp>
#include <sdv/core/rng.hpp>
#include <sdv/core/types.hpp>
#include <sdv/data/replay_buffer.hpp>
#include <sdv/data/transition_batch.hpp>

#include <cmath>
#include <string>

namespace sdv::data {

template <class S = float>
class MixedSampler {
 public:
  explicit MixedSampler(double real_fraction) : real_fraction_(real_fraction) {
    // Written so that NaN fails too.
    if (!(real_fraction >= 0.0 && real_fraction <= 1.0))
      throw InvalidArgument("real_fraction out of range", "MixedSampler", "[0, 1]",
                            to_text(real_fraction));
  }

  double real_fraction() const { return real_fraction_; }

  /// Number of real transitions in a batch of `batch`: round(real_fraction * batch).
  Index real_count(Index batch) const {
    if (batch < 0)
      throw InvalidArgument("negative batch size", "MixedSampler::real_count", ">= 0",
                            to_text(batch));
    return static_cast<Index>(std::llround(real_fraction_ * static_cast<double>(batch)));
  }

  /// Fills `out` (already sized): the first real_count(out.size()) columns from `real`, the
  /// rest from `model`. A buffer that contributes no columns may be empty.
  void sample(const ReplayBuffer<S>& real, const ReplayBuffer<S>& model, Rng& rng,
              TransitionBatch<S>& out) const {
    const Index batch = out.size(), n_real = real_count(batch), n_model = batch - n_real;
    // Checked here so the message says which buffer is empty.
    if (n_real > 0 && real.empty())
      throw InvalidArgument("the real buffer is empty", "MixedSampler::sample",
                            ">= 1 transition for " + to_text(n_real) + " real samples", "0");
    if (n_model > 0 && model.empty())
      throw InvalidArgument("the model buffer is empty", "MixedSampler::sample",
                            ">= 1 transition for " + to_text(n_model) + " model samples", "0");
    real.sample(rng, out, 0, n_real);
    model.sample(rng, out, n_real, n_model);
  }

 private:
  double real_fraction_;
};

}  // namespace sdv::data
