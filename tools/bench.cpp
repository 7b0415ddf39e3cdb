// upm-bench: particle-steps per second of a scene, for 1, 2, ... threads, measured in one run.
//
//   upm-bench --config configs/dam_break.json --set-particles fluid=100000 --steps 300 --threads
//   1,2
//
// --set-particles SET=N rescales /spacing so that set SET holds about N particles (the scene keeps
// its geometry). The run covers the first --steps steps after t = 0 and writes no output. Prints,
// per thread count: particles, steps, wall time of the time loop, particle-steps/s of all particles
// and of the named set, force evaluations/s, seconds per graph node, and the speed-up over the
// first thread count. --sequential adds, per thread count, a run with each level's nodes chained
// one after another (the gain of running SPH, DEM and Darcy concurrently); --csv FILE writes the
// rows. Compare figures only within one run: the machines are noisy.
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/info.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>

#include "engine/config.hpp"
#include "engine/errors.hpp"
#include "engine/simulation.hpp"
#include "modules/registry.hpp"
#include "modules/sph/pair_rows.hpp"

using namespace upm;

struct BenchRow {
  int threads = 0;
  std::string mode;
  long particles = 0, steps = 0;
  double wall = 0, rate = 0, set_rate = 0, speedup = 0;
  std::vector<std::pair<std::string, double>> nodes;
};

template <int D>
int bench(const schema::Json& resolved, const std::vector<int>& threads, long long steps,
          const std::string& set_name, bool compare_sequential, const std::string& csv) {
  const Registry& reg = modules::registry();
  double base = 0;
  std::vector<BenchRow> rows;
  std::cout << std::left << std::setw(8) << "threads" << std::setw(12) << "nodes" << std::setw(11)
            << "particles" << std::setw(8) << "steps" << std::setw(10) << "wall_s" << std::setw(16)
            << "p-steps/s" << std::setw(20) << (set_name + " p-steps/s") << std::setw(16)
            << "force evals/s" << std::setw(9) << "speedup"
            << "seconds per node\n";
  for (const int t : threads)
    for (const bool sequential : {false, true}) {
      if (sequential && !compare_sequential) continue;
      tbb::global_control control(tbb::global_control::max_allowed_parallelism, t);
      RunOptions opt;
      opt.max_steps = steps;
      opt.sequential_nodes = sequential;
      Simulation<D> sim(build_scene<D>(resolved, reg), opt);
      const ParticleSet<D>* set = sim.scene().find(set_name);
      if (!set) throw ConfigError("/sets/" + set_name, "the scene has no such set");
      const schema::Json s = sim.run().summary;
      BenchRow row;
      row.threads = t;
      row.mode = sequential ? "sequential" : "concurrent";
      row.particles = s["particles"].get<long>();
      row.steps = s["steps"].get<long>();
      row.wall = s["wall_time_s"].get<double>();
      row.rate = s["particle_steps_per_second"].get<double>();
      row.set_rate = static_cast<double>(set->size()) * static_cast<double>(row.steps) / row.wall;
      if (base == 0) base = row.wall;
      row.speedup = base / row.wall;
      std::cout << std::left << std::setw(8) << t << std::setw(12) << row.mode << std::setw(11)
                << row.particles << std::setw(8) << row.steps << std::setw(10)
                << std::setprecision(4) << row.wall << std::setw(16) << std::setprecision(4)
                << row.rate << std::setw(20) << row.set_rate << std::setw(16)
                << row.set_rate * s["force_evaluations_per_step"].get<double>() << std::setw(9)
                << std::setprecision(3) << row.speedup;
      for (const auto& [node, sec] : s["node_seconds"].items()) {
        row.nodes.emplace_back(node, sec.template get<double>());
        std::cout << node << "=" << std::setprecision(3) << sec.template get<double>() << " ";
      }
      for (const auto& [key, info] : s["modules"].items())
        if (info.contains("contacts_per_particle"))
          std::cout << "contacts/particle=" << std::setprecision(3)
                    << info["contacts_per_particle"].template get<double>() << " ";
      std::cout << std::endl;
      rows.push_back(std::move(row));
    }
  if (!csv.empty()) {
    std::ofstream out(csv);
    out << std::setprecision(8) << "threads,nodes,particles,steps,wall_s,particle_steps_per_s,"
        << set_name << "_particle_steps_per_s,speedup";
    for (const auto& [node, sec] : rows.front().nodes)
      out << ",node_s:" << node;
    out << "\n";
    for (const auto& r : rows) {
      out << r.threads << "," << r.mode << "," << r.particles << "," << r.steps << "," << r.wall
          << "," << r.rate << "," << r.set_rate << "," << r.speedup;
      for (const auto& [node, sec] : r.nodes)
        out << "," << sec;
      out << "\n";
    }
    if (!out) throw IoError(csv, "could not write the CSV");
  }
  return 0;
}

