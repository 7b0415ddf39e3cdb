// Checkpoints: everything needed to continue a run bit for bit, in one binary file.
//
// Layout: "UPMCKPT1", u64 length + JSON meta (format, version, dimension, resolved config, the time
// loop's state, each module's save_state()), u32 set count, then per set its name, particle count
// and every field (name, type tag, raw bytes in memory order), and a trailing FNV-1a 64 checksum of
// all that precedes it. Written under a temporary name and renamed, so a checkpoint on disk is
// always complete; the last two are kept in <out>/checkpoints/.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/scene.hpp"

namespace upm {

struct CheckpointData {
  schema::Json meta;
  struct FieldBlob {
    std::string name, tag;
    std::string bytes;
  };
  struct SetBlob {
    std::string name;
    std::uint64_t n = 0;
    std::vector<FieldBlob> fields;
  };
  std::vector<SetBlob> sets;
};

constexpr int kCheckpointFormat = 1;

template <int D>
void save_checkpoint(const std::string& path, const Scene<D>& scene, const schema::Json& meta);

// Throws ConfigError naming the file for a missing, truncated, corrupt or incompatible checkpoint.
CheckpointData load_checkpoint(const std::string& path);

// Replaces the particle fields of the scene's sets with the checkpoint's. Throws ConfigError if
// the scene does not match the checkpoint (other sets or fields).
template <int D>
void apply_checkpoint(const CheckpointData& data, Scene<D>& scene);

// The newest checkpoint of a run directory. Throws ConfigError if there is none, or if the
// directory's checkpoints or its summary.json carry different run ids (two runs mixed).
std::string latest_checkpoint(const std::string& run_dir);

// Deletes all but the `keep` newest checkpoints of a run directory.
void prune_checkpoints(const std::string& run_dir, int keep);

std::string checkpoint_path(const std::string& run_dir, long long step);

}  // namespace upm
