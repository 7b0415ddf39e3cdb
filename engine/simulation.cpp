#include "engine/simulation.hpp"

#include <fcntl.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_reduce.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <sstream>

#include "engine/checkpoint.hpp"
#include "engine/errors.hpp"
#include "engine/output.hpp"
#include "engine/reduce.hpp"
#include "engine/version.hpp"

namespace upm {

namespace fs = std::filesystem;
using schema::Json;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--:--";
  const long t = static_cast<long>(s + 0.5);
  std::ostringstream os;
  os << t / 3600 << ":" << std::setw(2) << std::setfill('0') << (t / 60) % 60 << ":" << std::setw(2)
     << t % 60;
  return os.str();
}

// 64 random bits and the start time, in hex: unique enough to tell two runs of one directory apart.
std::string new_run_id() {
  std::random_device rd;
  const std::uint64_t bits = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  std::ostringstream os;
  os << std::hex << std::setw(10) << std::setfill('0')
     << std::chrono::duration_cast<std::chrono::seconds>(now).count() << "-" << std::setw(16)
     << bits;
  return os.str();
}

std::string list(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t k = 0; k < names.size() && k < 6; ++k)
    out += (k ? ", " : "") + names[k];
  if (names.size() > 6) out += ", ...";
  return out;
}

}  // namespace

template <int D>
struct Simulation<D>::Output {
  SeriesWriter series;
  BackgroundWriter background;
  double last_frame_time = -1;
  Output(const std::string& dir, const std::vector<std::string>& sets) : series(dir, sets) {}
};

template <int D>
Simulation<D>::Simulation(std::unique_ptr<Scene<D>> scene, RunOptions options)
    : scene_(std::move(scene)), opt_(std::move(options)) {}

template <int D>
Simulation<D>::~Simulation() = default;

template <int D>
void Simulation<D>::build_graph() {
  Scene<D>& sc = *scene_;
  std::vector<std::string> kinematics;
  for (const auto& s : sc.sets) {
    kinematics.push_back(s->name() + "/position");
    kinematics.push_back(s->name() + "/velocity");
  }
  graph_.add(
      "integrator/drift", GraphLevel::Drift,
      [this] {
        if (!first_evaluation_) integrator_.drift(*scene_);
      },
      kinematics);
  graph_.add("neighbours", GraphLevel::Neighbours, [this] { scene_->rebuild_neighbours(); });
  for (auto& m : sc.modules) {
    Module<D>* raw = m.get();
    if (raw->has_prepass())
      graph_.add(
          raw->key() + ":prepass", GraphLevel::PrePass, [this, raw] { raw->prepass(*scene_); },
          raw->prepass_writes());
    graph_.add(
        raw->key(), raw->stage() == NodeStage::PrePass ? GraphLevel::PrePass : GraphLevel::Physics,
        [this, raw] { raw->compute(*scene_); }, raw->writes());
  }
  std::vector<std::string> accelerations;
  for (const auto& s : sc.sets)
    accelerations.push_back(s->name() + "/acceleration");
  graph_.add(
      "integrator/kick", GraphLevel::Kick, [this] { integrator_.kick(*scene_, first_evaluation_); },
      accelerations);
  // The implicit velocity solves (the Darcy drag), each in its own node so node_seconds shows
  // its cost apart from the kick's. They write every velocity: two would be refused at build.
  std::vector<std::string> velocities;
  for (const auto& s : sc.sets)
    velocities.push_back(s->name() + "/velocity");
  for (auto& m : sc.modules) {
    Module<D>* raw = m.get();
    if (raw->has_velocity_solve())
      graph_.add(
          raw->key() + ":solve", GraphLevel::Solve,
          [this, raw] { raw->velocity_solve(*scene_, first_evaluation_ ? 0.0 : scene_->dt); },
          velocities);
  }
  graph_.build(opt_.sequential_nodes);
}

