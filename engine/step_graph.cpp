#include "engine/step_graph.hpp"

#include <algorithm>
#include <chrono>
#include <map>
#include <stdexcept>

namespace upm {

void StepGraph::add(const std::string& name, GraphLevel level, std::function<void()> body,
                    std::vector<std::string> writes) {
  if (built_) throw std::logic_error("StepGraph::add after build()");
  auto n = std::make_unique<Node>();
  n->name = name;
  n->level = level;
  n->body = std::move(body);
  n->writes = std::move(writes);
  nodes_.push_back(std::move(n));
}

void StepGraph::build(bool sequential) {
  if (built_) throw std::logic_error("StepGraph::build called twice");
  std::stable_sort(nodes_.begin(), nodes_.end(),
                   [](const auto& a, const auto& b) { return a->level < b->level; });
  // No two nodes of one level may write the same field.
  for (std::size_t a = 0; a < nodes_.size(); ++a)
    for (std::size_t b = a + 1; b < nodes_.size(); ++b) {
      if (nodes_[a]->level != nodes_[b]->level) continue;
      for (const auto& w : nodes_[a]->writes)
        if (std::find(nodes_[b]->writes.begin(), nodes_[b]->writes.end(), w) !=
            nodes_[b]->writes.end())
          throw std::logic_error("step graph: concurrent nodes '" + nodes_[a]->name + "' and '" +
                                 nodes_[b]->name + "' both write '" + w + "'");
    }

  start_ = std::make_unique<tbb::flow::broadcast_node<tbb::flow::continue_msg>>(graph_);
  for (auto& n : nodes_) {
    Node* raw = n.get();
    n->node = std::make_unique<tbb::flow::continue_node<tbb::flow::continue_msg>>(
        graph_, [this, raw](const tbb::flow::continue_msg&) {
          if (failed_.load(std::memory_order_acquire)) return;
          const auto t0 = std::chrono::steady_clock::now();
          try {
            raw->body();
          } catch (...) {
            std::lock_guard<std::mutex> lock(error_mutex_);
            if (!error_) error_ = std::current_exception();
            failed_.store(true, std::memory_order_release);
          }
          raw->seconds +=
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          ++raw->calls;
        });
  }
  // Group by level and connect each level to the next non-empty one.
  std::vector<std::vector<Node*>> levels;
  for (auto& n : nodes_) {
    if (levels.empty() || levels.back().front()->level != n->level) levels.emplace_back();
    levels.back().push_back(n.get());
  }
  if (sequential) {  // one chain: each node waits for the one before it
    std::vector<std::vector<Node*>> chain;
    for (auto& level : levels)
      for (Node* n : level)
        chain.push_back({n});
    levels = std::move(chain);
  }
  for (std::size_t l = 0; l < levels.size(); ++l)
    for (Node* to : levels[l]) {
      if (l == 0) {
        tbb::flow::make_edge(*start_, *to->node);
        edges_.push_back("start -> " + to->name);
      } else {
        for (Node* from : levels[l - 1]) {
          tbb::flow::make_edge(*from->node, *to->node);
          edges_.push_back(from->name + " -> " + to->name);
        }
      }
    }
  built_ = true;
}

void StepGraph::fire() {
  if (!built_) throw std::logic_error("StepGraph::fire before build()");
  start_->try_put(tbb::flow::continue_msg());
  graph_.wait_for_all();
  ++fires_;
  if (failed_) {
    failed_ = false;
    std::exception_ptr e;
    std::swap(e, error_);
    std::rethrow_exception(e);
  }
}

std::vector<StepGraph::NodeTiming> StepGraph::timings() const {
  std::vector<NodeTiming> out;
  for (const auto& n : nodes_)
    out.push_back({n->name, n->seconds, n->calls});
  return out;
}

std::vector<std::string> StepGraph::node_names() const {
  std::vector<std::string> out;
  for (const auto& n : nodes_)
    out.push_back(n->name);
  return out;
}

}  // namespace upm
