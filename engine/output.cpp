#include "engine/output.hpp"

#include <vtkCellArray.h>
#include <vtkCellType.h>
#include <vtkDoubleArray.h>
#include <vtkErrorCode.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkTypeInt64Array.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <numeric>
#include <sstream>

#include "engine/errors.hpp"

namespace upm {

namespace fs = std::filesystem;

template <int D>
SetSnapshot snapshot(const ParticleSet<D>& set, double time) {
  SetSnapshot s;
  s.set = set.name();
  s.time = time;
  s.n = set.size();
  s.points.assign(3 * s.n, 0.0);
  const auto& x = set.position();
  for (std::size_t i = 0; i < s.n; ++i)
    for (int d = 0; d < D; ++d)
      s.points[3 * i + d] = x[i][d];
  for (const FieldBase* f : set.fields()) {
    if (!f->output()) continue;
    if (f->type() == typeid(double)) {
      const auto& v = static_cast<const Field<double>*>(f)->data;
      s.arrays.push_back({f->name(), 1, v});
    } else if (f->type() == typeid(Vec<D>)) {
      const auto& v = static_cast<const Field<Vec<D>>*>(f)->data;
      SetSnapshot::Array a{f->name(), 3, std::vector<double>(3 * s.n, 0.0)};
      for (std::size_t i = 0; i < s.n; ++i)
        for (int d = 0; d < D; ++d)
          a.values[3 * i + d] = v[i][d];
      s.arrays.push_back(std::move(a));
    } else if (D == 2 && f->type() == typeid(Rot<D>)) {  // about z: one component
      const auto& v = static_cast<const Field<Rot<D>>*>(f)->data;
      SetSnapshot::Array a{f->name(), 1, std::vector<double>(s.n)};
      for (std::size_t i = 0; i < s.n; ++i)
        a.values[i] = v[i][0];
      s.arrays.push_back(std::move(a));
    } else if (f->type() == typeid(Id)) {
      const auto& v = static_cast<const Field<Id>*>(f)->data;
      s.ids.assign(v.begin(), v.end());
    }
  }
  return s;
}

template SetSnapshot snapshot<2>(const ParticleSet<2>&, double);
template SetSnapshot snapshot<3>(const ParticleSet<3>&, double);

void write_text_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(tmp, "cannot open for writing");
    out << text;
    out.flush();
    if (!out) throw IoError(tmp, "write failed (disk full?)");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw IoError(path, "cannot rename from " + tmp + ": " + ec.message());
}

void write_vtu(const SetSnapshot& s, const std::string& path) {
  const auto n = static_cast<vtkIdType>(s.n);
  // Zero-copy: the VTK arrays point into the snapshot, which outlives the writer (save = 1).
  vtkNew<vtkDoubleArray> coords;
  coords->SetNumberOfComponents(3);
  coords->SetArray(const_cast<double*>(s.points.data()), 3 * n, 1);
  vtkNew<vtkPoints> points;
  points->SetData(coords);

  std::vector<vtkIdType> offsets(s.n + 1), connectivity(s.n);
  std::iota(offsets.begin(), offsets.end(), vtkIdType{0});
  std::iota(connectivity.begin(), connectivity.end(), vtkIdType{0});
  vtkNew<vtkIdTypeArray> off, conn;
  off->SetArray(offsets.data(), n + 1, 1);
  conn->SetArray(connectivity.data(), n, 1);
  vtkNew<vtkCellArray> cells;
  cells->SetData(off, conn);

  vtkNew<vtkUnstructuredGrid> grid;
  grid->SetPoints(points);
  grid->SetCells(VTK_VERTEX, cells);
  for (const auto& a : s.arrays) {
    vtkNew<vtkDoubleArray> arr;
    arr->SetName(a.name.c_str());
    arr->SetNumberOfComponents(a.components);
    arr->SetArray(const_cast<double*>(a.values.data()), a.components * n, 1);
    grid->GetPointData()->AddArray(arr);
  }
  if (!s.ids.empty()) {
    vtkNew<vtkTypeInt64Array> ids;
    ids->SetName("id");
    ids->SetArray(const_cast<long long*>(s.ids.data()), n, 1);
    grid->GetPointData()->AddArray(ids);
  }

  const std::string tmp = path + ".tmp";
  vtkNew<vtkXMLUnstructuredGridWriter> writer;
  writer->SetFileName(tmp.c_str());
  writer->SetInputData(grid);
  writer->SetDataModeToAppended();
  writer->EncodeAppendedDataOff();
  writer->SetCompressorTypeToNone();
  if (writer->Write() != 1 || writer->GetErrorCode() != vtkErrorCode::NoError) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw IoError(path, std::string("VTK writer failed: ") +
                            vtkErrorCode::GetStringFromErrorCode(writer->GetErrorCode()));
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw IoError(path, "cannot rename from " + tmp + ": " + ec.message());
}

nlohmann::ordered_json SeriesWriter::entries(std::size_t k) const {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const auto& [t, file] : entries_.at(k))
    out.push_back({t, file});
  return out;
}

void SeriesWriter::set_entries(std::size_t k, const nlohmann::ordered_json& e, int frames) {
  entries_.at(k).clear();
  for (const auto& item : e)
    entries_[k].emplace_back(item[0].get<double>(), item[1].get<std::string>());
  frames_ = frames;
}