template <int D>
double Simulation<D>::choose_dt(double next_stop, std::string& binding) {
  Scene<D>& sc = *scene_;
  double dt = sc.dt_max;
  binding = "/time/dt_max";
  std::vector<DtLimit> limits;
  for (const auto& m : sc.modules)
    m->dt_limits(limits);
  if (sc.fixed_dt > 0) {
    // A fixed step is checked against each limit at cfl = 1 (the stability bound itself).
    dt = sc.fixed_dt;
    binding = "/time/dt";
    for (const auto& l : limits)
      if (dt > sc.dt_guard * l.dt) {
        std::ostringstream os;
        os << "the fixed step /time/dt = " << dt << " s is " << dt / l.dt << " times the " << l.name
           << " limit " << l.dt << " s (above /time/dt_guard = " << sc.dt_guard
           << "): the step would be unstable (docs/stability.md); lower /time/dt below "
           << sc.dt_guard * l.dt << " s, or remove it for the adaptive step";
        throw RunError(l.name.substr(0, l.name.find(' ')), -1, os.str());
      }
  } else {
    for (const auto& l : limits) {
      const double v = l.scaled ? sc.cfl * l.dt : l.dt;
      if (v < dt) dt = v, binding = l.name;
    }
  }
  const double remaining = next_stop - sc.time;
  if (dt >= remaining * (1.0 - 1e-12)) {
    dt = remaining;
  } else if (2.0 * dt > remaining) {
    dt = 0.5 * remaining;  // two even steps instead of one full and one sliver
  }
  return dt;
}

template <int D>
Json Simulation<D>::budget() const {
  const Scene<D>& sc = *scene_;
  double kinetic = 0, potential = 0;
  Json mass = Json::object();
  for (const auto& s : sc.sets) {
    const auto& m = s->mass();
    const auto& v = s->velocity();
    const auto& x = s->position();
    mass[s->name()] = deterministic_sum(s->size(), [&](std::size_t i) { return m[i]; });
    if (!s->moving()) continue;
    kinetic += deterministic_sum(s->size(),
                                 [&](std::size_t i) { return 0.5 * m[i] * v[i].squaredNorm(); });
    potential +=
        deterministic_sum(s->size(), [&](std::size_t i) { return -m[i] * sc.gravity.dot(x[i]); });
  }
  double stored = 0;
  for (const auto& mod : sc.modules)
    stored += mod->stored_energy(sc);
  return {{"time", sc.time},        {"mass", mass},     {"kinetic", kinetic},
          {"potential", potential}, {"stored", stored}, {"total", kinetic + potential + stored}};
}

template <int D>
void Simulation<D>::write_frame(int index) {
  if (!out_) return;
  std::vector<SetSnapshot> frame;
  for (const auto& s : scene_->sets)
    frame.push_back(snapshot<D>(*s, scene_->time));
  out_->last_frame_time = scene_->time;
  record_trajectories();
  write_module_files();
  auto shared = std::make_shared<std::vector<SetSnapshot>>(std::move(frame));
  Output* o = out_.get();
  o->background.submit([o, shared, index] { o->series.write(*shared, index); });
}

template <int D>
void Simulation<D>::progress(double wall, bool final) {
  if (!opt_.log) return;
  const Scene<D>& sc = *scene_;
  if (!final && wall - last_progress_ < (opt_.progress_tty ? 0.25 : 10.0)) return;
  last_progress_ = wall;
  const double rate = wall > 0 ? static_cast<double>(sc.particle_count()) * sc.step / wall : 0;
  const double eta = sc.time > 0 ? wall * (sc.end_time - sc.time) / sc.time : NAN;
  std::ostringstream os;
  os << "t = " << std::fixed << std::setprecision(4) << sc.time << " / " << sc.end_time
     << " s  step " << sc.step << "  dt = " << std::scientific << std::setprecision(2) << sc.dt
     << " s (" << binding_ << ")  " << std::fixed << std::setprecision(2) << rate / 1e6
     << " M particle-steps/s  ETA " << format_duration(eta);
  if (opt_.progress_tty)
    *opt_.log << "\r" << os.str() << "   " << (final ? "\n" : "") << std::flush;
  else
    *opt_.log << "[upm] " << os.str() << "\n" << std::flush;
}

template <int D>
Json Simulation<D>::loop_state() const {
  const Scene<D>& sc = *scene_;
  Json bindings = Json::object();
  for (const auto& [name, count] : st_.bindings)
    bindings[name] = count;
  Json modules = Json::object();
  for (const auto& m : sc.modules)
    modules[m->key()] = m->save_state();
  Json series = Json::object();
  if (out_)
    for (std::size_t k = 0; k < sc.sets.size(); ++k)
      series[sc.sets[k]->name()] = out_->series.entries(k);
  return {{"format", kCheckpointFormat},
          {"upm_version", UPM_VERSION},
          {"run_id", run_id_},
          {"dimension", D},
          {"config", sc.config},
          {"time", sc.time},
          {"dt", sc.dt},
          {"step", sc.step},
          {"frame", st_.frame},
          {"k_out", st_.k_out},
          {"k_checkpoint", st_.k_checkpoint},
          {"last_frame_time", out_ ? out_->last_frame_time : -1.0},
          {"dt_lo", std::isfinite(st_.dt_lo) ? schema::Json(st_.dt_lo) : schema::Json(nullptr)},
          {"dt_hi", st_.dt_hi},
          {"bindings", bindings},
          {"start_budget", st_.start_budget},
          {"wall_before", st_.wall_before},
          {"series", series},
          {"trajectories", st_.trajectories},
          {"rigid", rigid_state()},
          {"modules", modules}};
}

