// Particle storage: one ParticleSet per named set ("fluid", "walls", "slide", "box", ...), stored
// as a structure of arrays. Every field is a named, typed, contiguous array registered once by the
// engine or by the module that owns it and looked up once at set-up (never by name in a hot loop).
// Vector fields hold D components; a 2D run carries no third component.
#pragma once

#include <array>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <typeinfo>
#include <vector>

#include "engine/types.hpp"

namespace upm {

// What a set is, decided by its name: the fluid is SPH water, walls are fixed boundary particles,
// the others are DEM solids.
enum class SetKind { Fluid, Wall, Solid };

class FieldBase {
 public:
  FieldBase(std::string name, bool output) : name_(std::move(name)), output_(output) {}
  virtual ~FieldBase() = default;
  const std::string& name() const { return name_; }
  bool output() const { return output_; }
  virtual void resize(std::size_t n) = 0;
  // New slot k takes the value of old slot order[k].
  virtual void permute(const std::vector<Index>& order) = 0;
  virtual const std::type_info& type() const = 0;
  // Raw storage, for checkpoints (every field type is trivially copyable).
  virtual std::size_t element_size() const = 0;
  virtual char* bytes() = 0;
  virtual const char* bytes() const = 0;

 private:
  std::string name_;
  bool output_;
};

// New elements start at zero (Eigen's fixed-size vectors are not initialised by default).
template <class T>
T zero_value() {
  if constexpr (requires { T::Zero(); })
    return T::Zero();
  else
    return T{};
}

template <class T>
class Field final : public FieldBase {
 public:
  using FieldBase::FieldBase;
  std::vector<T> data;
  void resize(std::size_t n) override { data.resize(n, zero_value<T>()); }
  void permute(const std::vector<Index>& order) override {
    std::vector<T> out(order.size());
    for (std::size_t k = 0; k < order.size(); ++k)
      out[k] = data[order[k]];
    data.swap(out);
  }
  const std::type_info& type() const override { return typeid(T); }
  std::size_t element_size() const override { return sizeof(T); }
  char* bytes() override { return reinterpret_cast<char*>(data.data()); }
  const char* bytes() const override { return reinterpret_cast<const char*>(data.data()); }
};

// A set that moves as one rigid body (a clump): mass, centre of mass and inertia from its
// particles; translation restricted to some axes, rotation optional.
template <int D>
struct RigidBody {
  bool enabled = false;
  std::array<bool, D> translate{};
  bool rotate = true;
  double mass = 0, inertia = 0;  // about the centre of mass, including the particles' own spin
  double angle = 0;              // 2D
  Vec<D> X = Vec<D>::Zero(), V = Vec<D>::Zero(), A = Vec<D>::Zero(), F = Vec<D>::Zero();
  Rot<D> Omega = Rot<D>::Zero(), Alpha = Rot<D>::Zero();
  // 3D rotation: orientation (w, x, y, z), angular momentum L and torque T in the world frame,
  // the inertia tensor in the body frame (row-major).
  std::array<double, 4> q{1, 0, 0, 0};
  Rot<D> L = Rot<D>::Zero(), T = Rot<D>::Zero();
  std::array<double, 9> inertia_body{};
  std::vector<Vec<D>>* offset = nullptr;  // each particle's position in the body frame
  bool initialised = false;               // inertia computed (after the modules' set-up)
};

template <int D>
class ParticleSet {
 public:
  using V = Vec<D>;

  ParticleSet(std::string name, SetKind kind) : name_(std::move(name)), kind_(kind) {
    position_ = &add<V>("position", false);  // written as the VTU points
    velocity_ = &add<V>("velocity", true);
    acceleration_ = &add<V>("acceleration", false);
    mass_ = &add<double>("mass", true);
    density_ = &add<double>("density", true);
    id_ = &add<Id>("id", true);
  }
  ParticleSet(const ParticleSet&) = delete;
  ParticleSet& operator=(const ParticleSet&) = delete;

  const std::string& name() const { return name_; }
  SetKind kind() const { return kind_; }
  bool moving() const { return kind_ != SetKind::Wall; }
  std::size_t size() const { return n_; }

