// Checkpoints and --resume: a run killed at an arbitrary moment and resumed ends bit for bit where
// an uninterrupted run ends; a finished run can be extended; bad checkpoints are clear errors.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <thread>

#include "engine/checkpoint.hpp"
#include "test_support.hpp"

namespace upm::test {
namespace {

using schema::Json;

const std::string kDamBreak = std::string(UPM_CONFIG_DIR) + "/dam_break.json";
const std::string kBallistic = std::string(UPM_CONFIG_DIR) + "/ballistic.json";
const std::string kSmall = "--set /spacing=0.0028575 --set /output/checkpoint_interval=0.02";

std::vector<fs::path> files_of(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".vtu") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// Every frame of `b` equals the frame of the same name in `a`, byte for byte.
void expect_same_frames(const fs::path& a, const fs::path& b) {
  const auto fa = files_of(a), fb = files_of(b);
  ASSERT_EQ(fa.size(), fb.size());
  for (std::size_t k = 0; k < fa.size(); ++k) {
    ASSERT_EQ(fs::relative(fa[k], a), fs::relative(fb[k], b));
    ASSERT_TRUE(read_file(fa[k]) == read_file(fb[k])) << fa[k] << " differs from " << fb[k];
  }
  EXPECT_EQ(read_file(a / "fluid.pvd"), read_file(b / "fluid.pvd"));
}

void expect_same_frames_of(const fs::path& a, const fs::path& b, const std::string& set) {
  const auto fa = files_of(a / set), fb = files_of(b / set);
  ASSERT_EQ(fa.size(), fb.size());
  ASSERT_GT(fa.size(), 2u);
  for (std::size_t k = 0; k < fa.size(); ++k)
    ASSERT_EQ(read_file(fa[k]), read_file(fb[k])) << fa[k];
  EXPECT_EQ(read_file(a / (set + ".pvd")), read_file(b / (set + ".pvd")));
}

// Starts the engine in the background and kills it with `sig` once `ready` holds.
void run_and_kill(const std::string& args, int sig, const std::function<bool()>& ready) {
  const std::string cmd = std::string(UPM_ENGINE_EXE) + " " + args + " > /dev/null 2>&1 & echo $!";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  long pid = 0;
  ASSERT_EQ(std::fscanf(p, "%ld", &pid), 1);
  ::pclose(p);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!ready() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ::kill(static_cast<pid_t>(pid), sig);
  while (::kill(static_cast<pid_t>(pid), 0) == 0)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

std::size_t checkpoint_count(const fs::path& dir) {
  std::size_t n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir / "checkpoints", ec))
    n += e.path().extension() == ".bin";
  return n;
}

// Runs `args` uninterrupted into `full`, and again into `part` killed (SIGKILL) once two
// checkpoints exist, then resumes `part` to the end.
void kill_and_resume(const std::string& args, const fs::path& full, const fs::path& part) {
  const auto r = run_engine(args + " --out " + full.string());
  ASSERT_EQ(r.code, 0) << r.output;
  run_and_kill(args + " --out " + part.string(), SIGKILL,
               [&] { return checkpoint_count(part) >= 2; });
  ASSERT_FALSE(fs::exists(part / "summary.json"));  // it really died before the end
  const auto q = run_engine("--resume " + part.string());
  ASSERT_EQ(q.code, 0) << q.output;
}

TEST(Checkpoint, ResumeAfterSigkillMatchesAnUninterruptedRun) {
  TempDir tmp;
  const fs::path full = tmp.path() / "full", part = tmp.path() / "part";
  ASSERT_EQ(run_engine("--config " + kDamBreak + " " + kSmall + " --out " + full.string()).code, 0);
  // Kill somewhere after the second checkpoint, mid-step.
  run_and_kill("--config " + kDamBreak + " " + kSmall + " --out " + part.string(), SIGKILL,
               [&] { return checkpoint_count(part) >= 2; });
  ASSERT_FALSE(fs::exists(part / "summary.json"));  // it really died before the end
  const auto r = run_engine("--resume " + part.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("resumed at step"), std::string::npos);
  expect_same_frames(full, part);
  const Json a = Json::parse(read_file(full / "summary.json"));
  const Json b = Json::parse(read_file(part / "summary.json"));
  EXPECT_EQ(a["steps"], b["steps"]);
  EXPECT_EQ(a["budget"]["end"], b["budget"]["end"]);
  EXPECT_LE(checkpoint_count(part), 2u);  // the last two are kept
}

TEST(Checkpoint, DemContactHistorySurvivesSigkillAndResume) {
  TempDir tmp;
  const std::string cfg = std::string(UPM_CONFIG_DIR) + "/granular_collapse.json";
  const std::string args =
      " --set /spacing=0.01 --set /time/end=0.3 --set /output/interval=0.02"
      " --set /output/checkpoint_interval=0.04";
  const fs::path full = tmp.path() / "full", part = tmp.path() / "part";
  ASSERT_NO_FATAL_FAILURE(kill_and_resume("--config " + cfg + args, full, part));
  const auto fa = files_of(full), fb = files_of(part);
  ASSERT_EQ(fa.size(), fb.size());
  for (std::size_t k = 0; k < fa.size(); ++k)
    ASSERT_EQ(read_file(fa[k]), read_file(fb[k])) << fa[k];
}

// DEM sub-steps (fixed and as many as each step needs) in the coupled granular flume: the first
// step after a resume takes its sub-steps before that step's neighbour rebuild.
TEST(Checkpoint, DemSubstepsSurviveSigkillAndResume) {
  for (const char* substeps : {"5", "0"}) {
    TempDir tmp;
    const std::string cfg = std::string(UPM_CONFIG_DIR) + "/nthmp_bp5_d10mm.json";
    const std::string args =
        std::string(" --set /spacing=0.01 --set /time/end=0.5 --set /output/interval=0.02") +
        " --set /output/checkpoint_interval=0.04 --set /modules/dem/hertz_mindlin/substeps=" +
        substeps;
    const fs::path full = tmp.path() / "full", part = tmp.path() / "part";
    ASSERT_NO_FATAL_FAILURE(kill_and_resume("--config " + cfg + args, full, part));
    expect_same_frames_of(full, part, "grains");
    expect_same_frames_of(full, part, "fluid");
    EXPECT_EQ(read_file(full / "wave_gauges.csv"), read_file(part / "wave_gauges.csv"));
    const Json a = Json::parse(read_file(full / "summary.json"));
    const Json b = Json::parse(read_file(part / "summary.json"));
    EXPECT_EQ(a["steps"], b["steps"]) << "substeps " << substeps;
    EXPECT_EQ(a["modules"]["dem/hertz_mindlin"], b["modules"]["dem/hertz_mindlin"]);
  }
}

// The coupled state (the Darcy drag's carried velocities and accelerations, the rigid box, its
// contacts with the tank, the wave gauges' series) survives a kill and resume.
// Scott Russell's scene, with its box as the drag box (coupled by the Darcy drag) or as shipped
// (a wall to the water): the frames, the box's trajectory, the gauges and the summary's results
// survive a kill and resume bit for bit.
void expect_scott_russell_resumes(const std::string& extra) {
  TempDir tmp;
  const std::string cfg = std::string(UPM_CONFIG_DIR) + "/scott_russell_d0210.json";
  const std::string args =
      " --set /spacing=0.01 --set /time/end=0.2 --set /output/interval=0.02"
      " --set /output/checkpoint_interval=0.04" +
      extra;
  const fs::path full = tmp.path() / "full", part = tmp.path() / "part";
  ASSERT_NO_FATAL_FAILURE(kill_and_resume("--config " + cfg + args, full, part));
  expect_same_frames_of(full, part, "fluid");
  expect_same_frames_of(full, part, "box");
  EXPECT_EQ(read_file(full / "box_trajectory.csv"), read_file(part / "box_trajectory.csv"));
  EXPECT_EQ(read_file(full / "wave_gauges.csv"), read_file(part / "wave_gauges.csv"));
  const Json a = Json::parse(read_file(full / "summary.json"));
  const Json b = Json::parse(read_file(part / "summary.json"));
  EXPECT_EQ(a["first_crest_amplitude_m"], b["first_crest_amplitude_m"]);
  if (a["modules"].contains("coupling/darcy")) {
    EXPECT_EQ(a["modules"]["coupling/darcy"]["solves"], b["modules"]["coupling/darcy"]["solves"]);
  }
}

TEST(Checkpoint, CoupledSceneSurvivesSigkillAndResume) {
  expect_scott_russell_resumes(
      " --set '/modules/sph/wcsph/solid_walls=[]'"
      " --set '/modules/coupling/darcy={\"permeability\":1e-4}'");
}

TEST(Checkpoint, SolidWallSceneSurvivesSigkillAndResume) {
  expect_scott_russell_resumes("");
}

// A rigid clump: its body state and trajectory rows survive a kill and resume.
TEST(Checkpoint, RigidBodySurvivesSigkillAndResume) {
  TempDir tmp;
  const std::string cfg = std::string(UPM_CONFIG_DIR) + "/granular_collapse.json";
  const std::string args =
      " --set /spacing=0.01 --set /time/end=0.4 --set /output/interval=0.02"
      " --set /output/checkpoint_interval=0.04 --set /domain/min/0=-1"
      " --set /sets/grains/blocks/0/max/1=0.1"
      " --set '/sets/grains/rigid={\"translation\":\"free\",\"rotation\":true}'"
      " --set '/gravity=[3,-9.81]'";
  const fs::path full = tmp.path() / "full", part = tmp.path() / "part";
  ASSERT_NO_FATAL_FAILURE(kill_and_resume("--config " + cfg + args, full, part));
  expect_same_frames_of(full, part, "grains");
  const std::string csv = read_file(full / "grains_trajectory.csv");
  EXPECT_EQ(csv, read_file(part / "grains_trajectory.csv"));
  // A header and one row per frame: t = 0, 0.02, ..., 0.4.
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 22);
  EXPECT_EQ(
      csv.rfind("time_s,x_m,y_m,vx_m_per_s,vy_m_per_s,fx_N,fy_N,angle_rad,omega_rad_per_s", 0), 0u);
}

