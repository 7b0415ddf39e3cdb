#include "engine/scene.hpp"

#include <cmath>
#include <map>
#include <numeric>
#include <sstream>

#include "engine/errors.hpp"

namespace upm {

using schema::Json;

const std::vector<SetName>& set_names() {
  static const std::vector<SetName> names = {
      {"fluid", SetKind::Fluid, "the water (SPH)"},
      {"walls", SetKind::Wall, "fixed boundary particles"},
      {"slide", SetKind::Solid, "the landslide (DEM)"},
      {"box", SetKind::Solid, "the falling box of Scott Russell's wave generator (DEM)"},
      {"grains", SetKind::Solid, "free granular material (DEM)"},
  };
  return names;
}

namespace {

Json point(int dim, const std::string& doc, const std::string& unit = "m") {
  return schema::vector(dim, {.doc = doc, .unit = unit});
}

Json set_schema(int dim, const std::string& doc) {
  using schema::Property;
  Json velocity = schema::vector(dim, {.doc = "initial velocity", .unit = "m/s", .def = 0.0});
  Json block = schema::object(
      "a box filled with particles on a lattice of pitch /spacing, the first half a spacing in "
      "from min",
      {{"min", point(dim, "lower corner"), true},
       {"max", point(dim, "upper corner"), true},
       {"velocity", velocity}});
  Json single = schema::object(
      "one particle", {{"position", point(dim, "position"), true}, {"velocity", velocity}});
  return schema::object(
      doc,
      {{"notes", schema::string("free text")},
       {"density", schema::number({.doc = "material density", .unit = "kg/m^3", .gt = 0.0}), true},
       {"blocks", schema::array(block, "boxes filled with particles")},
       {"points", schema::array(single, "single particles")}});
}

Json modules_schema(int dim, const Registry& registry) {
  std::map<std::string, std::vector<schema::Property>> families;
  for (const auto& info : registry) {
    const auto slash = info.key.find('/');
    Json p = info.parameters(dim);
    p["description"] = info.doc;
    families[info.key.substr(0, slash)].push_back({info.key.substr(slash + 1), p});
  }
  std::vector<schema::Property> props;
  for (auto& [family, models] : families)
    props.push_back({family, schema::object("one model of family '" + family + "'", models)});
  return schema::object("physics modules: an object at /modules/FAMILY/MODEL enables that module",
                        props, true);
}

double number_at(const Json& j, const std::string& ptr) {
  return j.at(Json::json_pointer(ptr)).get<double>();
}

template <int D>
Vec<D> vec_at(const Json& j, const std::string& ptr) {
  const Json& a = j.at(Json::json_pointer(ptr));
  Vec<D> v;
  for (int d = 0; d < D; ++d)
    v[d] = a[d].get<double>();
  return v;
}

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

template <int D>
std::string format(const Vec<D>& v) {
  std::string s = "[";
  for (int d = 0; d < D; ++d)
    s += (d ? ", " : "") + num(v[d]);
  return s + "]";
}

// Number of lattice sites of pitch dx in a length L (a length within 1e-9 of a whole number of
// spacings counts as that number).
long lattice_count(double length, double dx) {
  const double n = length / dx;
  const double r = std::round(n);
  return std::abs(n - r) < 1e-9 * std::max(1.0, r) ? static_cast<long>(r)
                                                   : static_cast<long>(std::floor(n));
}

template <int D>
void fill_set(ParticleSet<D>& set, const Json& cfg, const std::string& ptr, const Scene<D>& sc) {
  std::vector<Vec<D>> x, v;
  const Json& s = cfg.at(Json::json_pointer(ptr));
  const double dx = sc.spacing;
  auto check_inside = [&](const Vec<D>& p, const std::string& where) {
    for (int d = 0; d < D; ++d)
      if (p[d] < sc.domain_lo[d] - 1e-12 || p[d] > sc.domain_hi[d] + 1e-12)
        throw ConfigError(
            where + "/" + std::to_string(d),
            "lies outside the domain " + format<D>(sc.domain_lo) + " - " + format<D>(sc.domain_hi));
  };
  for (std::size_t b = 0; b < s["blocks"].size(); ++b) {
    const std::string bp = ptr + "/blocks/" + std::to_string(b);
    const Vec<D> lo = vec_at<D>(cfg, bp + "/min"), hi = vec_at<D>(cfg, bp + "/max");
    const Vec<D> vel = vec_at<D>(cfg, bp + "/velocity");
    std::array<long, D> n;
    long total = 1;
    for (int d = 0; d < D; ++d) {
      if (!(hi[d] > lo[d]))
        throw ConfigError(bp + "/max/" + std::to_string(d),
                          "must be greater than min (" + num(lo[d]) + ")");
      n[d] = lattice_count(hi[d] - lo[d], dx);
      if (n[d] < 1)
        throw ConfigError(bp + "/max/" + std::to_string(d),
                          "block is thinner than one spacing (" + num(dx) + " m)");
      total *= n[d];
    }
    check_inside(lo, bp + "/min");
    check_inside(hi, bp + "/max");
    if (total > 200'000'000)
      throw ConfigError(bp, "block holds " + std::to_string(total) + " particles; raise /spacing");
    std::array<long, D> i{};
    for (long k = 0; k < total; ++k) {
      long rem = k;
      for (int d = 0; d < D; ++d)
        i[d] = rem % n[d], rem /= n[d];
      Vec<D> p;
      for (int d = 0; d < D; ++d)
        p[d] = lo[d] + (static_cast<double>(i[d]) + 0.5) * dx;
      x.push_back(p);
      v.push_back(vel);
    }
  }
  for (std::size_t k = 0; k < s["points"].size(); ++k) {
    const std::string pp = ptr + "/points/" + std::to_string(k);
    x.push_back(vec_at<D>(cfg, pp + "/position"));
    v.push_back(vec_at<D>(cfg, pp + "/velocity"));
    check_inside(x.back(), pp + "/position");
  }
  if (x.empty()) throw ConfigError(ptr, "set has no particles: give /blocks or /points");

  const double rho = s["density"].get<double>();
  set.resize(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    set.position()[k] = x[k];
    set.velocity()[k] = v[k];
    set.acceleration()[k].setZero();
    set.mass()[k] = rho * std::pow(dx, D);  // a particle stands for its dx^D cell
    set.density()[k] = rho;
    set.id()[k] = static_cast<Id>(k);
  }
}

}  // namespace

Json scene_schema(int dim, const Registry& registry) {
  using schema::Property;
  Json gravity = schema::vector(dim, {.doc = "gravitational acceleration", .unit = "m/s^2"});
  gravity["default"] = dim == 2 ? Json::array({0.0, -9.81}) : Json::array({0.0, 0.0, -9.81});

  std::vector<Property> sets;
  for (const auto& s : set_names())
    sets.push_back({s.name, set_schema(dim, s.doc)});

  return schema::object(
      "a UPM scene",
      {
          {"notes", schema::string("free text: assumptions, sources")},
          {"dimension", schema::integer({.doc = "2 or 3", .def = 2, .min = 2, .max = 3})},
          {"spacing",
           schema::number({.doc = "initial particle spacing dx", .unit = "m", .gt = 0.0}), true},
          {"h_over_dx", schema::number({.doc = "smoothing length over spacing, h / dx",
                                        .def = 1.3,
                                        .min = 1.0,
                                        .max = 3.0})},
          {"gravity", gravity},
          {"domain",
           schema::object("the box particles must stay in (leaving it stops the run)",
                          {{"min", point(dim, "lower corner"), true},
                           {"max", point(dim, "upper corner"), true}}),
           true},
          {"time",
           schema::object(
               "time control",
               {{"end", schema::number({.doc = "simulated end time", .unit = "s", .min = 0.0}),
                 true},
                {"cfl", schema::number({.doc = "factor on every module's time-step limit",
                                        .def = 0.2,
                                        .max = 1.0,
                                        .gt = 0.0})},
                {"dt_max",
                 schema::number(
                     {.doc = "largest time step", .unit = "s", .def = 1e-3, .gt = 0.0})}}),
           true},
          {"output",
           schema::object(
               "output control",
               {{"interval",
                 schema::number({.doc = "simulated time between frames", .unit = "s", .gt = 0.0}),
                 true}}),
           true},
          {"neighbours",
           schema::object(
               "neighbour search",
               {{"reorder_interval",
                 schema::integer(
                     {.doc = "steps between memory reorders by cell", .def = 25, .min = 1})}},
               true)},
          {"sets", schema::object("particle sets, by fixed name", sets), true},
          {"modules", modules_schema(dim, registry)},
      });
}

template <int D>
void Scene<D>::rebuild_neighbours() {
  if (binned.size() != sets.size()) binned.resize(sets.size());
  const bool reorder = step % reorder_interval == 0;
  for (std::size_t k = 0; k < sets.size(); ++k) {
    ParticleSet<D>& s = *sets[k];
    auto& b = binned[k];
    if (!s.moving() && binned_once_) continue;
    try {
      grid.bin(s.position(), s.id(), b);
    } catch (RunError& e) {
      e.set = s.name();
      throw;
    }
    if (reorder || !binned_once_) {
      s.reorder(b.sorted);
      std::vector<std::uint32_t> cell(b.cell.size());
      for (std::size_t i = 0; i < cell.size(); ++i)
        cell[i] = b.cell[b.sorted[i]];
      b.cell.swap(cell);
      std::iota(b.sorted.begin(), b.sorted.end(), Index{0});
    }
  }
  binned_once_ = true;
}

template <int D>
std::unique_ptr<Scene<D>> build_scene(const Json& cfg, const Registry& registry) {
  auto sc = std::make_unique<Scene<D>>();
  sc->config = cfg;
  sc->spacing = number_at(cfg, "/spacing");
  sc->h = sc->spacing * number_at(cfg, "/h_over_dx");
  sc->gravity = vec_at<D>(cfg, "/gravity");
  sc->domain_lo = vec_at<D>(cfg, "/domain/min");
  sc->domain_hi = vec_at<D>(cfg, "/domain/max");
  sc->cfl = number_at(cfg, "/time/cfl");
  sc->dt_max = number_at(cfg, "/time/dt_max");
  sc->end_time = number_at(cfg, "/time/end");
  sc->output_interval = number_at(cfg, "/output/interval");
  sc->reorder_interval = cfg.at(Json::json_pointer("/neighbours/reorder_interval")).get<int>();
  for (int d = 0; d < D; ++d)
    if (!(sc->domain_hi[d] > sc->domain_lo[d]))
      throw ConfigError("/domain/max/" + std::to_string(d),
                        "must be greater than /domain/min/" + std::to_string(d));

  for (const auto& s : set_names()) {
    if (!cfg["sets"].contains(s.name)) continue;
    sc->sets.push_back(std::make_unique<ParticleSet<D>>(s.name, s.kind));
    fill_set<D>(*sc->sets.back(), cfg, std::string("/sets/") + s.name, *sc);
  }
  if (sc->sets.empty()) throw ConfigError("/sets", "the scene defines no particle set");

  for (const auto& [family, models] : cfg["modules"].items()) {
    if (models.size() > 1)
      throw ConfigError("/modules/" + family,
                        "enable at most one model of family '" + family + "'");
    for (const auto& [model, params] : models.items()) {
      const std::string key = family + "/" + model;
      for (const auto& info : registry)
        if (info.key == key) {
          if constexpr (D == 2)
            sc->modules.push_back(info.make2(params, cfg));
          else
            sc->modules.push_back(info.make3(params, cfg));
        }
    }
  }

  double radius = 2.0 * sc->h;
  for (const auto& m : sc->modules)
    radius = std::max(radius, m->interaction_radius());
  sc->grid.setup(sc->domain_lo, sc->domain_hi, radius);
  if (sc->grid.cell_count() > 400'000'000)
    throw ConfigError("/domain", "the domain holds " + std::to_string(sc->grid.cell_count()) +
                                     " neighbour cells; shrink it to what the physics needs");
  for (auto& m : sc->modules)
    m->setup(*sc);
  return sc;
}

template class Scene<2>;
template class Scene<3>;
template std::unique_ptr<Scene<2>> build_scene<2>(const Json&, const Registry&);
template std::unique_ptr<Scene<3>> build_scene<3>(const Json&, const Registry&);

}  // namespace upm
