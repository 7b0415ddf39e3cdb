#include "engine/checkpoint.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "engine/errors.hpp"

namespace upm {

namespace fs = std::filesystem;
using schema::Json;

namespace {

constexpr char kMagic[8] = {'U', 'P', 'M', 'C', 'K', 'P', 'T', '1'};

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s)
    h = (h ^ c) * 1099511628211ull;
  return h;
}

template <int D>
std::string type_tag(const FieldBase& f) {
  if (f.type() == typeid(double)) return "f64";
  if (f.type() == typeid(Vec<D>)) return "vec" + std::to_string(D);
  if (f.type() == typeid(Id)) return "i64";
  return "bytes" + std::to_string(f.element_size());
}

class Writer {
 public:
  void raw(const void* p, std::size_t n) { buf.append(static_cast<const char*>(p), n); }
  template <class T>
  void pod(T v) {
    raw(&v, sizeof v);
  }
  void str(const std::string& s) {
    pod<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    raw(s.data(), s.size());
  }
  std::string buf;
};

class Reader {
 public:
  Reader(const std::string& b, std::string path) : buf_(b), path_(std::move(path)) {}
  void raw(void* p, std::size_t n) {
    need(n);
    std::memcpy(p, buf_.data() + pos_, n);
    pos_ += n;
  }
  template <class T>
  T pod() {
    T v;
    raw(&v, sizeof v);
    return v;
  }
  std::string bytes(std::size_t n) {
    need(n);
    std::string s = buf_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  std::string str() { return bytes(pod<std::uint32_t>()); }
  std::size_t pos() const { return pos_; }

 private:
  void need(std::size_t n) {
    if (n > buf_.size() || pos_ > buf_.size() - n)
      throw ConfigError(path_, "checkpoint is truncated");
  }
  const std::string& buf_;
  std::string path_;
  std::size_t pos_ = 0;
};

long long step_of(const fs::path& p) {
  const std::string name = p.filename().string();  // ckpt_000000123.bin
  if (name.rfind("ckpt_", 0) != 0 || p.extension() != ".bin") return -1;
  try {
    return std::stoll(name.substr(5, name.size() - 9));
  } catch (...) {
    return -1;
  }
}

std::vector<fs::path> checkpoints_of(const std::string& run_dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(run_dir) / "checkpoints", ec))
    if (step_of(e.path()) >= 0) out.push_back(e.path());
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return step_of(a) < step_of(b); });
  return out;
}

}  // namespace

std::string checkpoint_path(const std::string& run_dir, long long step) {
  std::ostringstream name;
  name << "ckpt_" << std::setw(9) << std::setfill('0') << step << ".bin";
  return (fs::path(run_dir) / "checkpoints" / name.str()).string();
}

template <int D>
void save_checkpoint(const std::string& path, const Scene<D>& sc, const Json& meta) {
  Writer w;
  w.raw(kMagic, sizeof kMagic);
  const std::string m = meta.dump();
  w.pod<std::uint64_t>(m.size());
  w.raw(m.data(), m.size());
  w.pod<std::uint32_t>(static_cast<std::uint32_t>(sc.sets.size()));
  for (const auto& s : sc.sets) {
    w.str(s->name());
    w.pod<std::uint64_t>(s->size());
    w.pod<std::uint32_t>(static_cast<std::uint32_t>(s->fields().size()));
    for (const FieldBase* f : s->fields()) {
      w.str(f->name());
      w.str(type_tag<D>(*f));
      const std::uint64_t len = f->element_size() * s->size();
      w.pod<std::uint64_t>(len);
      w.raw(f->bytes(), len);
    }
  }
  w.pod<std::uint64_t>(fnv1a(w.buf));

  std::error_code ec;
  fs::create_directories(fs::path(path).parent_path(), ec);
  if (ec) throw IoError(path, "cannot create the checkpoint directory: " + ec.message());
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(tmp, "cannot open for writing");
    out.write(w.buf.data(), static_cast<std::streamsize>(w.buf.size()));
    out.flush();
    if (!out) throw IoError(tmp, "write failed (disk full?)");
  }
  fs::rename(tmp, path, ec);
  if (ec) throw IoError(path, "cannot rename from " + tmp + ": " + ec.message());
}

