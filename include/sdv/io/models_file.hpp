#pragma once
// The files that hand a phase-1 fit to other runs (sdv_train --models, Python's use_models):
// models.bin (a parameter file of kind "sdv_models") and fit.bin (io/checkpoint.hpp). Both record
// the reward scale the transition model learnt its reward in, so that a run of another reward
// scaling is refused (algo::check_reward_scale) instead of being handed rewards in other units.
// models.bin carries it after the models, behind a tag; a file written before it was recorded
// (nothing after the models) loads with the scale unknown.
#include <sdv/algo/sdv.hpp>
#include <sdv/core/binary_io.hpp>
#include <sdv/data/normalizer.hpp>
#include <sdv/io/checkpoint.hpp>
#include <sdv/nn/parameter_file.hpp>

#include <cstring>
#include <optional>
#include <string>
#include <utility>

namespace sdv::io {

inline constexpr char kModelsRewardScaleTag[8] = {'R', 'E', 'W', 'A', 'R', 'D', 'S', 'C'};
inline constexpr const char* kModelsKind = "sdv_models";

/// What a models or fit file holds beside the models.
struct ModelsFileInfo {
  std::optional<algo::Phase1Fit> fit;             // a fit.bin's scalars; empty for a models.bin
  std::optional<data::RewardScale> reward_scale;  // empty: written before files recorded it
};

namespace detail {

template <class S>
struct ModelsFileWriter {
  const algo::SdvModels<S>& models;
  const data::RewardScale& reward_scale;
  void write(BinaryWriter& w) const {
    models.write(w);
    w.put_bytes(kModelsRewardScaleTag, sizeof kModelsRewardScaleTag);
    reward_scale.write(w);
  }
};

/// Reads into copies and assigns only once the whole file is read: a rejected file changes nothing.
template <class S>
struct ModelsFileReader {
  algo::SdvModels<S>& models;
  std::optional<data::RewardScale>& reward_scale;
  void read(BinaryReader& r) {
    algo::SdvModels<S> m = models;
    m.read(r);
    std::optional<data::RewardScale> rs;
    if (r.remaining() > 0) {
      char tag[sizeof kModelsRewardScaleTag];
      if (r.remaining() < sizeof tag)
        throw IoError("unexpected trailing data after the models", r.name(), "the reward-scale tag REWARDSC",
                      to_text(r.remaining()) + " bytes");
      r.get_bytes(tag, sizeof tag, "models.reward_scale_tag");
      if (std::memcmp(tag, kModelsRewardScaleTag, sizeof tag) != 0)
        throw IoError("unexpected data after the models", r.name(), "the reward-scale tag REWARDSC", "other bytes");
      rs.emplace().read(r);
    }
    r.expect_end();
    models = std::move(m);
    reward_scale = rs;
  }
};

}  // namespace detail

/// Writes models.bin: the models and the reward scale they were fitted to (SdvPipeline::reward_scale).
template <class S>
void save_models_file(const std::string& path, const algo::SdvModels<S>& models, const data::RewardScale& reward_scale) {
  nn::save_parameters(path, detail::ModelsFileWriter<S>{models, reward_scale}, kModelsKind);
}

/// Reads the models of a models.bin or a fit.bin into `models`, which must be built with the
/// file's architectures (IoError otherwise, `models` unchanged). Returns the fit's scalars (for a
/// fit.bin) and the reward scale the file records.
template <class S>
ModelsFileInfo load_models_file(const std::string& path, algo::SdvModels<S>& models) {
  ModelsFileInfo info;
  if (is_fit_file(path)) {
    read_fit_file(path, [&](BinaryReader& r, std::uint32_t version) {
      algo::Phase1Fit f;
      f.read(r, version);
      algo::SdvModels<S> m = models;
      m.read(r);
      r.expect_end();
      models = std::move(m);
      info.reward_scale = f.reward_scale;
      info.fit = std::move(f);
    });
  } else {
    detail::ModelsFileReader<S> reader{models, info.reward_scale};
    nn::load_parameters(path, reader, kModelsKind);
  }
  return info;
}

}  // namespace sdv::io
