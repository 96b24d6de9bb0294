#pragma once
// RAII ownership of a compiled MuJoCo model (mjModel) and of one simulation state (mjData) on the
// MuJoCo 2.2 C API. A model is immutable once compiled and shared between copies of a simulation
// (MuJoCo only reads mjModel while stepping); each simulation owns its mjData, and copying one
// copies its complete state, so a copy continues bit for bit as the original would.
#include <sdv/core/error.hpp>
#include <sdv/core/types.hpp>

#include <mujoco/mujoco.h>

#include <array>
#include <memory>
#include <string>
#include <utility>

namespace sdv::envs::mujoco {

/// "2.2.2" for the library sdv runs against (not the header it was compiled with).
inline std::string mujoco_version_string() {
  const int v = mj_version();
  return to_text(v / 100) + "." + to_text((v / 10) % 10) + "." + to_text(v % 10);
}

/// A compiled MJCF model, shared (read-only) by every Simulation made from it.
class Model {
 public:
  /// Parses and compiles the MJCF file at `path`. Throws IoError naming the path and carrying
  /// MuJoCo's own message when the file is missing, unreadable or does not compile.
  static Model load(const std::string& path) {
    if (path.empty())
      throw IoError("empty MJCF model path", "mujoco::Model::load", "the path of an MJCF (.xml) file");
    std::array<char, 1024> err{};
    mjModel* m = mj_loadXML(path.c_str(), nullptr, err.data(), static_cast<int>(err.size()));
    if (m == nullptr) {
      std::string msg(err.data());
      if (msg.empty()) msg = "no message";
      throw IoError("MuJoCo " + mujoco_version_string() + " cannot load the MJCF model: " + msg, path,
                    "an MJCF file that exists and compiles");
    }
    Model out;
    out.model_ = std::shared_ptr<const mjModel>(m, [](const mjModel* p) {
      mj_deleteModel(const_cast<mjModel*>(p));
    });
    out.path_ = path;
    return out;
  }

  const mjModel* get() const { return model_.get(); }
  const mjModel& operator*() const { return *model_; }
  const mjModel* operator->() const { return model_.get(); }
  const std::string& path() const { return path_; }

 private:
  Model() = default;
  std::shared_ptr<const mjModel> model_;
  std::string path_;
};

/// One simulation state of a Model: owns an mjData, copyable (deep copy of the state).
class Simulation {
 public:
  explicit Simulation(Model model) : model_(std::move(model)), data_(make(model_)) {}

  Simulation(const Simulation& o) : model_(o.model_), data_(copy(o)) {}
  Simulation& operator=(const Simulation& o) {
    if (this != &o) {
      Simulation tmp(o);
      *this = std::move(tmp);
    }
    return *this;
  }
  Simulation(Simulation&&) noexcept = default;
  Simulation& operator=(Simulation&&) noexcept = default;

  const Model& model_handle() const { return model_; }
  const mjModel* model() const { return model_.get(); }
  mjData* data() { return data_.get(); }
  const mjData* data() const { return data_.get(); }

  Index nq() const { return model_->nq; }
  Index nv() const { return model_->nv; }
  Index nu() const { return model_->nu; }
  double timestep() const { return model_->opt.timestep; }

  /// mj_resetData: time 0, qpos = qpos0, qvel = 0, ctrl = 0, warm start cleared.
  void reset() { mj_resetData(model_.get(), data_.get()); }
  /// mj_forward: recomputes everything derived from the current state.
  void forward() { mj_forward(model_.get(), data_.get()); }
  /// n calls of mj_step.
  void step(int n) {
    for (int i = 0; i < n; ++i) mj_step(model_.get(), data_.get());
  }

  Eigen::Map<Eigen::VectorXd> qpos() { return Eigen::Map<Eigen::VectorXd>(data_->qpos, nq()); }
  Eigen::Map<const Eigen::VectorXd> qpos() const { return Eigen::Map<const Eigen::VectorXd>(data_->qpos, nq()); }
  Eigen::Map<Eigen::VectorXd> qvel() { return Eigen::Map<Eigen::VectorXd>(data_->qvel, nv()); }
  Eigen::Map<const Eigen::VectorXd> qvel() const { return Eigen::Map<const Eigen::VectorXd>(data_->qvel, nv()); }
  Eigen::Map<Eigen::VectorXd> ctrl() { return Eigen::Map<Eigen::VectorXd>(data_->ctrl, nu()); }
  Eigen::Map<const Eigen::VectorXd> ctrl() const { return Eigen::Map<const Eigen::VectorXd>(data_->ctrl, nu()); }
  /// The model's reference pose (qpos0), which mj_resetData restores.
  Eigen::Map<const Eigen::VectorXd> qpos0() const { return Eigen::Map<const Eigen::VectorXd>(model_->qpos0, nq()); }

 private:
  struct DataDeleter {
    void operator()(mjData* d) const { mj_deleteData(d); }
  };
  using DataPtr = std::unique_ptr<mjData, DataDeleter>;

  static DataPtr make(const Model& m) {
    mjData* d = mj_makeData(m.get());
    if (d == nullptr)
      throw Error("MuJoCo could not allocate simulation data", m.path(), "mj_makeData to succeed");
    return DataPtr(d);
  }
  static DataPtr copy(const Simulation& o) {
    mjData* d = mj_copyData(nullptr, o.model(), o.data());
    if (d == nullptr)
      throw Error("MuJoCo could not copy simulation data", o.model_.path(), "mj_copyData to succeed");
    return DataPtr(d);
  }

  Model model_;
  DataPtr data_;
};

}  // namespace sdv::envs::mujoco
