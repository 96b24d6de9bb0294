#pragma once
// Checkpoint files: magic "SDVCKPT\0", format version, the object's payload, and a checksum.
// Written atomically (temporary file, fsync, rename); the previous checkpoint is kept as
// <path>.prev until the new one is complete, so a crash at any moment leaves a good checkpoint.
#include <sdv/core/binary_io.hpp>
#include <sdv/core/error.hpp>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

namespace sdv::io {

inline constexpr char kCheckpointMagic[8] = {'S', 'D', 'V', 'C', 'K', 'P', 'T', '\0'};
// 2: the phase-2 divergence guard's state (issue 14). 3: the phase-1 diagnostics of a run started
// from a fit (whose values were not trained in this run); version 2 files still load.
inline constexpr std::uint32_t kCheckpointVersion = 3;
inline constexpr std::uint32_t kOldestCheckpointVersion = 2;

template <class T>
void save_checkpoint(const std::string& path, const T& object) {
  BinaryWriter w;
  w.put_bytes(kCheckpointMagic, sizeof kCheckpointMagic);
  w.put<std::uint32_t>(kCheckpointVersion);
  object.write_checkpoint(w);  // throws (and writes nothing) if the state is not finite
  w.finish();
  write_file_atomically(path, w.bytes(), /*keep_previous=*/true);
}

/// Loads `path`; when it is missing or unreadable, falls back to <path>.prev (a crash between
/// the two renames of a save leaves only that one). Returns the file actually loaded.
template <class T>
std::string load_checkpoint_or_previous(const std::string& path, T& object);

/// Opens a framed file (checksum, then `magic` and `version`), hands the payload to `read` and
/// checks that it consumed all of it. `what` names the kind of file in errors.
/// The same for formats `oldest`..`newest`; `read(r, version)` gets the file's version.
template <class F>
void read_framed_file_versions(const std::string& path, const char (&magic)[8], std::uint32_t oldest,
                               std::uint32_t newest, const char* what, F&& read) {
  BinaryReader r = BinaryReader::from_file(path);
  r.verify_checksum();
  char got[8];
  r.get_bytes(got, sizeof got, "magic");
  if (std::memcmp(got, magic, sizeof got) != 0)
    throw IoError(std::string("not an sdv ") + what, path, std::string("magic ") + magic, "other bytes");
  const auto v = r.get<std::uint32_t>("format_version");
  if (v < oldest || v > newest)
    throw IoError(std::string("unsupported ") + what + " version", path,
                  oldest == newest ? to_text(newest) : to_text(oldest) + " to " + to_text(newest), to_text(v));
  read(r, v);
  r.expect_end();
}

template <class F>
void read_framed_file(const std::string& path, const char (&magic)[8], std::uint32_t version, const char* what, F&& read) {
  read_framed_file_versions(path, magic, version, version, what, [&](BinaryReader& r, std::uint32_t) { read(r); });
}

template <class T>
void load_checkpoint(const std::string& path, T& object) {
  read_framed_file_versions(path, kCheckpointMagic, kOldestCheckpointVersion, kCheckpointVersion, "checkpoint",
                            [&](BinaryReader& r, std::uint32_t v) { object.read_checkpoint(r, v); });
}

template <class T>
std::string load_checkpoint_or_previous(const std::string& path, T& object) {
  try {
    load_checkpoint(path, object);
    return path;
  } catch (const IoError& first) {
    if (!std::filesystem::exists(path + ".prev")) throw;
    try {
      load_checkpoint(path + ".prev", object);
    } catch (const IoError&) {
      throw first;
    }
    return path + ".prev";
  }
}

/// Phase-1 fit files (SdvPipeline::write_fit): the same framing as checkpoints, their own magic.
inline constexpr char kFitMagic[8] = {'S', 'D', 'V', 'F', 'I', 'T', '\0', '\0'};
// 2: the reward scale the models were fitted to (checked by --models); version 1 files still load.
inline constexpr std::uint32_t kFitVersion = 2;
inline constexpr std::uint32_t kOldestFitVersion = 1;

template <class T>
void save_fit(const std::string& path, T& object) {
  BinaryWriter w;
  w.put_bytes(kFitMagic, sizeof kFitMagic);
  w.put<std::uint32_t>(kFitVersion);
  object.write_fit(w);
  w.finish();
  write_file_atomically(path, w.bytes());
}

/// Whether `path` starts like a phase-1 fit (else it may be a models file).
inline bool is_fit_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  char magic[8] = {};
  const bool ok = std::fread(magic, 1, sizeof magic, f) == sizeof magic && std::memcmp(magic, kFitMagic, sizeof magic) == 0;
  std::fclose(f);
  return ok;
}

/// Opens a fit file, checks its checksum and framing, and hands the payload to `read(r, version)`.
template <class F>
void read_fit_file(const std::string& path, F&& read) {
  read_framed_file_versions(path, kFitMagic, kOldestFitVersion, kFitVersion, "phase-1 fit", read);
}

template <class T>
void load_fit(const std::string& path, T& object) {
  read_fit_file(path, [&](BinaryReader& r, std::uint32_t v) { object.read_fit(r, v); });
}

}  // namespace sdv::io