TEST(Checkpoint, SigtermWritesACheckpointToResumeFrom) {
  TempDir tmp;
  const fs::path full = tmp.path() / "full", part = tmp.path() / "part";
  ASSERT_EQ(run_engine("--config " + kDamBreak + " " + kSmall + " --out " + full.string()).code, 0);
  run_and_kill("--config " + kDamBreak + " " + kSmall + " --out " + part.string(), SIGTERM, [&] {
    return checkpoint_count(part) >= 1 && fs::exists(part / "fluid" / "fluid_000003.vtu");
  });
  const Json s = Json::parse(read_file(part / "summary.json"));
  ASSERT_EQ(s["status"], "interrupted");
  ASSERT_EQ(run_engine("--resume " + part.string()).code, 0);
  expect_same_frames(full, part);
}

TEST(Checkpoint, FinishedRunCanBeExtended) {
  TempDir tmp;
  const fs::path full = tmp.path() / "full", part = tmp.path() / "part";
  ASSERT_EQ(run_engine("--config " + kBallistic + " --out " + full.string()).code, 0);
  ASSERT_EQ(
      run_engine("--config " + kBallistic + " --set /time/end=0.5 --out " + part.string()).code, 0);
  const auto r = run_engine("--resume " + part.string() + " --set /time/end=1.0");
  ASSERT_EQ(r.code, 0) << r.output;
  expect_same_frames(full, part);
  const Json resolved = Json::parse(read_file(part / "resolved_config.json"));
  EXPECT_EQ(resolved["time"]["end"], 1.0);
}

