// Helpers shared by the tests: temporary directories, running the engine binary, a test-only
// interaction module.
#pragma once

#include <gtest/gtest.h>
#include <oneapi/tbb/parallel_for.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "engine/config.hpp"
#include "engine/errors.hpp"
#include "engine/scene.hpp"
#include "modules/registry.hpp"

namespace upm::test {

namespace fs = std::filesystem;

// A fresh, empty directory under the system temp dir, removed on destruction.
class TempDir {
 public:
  TempDir() {
    static std::mt19937_64 rng(std::random_device{}());
    path_ = fs::temp_directory_path() / ("upm_test_" + std::to_string(rng()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  std::string str(const std::string& sub = "") const { return (path_ / sub).string(); }

 private:
  fs::path path_;
};

inline std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_file(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

struct Result {
  int code;
  std::string output;  // stdout and stderr together
};

// Runs the engine binary with `args` (a shell-quoted string).
inline Result run_engine(const std::string& args) {
  const std::string cmd = std::string(UPM_ENGINE_EXE) + " " + args + " 2>&1";
  Result r{-1, ""};
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0)
    r.output.append(buf.data(), n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

// Removes a key from an object (or an element from an array) by rebuilding it: nlohmann-json
// 3.11's erase on ordered_json leaves the moved elements' children pointing at their old parents,
// which its JSON_DIAGNOSTICS invariant check (Debug builds, the ASan run) reports.
inline void erase_key(schema::Json& j, const std::string& key) {
  schema::Json rebuilt = schema::Json::object();
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != key) rebuilt[it.key()] = *it;
  j = std::move(rebuilt);
}
inline void erase_index(schema::Json& j, std::size_t index) {
  schema::Json rebuilt = schema::Json::array();
  for (std::size_t k = 0; k < j.size(); ++k)
    if (k != index) rebuilt.push_back(j[k]);
  j = std::move(rebuilt);
}

inline schema::Json load_shipped(const std::string& name) {
  return load_config_file(std::string(UPM_CONFIG_DIR) + "/" + name);
}

// A soft pair repulsion between fluid particles, a_i = sum_j k (1 - r/rc) (x_i - x_j) / r, in
// gather form. Only for testing the engine (neighbour loops, determinism); not physics.
template <int D>
class SoftRepulsion final : public Module<D> {
 public:
  static schema::Json parameters(int) {
    return schema::object(
        "test-only soft repulsion",
        {{"k", schema::number({.doc = "strength", .unit = "m/s^2", .def = 50.0})}});
  }
  SoftRepulsion(const schema::Json& p, const schema::Json&) : k_(p["k"].get<double>()) {}
  std::string key() const override { return "test/soft_repulsion"; }
  double interaction_radius() const override { return rc_; }
  void setup(Scene<D>& sc) override {
    rc_ = 2.0 * sc.h;
    fluid_ = sc.find("fluid");
    acc_ = &fluid_->template add<Vec<D>>("repulsion", false);
    fluid_->acceleration_sources.push_back(acc_);
  }
  void compute(Scene<D>& sc) override {
    const auto& x = fluid_->position();
    const auto& cells = sc.cells(*fluid_);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, fluid_->size(), 256), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        Vec<D> a = Vec<D>::Zero();
        sc.grid.for_each_neighbour(x[i], cells, x, rc_, [&](Index j, const Vec<D>& dx, double r2) {
          if (j == i || r2 == 0) return;
          const double r = std::sqrt(r2);
          a += k_ * (1.0 - r / rc_) * dx / r;
        });
        (*acc_)[i] = a;
      }
    });
  }
  std::vector<std::string> writes() const override { return {"fluid/repulsion"}; }
  void dt_limits(std::vector<DtLimit>& out) const override {
    out.push_back({"test/soft_repulsion force", std::sqrt(rc_ / k_)});
  }

 private:
  double k_, rc_ = 0;
  ParticleSet<D>* fluid_ = nullptr;
  std::vector<Vec<D>>* acc_ = nullptr;
};

inline Registry registry_with_test_modules() {
  Registry r = modules::registry();
  r.push_back(make_module_info<SoftRepulsion>("test/soft_repulsion", "test-only soft repulsion"));
  return r;
}

// Rows of a reference CSV (lines starting with '#' are the source notes; the first other line is
// the header).
inline std::vector<std::vector<double>> read_reference(const std::string& name) {
  std::ifstream in(std::string(UPM_REFERENCE_DIR) + "/" + name);
  EXPECT_TRUE(in.good()) << "missing reference data " << name;
  std::vector<std::vector<double>> rows;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {  // a text cell reads as NaN
      try {
        row.push_back(std::stod(cell));
      } catch (const std::invalid_argument&) {
        row.push_back(NAN);
      }
    }
    rows.push_back(row);
  }
  return rows;
}

}  // namespace upm::test