int main(int argc, char** argv) {
  CLI::App app{"upm-bench: particle-steps per second against the thread count"};
  std::string config, target;
  std::vector<std::string> overrides;
  std::vector<int> threads;
  long long steps = 300;
  app.add_option("--config", config, "scene file")->required();
  app.add_option("--set", overrides, "override /json/pointer=VALUE")
      ->type_size(1)
      ->allow_extra_args(false);
  app.add_option("--set-particles", target,
                 "SET=N: rescale /spacing so SET holds about N particles");
  app.add_option("--steps", steps, "steps to time (after the evaluation at t = 0)");
  app.add_option("--threads", threads, "thread counts (default 1, 2, ... all cores)")
      ->delimiter(',');
  bool sequential = false;
  std::string csv;
  app.add_flag("--sequential", sequential,
               "also run each thread count with the physics nodes one after another");
  app.add_option("--csv", csv, "write the rows to this CSV file");
  std::string simd;
  app.add_option("--simd", simd,
                 "run the SPH pair loop on this instruction set or below (AVX3 = AVX-512, AVX2, "
                 "SSE4, ...; default: the best this CPU has)");
  CLI11_PARSE(app, argc, argv);
  if (!simd.empty() && !sph::limit_vector_target(simd)) {
    std::cerr << "error: --simd " << simd
              << ": not among this CPU's and build's instruction sets\n";
    return 2;
  }
  if (threads.empty())
    for (int t = 1; t <= tbb::info::default_concurrency(); ++t)
      threads.push_back(t);
  try {
    schema::Json doc = load_config_file(config);
    for (const auto& o : overrides)
      apply_override(doc, o);
    std::string set_name = "fluid";
    schema::Json resolved = resolve_config(doc, modules::registry());
    if (!target.empty()) {
      const auto eq = target.find('=');
      if (eq == std::string::npos) throw UsageError("--set-particles expects SET=N");
      set_name = target.substr(0, eq);
      const double want = std::stod(target.substr(eq + 1));
      const int dim = resolved["dimension"].get<int>();
      // Two passes: the count depends on the lattice, so rescale, count, rescale once more.
      for (int pass = 0; pass < 2; ++pass) {
        std::size_t have = 0;
        if (dim == 2) {
          auto sc = build_scene<2>(resolved, modules::registry());
          if (auto* s = sc->find(set_name)) have = s->size();
        } else {
          auto sc = build_scene<3>(resolved, modules::registry());
          if (auto* s = sc->find(set_name)) have = s->size();
        }
        if (have == 0) throw ConfigError("/sets/" + set_name, "no such set in the scene");
        const double dx = resolved["spacing"].get<double>() * std::pow(have / want, 1.0 / dim);
        doc["spacing"] = dx;
        resolved = resolve_config(doc, modules::registry());
      }
    }
    std::cout << "upm-bench: " << config << ", spacing " << resolved["spacing"] << " m, " << steps
              << " steps, SPH pair loop on " << sph::vector_target() << "\n";
    return resolved["dimension"] == 3
               ? bench<3>(resolved, threads, steps, set_name, sequential, csv)
               : bench<2>(resolved, threads, steps, set_name, sequential, csv);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
}