template <int D>
Json Simulation<D>::rigid_state() const {
  Json out = Json::object();
  auto vec = [](const auto& v) {
    Json a = Json::array();
    for (int d = 0; d < v.size(); ++d)
      a.push_back(v[d]);
    return a;
  };
  for (const auto& s : scene_->sets) {
    const RigidBody<D>& b = s->rigid;
    if (!b.enabled) continue;
    out[s->name()] = {{"X", vec(b.X)},
                      {"V", vec(b.V)},
                      {"A", vec(b.A)},
                      {"F", vec(b.F)},
                      {"Omega", vec(b.Omega)},
                      {"Alpha", vec(b.Alpha)},
                      {"angle", b.angle},
                      {"mass", b.mass},
                      {"inertia", b.inertia},
                      {"q", b.q},
                      {"L", vec(b.L)},
                      {"T", vec(b.T)},
                      {"inertia_body", b.inertia_body},
                      {"initialised", b.initialised}};
  }
  return out;
}

template <int D>
void Simulation<D>::load_rigid_state(const Json& j) {
  auto vec = [](const Json& a, auto& v) {
    for (int d = 0; d < v.size(); ++d)
      v[d] = a.at(d).get<double>();
  };
  for (auto& s : scene_->sets) {
    RigidBody<D>& b = s->rigid;
    if (!b.enabled || !j.contains(s->name())) continue;
    const Json& r = j[s->name()];
    vec(r.at("X"), b.X);
    vec(r.at("V"), b.V);
    vec(r.at("A"), b.A);
    vec(r.at("F"), b.F);
    vec(r.at("Omega"), b.Omega);
    vec(r.at("Alpha"), b.Alpha);
    b.angle = r.at("angle").get<double>();
    b.mass = r.at("mass").get<double>();
    b.inertia = r.at("inertia").get<double>();
    b.q = r.at("q").get<std::array<double, 4>>();
    vec(r.at("L"), b.L);
    vec(r.at("T"), b.T);
    b.inertia_body = r.at("inertia_body").get<std::array<double, 9>>();
    b.initialised = r.at("initialised").get<bool>();
  }
}

// One CSV row per frame for each rigid body: time, centre, velocity, total force, angle, spin.
template <int D>
void Simulation<D>::record_trajectories() {
  if (!out_) return;
  for (const auto& s : scene_->sets) {
    const RigidBody<D>& b = s->rigid;
    if (!b.enabled) continue;
    Json row = Json::array({scene_->time});
    for (int d = 0; d < D; ++d)
      row.push_back(b.X[d]);
    for (int d = 0; d < D; ++d)
      row.push_back(b.V[d]);
    for (int d = 0; d < D; ++d)
      row.push_back(b.F[d]);
    if constexpr (D == 2) {
      row.push_back(b.angle);
      row.push_back(b.Omega[0]);
    } else {
      for (double c : b.q)
        row.push_back(c);
      for (int d = 0; d < 3; ++d)
        row.push_back(b.Omega[d]);
    }
    Json& rows = st_.trajectories[s->name()];
    if (!rows.is_array()) rows = Json::array();
    rows.push_back(row);
    const char* axes[] = {"x", "y", "z"};
    std::ostringstream csv;
    csv << "time_s";
    for (const char* q : {"", "v", "f"})
      for (int d = 0; d < D; ++d)
        csv << "," << q << axes[d] << (q[0] == 'f' ? "_N" : q[0] == 'v' ? "_m_per_s" : "_m");
    csv << (D == 2 ? ",angle_rad,omega_rad_per_s\n"
                   : ",qw,qx,qy,qz,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s\n")
        << std::setprecision(10);
    for (const auto& r : rows) {
      for (std::size_t k = 0; k < r.size(); ++k)
        csv << (k ? "," : "") << r[k].get<double>();
      csv << "\n";
    }
    write_text_atomic((fs::path(opt_.out_dir) / (s->name() + "_trajectory.csv")).string(),
                      csv.str());
  }
}

