// The step graph: built once, fired N times, levels ordered, concurrent writes refused.
#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <mutex>

#include "engine/simulation.hpp"
#include "engine/step_graph.hpp"
#include "test_support.hpp"

namespace upm::test {
namespace {

struct Stamps {
  std::atomic<int> clock{0};
  std::mutex m;
  std::map<std::string, std::vector<std::pair<int, int>>> spans;  // name -> (enter, leave)
  std::function<void()> body(const std::string& name) {
    return [this, name] {
      const int enter = clock++;
      const int leave = clock++;
      std::lock_guard<std::mutex> lock(m);
      spans[name].emplace_back(enter, leave);
    };
  }
};

TEST(StepGraph, BuiltOnceFiredNTimesInLevelOrder) {
  StepGraph g;
  Stamps s;
  g.add("kick", GraphLevel::Kick, s.body("kick"));
  g.add("sph", GraphLevel::Physics, s.body("sph"), {"fluid/a"});
  g.add("dem", GraphLevel::Physics, s.body("dem"), {"slide/f"});
  g.add("walls", GraphLevel::PrePass, s.body("walls"), {"walls/p"});
  g.add("neighbours", GraphLevel::Neighbours, s.body("neighbours"));
  g.add("drift", GraphLevel::Drift, s.body("drift"));
  g.build();
  EXPECT_THROW(g.build(), std::logic_error);
  EXPECT_EQ(g.node_names(),
            (std::vector<std::string>{"drift", "neighbours", "walls", "sph", "dem", "kick"}));
  const int n = 25;
  for (int k = 0; k < n; ++k)
    g.fire();
  EXPECT_EQ(g.fire_count(), n);
  for (const auto& t : g.timings())
    EXPECT_EQ(t.calls, n) << t.name;
  const std::vector<std::pair<std::string, std::string>> before = {
      {"drift", "neighbours"}, {"neighbours", "walls"}, {"walls", "sph"},
      {"walls", "dem"},        {"sph", "kick"},         {"dem", "kick"}};
  for (int k = 0; k < n; ++k) {
    for (const auto& [a, b] : before)
      EXPECT_LT(s.spans[a][k].second, s.spans[b][k].first) << a << " before " << b;
    if (k > 0) {
      EXPECT_LT(s.spans["kick"][k - 1].second, s.spans["drift"][k].first);
    }
  }
}

TEST(StepGraph, RefusesConcurrentWritesOfOneField) {
  StepGraph g;
  g.add("sph", GraphLevel::Physics, [] {}, {"fluid/acceleration_sph", "fluid/drho"});
  g.add("darcy", GraphLevel::Physics, [] {}, {"fluid/drho"});
  try {
    g.build();
    FAIL();
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("fluid/drho"), std::string::npos);
  }
  StepGraph ok;  // the same field on different levels is fine
  ok.add("walls", GraphLevel::PrePass, [] {}, {"walls/pressure"});
  ok.add("sph", GraphLevel::Physics, [] {}, {"walls/pressure"});
  EXPECT_NO_THROW(ok.build());
}

TEST(StepGraph, ThrowingNodeStopsTheStepAndRethrows) {
  StepGraph g;
  int after = 0;
  bool fail = true;
  g.add("physics", GraphLevel::Physics, [&] {
    if (fail) throw RunError("test/module", 7, "boom");
  });
  g.add("kick", GraphLevel::Kick, [&] { ++after; });
  g.build();
  EXPECT_THROW(g.fire(), RunError);
  EXPECT_EQ(after, 0);  // the join did not run on a half-computed state
  fail = false;
  g.fire();  // the graph is usable again
  EXPECT_EQ(after, 1);
}

TEST(StepGraph, SimulationHoldsOnlyTheNodesTheSceneUses) {
  const Registry reg = registry_with_test_modules();
  schema::Json doc = load_shipped("ballistic.json");
  {
    Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
    const auto report = sim.run();
    EXPECT_EQ(sim.graph().node_names(),
              (std::vector<std::string>{"integrator/drift", "neighbours", "integrator/kick"}));
    // One evaluation at t = 0, then one per step.
    EXPECT_EQ(sim.graph().fire_count(), report.summary["steps"].get<long long>() + 1);
  }
  apply_override(doc, "/modules/test/soft_repulsion={\"k\":1}");
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  sim.run();
  EXPECT_EQ(sim.graph().node_names(),
            (std::vector<std::string>{"integrator/drift", "neighbours", "test/soft_repulsion",
                                      "integrator/kick"}));
}

TEST(StepGraph, SequentialModeChainsEveryNode) {
  StepGraph g;
  Stamps s;
  g.add("kick", GraphLevel::Kick, s.body("kick"));
  g.add("sph", GraphLevel::Physics, s.body("sph"), {"fluid/a"});
  g.add("dem", GraphLevel::Physics, s.body("dem"), {"slide/f"});
  g.add("drift", GraphLevel::Drift, s.body("drift"));
  g.build(true);
  EXPECT_EQ(g.edges(), (std::vector<std::string>{"start -> drift", "drift -> sph", "sph -> dem",
                                                 "dem -> kick"}));
  for (int i = 0; i < 5; ++i)
    g.fire();
  for (int i = 0; i < 5; ++i)  // dem starts after sph left, every time
    EXPECT_GT(s.spans["dem"][i].first, s.spans["sph"][i].second);
}

// Scott Russell's generator (SPH, DEM, Darcy and probe nodes on one level) run with the physics
// nodes concurrent and one after another: the same state, bit for bit.
TEST(StepGraph, SequentialNodesGiveTheSameResults) {
  auto run = [](bool sequential) {
    schema::Json doc = load_shipped("scott_russell_d0210.json");
    apply_override(doc, "/spacing=0.01");
    apply_override(doc, "/time/end=0.03");
    const Registry& reg = modules::registry();
    RunOptions opt;
    opt.sequential_nodes = sequential;
    Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), opt);
    sim.run();
    std::map<Id, Vec<2>> x;
    for (const auto& set : sim.scene().sets)
      for (std::size_t i = 0; i < set->size(); ++i)
        x[set->id()[i]] = set->position()[i];
    return x;
  };
  const auto a = run(false), b = run(true);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [id, x] : a)
    ASSERT_EQ(x, b.at(id)) << "particle " << id;
}

}  // namespace
}  // namespace upm::test
