// Typed errors of the engine. Library code throws these; only main() (apps/) turns them into exit
// codes: ConfigError and UsageError -> 2, RunError and IoError -> 1.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace upm {

// A bad command line (unknown flag, malformed --set, unwritable --out).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A bad scene: `where` is the JSON pointer of the offending value ("/time/end"), or a file path
// (with line and column for malformed JSON).
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string where, const std::string& what)
      : std::runtime_error(where + ": " + what), where_(std::move(where)) {}
  const std::string& where() const { return where_; }

 private:
  std::string where_;
};

// A failure while stepping (instability, particle leaving the domain). Carries the step, the
// simulated time, the module that detected it and the particle's id (-1 if none).
class RunError : public std::runtime_error {
 public:
  RunError(std::string module, std::int64_t particle_id, const std::string& what)
      : std::runtime_error(what), module_(std::move(module)), particle_(particle_id) {}
  const std::string& module() const { return module_; }
  std::int64_t particle() const { return particle_; }
  // Filled in by the time loop, which knows where the step was.
  std::int64_t step = -1;
  double time = 0.0;
  std::string set;

 private:
  std::string module_;
  std::int64_t particle_;
};

// A file could not be written or read during the run.
class IoError : public std::runtime_error {
 public:
  IoError(std::string path, const std::string& what)
      : std::runtime_error(path + ": " + what), path_(std::move(path)) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace upm