template <int D>
void Simulation<D>::write_module_files() {
  if (!out_) return;
  for (const auto& m : scene_->modules)
    for (const auto& [name, text] : m->output_files())
      write_text_atomic((fs::path(opt_.out_dir) / name).string(), text);
}

template <int D>
void Simulation<D>::restore(const CheckpointData& data) {
  Scene<D>& sc = *scene_;
  const Json& m = data.meta;
  apply_checkpoint<D>(data, sc);
  sc.time = m.at("time").get<double>();
  sc.dt = m.at("dt").get<double>();
  sc.step = m.at("step").get<long long>();
  st_.frame = m.at("frame").get<int>();
  st_.k_out = m.at("k_out").get<long long>();
  st_.k_checkpoint = m.at("k_checkpoint").get<long long>();
  st_.last_frame_time = m.at("last_frame_time").get<double>();
  // Before the first step (a checkpoint at t = 0) the smallest dt is still infinite: null.
  st_.dt_lo = m.at("dt_lo").is_null() ? INFINITY : m.at("dt_lo").get<double>();
  st_.dt_hi = m.at("dt_hi").get<double>();
  for (const auto& [name, count] : m.at("bindings").items())
    st_.bindings[name] = count;
  st_.start_budget = m.at("start_budget");
  st_.wall_before = m.at("wall_before").get<double>();
  for (const auto& mod : sc.modules)
    if (m.at("modules").contains(mod->key())) mod->load_state(m["modules"][mod->key()]);
  restored_series_ = m.at("series");
  st_.trajectories = m.at("trajectories");
  run_id_ = m.value("run_id", "");
  load_rigid_state(m.at("rigid"));
  first_evaluation_ = false;
  resumed_ = true;
}

template <int D>
void Simulation<D>::write_checkpoint() {
  if (!out_) return;
  out_->background.finish();  // the series entries are final for the frames so far
  save_checkpoint<D>(checkpoint_path(opt_.out_dir, scene_->step), *scene_, loop_state());
  prune_checkpoints(opt_.out_dir, 2);
}

// One run at a time writes into an output directory: an exclusive lock on DIR/.upm.lock (flock,
// released by the kernel when the process ends, however it ends), taken before --overwrite
// removes anything. A second run into the same directory stops at once, naming the first one's
// pid, instead of removing its frames under it or mixing its own with them.
template <int D>
struct Simulation<D>::RunLock {
  int fd = -1;
  explicit RunLock(const std::string& dir) {
    const std::string path = (fs::path(dir) / ".upm.lock").string();
    fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) throw IoError(path, "cannot open the output directory's lock");
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      if (err != EWOULDBLOCK) {  // a file system without locks, say: not another run
        ::close(fd);
        throw IoError(path, std::string("cannot lock the output directory: ") + std::strerror(err));
      }
      char buf[32] = {};
      const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
      ::close(fd);
      const std::string pid = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "?";
      throw UsageError("--out " + dir + ": another run (pid " + pid +
                       ") is writing there; wait for it to end or choose another --out");
    }
    const std::string pid = std::to_string(::getpid());
    if (::ftruncate(fd, 0) != 0 ||
        ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
      // The pid is only for the other run's message; the lock holds without it.
    }
  }
  ~RunLock() {
    if (fd >= 0) ::close(fd);
  }
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
};

