#include "engine/scene.hpp"

#include <cmath>
#include <map>
#include <numeric>
#include <sstream>

#include "engine/errors.hpp"
#include "engine/geometry.hpp"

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

double set_spacing(const Json& cfg, const std::string& set) {
  const Json& s = cfg.at("sets").at(set);
  return s.contains("spacing") ? s["spacing"].get<double>() : cfg.at("spacing").get<double>();
}

namespace {

Json point(int dim, const std::string& doc, const std::string& unit = "m") {
  return schema::vector(dim, {.doc = doc, .unit = unit});
}

Json set_schema(int dim, const SetName& set) {
  using schema::Property;
  Json velocity = schema::vector(dim, {.doc = "initial velocity", .unit = "m/s", .def = 0.0});
  Json block = schema::object(
      "a box filled with particles on a lattice of pitch /spacing (a solid set's own spacing "
      "where it has one), the first half a spacing in from min",
      {{"min", point(dim, "lower corner"), true},
       {"max", point(dim, "upper corner"), true},
       {"velocity", velocity}});
  Json single = schema::object(
      "one particle", {{"position", point(dim, "position"), true}, {"velocity", velocity}});
  std::vector<Property> props = {
      {"notes", schema::string("free text")},
      {"density", schema::number({.doc = "material density", .unit = "kg/m^3", .gt = 0.0}), true},
      {"blocks", schema::array(block, "boxes filled with particles")},
      {"points", schema::array(single, "single particles")}};
  if (set.kind != SetKind::Wall)
    props.push_back(
        {"polygons",
         schema::array(
             schema::object(
                 "2D only: a polygon filled with particles on a lattice of pitch /spacing (a "
                 "solid set's own spacing where it has one) aligned with its first edge (rows "
                 "parallel to it, the first half a spacing inside it), "
                 "e.g. a slide layer on a slope",
                 {{"points", schema::array(point(dim, "vertex"), "vertices, in order", 3), true},
                  {"velocity", velocity}}),
             "polygons filled with particles (2D)")});
  if (set.kind == SetKind::Solid)
    props.push_back(
        {"spacing",
         schema::number({.doc = "the lattice pitch of this set's particles, their diameter as "
                                "DEM grains (default /spacing): grains coarser than the water's "
                                "spacing, so that the water can be refined with the grains' "
                                "size kept (a 2D grain is its spacing x spacing cell)",
                         .unit = "m",
                         .gt = 0.0})});
  if (set.kind == SetKind::Solid)
    props.push_back(
        {"rigid", schema::object("the whole set moves as one rigid body (a clump)",
                                 {{"translation", schema::string("allowed translation", "free",
                                                                 {"free", "vertical", "none"})},
                                  {"rotation", schema::boolean("may rotate", true)}})});
  if (set.kind == SetKind::Wall) {
    props.push_back({"layers", schema::integer({.doc = "wall thickness in particle layers (must "
                                                       "cover the kernel support)",
                                                .def = 3,
                                                .min = 1,
                                                .max = 20})});
    Json tank = schema::object(
        "a box whose walls hug its outside, `layers` deep; the lattice is anchored at min so a "
        "fluid block starting at min fits it",
        {{"min", point(dim, "inner lower corner"), true},
         {"max", point(dim, "inner upper corner"), true},
         {"open_top", schema::boolean("no lid (the last axis is vertical)", true)}});
    Json polyline = schema::object(
        "2D only: a wall along a polyline, `layers` deep on its solid side; particles of other "
        "sets closer than half a spacing to it or on its solid side are removed",
        {{"points", schema::array(point(dim, "vertex"), "vertices, in order", 2), true},
         {"solid_side", schema::string("side of the solid, seen along the polyline", "right",
                                       {"right", "left"})}});
    props.push_back({"tanks", schema::array(tank, "open or closed boxes of wall particles")});
    props.push_back({"polylines", schema::array(polyline, "2D wall polylines")});
  }
  return schema::object(set.doc, props);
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
  if (!(n < 1e12)) return 1'000'000'000'000;  // (the callers refuse such a lattice)
  const double r = std::round(n);
  return std::abs(n - r) < 1e-9 * std::max(1.0, r) ? static_cast<long>(r)
                                                   : static_cast<long>(std::floor(n));
}

// The lattice of a box given at `bp` (min, max): its corners and the number of sites per axis.
// Refuses an inverted box, and with `need_one` a box thinner than one spacing.
template <int D>
std::array<long, D> box_lattice(const Json& cfg, const std::string& bp, double dx, bool need_one,
                                Vec<D>& lo, Vec<D>& hi) {
  lo = vec_at<D>(cfg, bp + "/min");
  hi = vec_at<D>(cfg, bp + "/max");
  std::array<long, D> n;
  for (int d = 0; d < D; ++d) {
    if (!(hi[d] > lo[d]))
      throw ConfigError(bp + "/max/" + std::to_string(d),
                        "must be greater than min (" + num(lo[d]) + ")");
    n[d] = lattice_count(hi[d] - lo[d], dx);
    if (need_one && n[d] < 1)
      throw ConfigError(bp + "/max/" + std::to_string(d),
                        "thinner than one spacing (" + num(dx) + " m)");
  }
  return n;
}

// Lattice sites of one block.
template <int D>
void block_sites(const Json& cfg, const std::string& bp, double dx, std::vector<Vec<D>>& x,
                 std::vector<Vec<D>>& v) {
  Vec<D> lo, hi;
  const std::array<long, D> n = box_lattice<D>(cfg, bp, dx, true, lo, hi);
  const Vec<D> vel = cfg.at(Json::json_pointer(bp)).contains("velocity")
                         ? vec_at<D>(cfg, bp + "/velocity")
                         : Vec<D>::Zero();
  long total = 1;
  double volume = 1;  // (in double: the product of huge counts overflows a long)
  for (int d = 0; d < D; ++d)
    total *= n[d], volume *= static_cast<double>(n[d]);
  if (volume > 2e8)
    throw ConfigError(bp,
                      "holds " + std::to_string(total) +
                          " particles; raise /spacing (a solid set: its own /sets/NAME/spacing)");
  for (long k = 0; k < total; ++k) {
    long rem = k;
    Vec<D> p;
    for (int d = 0; d < D; ++d) {
      p[d] = lo[d] + (static_cast<double>(rem % n[d]) + 0.5) * dx;
      rem /= n[d];
    }
    x.push_back(p);
    v.push_back(vel);
  }
}

// Wall sites of a tank: the lattice anchored at min, `layers` deep outside the inner box.
template <int D>
void tank_sites(const Json& cfg, const std::string& tp, double dx, int layers,
                std::vector<Vec<D>>& x) {
  Vec<D> lo, hi;
  const std::array<long, D> n = box_lattice<D>(cfg, tp, dx, false, lo, hi);
  const bool open_top = cfg.at(Json::json_pointer(tp + "/open_top")).get<bool>();
  std::array<long, D> count;
  long total = 1;
  double volume = 1;  // (in double: the product of huge counts overflows a long)
  for (int d = 0; d < D; ++d) {
    count[d] = n[d] + 2 * layers;
    total *= count[d];
    volume *= static_cast<double>(count[d]);
  }
  if (volume > 4e8)
    throw ConfigError(tp, "spans more than 400 000 000 lattice sites; raise /spacing");
  for (long k = 0; k < total; ++k) {
    long rem = k;
    bool inside = true, above = false;
    Vec<D> p;
    for (int d = 0; d < D; ++d) {
      const long i = rem % count[d] - layers;
      rem /= count[d];
      p[d] = lo[d] + (static_cast<double>(i) + 0.5) * dx;
      inside = inside && i >= 0 && i < n[d];
      if (d == D - 1) above = i >= n[d];
    }
    if (!inside && !(open_top && above)) x.push_back(p);
  }
}

// Wall sites of a polyline: lattice anchored at its first vertex, kept where 0 < depth <= layers
// spacings on the solid side (not past either end).
void polyline_sites(const Polyline& line, double dx, int layers, std::vector<Vec<2>>& x,
                    const std::string& where) {
  Vec<2> lo = line.points()[0], hi = lo;
  for (const auto& p : line.points())
    lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const double pad = (layers + 1) * dx;
  const Vec<2> o = line.points()[0];
  const long i0 = static_cast<long>(std::floor((lo.x() - pad - o.x()) / dx));
  const long i1 = static_cast<long>(std::ceil((hi.x() + pad - o.x()) / dx));
  const long j0 = static_cast<long>(std::floor((lo.y() - pad - o.y()) / dx));
  const long j1 = static_cast<long>(std::ceil((hi.y() + pad - o.y()) / dx));
  if (static_cast<double>(i1 - i0) * static_cast<double>(j1 - j0) > 4e8)
    throw ConfigError(where, "spans more than 400 000 000 lattice sites; raise /spacing");
  for (long j = j0; j <= j1; ++j)
    for (long i = i0; i <= i1; ++i) {
      const Vec<2> p(o.x() + (i + 0.5) * dx, o.y() + (j - 0.5) * dx);
      const auto c = line.closest(p);
      if (!c.beyond_end && c.depth > 1e-9 * dx && c.depth <= layers * dx * (1 + 1e-9))
        x.push_back(p);
    }
}

// Sites of a polygon: a lattice of pitch dx aligned with its first edge (p0 -> p1), rows half a
// spacing inside it, kept when inside the polygon (crossing rule; sites on an edge are out).
void polygon_sites(const std::vector<Vec<2>>& poly, double dx, std::vector<Vec<2>>& x,
                   const std::string& where) {
  const std::size_t n = poly.size();
  double area2 = 0;
  for (std::size_t k = 0; k < n; ++k)
    area2 += poly[k].x() * poly[(k + 1) % n].y() - poly[(k + 1) % n].x() * poly[k].y();
  const Vec<2> u = (poly[1] - poly[0]).normalized();
  const Vec<2> w = area2 > 0 ? Vec<2>(-u.y(), u.x()) : Vec<2>(u.y(), -u.x());  // into it
  double a0 = 0, a1 = 0, b1 = 0;
  for (const auto& p : poly) {
    const Vec<2> r = p - poly[0];
    a0 = std::min(a0, r.dot(u)), a1 = std::max(a1, r.dot(u)), b1 = std::max(b1, r.dot(w));
  }
  auto inside = [&](const Vec<2>& q) {
    bool in = false;
    for (std::size_t k = 0; k < n; ++k) {
      const Vec<2>& a = poly[k];
      const Vec<2>& b = poly[(k + 1) % n];
      const Vec<2> ab = b - a;
      const double t = std::clamp((q - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      if ((q - (a + t * ab)).norm() < 1e-9 * dx) return false;  // on an edge
      if ((a.y() > q.y()) != (b.y() > q.y()) && q.x() < a.x() + (q.y() - a.y()) * ab.x() / ab.y())
        in = !in;
    }
    return in;
  };
  if ((a1 - a0) / dx * (b1 / dx) > 2e8)
    throw ConfigError(where,
                      "spans more than 200 000 000 lattice sites; raise /spacing (a solid set: its "
                      "own /sets/NAME/spacing)");
  const long i0 = static_cast<long>(std::floor(a0 / dx)) - 1;
  const long i1 = static_cast<long>(std::ceil(a1 / dx)) + 1;
  const long j1 = static_cast<long>(std::ceil(b1 / dx)) + 1;
  for (long j = 0; j <= j1; ++j)
    for (long i = i0; i <= i1; ++i) {
      const Vec<2> q = poly[0] + (i + 0.5) * dx * u + (j + 0.5) * dx * w;
      if (inside(q)) x.push_back(q);
    }
}

template <int D>
void check_inside(const Scene<D>& sc, const Vec<D>& p, const std::string& where) {
  for (int d = 0; d < D; ++d)
    if (p[d] < sc.domain_lo[d] - 1e-12 || p[d] > sc.domain_hi[d] + 1e-12)
      throw ConfigError(where, "particles at " + format<D>(p) + " lie outside the domain " +
                                   format<D>(sc.domain_lo) + " - " + format<D>(sc.domain_hi));
}

template <int D>
void fill_set(ParticleSet<D>& set, const Json& cfg, const std::string& ptr, Scene<D>& sc,
              const std::vector<Polyline>& polylines, const ParticleSet<D>* walls) {
  std::vector<Vec<D>> x, v;
  const Json& s = cfg.at(Json::json_pointer(ptr));
  const double dx = set_spacing(cfg, set.name());
  for (std::size_t b = 0; b < s["blocks"].size(); ++b) {
    const std::string bp = ptr + "/blocks/" + std::to_string(b);
    const std::size_t first = x.size();
    block_sites<D>(cfg, bp, dx, x, v);
    for (std::size_t k = first; k < x.size(); ++k) {
      for (int d = 0; d < D; ++d)  // name the corner that sticks out
        if (x[k][d] < sc.domain_lo[d] || x[k][d] > sc.domain_hi[d])
          check_inside<D>(sc, vec_at<D>(cfg, bp + (x[k][d] < sc.domain_lo[d] ? "/min" : "/max")),
                          bp + (x[k][d] < sc.domain_lo[d] ? "/min/" : "/max/") + std::to_string(d));
    }
  }
  for (std::size_t k = 0; k < s["points"].size(); ++k) {
    const std::string pp = ptr + "/points/" + std::to_string(k);
    x.push_back(vec_at<D>(cfg, pp + "/position"));
    v.push_back(vec_at<D>(cfg, pp + "/velocity"));
    for (int d = 0; d < D; ++d)
      if (x.back()[d] < sc.domain_lo[d] || x.back()[d] > sc.domain_hi[d])
        check_inside<D>(sc, x.back(), pp + "/position/" + std::to_string(d));
  }
  if (s.contains("polygons"))
    for (std::size_t k = 0; k < s["polygons"].size(); ++k) {
      const std::string pp = ptr + "/polygons/" + std::to_string(k);
      if constexpr (D == 2) {
        std::vector<Vec<2>> poly;
        for (const auto& q : s["polygons"][k]["points"])
          poly.emplace_back(q[0].get<double>(), q[1].get<double>());
        if ((poly[1] - poly[0]).norm() < 1e-9 * dx)
          throw ConfigError(pp + "/points/1",
                            "repeats the first vertex (the lattice follows "
                            "the first edge)");
        std::vector<Vec<2>> sites;
        polygon_sites(poly, dx, sites, pp);
        if (sites.empty()) throw ConfigError(pp, "holds no lattice site; raise its size");
        const Vec<2> vel = vec_at<2>(cfg, pp + "/velocity");
        for (const auto& q : sites) {
          check_inside<D>(sc, q, pp);
          x.push_back(q);
          v.push_back(vel);
        }
      } else {
        throw ConfigError(pp, "polygons are 2D only; use blocks in 3D");
      }
    }
  if (set.kind() == SetKind::Wall) {
    const int layers = s["layers"].get<int>();
    for (std::size_t k = 0; k < s["tanks"].size(); ++k) {
      const std::string tp = ptr + "/tanks/" + std::to_string(k);
      const std::size_t first = x.size();
      tank_sites<D>(cfg, tp, dx, layers, x);
      for (std::size_t q = first; q < x.size(); ++q)
        check_inside<D>(sc, x[q], tp);
    }
    for (std::size_t k = 0; k < s["polylines"].size(); ++k) {
      const std::string lp = ptr + "/polylines/" + std::to_string(k);
      if constexpr (D == 2) {
        std::vector<Vec<2>> sites;
        polyline_sites(polylines[k], dx, layers, sites, lp);
        for (const auto& p : sites)
          check_inside<D>(sc, p, lp);
        x.insert(x.end(), sites.begin(), sites.end());
      } else {
        throw ConfigError(lp, "polylines are 2D only; use tanks or blocks in 3D");
      }
    }
    v.resize(x.size(), Vec<D>::Zero());
  } else if (walls || !polylines.empty()) {
    // Particles of other sets do not overlap the walls: drop those on a polyline's solid side or
    // closer than half a spacing to it, and those within half a spacing of a wall particle.
    NeighbourGrid<D> grid(sc.domain_lo, sc.domain_hi, dx);
    typename NeighbourGrid<D>::Binned b;
    if (walls) grid.bin(walls->position(), walls->id(), b);
    std::size_t kept = 0;
    for (std::size_t k = 0; k < x.size(); ++k) {
      bool clash = false;
      if constexpr (D == 2)
        for (const auto& line : polylines) {
          const auto c = line.closest(x[k]);
          clash = clash || (!c.beyond_end && c.depth > -0.5 * dx * (1 - 1e-9));
        }
      if (walls && !clash)
        grid.for_each_neighbour(x[k], b, walls->position(), 0.5 * dx * (1 - 1e-9),
                                [&](Index, const Vec<D>&, double) { clash = true; });
      if (!clash) x[kept] = x[k], v[kept] = v[k], ++kept;
    }
    x.resize(kept);
    v.resize(kept);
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
    sets.push_back({s.name, set_schema(dim, s)});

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
          {"kernel",
           schema::string("smoothing kernel of every SPH sum, the fluid's and the coupling's "
                          "(support 2h): wendland_c2 by default; the paper's cubic_spline (Eq. 4) "
                          "pairs particles at h/dx = 1.3 within a second of flow "
                          "(docs/stability.md)",
                          "wendland_c2", {"cubic_spline", "wendland_c2"})},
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
                                        .gt = 0.0,
                                        .max = 1.0})},
                {"dt_max",
                 schema::number({.doc = "largest time step", .unit = "s", .def = 1e-3, .gt = 0.0})},
                {"dt", schema::number({.doc = "fixed time step (the paper's approach): every "
                                              "step takes it, shortened only to land on output "
                                              "times; /time/cfl and /time/dt_max then do not "
                                              "apply (default: adaptive)",
                                       .unit = "s",
                                       .gt = 0.0})},
                {"dt_guard",
                 schema::number({.doc = "with a fixed /time/dt, the run stops when dt exceeds "
                                        "dt_guard times a module's stability limit (the limit "
                                        "at cfl = 1; measured thresholds in docs/stability.md)",
                                 .def = 0.4,
                                 .gt = 0.0})}}),
           true},
          {"output",
           schema::object(
               "output control",
               {{"interval",
                 schema::number({.doc = "simulated time between frames", .unit = "s", .gt = 0.0}),
                 true},
                {"checkpoint_interval",
                 schema::number({.doc = "simulated time between checkpoints (default: 10 output "
                                        "intervals)",
                                 .unit = "s",
                                 .gt = 0.0})}}),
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
    // A fixed set is binned once, and reordered then. A moving set only on the reorder steps, also
    // right after a resume: its memory order is the checkpoint's, which is the order an
    // uninterrupted run has at that step, so a resumed run writes the same frames byte for byte.
    if (reorder || !s.moving()) {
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
void Scene<D>::ensure_binned(std::size_t k) {
  if (binned.size() != sets.size()) binned.resize(sets.size());
  if (binned[k].cell.size() == sets[k]->size() && !binned[k].cell_start.empty()) return;
  try {
    grid.bin(sets[k]->position(), sets[k]->id(), binned[k]);
  } catch (RunError& e) {
    e.set = sets[k]->name();
    throw;
  }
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
  sc->fixed_dt = cfg["time"].contains("dt") ? number_at(cfg, "/time/dt") : 0.0;
  sc->dt_guard = number_at(cfg, "/time/dt_guard");
  sc->end_time = number_at(cfg, "/time/end");
  sc->output_interval = number_at(cfg, "/output/interval");
  sc->checkpoint_interval = cfg["output"].contains("checkpoint_interval")
                                ? number_at(cfg, "/output/checkpoint_interval")
                                : 10.0 * sc->output_interval;
  sc->reorder_interval = cfg.at(Json::json_pointer("/neighbours/reorder_interval")).get<int>();
  for (int d = 0; d < D; ++d)
    if (!(sc->domain_hi[d] > sc->domain_lo[d]))
      throw ConfigError("/domain/max/" + std::to_string(d),
                        "must be greater than /domain/min/" + std::to_string(d));

  // Walls first: the other sets are clipped against them.
  std::vector<Polyline> polylines;
  std::unique_ptr<ParticleSet<D>> walls;
  if (cfg["sets"].contains("walls")) {
    if constexpr (D == 2)
      for (std::size_t k = 0; k < cfg["sets"]["walls"]["polylines"].size(); ++k) {
        const Json& pl = cfg["sets"]["walls"]["polylines"][k];
        std::vector<Vec<2>> pts;
        for (const auto& p : pl["points"]) {
          pts.emplace_back(p[0].get<double>(), p[1].get<double>());
          if (pts.size() > 1 && (pts.back() - pts[pts.size() - 2]).norm() < 1e-9 * sc->spacing)
            throw ConfigError("/sets/walls/polylines/" + std::to_string(k) + "/points/" +
                                  std::to_string(pts.size() - 1),
                              "repeats the previous vertex (a segment of zero length)");
        }
        polylines.emplace_back(pts, pl["solid_side"] == "right");
      }
    walls = std::make_unique<ParticleSet<D>>("walls", SetKind::Wall);
    fill_set<D>(*walls, cfg, "/sets/walls", *sc, polylines, nullptr);
  }
  for (const auto& s : set_names()) {
    if (!cfg["sets"].contains(s.name)) continue;
    if (s.kind == SetKind::Wall) {
      sc->sets.push_back(std::move(walls));
      continue;
    }
    sc->sets.push_back(std::make_unique<ParticleSet<D>>(s.name, s.kind));
    if (cfg["sets"][s.name].contains("rigid")) {
      const Json& rb = cfg["sets"][s.name]["rigid"];
      RigidBody<D>& body = sc->sets.back()->rigid;
      body.enabled = true;
      const std::string tr = rb["translation"].get<std::string>();
      for (int d = 0; d < D; ++d)
        body.translate[d] = tr == "free" || (tr == "vertical" && d == D - 1);
      body.rotate = rb["rotation"].get<bool>();
      body.offset = &sc->sets.back()->template add<Vec<D>>("body_offset", false);
    }
    const ParticleSet<D>* w = nullptr;
    for (const auto& t : sc->sets)
      w = t->kind() == SetKind::Wall ? t.get() : w;
    fill_set<D>(*sc->sets.back(), cfg, std::string("/sets/") + s.name, *sc, polylines,
                walls ? walls.get() : w);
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