  // Registers a field (or returns the existing one of the same type). The returned reference stays
  // valid for the life of the set; its contents move on reorder().
  template <class T>
  std::vector<T>& add(const std::string& name, bool output) {
    auto it = fields_.find(name);
    if (it != fields_.end()) {
      if (it->second->type() != typeid(T))
        throw std::logic_error("field '" + name + "' of set '" + name_ + "' registered twice " +
                               "with different types");
      return static_cast<Field<T>&>(*it->second).data;
    }
    auto f = std::make_unique<Field<T>>(name, output);
    f->resize(n_);
    auto& data = f->data;
    order_.push_back(f.get());
    fields_.emplace(name, std::move(f));
    return data;
  }

  template <class T>
  std::vector<T>& get(const std::string& name) {
    auto it = fields_.find(name);
    if (it == fields_.end() || it->second->type() != typeid(T))
      throw std::logic_error("set '" + name_ + "' has no field '" + name + "' of that type");
    return static_cast<Field<T>&>(*it->second).data;
  }
  template <class T>
  const std::vector<T>& get(const std::string& name) const {
    return const_cast<ParticleSet*>(this)->template get<T>(name);
  }
  bool has(const std::string& name) const { return fields_.count(name) != 0; }

  void resize(std::size_t n) {
    n_ = n;
    for (auto* f : order_)
      f->resize(n);
  }
  void reorder(const std::vector<Index>& order) {
    for (auto* f : order_)
      f->permute(order);
  }
  // Fields in registration order (deterministic output layout).
  const std::vector<FieldBase*>& fields() const { return order_; }
  FieldBase* field(const std::string& name) {
    auto it = fields_.find(name);
    return it == fields_.end() ? nullptr : it->second.get();
  }

  // The fields every set has, as direct references.
  std::vector<V>& position() { return *position_; }
  std::vector<V>& velocity() { return *velocity_; }
  std::vector<V>& acceleration() { return *acceleration_; }
  std::vector<double>& mass() { return *mass_; }
  std::vector<double>& density() { return *density_; }
  std::vector<Id>& id() { return *id_; }
  const std::vector<V>& position() const { return *position_; }
  const std::vector<V>& velocity() const { return *velocity_; }
  const std::vector<double>& mass() const { return *mass_; }
  const std::vector<Id>& id() const { return *id_; }

  // Extra acceleration accumulators (written by modules, summed by the integrator) and
  // integrated scalar pairs (value += dt * rate), registered by modules at set-up.
  std::vector<std::vector<V>*> acceleration_sources;
  // Accelerations that only the drift's half kick adds (x_{n+1} = x_n + dt (v_n + dt/2 (a_n +
  // d_n))): a module that integrates a stiff term implicitly in the kick stores its last effective
  // acceleration d_n here, so that positions follow the velocity the stiff term allows, and
  // removes it again from the velocity before its solve (coupling/darcy).
  std::vector<std::vector<V>*> drift_sources;
  // Multiple time stepping (Scene::substeps > 1): the one acceleration source (and the angular
  // acceleration) that the integrator advances in sub-steps of dt / substeps; every other source,
  // gravity and the drift sources are held over the step and kicked at its ends.
  std::vector<V>* fast_acceleration = nullptr;
  // The integrator keeps the previous rate in the field "<rate>_prev", so it moves with reorders.
  struct Integrated {
    std::vector<double>* value;
    std::vector<double>* rate;
    std::vector<double>* rate_prev;
  };
  std::vector<Integrated> integrated;
  RigidBody<D> rigid;
  // Angular velocity and its rate (torque / inertia), kicked like the velocity by the integrator.
  std::vector<Rot<D>>* angular_velocity = nullptr;
  std::vector<Rot<D>>* angular_acceleration = nullptr;
  void add_rotation() {
    angular_velocity = &add<Rot<D>>("angular_velocity", true);
    angular_acceleration = &add<Rot<D>>("angular_acceleration", false);
  }
  void add_integrated(const std::string& value, const std::string& rate) {
    integrated.push_back({&add<double>(value, true), &add<double>(rate, false),
                          &add<double>(rate + "_prev", false)});
  }

 private:
  std::string name_;
  SetKind kind_;
  std::size_t n_ = 0;
  std::map<std::string, std::unique_ptr<FieldBase>> fields_;
  std::vector<FieldBase*> order_;
  std::vector<V>* position_;
  std::vector<V>* velocity_;
  std::vector<V>* acceleration_;
  std::vector<double>* mass_;
  std::vector<double>* density_;
  std::vector<Id>* id_;
};

}  // namespace upm
