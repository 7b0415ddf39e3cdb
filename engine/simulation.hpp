// The time loop: builds the step graph once, fires it every step, chooses dt from the limits the
// modules report, writes frames, progress, resolved_config.json and summary.json.
#pragma once

#include <atomic>
#include <cmath>
#include <functional>
#include <iosfwd>
#include <map>
#include <memory>
#include <string>

#include "engine/checkpoint.hpp"
#include "engine/integrator.hpp"
#include "engine/scene.hpp"
#include "engine/step_graph.hpp"

namespace upm {

struct RunOptions {
  std::string out_dir;          // created by the run; "" writes nothing (tests)
  std::string config_path;      // for the summary
  std::ostream* log = nullptr;  // progress and log lines; nullptr: silent
  bool progress_tty = false;    // redraw one progress line instead of printing log lines
  const std::atomic<int>* stop_signal = nullptr;  // non-zero: finish the step and stop cleanly
  long long max_steps = 0;                        // > 0: stop after this many steps (benchmarks)
  bool sequential_nodes = false;  // run a level's nodes one after another (benchmarks)
  // A fresh run into a directory that holds an earlier run's files (earlier_run_files) removes
  // them first with overwrite, and stops with a UsageError without.
  bool overwrite = false;
};

struct RunReport {
  schema::Json summary;
  int signal = 0;  // the signal that stopped the run, 0 if it ran to the end
};

template <int D>
class Simulation {
 public:
  Simulation(std::unique_ptr<Scene<D>> scene, RunOptions options);
  ~Simulation();
  // Continues from a checkpoint: call before run().
  void restore(const CheckpointData& data);
  // Runs to /time/end (or to a stop signal). Throws RunError (with step and time filled in) or
  // IoError; frames written before the failure stay a valid series.
  RunReport run();

  Scene<D>& scene() { return *scene_; }
  const StepGraph& graph() const { return graph_; }
  // Called after the evaluation at t = 0 and after every step, with the scene at a synchronous
  // time level (for probes and tests; must not modify the scene).
  std::function<void(const Scene<D>&)> after_step;

 private:
  void build_graph();
  double choose_dt(double next_stop, std::string& binding);
  schema::Json budget() const;
  void write_frame(int index);
  void progress(double wall, bool final);

  schema::Json loop_state() const;
  schema::Json rigid_state() const;
  void load_rigid_state(const schema::Json& j);
  void record_trajectories();
  void write_module_files();
  void write_checkpoint();

  // The time loop's state (carried by checkpoints).
  struct LoopState {
    int frame = 0;
    long long k_out = 1, k_checkpoint = 1;
    double last_frame_time = -1, dt_lo = INFINITY, dt_hi = 0, wall_before = 0;
    std::map<std::string, long long> bindings;
    schema::Json start_budget;
    schema::Json trajectories = schema::Json::object();
  } st_;
  bool resumed_ = false;
  schema::Json restored_series_;
  // Names this run in its checkpoints and summary.json: --resume continues only the run that its
  // checkpoints belong to. Drawn at a fresh start, carried through resumes.
  std::string run_id_;

  std::unique_ptr<Scene<D>> scene_;
  RunOptions opt_;
  StepGraph graph_;
  LeapfrogKDK<D> integrator_;
  std::atomic<bool> first_evaluation_{true};  // read by graph nodes on worker threads
  // The output directory's lock, held for the run; declared before out_ so that it is released
  // after the frame writer has finished.
  struct RunLock;
  std::unique_ptr<RunLock> lock_;
  struct Output;
  std::unique_ptr<Output> out_;
  double last_progress_ = -1e9;
  std::string binding_;
};

// Checks that `dir` exists and is writable, or can be created, and (for a fresh run, without
// overwrite) that it holds no earlier run's files; creates and removes nothing. Throws UsageError.
void check_output_dir(const std::string& dir, bool overwrite);

// Builds the scene for the config's dimension and runs it.
RunReport run_config(const schema::Json& resolved, const Registry& registry,
                     const RunOptions& options);

}  // namespace upm