// A run stopped by the DEM overlap guard resumes from its last checkpoint with a raised limit
// (a guard, not physics: the only module parameter a resume may change).
TEST(Checkpoint, GuardStopResumesWithARaisedOverlapLimit) {
  TempDir tmp;
  const fs::path run = tmp.path() / "run";
  const std::string cfg = std::string(UPM_CONFIG_DIR) + "/granular_collapse.json";
  auto r = run_engine("--config " + cfg +
                      " --set /spacing=0.01 --set /time/end=0.3 --set /output/interval=0.01 "
                      "--set /modules/dem/hertz_mindlin/max_overlap=0.002 --out " +
                      run.string());
  ASSERT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("max_overlap=..."), std::string::npos) << r.output;
  r = run_engine("--resume " + run.string() + " --set /modules/dem/hertz_mindlin/max_overlap=0.2");
  EXPECT_EQ(r.code, 0) << r.output;
  r = run_engine("--resume " + run.string() + " --set /modules/dem/hertz_mindlin/poisson=0.2");
  EXPECT_EQ(r.code, 2) << r.output;
}

// The run id of every checkpoint in `dir` (one entry per checkpoint).
std::vector<std::string> checkpoint_run_ids(const fs::path& dir) {
  std::vector<std::string> ids;
  for (const auto& e : fs::directory_iterator(dir / "checkpoints"))
    ids.push_back(load_checkpoint(e.path().string()).meta.at("run_id").get<std::string>());
  return ids;
}

