// The command-line and output contract, exercised through the real binary.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "test_support.hpp"

extern char** environ;

namespace upm::test {
namespace {

using schema::Json;

const std::string kBallistic = std::string(UPM_CONFIG_DIR) + "/ballistic.json";

std::size_t count_vtu(const fs::path& dir) {
  std::size_t n = 0;
  if (!fs::exists(dir)) return 0;
  for (const auto& e : fs::directory_iterator(dir))
    n += e.path().extension() == ".vtu";
  return n;
}

std::vector<double> pvd_times(const fs::path& pvd) {
  std::vector<double> t;
  const std::string text = read_file(pvd);
  for (std::size_t p = text.find("timestep=\""); p != std::string::npos;
       p = text.find("timestep=\"", p + 1))
    t.push_back(std::stod(text.substr(p + 10)));
  return t;
}

TEST(Cli, HelpAndVersionExitZero) {
  auto r = run_engine("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("--config"), std::string::npos);
  EXPECT_NE(r.output.find("--set"), std::string::npos);
  r = run_engine("--version");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("upm-engine 0."), std::string::npos);
}

TEST(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(run_engine("").code, 2);  // no --config
  EXPECT_EQ(run_engine("--bogus").code, 2);
  EXPECT_EQ(run_engine("--config " + kBallistic + " --threads 0").code, 2);
  const auto r = run_engine("--config " + kBallistic + " --set time/end=1 --validate-only");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("/json/pointer=VALUE"), std::string::npos);
}

TEST(Cli, ConfigErrorsExitTwoAndWriteNothing) {
  TempDir tmp;
  const std::string out = tmp.str("new_out");
  auto r = run_engine("--config " + kBallistic + " --set /time/edn=1 --out " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("/time/edn"), std::string::npos);
  EXPECT_FALSE(fs::exists(out));
  r = run_engine("--config " + tmp.str("missing.json") + " --out " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find(tmp.str("missing.json")), std::string::npos);
  EXPECT_FALSE(fs::exists(out));
  write_file(tmp.path() / "bad.json", "{\n  \"spacing\": 0.1,,\n}\n");
  r = run_engine("--config " + tmp.str("bad.json") + " --out " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("bad.json:2:"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
}

TEST(Cli, ConfigThatIsADirectorySaysSo) {
  TempDir tmp;
  const auto r = run_engine("--config " + std::string(UPM_CONFIG_DIR) + " --out " + tmp.str("o"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("is a directory"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("malformed"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(tmp.path() / "o"));
}

// A plain word is a string where the key is one; a number key keeps the JSON error, and a quoted
// string still works.
TEST(Cli, SetTakesAPlainWordAsAStringWhereTheKeyIsOne) {
  const std::string dam = std::string(UPM_CONFIG_DIR) + "/dam_break.json";
  auto r = run_engine("--config " + dam +
                      " --set /modules/sph/wcsph/density_diffusion=molteni --print-config");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(Json::parse(r.output)["modules"]["sph"]["wcsph"]["density_diffusion"], "molteni");
  r = run_engine("--config " + dam + " --set /kernel=cubic_spline --print-config");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(Json::parse(r.output)["kernel"], "cubic_spline");
  r = run_engine("--config " + dam + " --set '/notes=\"quoted text\"' --print-config");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(Json::parse(r.output)["notes"], "quoted text");
  r = run_engine("--config " + dam + " --set /time/end=soon --validate-only");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("VALUE is not valid JSON"), std::string::npos) << r.output;
  r = run_engine("--config " + dam + " --set /modules/sph/wcsph/density_diffusion=sideways " +
                 "--validate-only");
  EXPECT_EQ(r.code, 2);  // a string, but not one of the allowed values: the schema's error
  EXPECT_NE(r.output.find("/modules/sph/wcsph/density_diffusion"), std::string::npos) << r.output;
}

TEST(Cli, UnwritableOutputDirectoryExitsTwoBeforeTheRun) {
  TempDir tmp;
  write_file(tmp.path() / "a_file", "x");
  auto r = run_engine("--config " + kBallistic + " --out " + tmp.str("a_file/sub"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--out"), std::string::npos);
  r = run_engine("--config " + kBallistic + " --out " + tmp.str("a_file"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("not a directory"), std::string::npos);
}

// Two runs into one directory: while one holds it (its lock), a second stops at once with exit 2,
// naming the first one's pid, and --overwrite removes nothing; once the first has ended, the
// second runs.
TEST(Cli, SecondRunIntoADirectoryInUseIsRefusedAndRemovesNothing) {
  TempDir tmp;
  const fs::path out = tmp.path() / "run";
  auto r = run_engine("--config " + kBallistic + " --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const std::size_t frames = count_vtu(out / "fluid");
  ASSERT_GT(frames, 0u);
  const int fd = ::open((out / ".upm.lock").c_str(), O_RDWR);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);  // a run still going, as far as the engine sees
  const std::string pid = std::to_string(::getpid());
  ASSERT_EQ(::ftruncate(fd, 0), 0);
  ASSERT_EQ(::pwrite(fd, pid.data(), pid.size(), 0), static_cast<ssize_t>(pid.size()));
  r = run_engine("--config " + kBallistic + " --overwrite --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("another run (pid " + pid + ") is writing there"), std::string::npos)
      << r.output;
  EXPECT_EQ(count_vtu(out / "fluid"), frames);  // nothing removed
  ::close(fd);
  r = run_engine("--config " + kBallistic + " --overwrite --out " + out.string());
  EXPECT_EQ(r.code, 0) << r.output;
}

TEST(Cli, ValidateOnlyAndPrintConfigWriteNothing) {
  TempDir tmp;
  const std::string out = tmp.str("o");
  auto r = run_engine("--config " + kBallistic + " --validate-only --out " + out);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(out));
  r = run_engine("--config " + kBallistic + " --print-config --set /time/end=0.5 --out " + out);
  EXPECT_EQ(r.code, 0);
  EXPECT_FALSE(fs::exists(out));
  const Json printed = Json::parse(r.output);
  EXPECT_EQ(printed["time"]["end"], 0.5);
  EXPECT_EQ(printed["h_over_dx"], 1.3);
}

TEST(Cli, RunWritesTheOutputContract) {
  TempDir tmp;
  const fs::path out = tmp.path() / "run";
  const auto r = run_engine("--config " + kBallistic + " --threads 1 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out / "fluid.pvd"));
  EXPECT_EQ(count_vtu(out / "fluid"), 11u);  // t = 0, 0.1, ..., 1.0
  const auto times = pvd_times(out / "fluid.pvd");
  ASSERT_EQ(times.size(), 11u);
  for (std::size_t k = 0; k < times.size(); ++k)
    EXPECT_NEAR(times[k], 0.1 * k, 1e-12);

  const Json resolved = Json::parse(read_file(out / "resolved_config.json"));
  const auto printed = run_engine("--config " + kBallistic + " --print-config");
  EXPECT_EQ(resolved, Json::parse(printed.output));

  const Json s = Json::parse(read_file(out / "summary.json"));
  for (const char* key :
       {"particles", "fluid_particles", "steps", "force_evaluations_per_step", "simulated_time",
        "wall_time_s", "particle_steps_per_second", "threads", "node_seconds", "budget"})
    EXPECT_TRUE(s.contains(key)) << key;
  EXPECT_EQ(s["particles"], 100);
  EXPECT_EQ(s["fluid_particles"], 100);
  EXPECT_EQ(s["threads"], 1);
  EXPECT_EQ(s["simulated_time"], 1.0);
  EXPECT_NEAR(s["particle_steps_per_second"].get<double>(),
              100.0 * s["steps"].get<double>() / s["wall_time_s"].get<double>(),
              1e-6 * s["particle_steps_per_second"].get<double>());
  for (const char* node : {"integrator/drift", "neighbours", "integrator/kick"})
    EXPECT_TRUE(s["node_seconds"].contains(node)) << node;
  for (const char* part : {"start", "end"})
    for (const char* key : {"kinetic", "potential", "mass"})
      EXPECT_TRUE(s["budget"][part].contains(key)) << part << "/" << key;
  EXPECT_TRUE(s["budget"].contains("dissipated"));
}

TEST(Cli, DefaultOutputDirectoryIsOutSlashStem) {
  TempDir tmp;
  const std::string cmd = "cd " + tmp.str() + " && " + UPM_ENGINE_EXE + " --config " + kBallistic +
                          " --set /time/end=0 > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_TRUE(fs::exists(tmp.path() / "out" / "ballistic" / "fluid.pvd"));
}

TEST(Cli, FrameTimes) {
  struct Case {
    std::string sets;
    std::vector<double> times;
  };
  const std::vector<Case> cases = {
      {"--set /time/end=0", {0.0}},                                  // initial state only
      {"--set /time/end=0.3 --set /output/interval=5", {0.0, 0.3}},  // first and last
      {"--set /time/end=1 --set /output/interval=0.3", {0.0, 0.3, 0.6, 0.9, 1.0}},
  };
  for (const auto& c : cases) {
    TempDir tmp;
    const auto r = run_engine("--config " + kBallistic + " " + c.sets + " --out " + tmp.str("o"));
    ASSERT_EQ(r.code, 0) << r.output;
    const auto times = pvd_times(tmp.path() / "o" / "fluid.pvd");
    ASSERT_EQ(times.size(), c.times.size()) << c.sets;
    for (std::size_t k = 0; k < times.size(); ++k)
      EXPECT_NEAR(times[k], c.times[k], 1e-12);
    EXPECT_EQ(count_vtu(tmp.path() / "o" / "fluid"), c.times.size());
    EXPECT_TRUE(fs::exists(tmp.path() / "o" / "summary.json"));
    EXPECT_TRUE(fs::exists(tmp.path() / "o" / "resolved_config.json"));
  }
}

TEST(Cli, RunFailureExitsOneNamingStepTimeModuleAndParticle) {
  TempDir tmp;
  // The block flies out of a domain that ends at x = 2.
  const auto r =
      run_engine("--config " + kBallistic + " --set /domain/max/0=2 --out " + tmp.str("o"));
  EXPECT_EQ(r.code, 1) << r.output;
  for (const char* part :
       {"step ", "t = ", "module neighbours", "particle ", "set fluid", "left the domain"})
    EXPECT_NE(r.output.find(part), std::string::npos) << part << "\n" << r.output;
  // The failing state is written for inspection, and the summary says what stopped the run.
  EXPECT_TRUE(fs::exists(tmp.path() / "o" / "at_failure" / "fluid.vtu"));
  const Json s = Json::parse(read_file(tmp.path() / "o" / "summary.json"));
  EXPECT_EQ(s["status"], "failed");
  EXPECT_EQ(s["module"], "neighbours");
  // The frames before the failure form a valid series.
  const auto times = pvd_times(tmp.path() / "o" / "fluid.pvd");
  EXPECT_GE(times.size(), 2u);
  EXPECT_EQ(count_vtu(tmp.path() / "o" / "fluid"), times.size());
}

// A failure in the evaluation at t = 0 (a grain generated 0.4 r into the floor) is step 0: the
// summary and the initial state are written, and the message does not promise a series.
TEST(Cli, FailureAtTheFirstEvaluationIsStepZero) {
  TempDir tmp;
  const auto r = run_engine("--config " + std::string(UPM_CONFIG_DIR) +
                            "/granular_collapse.json --set "
                            "'/sets/grains/points=[{\"position\":[0.5,0.0015]}]' --out " +
                            tmp.str("o"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("step 0, t = 0 s, module dem/hertz_mindlin"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("no series or checkpoint"), std::string::npos) << r.output;
  const Json s = Json::parse(read_file(tmp.path() / "o" / "summary.json"));
  EXPECT_EQ(s["status"], "failed");
  EXPECT_EQ(s["step"], 0);
  EXPECT_TRUE(fs::exists(tmp.path() / "o" / "at_failure" / "grains.vtu"));
  EXPECT_FALSE(fs::exists(tmp.path() / "o" / "grains.pvd"));
}

// Starts the engine with SIGINT ignored (as a script's background job inherits it), signals it
// once its series exists, and checks the clean stop.
void check_signal(int sig, int expected_code) {
  TempDir tmp;
  const std::string out = tmp.str("o");
  const std::string exe = UPM_ENGINE_EXE;
  std::vector<std::string> args = {exe,     "--config",          kBallistic, "--out",        out,
                                   "--set", "/time/dt_max=1e-6", "--set",    "/time/end=100"};
  std::vector<char*> argv;
  for (auto& a : args)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  signal(SIGINT, SIG_IGN);  // inherited as ignored
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid;
  ASSERT_EQ(posix_spawn(&pid, exe.c_str(), &files, &attr, argv.data(), environ), 0);
  signal(SIGINT, SIG_DFL);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(fs::path(out) / "fluid.pvd") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(pid, sig);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), expected_code);
  const auto times = pvd_times(fs::path(out) / "fluid.pvd");
  ASSERT_GE(times.size(), 2u);  // the initial frame and the last one
  EXPECT_GT(times.back(), 0.0);
  EXPECT_EQ(count_vtu(fs::path(out) / "fluid"), times.size());
  const Json s = Json::parse(read_file(fs::path(out) / "summary.json"));
  EXPECT_EQ(s["status"], "interrupted");
  EXPECT_DOUBLE_EQ(s["simulated_time"].get<double>(), times.back());
}

TEST(Cli, SigintStopsCleanlyEvenWhenInheritedIgnored) {
  check_signal(SIGINT, 130);
}
TEST(Cli, SigtermStopsCleanly) {
  check_signal(SIGTERM, 143);
}

}  // namespace
}  // namespace upm::test