SeriesWriter::SeriesWriter(std::string out_dir, const std::vector<std::string>& sets)
    : dir_(std::move(out_dir)), sets_(sets), entries_(sets.size()) {
  for (const auto& s : sets_) {
    const fs::path sub = fs::path(dir_) / s;
    std::error_code ec;
    fs::create_directories(sub, ec);
    if (ec) throw IoError(sub.string(), "cannot create directory: " + ec.message());
  }
}

namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// A frame of folder `folder`: <folder>_<digits>.vtu (or its temporary .vtu.tmp).
bool is_frame(const std::string& folder, const std::string& name) {
  const std::string stem = ends_with(name, ".vtu")       ? name.substr(0, name.size() - 4)
                           : ends_with(name, ".vtu.tmp") ? name.substr(0, name.size() - 8)
                                                         : std::string();
  if (stem.size() <= folder.size() + 1 || stem.compare(0, folder.size() + 1, folder + "_") != 0)
    return false;
  return std::all_of(stem.begin() + static_cast<long>(folder.size()) + 1, stem.end(),
                     [](unsigned char c) { return std::isdigit(c) != 0; });
}

bool is_run_file(const std::string& name) {
  return name == "summary.json" || name == "resolved_config.json" || name == "wave_gauges.csv" ||
         name == "runup.csv" || ends_with(name, ".pvd") || ends_with(name, "_trajectory.csv") ||
         ends_with(name, "_centroid.csv");
}

bool holds_frames(const fs::path& folder) {
  std::error_code ec;
  const std::string name = folder.filename().string();
  for (const auto& e : fs::directory_iterator(folder, ec))
    if (is_frame(name, e.path().filename().string())) return true;
  return false;
}

}  // namespace

std::vector<std::string> earlier_run_files(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (e.is_directory(ec)) {
      if (name == "checkpoints" || name == "at_failure" || holds_frames(e.path()))
        out.push_back(name + "/");
    } else if (is_run_file(name)) {
      out.push_back(name);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

void remove_earlier_run(const std::string& dir) {
  for (const auto& entry : earlier_run_files(dir)) {
    const fs::path p = fs::path(dir) / entry;
    std::error_code ec;
    if (entry.back() != '/') {
      fs::remove(p, ec);
    } else if (entry == "checkpoints/" || entry == "at_failure/") {
      fs::remove_all(p, ec);
    } else {
      const std::string folder = entry.substr(0, entry.size() - 1);
      std::vector<fs::path> frames;
      for (const auto& e : fs::directory_iterator(p, ec))
        if (is_frame(folder, e.path().filename().string())) frames.push_back(e.path());
      for (const auto& f : frames) {
        fs::remove(f, ec);
        if (ec) throw IoError(f.string(), "cannot remove the earlier run's frame: " + ec.message());
      }
      if (fs::is_empty(p, ec)) fs::remove(p, ec);
      ec.clear();
    }
    if (ec) throw IoError(p.string(), "cannot remove the earlier run's file: " + ec.message());
  }
}

void SeriesWriter::write(const std::vector<SetSnapshot>& frame, int index) {
  for (std::size_t k = 0; k < sets_.size(); ++k) {
    const SetSnapshot& s = frame.at(k);
    std::ostringstream name;
    name << sets_[k] << "/" << sets_[k] << "_" << std::setw(6) << std::setfill('0') << index
         << ".vtu";
    write_vtu(s, (fs::path(dir_) / name.str()).string());
    entries_[k].emplace_back(s.time, name.str());

    std::ostringstream pvd;
    pvd << "<?xml version=\"1.0\"?>\n"
        << "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
        << "  <Collection>\n";
    pvd << std::setprecision(17);
    for (const auto& [t, file] : entries_[k])
      pvd << "    <DataSet timestep=\"" << t << "\" group=\"\" part=\"0\" file=\"" << file
          << "\"/>\n";
    pvd << "  </Collection>\n</VTKFile>\n";
    write_text_atomic((fs::path(dir_) / (sets_[k] + ".pvd")).string(), pvd.str());
  }
  ++frames_;
}

BackgroundWriter::BackgroundWriter() : thread_([this] { loop(); }) {}

BackgroundWriter::~BackgroundWriter() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void BackgroundWriter::loop() {
  std::unique_lock<std::mutex> lock(m_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || busy_; });
    if (busy_) {
      auto job = std::move(job_);
      lock.unlock();
      try {
        job();
      } catch (...) {
        lock.lock();
        if (!error_) error_ = std::current_exception();
        lock.unlock();
      }
      lock.lock();
      busy_ = false;
      cv_.notify_all();
    } else if (stop_) {
      return;
    }
  }
}

void BackgroundWriter::submit(std::function<void()> job) {
  std::unique_lock<std::mutex> lock(m_);
  cv_.wait(lock, [this] { return !busy_; });
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  job_ = std::move(job);
  busy_ = true;
  cv_.notify_all();
}

void BackgroundWriter::finish() {
  std::unique_lock<std::mutex> lock(m_);
  cv_.wait(lock, [this] { return !busy_; });
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

}  // namespace upm
