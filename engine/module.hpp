// The module interface: one class per published physics model, registered under a key
// "family/model" (e.g. "sph/wcsph") whose parameters live in the scene at /modules/family/model.
//
// A module is one node of the step graph. It declares the fields it writes (its own accumulators;
// the graph builder rejects two concurrent nodes writing the same field), the interaction radius
// the neighbour grid must support, and the time-step limits it imposes. Only the integrator
// combines the accumulators of different modules.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "engine/schema.hpp"

namespace upm {

template <int D>
class Scene;

enum class NodeStage {
  PrePass,  // runs after the neighbour rebuild, before the physics nodes (e.g. a wall condition)
  Physics,  // runs concurrently with the other physics nodes
};

// One time-step limit: dt <= cfl * dt_raw (cfl from /time/cfl) unless `scaled` is false.
struct DtLimit {
  std::string name;  // e.g. "sph/wcsph acoustic"
  double dt;
  bool scaled = true;
};

template <int D>
class Module {
 public:
  virtual ~Module() = default;
  virtual std::string key() const = 0;
  virtual NodeStage stage() const { return NodeStage::Physics; }
  // The largest distance at which two particles interact [m]; the grid cell is at least this.
  virtual double interaction_radius() const { return 0.0; }
  // Registers fields and accumulators, looks up the fields it reads, initialises state. Runs once,
  // before the first step, after every module was constructed.
  virtual void setup(Scene<D>& scene) = 0;
  // The graph node body. Writes only the fields listed in writes().
  virtual void compute(Scene<D>& scene) = 0;
  // "set/field" for every field compute() writes.
  virtual std::vector<std::string> writes() const = 0;
  // Limits from the state of the last compute().
  virtual void dt_limits(std::vector<DtLimit>& /*out*/) const {}
  // Energy held by the module (elastic, compressional) for the energy budget [J, or J/m in 2D].
  virtual double stored_energy(const Scene<D>& /*scene*/) const { return 0.0; }
  // An optional pre-pass node (after the neighbour rebuild, before every physics node), e.g. an
  // equation of state and a wall boundary condition that the physics nodes read.
  virtual bool has_prepass() const { return false; }
  virtual void prepass(Scene<D>& /*scene*/) {}
  virtual std::vector<std::string> prepass_writes() const { return {}; }
  // An implicit velocity update run by the integrator's kick after the explicit accelerations
  // were applied (a stiff drag solved together with them). dt = 0 at the evaluation at t = 0.
  // It may change the velocities of any moving set and the rigid bodies' V and Omega; it must
  // leave the particles of a rigid set moving rigidly.
  virtual bool has_velocity_solve() const { return false; }
  virtual void velocity_solve(Scene<D>& /*scene*/, double /*dt*/) {}
  // Results for the top level of summary.json (e.g. a wave gauge's first crest), plain numbers
  // in SI units.
  virtual schema::Json summary() const { return schema::Json::object(); }
  // Files the module keeps in the output directory, as (file name, contents); the engine rewrites
  // them atomically at every frame and at the end (time series as CSV).
  virtual std::vector<std::pair<std::string, std::string>> output_files() const { return {}; }
  // Derived parameters (speed of sound, ...) for summary.json and the log.
  virtual schema::Json info() const { return schema::Json::object(); }
  // State beyond the particle fields that a checkpoint must carry to continue bit for bit
  // (derived constants, the limits of the last compute()). Doubles survive JSON exactly.
  virtual schema::Json save_state() const { return schema::Json::object(); }
  virtual void load_state(const schema::Json& /*state*/) {}
};

// How a module is described and made. `parameters(dim)` returns the object schema of
// /modules/family/model; `make` receives the resolved parameters and the whole resolved scene
// and throws ConfigError (naming the pointer) for physically inconsistent values.
struct ModuleInfo {
  std::string key;
  std::string doc;
  std::function<schema::Json(int dim)> parameters;
  std::function<std::unique_ptr<Module<2>>(const schema::Json& params, const schema::Json& scene)>
      make2;
  std::function<std::unique_ptr<Module<3>>(const schema::Json& params, const schema::Json& scene)>
      make3;
};

using Registry = std::vector<ModuleInfo>;

// Registers a module class M (templated on D) with a static `parameters(int)` and a constructor
// M(const Json& params, const Json& scene).
template <template <int> class M>
ModuleInfo make_module_info(const std::string& key, const std::string& doc) {
  ModuleInfo info;
  info.key = key;
  info.doc = doc;
  info.parameters = [](int dim) { return M<2>::parameters(dim); };
  info.make2 = [](const schema::Json& p, const schema::Json& s) {
    return std::unique_ptr<Module<2>>(new M<2>(p, s));
  };
  info.make3 = [](const schema::Json& p, const schema::Json& s) {
    return std::unique_ptr<Module<3>>(new M<3>(p, s));
  };
  return info;
}

}  // namespace upm