std::string summary_run_id(const fs::path& dir) {
  return Json::parse(read_file(dir / "summary.json")).at("run_id").get<std::string>();
}

// Every file under `dir` with its bytes.
std::map<std::string, std::string> tree_of(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).string()] = read_file(e.path());
  return out;
}

// A second fresh run into a directory that holds a first run's files, with another end time:
// refused without --overwrite (nothing touched), and with it the directory holds only the second
// run, whose --resume continues the second run and no other.
void second_run_into_the_same_directory(double first_end, double second_end) {
  TempDir tmp;
  const fs::path dir = tmp.path() / "run", full = tmp.path() / "full";
  auto end = [](double t) { return " --set /time/end=" + std::to_string(t); };
  ASSERT_EQ(run_engine("--config " + kBallistic + end(first_end) + " --out " + dir.string()).code,
            0);
  const std::string first_id = summary_run_id(dir);
  const auto before = tree_of(dir);

  auto r = run_engine("--config " + kBallistic + end(second_end) + " --out " + dir.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("holds an earlier run's files"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--overwrite"), std::string::npos) << r.output;
  EXPECT_EQ(tree_of(dir), before) << "a refused run changed the directory";
  r = run_engine("--config " + kBallistic + end(second_end) + " --validate-only --out " +
                 dir.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_EQ(run_engine("--config " + kBallistic + end(second_end) +
                       " --validate-only --overwrite --out " + dir.string())
                .code,
            0);
  EXPECT_EQ(tree_of(dir), before) << "--validate-only removed files";

  write_file(dir / "notes.txt", "the user's own file");
  r = run_engine("--config " + kBallistic + end(second_end) + " --overwrite --out " + dir.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string second_id = summary_run_id(dir);
  EXPECT_NE(second_id, first_id);
  for (const auto& id : checkpoint_run_ids(dir))
    EXPECT_EQ(id, second_id) << "a checkpoint of the first run is left";
  EXPECT_EQ(read_file(dir / "notes.txt"), "the user's own file");
  // Only the second run's frames: the same as the second run into an empty directory.
  ASSERT_EQ(run_engine("--config " + kBallistic + end(second_end) + " --out " + full.string()).code,
            0);
  expect_same_frames(full, dir);

  // --resume continues the second run: extended, it ends as one uninterrupted longer run.
  const double longer = 1.0;  // (ballistic leaves its domain at 1.19 s)
  r = run_engine("--resume " + dir.string() + end(longer));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(summary_run_id(dir), second_id);
  const fs::path whole = tmp.path() / "whole";
  ASSERT_EQ(run_engine("--config " + kBallistic + end(longer) + " --out " + whole.string()).code,
            0);
  expect_same_frames(whole, dir);
}

TEST(OutputDirectory, ShorterSecondRunReplacesALongerOneOnlyWithOverwrite) {
  second_run_into_the_same_directory(0.8, 0.4);
}

TEST(OutputDirectory, LongerSecondRunReplacesAShorterOneOnlyWithOverwrite) {
  second_run_into_the_same_directory(0.4, 0.8);
}

// A directory whose checkpoints or summary belong to two runs (copied together by hand) is refused
// by --resume, naming both run ids.
TEST(OutputDirectory, ResumeRefusesADirectoryThatMixesTwoRuns) {
  TempDir tmp;
  const fs::path a = tmp.path() / "a", b = tmp.path() / "b";
  ASSERT_EQ(run_engine("--config " + kBallistic + " --out " + a.string()).code, 0);
  ASSERT_EQ(run_engine("--config " + kBallistic + " --set /time/end=0.5 --out " + b.string()).code,
            0);
  const std::string id_a = summary_run_id(a), id_b = summary_run_id(b);

  const fs::path mixed = tmp.path() / "mixed";
  fs::copy(b, mixed, fs::copy_options::recursive);
  fs::copy_file(a / "summary.json", mixed / "summary.json", fs::copy_options::overwrite_existing);
  auto r = run_engine("--resume " + mixed.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(id_a), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(id_b), std::string::npos) << r.output;

  fs::remove_all(mixed);
  fs::copy(b, mixed, fs::copy_options::recursive);
  const fs::path newest_of_a = latest_checkpoint(a.string());
  fs::copy_file(newest_of_a, mixed / "checkpoints" / "ckpt_999999999.bin");
  r = run_engine("--resume " + mixed.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("mixes two runs"), std::string::npos) << r.output;
  EXPECT_EQ(run_engine("--resume " + b.string()).code, 0);
  EXPECT_EQ(run_engine("--resume " + b.string() + " --overwrite").code, 2);
}

TEST(Checkpoint, BadCheckpointsAreClearErrors) {
  TempDir tmp;
  const fs::path run = tmp.path() / "run";
  auto r = run_engine("--resume " + tmp.str("nothing_here"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("no checkpoint"), std::string::npos) << r.output;

  ASSERT_EQ(run_engine("--config " + kBallistic + " --out " + run.string()).code, 0);
  r = run_engine("--resume " + run.string() + " --set /spacing=0.1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("may change only"), std::string::npos) << r.output;
  EXPECT_EQ(run_engine("--resume " + run.string() + " --config " + kBallistic).code, 2);

  const std::string latest = latest_checkpoint(run.string());
  std::string bytes = read_file(latest);
  bytes[bytes.size() / 2] ^= 0x5a;  // a flipped bit
  write_file(latest, bytes);
  r = run_engine("--resume " + run.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("corrupt"), std::string::npos) << r.output;

  write_file(latest, bytes.substr(0, 20));  // truncated
  EXPECT_EQ(run_engine("--resume " + run.string()).code, 2);
  write_file(latest, "{\"not\": \"a checkpoint\"}");
  r = run_engine("--resume " + run.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("not a UPM checkpoint"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// Every shipped scene, at reduced size: 1 and 2 threads give identical frames.
TEST(Determinism, EveryShippedSceneIsThreadCountIndependent) {
  const std::vector<std::pair<std::string, std::string>> scenes = {
      {"ballistic.json", ""},
      {"hydrostatic.json", " --set /spacing=0.02 --set /time/end=0.2"},
      {"dam_break.json", " --set /spacing=0.0028575 --set /time/end=0.1"},
      {"granular_collapse.json", " --set /spacing=0.01 --set /time/end=0.1"},
      {"scott_russell_d0116.json", " --set /spacing=0.01 --set /time/end=0.05"},
      {"scott_russell_d0210.json", " --set /spacing=0.01 --set /time/end=0.05"},
      {"scott_russell_d0288.json", " --set /spacing=0.01 --set /time/end=0.05"},
      // to 0.2 s after the release: the grains in the water (sub-steps, drag, the water they
      // displace, rolling resistance)
      {"nthmp_bp5_d10mm.json", " --set /spacing=0.01 --set /time/end=0.5"},
      // the same in water that shares the grains' space (coupling/darcy buoyancy)
      {"nthmp_bp5_d10mm_shared_space.json", " --set /spacing=0.01 --set /time/end=0.5"},
      {"huangping.json",
       " --set /spacing=4 --set /time/end=0.3 --set /modules/dem/hertz_mindlin/release_time=0.1 "
       "--set /domain/min=[-135,-150] --set /domain/max=[880,125]"},
  };
  for (const auto& [name, args] : scenes) {
    TempDir tmp;
    const std::string cfg = std::string(UPM_CONFIG_DIR) + "/" + name;
    for (const int t : {1, 2})
      ASSERT_EQ(run_engine("--config " + cfg + args + " --threads " + std::to_string(t) +
                           " --out " + tmp.str(std::to_string(t)))
                    .code,
                0)
          << name;
    const auto fa = files_of(tmp.path() / "1"), fb = files_of(tmp.path() / "2");
    ASSERT_EQ(fa.size(), fb.size()) << name;
    for (std::size_t k = 0; k < fa.size(); ++k)
      ASSERT_EQ(read_file(fa[k]), read_file(fb[k])) << name << " " << fa[k];
    for (const char* csv :
         {"wave_gauges.csv", "box_trajectory.csv", "runup.csv", "slide_centroid.csv"}) {
      if (!fs::exists(tmp.path() / "1" / csv)) continue;
      EXPECT_EQ(read_file(tmp.path() / "1" / csv), read_file(tmp.path() / "2" / csv)) << csv;
    }
  }
  // Every shipped scene is covered.
  std::size_t shipped = 0;
  for (const auto& e : fs::directory_iterator(UPM_CONFIG_DIR))
    shipped += e.path().extension() == ".json";
  EXPECT_EQ(shipped, scenes.size());
}

// The output directory vanishing during the run stops it with a clear message (exit 1).
TEST(OutputFailure, VanishedOutputDirectoryStopsTheRun) {
  TempDir tmp;
  const fs::path out = tmp.path() / "run";
  const std::string cmd = std::string(UPM_ENGINE_EXE) + " --config " + kBallistic +
                          " --set /time/dt_max=1e-6 --set /time/end=2 --out " + out.string() +
                          " > " + tmp.str("log") +
                          " 2>&1 & pid=$!; "
                          "while [ ! -f " +
                          (out / "fluid.pvd").string() +
                          " ]; do sleep 0.01; done; "
                          "sleep 0.2; rm -rf " +
                          out.string() + "; wait $pid; echo $? > " + tmp.str("rc");
  ASSERT_EQ(std::system(("bash -c '" + cmd + "'").c_str()), 0);
  EXPECT_EQ(read_file(tmp.path() / "rc"), "1\n");
  const std::string log = read_file(tmp.path() / "log");
  EXPECT_NE(log.find("error: output failed"), std::string::npos) << log;
}

// A full disk, as the kernel reports it to a writer that may not grow a file (a file-size limit:
// writes fail with EFBIG, SIGXFSZ ignored): an extension of a finished run stops with the output
// error, and the run's last checkpoint is intact, so the extension succeeds once there is room.
TEST(OutputFailure, FullDiskStopsTheRunAndKeepsTheLastCheckpoint) {
  TempDir tmp;
  const fs::path out = tmp.path() / "run";
  ASSERT_EQ(
      run_engine("--config " + kBallistic + " --set /time/end=0.5 --out " + out.string()).code, 0);
  const std::string limited = "bash -c 'trap \"\" XFSZ; ulimit -f 1; exec " +
                              std::string(UPM_ENGINE_EXE) + " --resume " + out.string() +
                              " --set /time/end=1.0' > " + tmp.str("log") + " 2>&1";
  const int status = std::system(limited.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string log = read_file(tmp.path() / "log");
  EXPECT_NE(log.find("error: output failed"), std::string::npos) << log;
  for (const auto& e : fs::directory_iterator(out / "checkpoints"))  // no half-written checkpoint
    EXPECT_EQ(e.path().extension(), ".bin") << e.path();
  const auto r = run_engine("--resume " + out.string() + " --set /time/end=1.0");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("resumed at step"), std::string::npos);
}

}  // namespace
}  // namespace upm::test