CheckpointData load_checkpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, "cannot read the checkpoint");
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string buf = ss.str();
  if (buf.size() < sizeof kMagic + 16 || std::memcmp(buf.data(), kMagic, sizeof kMagic) != 0)
    throw ConfigError(path, "not a UPM checkpoint (or one of an incompatible format)");
  std::uint64_t stored;
  std::memcpy(&stored, buf.data() + buf.size() - 8, 8);
  if (stored != fnv1a(buf.substr(0, buf.size() - 8)))
    throw ConfigError(path,
                      "checkpoint is corrupt (checksum mismatch); delete it to resume from "
                      "the previous one");
  Reader r(buf, path);
  char magic[8];
  r.raw(magic, 8);
  CheckpointData d;
  try {
    d.meta = Json::parse(r.bytes(r.pod<std::uint64_t>()));
  } catch (const Json::parse_error&) {
    throw ConfigError(path, "checkpoint metadata is unreadable");
  }
  if (d.meta.value("format", 0) != kCheckpointFormat)
    throw ConfigError(path, "checkpoint format " + d.meta.value("format", Json()).dump() +
                                " is not this engine's (" + std::to_string(kCheckpointFormat) +
                                ")");
  const auto nsets = r.pod<std::uint32_t>();
  for (std::uint32_t k = 0; k < nsets; ++k) {
    CheckpointData::SetBlob s;
    s.name = r.str();
    s.n = r.pod<std::uint64_t>();
    const auto nf = r.pod<std::uint32_t>();
    for (std::uint32_t f = 0; f < nf; ++f) {
      CheckpointData::FieldBlob b;
      b.name = r.str();
      b.tag = r.str();
      b.bytes = r.bytes(r.pod<std::uint64_t>());
      s.fields.push_back(std::move(b));
    }
    d.sets.push_back(std::move(s));
  }
  return d;
}

template <int D>
void apply_checkpoint(const CheckpointData& d, Scene<D>& sc) {
  if (d.sets.size() != sc.sets.size())
    throw ConfigError("/sets", "the scene's particle sets do not match the checkpoint's");
  for (const auto& blob : d.sets) {
    ParticleSet<D>* s = sc.find(blob.name);
    if (!s) throw ConfigError("/sets/" + blob.name, "set of the checkpoint is not in the scene");
    s->resize(blob.n);
    if (blob.fields.size() != s->fields().size())
      throw ConfigError("/sets/" + blob.name, "fields differ from the checkpoint's");
    for (const auto& fb : blob.fields) {
      FieldBase* f = s->field(fb.name);
      if (!f || type_tag<D>(*f) != fb.tag || fb.bytes.size() != f->element_size() * blob.n)
        throw ConfigError("/sets/" + blob.name,
                          "field '" + fb.name + "' does not match the checkpoint's");
      std::memcpy(f->bytes(), fb.bytes.data(), fb.bytes.size());
    }
  }
}

namespace {

// The run id in a checkpoint's metadata, read from its head only; "" for a checkpoint written
// before run ids, or one whose head is unreadable (load_checkpoint reports that one in full).
std::string run_id_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8];
  std::uint64_t len = 0;
  if (!in.read(magic, 8) || std::memcmp(magic, kMagic, 8) != 0 ||
      !in.read(reinterpret_cast<char*>(&len), 8) || len > (std::uint64_t{1} << 32))
    return "";
  std::string meta(len, '\0');
  if (!in.read(meta.data(), static_cast<std::streamsize>(len))) return "";
  const Json j = Json::parse(meta, nullptr, false);
  return j.is_object() ? j.value("run_id", "") : "";
}

}  // namespace

std::string latest_checkpoint(const std::string& run_dir) {
  const auto all = checkpoints_of(run_dir);
  if (all.empty())
    throw ConfigError(run_dir, "no checkpoint to resume from (looked in " +
                                   (fs::path(run_dir) / "checkpoints").string() + ")");
  const std::string id = run_id_of(all.back());
  for (const auto& c : all) {
    const std::string other = run_id_of(c);
    if (!other.empty() && !id.empty() && other != id)
      throw ConfigError(c.string(), "belongs to run " + other + ", the newest checkpoint " +
                                        all.back().filename().string() + " to run " + id +
                                        ": the directory mixes two runs; start afresh with "
                                        "--overwrite, or remove the other run's checkpoints");
  }
  const fs::path summary = fs::path(run_dir) / "summary.json";
  std::ifstream in(summary);
  if (in && !id.empty()) {
    const Json s = Json::parse(in, nullptr, false);
    const std::string sid = s.is_object() ? s.value("run_id", "") : "";
    if (!sid.empty() && sid != id)
      throw ConfigError(summary.string(),
                        "belongs to run " + sid + ", the checkpoints to run " + id +
                            ": --resume continues only the run its checkpoints belong to; start "
                            "afresh with --overwrite");
  }
  return all.back().string();
}

void prune_checkpoints(const std::string& run_dir, int keep) {
  auto all = checkpoints_of(run_dir);
  std::error_code ec;
  for (std::size_t k = 0; k + keep < all.size(); ++k)
    fs::remove(all[k], ec);
}

template void save_checkpoint<2>(const std::string&, const Scene<2>&, const Json&);
template void save_checkpoint<3>(const std::string&, const Scene<3>&, const Json&);
template void apply_checkpoint<2>(const CheckpointData&, Scene<2>&);
template void apply_checkpoint<3>(const CheckpointData&, Scene<3>&);

}  // namespace upm
