// The whole pipeline in-process: the ballistic scene against the analytic trajectory, and results
// that do not depend on the thread count or on how often memory is reordered.
#include <gtest/gtest.h>
#include <oneapi/tbb/global_control.h>

#include <map>

#include "engine/simulation.hpp"
#include "test_support.hpp"

namespace upm::test {
namespace {

using schema::Json;

template <int D>
struct Final {
  std::map<Id, Vec<D>> x, v;
  Json summary;
};

template <int D>
Final<D> run_scene(const Json& doc, int threads, std::map<Id, Vec<D>>* initial = nullptr) {
  tbb::global_control control(tbb::global_control::max_allowed_parallelism, threads);
  const Registry reg = registry_with_test_modules();
  Simulation<D> sim(build_scene<D>(resolve_config(doc, reg), reg), {});
  auto& fluid = *sim.scene().find("fluid");
  if (initial)
    for (std::size_t i = 0; i < fluid.size(); ++i)
      (*initial)[fluid.id()[i]] = fluid.position()[i];
  Final<D> out;
  out.summary = sim.run().summary;
  for (std::size_t i = 0; i < fluid.size(); ++i) {
    out.x[fluid.id()[i]] = fluid.position()[i];
    out.v[fluid.id()[i]] = fluid.velocity()[i];
  }
  return out;
}

TEST(Ballistic, MatchesTheAnalyticTrajectory) {
  const Json doc = load_shipped("ballistic.json");
  std::map<Id, Vec<2>> x0;
  const auto f = run_scene<2>(doc, 2, &x0);
  const double t = doc["time"]["end"].get<double>();
  const Vec<2> v0(doc["sets"]["fluid"]["blocks"][0]["velocity"][0].get<double>(),
                  doc["sets"]["fluid"]["blocks"][0]["velocity"][1].get<double>());
  const Vec<2> g(doc["gravity"][0].get<double>(), doc["gravity"][1].get<double>());
  ASSERT_EQ(f.summary["simulated_time"].get<double>(), t);
  ASSERT_EQ(f.x.size(), 100u);
  for (const auto& [id, x] : f.x) {
    const Vec<2> expected = x0.at(id) + v0 * t + 0.5 * g * t * t;
    EXPECT_LT((x - expected).norm(), 1e-9) << "particle " << id;
    EXPECT_LT((f.v.at(id) - (v0 + g * t)).norm(), 1e-9) << "particle " << id;
  }
  // Free flight conserves energy: nothing is dissipated beyond round-off.
  const Json& b = f.summary["budget"];
  EXPECT_LT(std::abs(b["dissipated"].get<double>()), 1e-9 * b["start"]["total"].get<double>());
  EXPECT_EQ(b["start"]["mass"]["fluid"], b["end"]["mass"]["fluid"]);
}

// A compressed block that pushes itself apart while falling: every particle interacts.
Json interacting_scene(int dim, int reorder_interval) {
  Json doc = load_shipped("ballistic.json");
  apply_override(doc, "/h_over_dx=2.0");
  apply_override(doc, "/time/end=0.2");
  apply_override(doc, "/time/dt_max=0.002");
  apply_override(doc, "/output/interval=0.05");
  apply_override(doc, "/spacing=0.0125");
  apply_override(doc, "/modules/test/soft_repulsion/k=200");
  apply_override(doc, "/neighbours/reorder_interval=" + std::to_string(reorder_interval));
  if (dim == 3) {
    apply_override(doc, "/dimension=3");
    apply_override(doc, "/spacing=0.04");
    apply_override(doc, "/modules/test/soft_repulsion/k=20");
    apply_override(doc, "/gravity=[0,0,-9.81]");
    apply_override(doc, "/domain={\"min\":[-4,-4,-4],\"max\":[4,4,4]}");
    apply_override(doc,
                   "/sets/fluid/blocks/0={\"min\":[0,0,0],\"max\":[0.4,0.4,0.4],"
                   "\"velocity\":[1,0.5,2]}");
  }
  return doc;
}

template <int D>
void expect_identical(const Final<D>& a, const Final<D>& b) {
  ASSERT_EQ(a.x.size(), b.x.size());
  std::size_t moved = 0;
  for (const auto& [id, x] : a.x) {
    ASSERT_EQ(x, b.x.at(id)) << "particle " << id;  // bit for bit
    ASSERT_EQ(a.v.at(id), b.v.at(id)) << "particle " << id;
  }
  for (const auto& [id, v] : a.v)
    moved += v.norm() > 0;
  EXPECT_EQ(moved, a.v.size());
  EXPECT_EQ(a.summary["steps"], b.summary["steps"]);
}

TEST(Determinism, ThreadCountDoesNotChangeResults2D) {
  const Json doc = interacting_scene(2, 25);
  const auto one = run_scene<2>(doc, 1), two = run_scene<2>(doc, 2), four = run_scene<2>(doc, 4);
  expect_identical(one, two);
  expect_identical(one, four);
}

TEST(Determinism, ThreadCountDoesNotChangeResults3D) {
  const Json doc = interacting_scene(3, 25);
  expect_identical(run_scene<3>(doc, 1), run_scene<3>(doc, 2));
}

TEST(Determinism, ReorderIntervalDoesNotChangeResults) {
  expect_identical(run_scene<2>(interacting_scene(2, 1), 2),
                   run_scene<2>(interacting_scene(2, 7), 2));
}

TEST(Determinism, InteractionChangesTheTrajectory) {
  // Guard against a vacuous determinism test: with the repulsion off, positions differ.
  Json off = interacting_scene(2, 25);
  off["modules"] = Json::object();
  const auto a = run_scene<2>(interacting_scene(2, 25), 2), b = run_scene<2>(off, 2);
  double max_diff = 0;
  for (const auto& [id, x] : a.x)
    max_diff = std::max(max_diff, (x - b.x.at(id)).norm());
  EXPECT_GT(max_diff, 0.01);
}

}  // namespace
}  // namespace upm::test
