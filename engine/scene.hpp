// A scene: the resolved configuration, the particle sets it defines, the neighbour grid and the
// modules that act on them, plus the time state. Built from a resolved config by build_scene(),
// which runs every consistency check a schema cannot express before anything is written.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/module.hpp"
#include "engine/neighbour_grid.hpp"
#include "engine/particles.hpp"
#include "engine/schema.hpp"

namespace upm {

// Fixed particle-set names and what they are. "fluid" is the water in every scene.
struct SetName {
  const char* name;
  SetKind kind;
  const char* doc;
};
const std::vector<SetName>& set_names();

// The lattice pitch of a set's particles: its own /sets/NAME/spacing (solid sets) or /spacing.
double set_spacing(const schema::Json& cfg, const std::string& set);

// The JSON Schema of a scene in `dim` dimensions, with every registered module's parameters.
schema::Json scene_schema(int dim, const Registry& registry);

template <int D>
class Scene {
 public:
  using V = Vec<D>;

  schema::Json config;  // resolved
  double spacing = 0;   // initial particle spacing dx [m]
  double h = 0;         // smoothing length [m]
  V gravity = V::Zero();
  V domain_lo = V::Zero(), domain_hi = V::Zero();
  double fixed_dt = 0;    // > 0: /time/dt, every step takes it
  double dt_guard = 0.4;  // a fixed dt above dt_guard x a module's limit stops the run
  double cfl = 0.2, dt_max = 1e-3, end_time = 0, output_interval = 1, checkpoint_interval = 10;
  int reorder_interval = 25;

  std::vector<std::unique_ptr<ParticleSet<D>>> sets;
  std::vector<std::unique_ptr<Module<D>>> modules;
  NeighbourGrid<D> grid;
  std::vector<typename NeighbourGrid<D>::Binned> binned;  // parallel to `sets`

  // Multiple time stepping (r-RESPA, Tuckerman, Berne & Martyna 1992), set up by a module whose
  // forces are much stiffer than the rest's (dem/hertz_mindlin's contacts): the sets with a
  // fast_acceleration are advanced in `substeps` velocity-Verlet sub-steps of h = dt / substeps
  // under that acceleration alone, between two half kicks of dt / 2 with all the others. The
  // integrator calls fast_forces(h, t) between sub-steps (t: the time of the positions); the
  // module's own node evaluates the last one, at the step's end positions.
  int substeps = 1;
  std::function<void(double h, double t)> fast_forces;
  // Where set, the drift sets substeps = substep_rule(dt) at the start of each step (a module
  // that picks as many sub-steps as its limit needs).
  std::function<int(double dt)> substep_rule;

  // Time state.
  double time = 0;
  double dt = 0;  // the step being taken (or the last one taken)
  long long step = 0;

  ParticleSet<D>* find(const std::string& name) {
    for (auto& s : sets)
      if (s->name() == name) return s.get();
    return nullptr;
  }
  const ParticleSet<D>* find(const std::string& name) const {
    return const_cast<Scene*>(this)->find(name);
  }
  std::size_t index_of(const ParticleSet<D>& set) const {
    for (std::size_t k = 0; k < sets.size(); ++k)
      if (sets[k].get() == &set) return k;
    return sets.size();
  }
  const typename NeighbourGrid<D>::Binned& cells(const ParticleSet<D>& set) const {
    return binned[index_of(set)];
  }
  std::size_t particle_count() const {
    std::size_t n = 0;
    for (const auto& s : sets)
      n += s->size();
    return n;
  }

  // Bins every moving set (fixed sets once) and, every reorder_interval steps, permutes each set's
  // memory into (cell, id) order for locality.
  void rebuild_neighbours();
  // Bins set k, without reordering, where it has not been binned yet: after a resume the first
  // step's DEM sub-steps look up neighbours before that step's rebuild. The memory order is the
  // checkpoint's, so the bins equal those of the uninterrupted run.
  void ensure_binned(std::size_t k);

 private:
  bool binned_once_ = false;
};

template <int D>
std::unique_ptr<Scene<D>> build_scene(const schema::Json& resolved, const Registry& registry);

}  // namespace upm
