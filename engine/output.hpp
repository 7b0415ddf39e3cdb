// Output: VTU frames written by VTK's XML writer (binary, appended, zero-copy from a snapshot),
// one .pvd series per particle set rewritten atomically after every frame, so a run that dies
// leaves a valid series. A frame is a snapshot copied right after the step; the files are written
// by a background thread, off the step loop's critical path (at most one frame in flight).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/particles.hpp"

namespace upm {

// One set at one time, copied out of the particle arrays. Points have 3 components (z = 0 in 2D),
// vector fields too, so ParaView's glyph and calculator filters work unchanged.
struct SetSnapshot {
  std::string set;
  double time = 0;
  std::size_t n = 0;
  std::vector<double> points;
  struct Array {
    std::string name;
    int components;
    std::vector<double> values;
  };
  std::vector<Array> arrays;
  std::vector<long long> ids;  // vtkTypeInt64
};

template <int D>
SetSnapshot snapshot(const ParticleSet<D>& set, double time);

// Writes `path` atomically (a temporary name in the same directory, then rename).
void write_text_atomic(const std::string& path, const std::string& text);
void write_vtu(const SetSnapshot& s, const std::string& path);

// The .pvd series of every set of a run.
class SeriesWriter {
 public:
  // Creates the set folders; frames already there are left alone (a fresh run refuses a directory
  // with an earlier run's files before it gets here: earlier_run_files).
  SeriesWriter(std::string out_dir, const std::vector<std::string>& sets);
  // The (time, file) entries of set k, and restoring them when a run resumes.
  nlohmann::ordered_json entries(std::size_t k) const;
  void set_entries(std::size_t k, const nlohmann::ordered_json& e, int frames);
  // Writes frame `index` of every set, then rewrites each set's .pvd.
  void write(const std::vector<SetSnapshot>& frame, int index);
  int frames() const { return frames_; }

 private:
  std::string dir_;
  std::vector<std::string> sets_;
  std::vector<std::vector<std::pair<double, std::string>>> entries_;
  int frames_ = 0;
};

// What a run writes into its output directory, found there: the top level's `summary.json`,
// `resolved_config.json`, `*.pvd` series and the probes' and bodies' CSVs (`wave_gauges.csv`,
// `runup.csv`, `*_trajectory.csv`, `*_centroid.csv`), the `checkpoints/` and `at_failure/` folders,
// and each folder S holding frames `S_NNNNNN.vtu`. Paths relative to `dir`, sorted; empty when
// `dir` does not exist. Anything else in the directory is the user's and is never touched.
std::vector<std::string> earlier_run_files(const std::string& dir);

// Removes what earlier_run_files finds (the frames inside a frame folder, then the folder if it is
// left empty; the checkpoints/ and at_failure/ folders whole). Throws IoError naming a file it
// cannot remove.
void remove_earlier_run(const std::string& dir);

// Runs jobs on one background thread, one at a time. submit() waits while a job is in flight; the
// first exception a job throws is rethrown by the next submit() or by finish().
class BackgroundWriter {
 public:
  BackgroundWriter();
  ~BackgroundWriter();
  void submit(std::function<void()> job);
  void finish();

 private:
  void loop();
  std::mutex m_;
  std::condition_variable cv_;
  std::function<void()> job_;
  bool busy_ = false, stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace upm