template <int D>
RunReport Simulation<D>::run() {
  Scene<D>& sc = *scene_;
  RunReport report;
  std::vector<std::string> names;
  for (const auto& s : sc.sets)
    names.push_back(s->name());
  if (!resumed_) run_id_ = new_run_id();
  if (!opt_.out_dir.empty()) {
    if (!resumed_) check_output_dir(opt_.out_dir, opt_.overwrite);
    std::error_code ec;
    fs::create_directories(opt_.out_dir, ec);
    if (ec) throw IoError(opt_.out_dir, "cannot create the output directory: " + ec.message());
    lock_ = std::make_unique<RunLock>(opt_.out_dir);
    if (!resumed_ && opt_.overwrite) remove_earlier_run(opt_.out_dir);
    write_text_atomic((fs::path(opt_.out_dir) / "resolved_config.json").string(),
                      sc.config.dump(2) + "\n");
    out_ = std::make_unique<Output>(opt_.out_dir, names);
    if (resumed_)
      for (std::size_t k = 0; k < names.size(); ++k)
        out_->series.set_entries(k, restored_series_.at(names[k]), st_.frame);
    out_->last_frame_time = st_.last_frame_time;
  }
  build_graph();
  if (opt_.log) {
    *opt_.log << "[upm] " << D << "D scene:";
    for (const auto& s : sc.sets)
      *opt_.log << " " << s->name() << " (" << s->size() << ")";
    *opt_.log << "; h = " << sc.h << " m; integrator: " << LeapfrogKDK<D>::name << "\n[upm] graph:";
    for (const auto& e : graph_.edges())
      *opt_.log << "  " << e << ";";
    *opt_.log << "\n";
    if (resumed_) *opt_.log << "[upm] resumed at step " << sc.step << ", t = " << sc.time << " s\n";
    *opt_.log << std::flush;
  }

  std::string status = "completed";
  auto wall0 = Clock::now();
  try {
    if (!resumed_) {
      sc.dt = 0;
      graph_.fire();  // the evaluation at t = 0: a_0 and the modules' initial rates
      first_evaluation_ = false;
      st_.start_budget = budget();
      if (after_step) after_step(sc);
      write_frame(0);
      st_.frame = 1;
      write_checkpoint();
      wall0 = Clock::now();
    }
    while (sc.time < sc.end_time && (opt_.max_steps <= 0 || sc.step < opt_.max_steps)) {
      if (opt_.stop_signal && opt_.stop_signal->load() != 0) {
        report.signal = opt_.stop_signal->load();
        status = "interrupted";
        break;
      }
      const double next_output = static_cast<double>(st_.k_out) * sc.output_interval;
      const double next_stop = std::min(next_output, sc.end_time);
      sc.dt = choose_dt(next_stop, binding_);
      const bool snapped = sc.dt == next_stop - sc.time;
      graph_.fire();
      ++sc.step;
      sc.time = snapped ? next_stop : sc.time + sc.dt;
      ++st_.bindings[binding_];
      if (after_step) after_step(sc);
      st_.dt_lo = std::min(st_.dt_lo, sc.dt);
      st_.dt_hi = std::max(st_.dt_hi, sc.dt);
      if (sc.time >= next_output) {
        write_frame(st_.frame++);
        ++st_.k_out;
      } else if (sc.time >= sc.end_time) {
        write_frame(st_.frame++);
      }
      if (sc.time >= static_cast<double>(st_.k_checkpoint) * sc.checkpoint_interval &&
          sc.time < sc.end_time) {
        st_.wall_before += seconds_since(wall0);  // counted once: restored on resume
        write_checkpoint();
        st_.wall_before -= seconds_since(wall0);
        while (static_cast<double>(st_.k_checkpoint) * sc.checkpoint_interval <= sc.time)
          ++st_.k_checkpoint;
      }
      // The whole run's wall time, as the steps and the time are the whole run's (a resumed run's
      // own seconds against all its steps would give a rate far too high and an ETA of seconds).
      progress(st_.wall_before + seconds_since(wall0), false);
    }
  } catch (RunError& e) {
    e.step = first_evaluation_ ? 0 : sc.step + 1;  // step 0: the evaluation at t = 0
    e.time = sc.time;
    if (out_) {
      try {
        out_->background.finish();
        // The state the guard stopped on, for inspection in ParaView (not part of the series).
        const fs::path dir = fs::path(opt_.out_dir) / "at_failure";
        fs::create_directories(dir);
        for (const auto& set : sc.sets)
          write_vtu(snapshot<D>(*set, sc.time), (dir / (set->name() + ".vtu")).string());
        write_text_atomic((fs::path(opt_.out_dir) / "summary.json").string(),
                          Json({{"status", "failed"},
                                {"run_id", run_id_},
                                {"error", e.what()},
                                {"step", e.step},
                                {"time", e.time},
                                {"module", e.module()},
                                {"particle", e.particle()},
                                {"set", e.set}})
                                  .dump(2) +
                              "\n");
      } catch (...) {  // the run error is what the user must see
      }
    }
    throw;
  }
  const double wall = st_.wall_before + seconds_since(wall0);
  progress(wall, true);
  st_.wall_before = wall;
  // At the end, also after a signal: a finished run can be extended, an interrupted one resumed.
  // Taken before an interruption's extra frame, so a resumed series is the uninterrupted one.
  write_checkpoint();
  if (out_ && out_->last_frame_time != sc.time) write_frame(st_.frame++);
  if (out_) out_->background.finish();

  const Json end = budget();
  Json nodes = Json::object();
  for (const auto& t : graph_.timings())
    nodes[t.name] = t.seconds;
  Json bindings = Json::object();
  for (const auto& [name, count] : st_.bindings)
    bindings[name] = count;
  std::size_t fluid = 0;
  Json per_set = Json::object();
  for (const auto& s : sc.sets) {
    per_set[s->name()] = s->size();
    if (s->kind() == SetKind::Fluid) fluid += s->size();
  }
  const auto particles = sc.particle_count();
  Json summary = {
      {"status", status},
      {"run_id", run_id_},
      {"upm_version", UPM_VERSION},
      {"config", opt_.config_path},
      {"dimension", D},
      {"particles", particles},
      {"fluid_particles", fluid},
      {"sets", per_set},
      {"steps", sc.step},
      {"integrator", LeapfrogKDK<D>::name},
      {"force_evaluations_per_step", LeapfrogKDK<D>::force_evaluations_per_step},
      {"simulated_time", sc.time},
      {"wall_time_s", wall},
      {"particle_steps_per_second",
       wall > 0 ? static_cast<double>(particles) * static_cast<double>(sc.step) / wall : 0.0},
      {"threads", tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)},
      {"node_seconds", nodes},
      {"dt_s",
       {{"min", sc.step ? st_.dt_lo : 0.0}, {"max", st_.dt_hi}, {"binding_steps", bindings}}},
      {"frames", st_.frame},
      {"units", D == 2 ? "per unit thickness: mass kg/m, energy J/m" : "mass kg, energy J"},
      {"budget",
       {{"start", st_.start_budget},
        {"end", end},
        {"dissipated",
         st_.start_budget["total"].template get<double>() - end["total"].get<double>()}}},
  };
  Json modules = Json::object();
  for (const auto& m : sc.modules) {
    modules[m->key()] = m->info();
    if (modules[m->key()].contains("contacts_per_particle"))  // the DEM's mean coordination
      summary["contacts_per_particle"] = modules[m->key()]["contacts_per_particle"];
    const Json results = m->summary();  // (a temporary's items() would dangle)
    for (const auto& [k, v] : results.items())
      summary[k] = v;
  }
  summary["modules"] = modules;
  if (!opt_.out_dir.empty())
    write_text_atomic((fs::path(opt_.out_dir) / "summary.json").string(), summary.dump(2) + "\n");
  report.summary = summary;
  return report;
}

