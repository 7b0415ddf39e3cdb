// The time step as a oneTBB flow graph, built once per run and fired once per step.
//
// Nodes sit on levels; every node of a level precedes every node of the next non-empty level:
//   integrator drift -> neighbour rebuild -> pre-pass nodes -> physics nodes (concurrent)
//   -> integrator kick (the join)
// Nodes on one level run concurrently and must not write the same field: build() checks the
// declared writes and refuses a conflict. Each node parallelises inside with parallel_for.
// A body that throws stops the step: the remaining nodes are skipped and fire() rethrows the first
// exception, so no node runs on a half-computed state.
#pragma once

#include <oneapi/tbb/flow_graph.h>

#include <atomic>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace upm {

enum class GraphLevel : int {
  Drift = 0,
  Neighbours = 1,
  PrePass = 2,
  Physics = 3,
  Kick = 4,
  Solve = 5  // implicit velocity solves after the kick (the Darcy drag)
};

class StepGraph {
 public:
  struct NodeTiming {
    std::string name;
    double seconds = 0;
    long long calls = 0;
  };

  // writes: "set/field" names the body writes.
  void add(const std::string& name, GraphLevel level, std::function<void()> body,
           std::vector<std::string> writes = {});
  // Connects the nodes. Throws std::logic_error if two nodes on one level write the same field.
  // sequential: the nodes of a level run one after another in the order added (for measuring
  // what running them concurrently gains; results are the same, since they write disjoint fields).
  void build(bool sequential = false);
  // Runs every node once and waits; rethrows the first exception a node threw.
  void fire();

  bool built() const { return built_; }
  long long fire_count() const { return fires_; }
  std::vector<NodeTiming> timings() const;
  // Node names in level order (for logs and tests).
  std::vector<std::string> node_names() const;
  // Edges "from -> to" (for tests and docs).
  std::vector<std::string> edges() const { return edges_; }

 private:
  struct Node {
    std::string name;
    GraphLevel level;
    std::function<void()> body;
    std::vector<std::string> writes;
    double seconds = 0;
    long long calls = 0;
    std::unique_ptr<tbb::flow::continue_node<tbb::flow::continue_msg>> node;
  };
  tbb::flow::graph graph_;
  std::unique_ptr<tbb::flow::broadcast_node<tbb::flow::continue_msg>> start_;
  std::vector<std::unique_ptr<Node>> nodes_;
  std::vector<std::string> edges_;
  bool built_ = false;
  long long fires_ = 0;
  std::atomic<bool> failed_{false};
  std::exception_ptr error_;
  std::mutex error_mutex_;
};

}  // namespace upm