template class Simulation<2>;
template class Simulation<3>;

void check_output_dir(const std::string& dir, bool overwrite) {
  std::error_code ec;
  fs::path p = fs::absolute(dir, ec);
  if (ec) throw UsageError("--out " + dir + ": invalid path");
  if (fs::exists(p, ec)) {
    if (!fs::is_directory(p, ec))
      throw UsageError("--out " + dir + ": exists and is not a directory");
    if (::access(p.c_str(), W_OK | X_OK) != 0)
      throw UsageError("--out " + dir + ": directory is not writable");
    const auto earlier = earlier_run_files(dir);
    if (!earlier.empty() && !overwrite)
      throw UsageError("--out " + dir + ": holds an earlier run's files (" + list(earlier) +
                       "); a fresh run does not mix with them: pass --overwrite to remove them " +
                       "first, --resume " + dir + " to continue that run, or choose another --out");
    return;
  }
  // The nearest existing ancestor must be a writable directory.
  fs::path q = p.parent_path();
  while (!q.empty() && !fs::exists(q, ec))
    q = q.parent_path();
  if (q.empty() || !fs::is_directory(q, ec))
    throw UsageError("--out " + dir + ": cannot be created (" + q.string() +
                     " is not a directory)");
  if (::access(q.c_str(), W_OK | X_OK) != 0)
    throw UsageError("--out " + dir + ": cannot be created (" + q.string() + " is not writable)");
}

RunReport run_config(const Json& resolved, const Registry& registry, const RunOptions& options) {
  if (resolved["dimension"].get<int>() == 3)
    return Simulation<3>(build_scene<3>(resolved, registry), options).run();
  return Simulation<2>(build_scene<2>(resolved, registry), options).run();
}

}  // namespace upm
