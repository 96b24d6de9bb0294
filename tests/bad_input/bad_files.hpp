#pragma once
// Malformed inputs for sdv's loaders, shared by the bad-input gtest (sdv_test_bad_input), the
// helper that writes them for the program-level driver (sdv_bad_input_files) and the fuzz seed
// corpus generator.
//
//  * D4RL HDF5 files: a declarative description (key -> array or string) written with the raw
//    HDF5 C API, so each case changes exactly one thing of a good file (a missing key, a wrong
//    type, shape, row count, a NaN, a huge declared size, ...). Every case names the key the
//    loader's message must mention.
//  * Raw byte mutations of any file: truncations, garbage, appended bytes.
#include <sdv/core/binary_io.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#if defined(SDV_WITH_HDF5)
#include <sdv/data/d4rl_hdf5.hpp>
#endif

namespace sdv::bad_input {

inline std::string read_bytes(const std::string& path) { return read_whole_file(path); }

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// Deterministic garbage (splitmix64), so a failing case can be reproduced from its name.
inline std::string garbage(std::size_t n, std::uint64_t seed) {
  std::string s(n, '\0');
  std::uint64_t x = seed * 0x9E3779B97F4A7C15ull + 1;
  for (std::size_t i = 0; i < n; ++i) {
    x += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = x;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    s[i] = static_cast<char>((z ^ (z >> 31)) & 0xFF);
  }
  return s;
}

/// Truncation lengths that cover a file of `size` bytes: every length up to 64, then every
/// `step` bytes, and the last 16 lengths (size-1, size-2, ...).
inline std::vector<std::size_t> truncation_lengths(std::size_t size, std::size_t step) {
  std::vector<std::size_t> out;
  for (std::size_t n = 0; n < size && n <= 64; ++n) out.push_back(n);
  for (std::size_t n = 65; n < size; n += step) out.push_back(n);
  for (std::size_t k = 16; k >= 1; --k)
    if (size >= k && size - k > 64 && (out.empty() || out.back() < size - k)) out.push_back(size - k);
  return out;
}

/// Replaces the trailing FNV-1a checksum of a BinaryWriter file so that a mutated body passes
/// verify_checksum and reaches the parser.
inline std::string fix_checksum(std::string bytes) {
  if (bytes.size() < 8) return bytes;
  const std::size_t body = bytes.size() - 8;
  const std::uint64_t h = fnv1a64(bytes.data(), body);
  std::memcpy(bytes.data() + body, &h, 8);
  return bytes;
}
/// Appends a valid checksum to `body` (a file that is all body).
inline std::string with_checksum(std::string body) {
  const std::uint64_t h = fnv1a64(body.data(), body.size());
  body.append(reinterpret_cast<const char*>(&h), 8);
  return body;
}

#if defined(SDV_WITH_HDF5)

/// One object of a D4RL-layout test file.
struct H5Item {
  enum class As {
    Numeric,          // `values` (row-major) as `file_type` with `dims`
    Text,             // scalar variable-length UTF-8 string (h5py's str)
    FixedText,        // scalar fixed-length string of `text`'s size (or `fixed_size`)
    Compound,         // a compound {double x; int y} array with `dims`
    Opaque,           // opaque bytes with `dims`
    Group,            // an empty group
    Unallocated,      // contiguous `file_type` array with `dims`, storage never written
    Chunked,          // chunked, extendable `file_type` array with `dims`, nothing written
    NullSpace,        // a dataset with an H5S_NULL dataspace
    ExternalLink,     // an external link to `text` (file) : "/observations"
    SoftLink,         // a soft link to `text` (a path in this file)
    Attribute,        // a scalar attribute of the parent group: Numeric (1 value) or Text
  };
  As as = As::Numeric;
  hid_t file_type = H5T_IEEE_F64LE;
  std::vector<hsize_t> dims;
  std::vector<double> values;
  std::string text;
  std::size_t fixed_size = 0;
  bool attr_is_text = false;
  bool h5py_bool = false;  // Numeric: store as h5py's bool enum instead of file_type
  bool deflate = false;    // Numeric: chunked and gzip-compressed (as h5py's compression="gzip")
  bool first_chunk = false;  // Chunked: write the first chunk (zeros), leave the rest unwritten
};

using D4rlSpec = std::map<std::string, H5Item>;

inline H5Item numeric(std::vector<hsize_t> dims, std::vector<double> values, hid_t type = H5T_IEEE_F64LE) {
  H5Item i;
  i.dims = std::move(dims);
  i.values = std::move(values);
  i.file_type = type;
  return i;
}
inline H5Item text_item(std::string s) {
  H5Item i;
  i.as = H5Item::As::Text;
  i.text = std::move(s);
  return i;
}
inline H5Item kind_only(H5Item::As as, std::vector<hsize_t> dims = {}, hid_t type = H5T_IEEE_F64LE) {
  H5Item i;
  i.as = as;
  i.dims = std::move(dims);
  i.file_type = type;
  return i;
}

/// A good D4RL file: `rows` transitions of obs_dim x act_dim, row-major float64 observations,
/// float32 actions and rewards, uint8 terminals, h5py-bool timeouts, next_observations and
/// metadata datasets. Actions lie in [-1, 1]; a terminal at row 5 and a timeout at row 11.
inline D4rlSpec good_spec(int rows = 24, int obs_dim = 3, int act_dim = 1, bool with_next = true) {
  D4rlSpec s;
  std::vector<double> obs, next, act, rew, term, tout;
  for (int i = 0; i < rows; ++i) {
    for (int k = 0; k < obs_dim; ++k) {
      obs.push_back(0.25 * i + k);
      next.push_back(0.25 * (i + 1) + k);
    }
    for (int k = 0; k < act_dim; ++k) act.push_back(std::sin(0.7 * i + k) * 0.9);
    rew.push_back(-0.5 * i);
    term.push_back(i == 5 ? 1 : 0);
    tout.push_back(i == 11 ? 1 : 0);
  }
  const auto r = static_cast<hsize_t>(rows);
  s["observations"] = numeric({r, hsize_t(obs_dim)}, obs);
  s["actions"] = numeric({r, hsize_t(act_dim)}, act, H5T_IEEE_F32LE);
  s["rewards"] = numeric({r}, rew, H5T_IEEE_F32LE);
  s["terminals"] = numeric({r}, term, H5T_STD_U8LE);
  s["timeouts"] = numeric({r}, tout, H5T_STD_U8LE);
  if (with_next) s["next_observations"] = numeric({r, hsize_t(obs_dim)}, next);
  s["metadata/env"] = text_item("pendulum");
  s["metadata/kind"] = text_item("bad-input-test");
  s["metadata/seed"] = numeric({}, {7}, H5T_STD_U64LE);
  s["metadata/behavior_score"] = numeric({}, {12.5});
  return s;
}

/// Writes `spec` to `path`; returns false (and leaves what was written) if HDF5 refused.
/// `userblock` > 0 (512, 1024, ...) puts that many bytes before the HDF5 data, as tools that
/// prepend a header do: every address in the file is then relative to it.
inline bool write_spec(const std::string& path, const D4rlSpec& spec, hsize_t userblock = 0) {
  using data::h5::Handle;
  data::h5::QuietErrors quiet;
  Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
  if (userblock) H5Pset_userblock(fcpl.get(), userblock);
  Handle f(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl.get(), H5P_DEFAULT), H5Fclose);
  if (!f) return false;
  Handle lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  bool ok = true;
  auto space_for = [](const std::vector<hsize_t>& dims) {
    return dims.empty() ? Handle(H5Screate(H5S_SCALAR), H5Sclose)
                        : Handle(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  };
  auto write_values = [&](hid_t ds, hid_t type, const std::vector<double>& v) {
    if (v.empty()) return true;
    if (H5Tget_class(type) == H5T_ENUM) {  // h5py bools: write the int8 codes as the enum itself
      std::vector<std::int8_t> codes(v.size());
      for (std::size_t i = 0; i < v.size(); ++i) codes[i] = static_cast<std::int8_t>(v[i]);
      return H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, codes.data()) >= 0;
    }
    return H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) >= 0;
  };
  for (const auto& [key, item] : spec) {
    const hid_t loc = f.get();
    switch (item.as) {
      case H5Item::As::Numeric: {
        Handle sp = space_for(item.dims);
        const Handle b = item.h5py_bool ? data::h5::bool_type() : Handle();
        const hid_t type = item.h5py_bool ? b.get() : item.file_type;
        Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
        if (item.deflate && !item.dims.empty()) {
          std::vector<hsize_t> chunk = item.dims;
          chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(chunk[0], 8));
          H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
          H5Pset_deflate(dcpl.get(), 9);
        }
        Handle ds(H5Dcreate2(loc, key.c_str(), type, sp.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT), H5Dclose);
        ok = ok && ds && write_values(ds.get(), type, item.values);
        break;
      }
      case H5Item::As::Text:
      case H5Item::As::FixedText: {
        Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
        const bool fixed = item.as == H5Item::As::FixedText;
        const std::size_t n = item.fixed_size ? item.fixed_size : std::max<std::size_t>(1, item.text.size());
        H5Tset_size(t.get(), fixed ? n : H5T_VARIABLE);
        H5Tset_cset(t.get(), H5T_CSET_UTF8);
        Handle sp = space_for(item.dims);
        Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
        if (item.fixed_size) H5Pset_alloc_time(dcpl.get(), H5D_ALLOC_TIME_LATE);  // huge: never written
        Handle ds(H5Dcreate2(loc, key.c_str(), t.get(), sp.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT), H5Dclose);
        if (!ds) { ok = false; break; }
        if (item.fixed_size) break;
        if (fixed) {
          std::string buf = item.text;
          buf.resize(n * std::max<hsize_t>(1, item.dims.empty() ? 1 : item.dims[0]), ' ');
          ok = ok && H5Dwrite(ds.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) >= 0;
        } else {
          const hsize_t count = item.dims.empty() ? 1 : item.dims[0];
          std::vector<const char*> p(count, item.text.c_str());
          ok = ok && H5Dwrite(ds.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, p.data()) >= 0;
        }
        break;
      }
      case H5Item::As::Compound: {
        struct Rec { double x; int y; };
        Handle t(H5Tcreate(H5T_COMPOUND, sizeof(Rec)), H5Tclose);
        H5Tinsert(t.get(), "x", HOFFSET(Rec, x), H5T_NATIVE_DOUBLE);
        H5Tinsert(t.get(), "y", HOFFSET(Rec, y), H5T_NATIVE_INT);
        Handle sp = space_for(item.dims);
        Handle ds(H5Dcreate2(loc, key.c_str(), t.get(), sp.get(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
        hsize_t n = 1;
        for (hsize_t d : item.dims) n *= d;
        std::vector<Rec> recs(n, Rec{1.0, 2});
        ok = ok && ds && H5Dwrite(ds.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, recs.data()) >= 0;
        break;
      }
      case H5Item::As::Opaque: {
        Handle t(H5Tcreate(H5T_OPAQUE, 4), H5Tclose);
        H5Tset_tag(t.get(), "sdv-bad-input");
        Handle sp = space_for(item.dims);
        Handle ds(H5Dcreate2(loc, key.c_str(), t.get(), sp.get(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
        hsize_t n = 1;
        for (hsize_t d : item.dims) n *= d;
        std::vector<char> bytes(4 * n, 'z');
        ok = ok && ds && H5Dwrite(ds.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()) >= 0;
        break;
      }
      case H5Item::As::Group: {
        Handle g(H5Gcreate2(loc, key.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
        ok = ok && g;
        break;
      }
      case H5Item::As::Unallocated:
      case H5Item::As::Chunked: {
        Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
        std::vector<hsize_t> maxdims = item.dims;
        if (item.as == H5Item::As::Chunked) {
          std::vector<hsize_t> chunk = item.dims;
          chunk[0] = 1024;
          H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
          H5Pset_deflate(dcpl.get(), 6);
          maxdims[0] = H5S_UNLIMITED;
        } else {
          H5Pset_layout(dcpl.get(), H5D_CONTIGUOUS);
          H5Pset_alloc_time(dcpl.get(), H5D_ALLOC_TIME_LATE);
        }
        Handle sp(H5Screate_simple(static_cast<int>(item.dims.size()), item.dims.data(), maxdims.data()), H5Sclose);
        Handle ds(H5Dcreate2(loc, key.c_str(), item.file_type, sp.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT), H5Dclose);
        ok = ok && ds;
        if (ok && item.first_chunk) {  // rows [0, 1024) of zeros: a little real storage
          std::vector<hsize_t> start(item.dims.size(), 0), count = item.dims;
          count[0] = 1024;
          hsize_t n = 1;
          for (hsize_t c : count) n *= c;
          std::vector<double> zeros(n, 0.0);
          Handle fs(H5Dget_space(ds.get()), H5Sclose);
          H5Sselect_hyperslab(fs.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
          Handle ms(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose);
          ok = H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, ms.get(), fs.get(), H5P_DEFAULT, zeros.data()) >= 0;
        }
        break;
      }
      case H5Item::As::NullSpace: {
        Handle sp(H5Screate(H5S_NULL), H5Sclose);
        Handle ds(H5Dcreate2(loc, key.c_str(), item.file_type, sp.get(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
        ok = ok && ds;
        break;
      }
      case H5Item::As::ExternalLink:
        ok = ok && H5Lcreate_external(item.text.c_str(), "/observations", loc, key.c_str(), lcpl.get(), H5P_DEFAULT) >= 0;
        break;
      case H5Item::As::SoftLink:
        ok = ok && H5Lcreate_soft(item.text.c_str(), loc, key.c_str(), lcpl.get(), H5P_DEFAULT) >= 0;
        break;
      case H5Item::As::Attribute: {
        // key = "group/name": an attribute `name` of `group` (created if needed).
        const auto slash = key.rfind('/');
        const std::string group = key.substr(0, slash), name = key.substr(slash + 1);
        if (H5Lexists(loc, group.c_str(), H5P_DEFAULT) <= 0) {
          Handle g(H5Gcreate2(loc, group.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
        }
        Handle sp(H5Screate(H5S_SCALAR), H5Sclose);
        if (item.attr_is_text) {
          Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
          H5Tset_size(t.get(), H5T_VARIABLE);
          Handle a(H5Acreate_by_name(loc, group.c_str(), name.c_str(), t.get(), sp.get(), H5P_DEFAULT,
                                     H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
          const char* p = item.text.c_str();
          ok = ok && a && H5Awrite(a.get(), t.get(), &p) >= 0;
        } else {
          Handle a(H5Acreate_by_name(loc, group.c_str(), name.c_str(), item.file_type, sp.get(), H5P_DEFAULT,
                                     H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
          ok = ok && a && !item.values.empty() &&
               H5Awrite(a.get(), H5T_NATIVE_DOUBLE, item.values.data()) >= 0;
        }
        break;
      }
    }
  }
  return ok && H5Fflush(f.get(), H5F_SCOPE_GLOBAL) >= 0;
}

/// One malformed D4RL file: how it differs from good_spec(), and the text the loader's error
/// message must contain besides the file's path (usually the key, quoted as the loader does).
struct D4rlCase {
  std::string name;
  std::function<void(D4rlSpec&)> mutate;
  std::string expect;  // substring of the error message
};

inline std::vector<D4rlCase> d4rl_cases(const std::string& dir) {
  using As = H5Item::As;
  std::vector<D4rlCase> c;
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  auto set_at = [](const char* key, std::size_t i, double v) {
    return [=](D4rlSpec& s) { s[key].values.at(i) = v; };
  };
  // Missing keys, and groups where datasets belong.
  for (const char* k : {"observations", "actions", "rewards", "terminals"}) {
    c.push_back({std::string("missing-") + k, [k](D4rlSpec& s) { s.erase(k); }, std::string("'") + k + "'"});
    c.push_back({std::string("group-") + k, [k](D4rlSpec& s) { s[k] = kind_only(As::Group); }, std::string("'") + k + "'"});
  }
  c.push_back({"group-timeouts", [](D4rlSpec& s) { s["timeouts"] = kind_only(As::Group); }, "'timeouts'"});
  c.push_back({"group-next_observations", [](D4rlSpec& s) { s["next_observations"] = kind_only(As::Group); },
               "'next_observations'"});
  // Wrong types.
  for (const char* k : {"observations", "actions", "rewards", "terminals", "timeouts", "next_observations"}) {
    c.push_back({std::string("string-") + k, [k](D4rlSpec& s) {
                   H5Item i = text_item("1.0");
                   i.as = As::FixedText;
                   i.dims = {24};
                   s[k] = i;
                 }, std::string("'") + k + "'"});
    c.push_back({std::string("compound-") + k, [k](D4rlSpec& s) { s[k] = kind_only(As::Compound, {24, 3}); },
                 std::string("'") + k + "'"});
    c.push_back({std::string("opaque-") + k, [k](D4rlSpec& s) { s[k] = kind_only(As::Opaque, {24}); },
                 std::string("'") + k + "'"});
    c.push_back({std::string("vlen-string-") + k, [k](D4rlSpec& s) {
                   H5Item i = text_item("abc");
                   i.dims = {24};
                   s[k] = i;
                 }, std::string("'") + k + "'"});
  }
  // Wrong ranks and shapes.
  c.push_back({"observations-rank1", [](D4rlSpec& s) { s["observations"].dims = {72}; }, "'observations'"});
  c.push_back({"observations-rank3", [](D4rlSpec& s) { s["observations"].dims = {24, 3, 1}; }, "'observations'"});
  c.push_back({"observations-scalar", [](D4rlSpec& s) { s["observations"] = numeric({}, {1.0}); }, "'observations'"});
  c.push_back({"observations-null-space", [](D4rlSpec& s) { s["observations"] = kind_only(As::NullSpace); }, "'observations'"});
  c.push_back({"observations-zero-rows", [](D4rlSpec& s) { s["observations"] = numeric({0, 3}, {}); }, "'observations'"});
  c.push_back({"observations-zero-columns", [](D4rlSpec& s) { s["observations"] = numeric({24, 0}, {}); }, "'observations'"});
  c.push_back({"actions-rank1", [](D4rlSpec& s) { s["actions"].dims = {24}; }, "'actions'"});
  c.push_back({"actions-rank3", [](D4rlSpec& s) { s["actions"].dims = {24, 1, 1}; }, "'actions'"});
  c.push_back({"actions-zero-columns", [](D4rlSpec& s) { s["actions"] = numeric({24, 0}, {}); }, "'actions'"});
  c.push_back({"rewards-rank3", [](D4rlSpec& s) { s["rewards"].dims = {24, 1, 1}; }, "'rewards'"});
  c.push_back({"rewards-two-columns", [](D4rlSpec& s) {
                 s["rewards"] = numeric({12, 2}, std::vector<double>(24, 0.0));
               }, "'rewards'"});
  c.push_back({"terminals-two-columns", [](D4rlSpec& s) {
                 s["terminals"] = numeric({24, 2}, std::vector<double>(48, 0.0), H5T_STD_U8LE);
               }, "'terminals'"});
  c.push_back({"terminals-scalar", [](D4rlSpec& s) { s["terminals"] = numeric({}, {0}, H5T_STD_U8LE); }, "'terminals'"});
  c.push_back({"next_observations-rank1", [](D4rlSpec& s) { s["next_observations"].dims = {72}; },
               "'next_observations'"});
  c.push_back({"next_observations-width", [](D4rlSpec& s) {
                 s["next_observations"] = numeric({24, 2}, std::vector<double>(48, 0.0));
               }, "'next_observations'"});
  // Row counts that disagree with observations.
  auto rows = [](const char* key, int n, hid_t type, int width) {
    return [=](D4rlSpec& s) {
      std::vector<hsize_t> dims = {hsize_t(n)};
      if (width > 0) dims.push_back(hsize_t(width));
      s[key] = numeric(dims, std::vector<double>(std::size_t(n) * std::size_t(std::max(width, 1)), 0.0), type);
    };
  };
  c.push_back({"actions-short", rows("actions", 23, H5T_IEEE_F32LE, 1), "'actions'"});
  c.push_back({"actions-long", rows("actions", 25, H5T_IEEE_F32LE, 1), "'actions'"});
  c.push_back({"rewards-short", rows("rewards", 23, H5T_IEEE_F32LE, 0), "'rewards'"});
  c.push_back({"rewards-long", rows("rewards", 100, H5T_IEEE_F32LE, 0), "'rewards'"});
  c.push_back({"terminals-short", rows("terminals", 1, H5T_STD_U8LE, 0), "'terminals'"});
  c.push_back({"timeouts-short", rows("timeouts", 23, H5T_STD_U8LE, 0), "'timeouts'"});
  c.push_back({"next_observations-short", rows("next_observations", 23, H5T_IEEE_F64LE, 3), "'next_observations'"});
  // Non-finite values and flags that are not 0/1.
  c.push_back({"observations-nan", set_at("observations", 10, nan), "'observations'"});
  c.push_back({"observations-inf", set_at("observations", 0, inf), "'observations'"});
  c.push_back({"actions-nan", set_at("actions", 3, nan), "'actions'"});
  c.push_back({"actions-minus-inf", set_at("actions", 23, -inf), "'actions'"});
  c.push_back({"rewards-nan", set_at("rewards", 7, nan), "'rewards'"});
  c.push_back({"rewards-inf", set_at("rewards", 0, inf), "'rewards'"});
  c.push_back({"next_observations-nan", set_at("next_observations", 71, nan), "'next_observations'"});
  c.push_back({"terminals-two", set_at("terminals", 2, 2), "'terminals'"});
  c.push_back({"timeouts-255", set_at("timeouts", 4, 255), "'timeouts'"});
  c.push_back({"terminals-float-half", [](D4rlSpec& s) {
                 s["terminals"].file_type = H5T_IEEE_F64LE;
                 s["terminals"].values[1] = 0.5;
               }, "'terminals'"});
  c.push_back({"terminals-float-nan", [nan](D4rlSpec& s) {
                 s["terminals"].file_type = H5T_IEEE_F64LE;
                 s["terminals"].values[1] = nan;
               }, "'terminals'"});
  c.push_back({"timeouts-negative", [](D4rlSpec& s) {
                 s["timeouts"].file_type = H5T_STD_I32LE;
                 s["timeouts"].values[0] = -1;
               }, "'timeouts'"});
  // Huge declared sizes with (almost) nothing stored: must be refused before allocating.
  for (const char* k : {"observations", "actions", "next_observations"}) {
    c.push_back({std::string("unallocated-huge-") + k, [k](D4rlSpec& s) {
                   s[k] = kind_only(As::Unallocated, {hsize_t(1) << 36, 3});
                 }, std::string("'") + k + "'"});
    c.push_back({std::string("chunked-huge-") + k, [k](D4rlSpec& s) {
                   s[k] = kind_only(As::Chunked, {hsize_t(1) << 37, 3});
                 }, std::string("'") + k + "'"});
  }
  for (const char* k : {"rewards", "terminals", "timeouts"}) {
    c.push_back({std::string("chunked-huge-") + k, [k](D4rlSpec& s) {
                   s[k] = kind_only(As::Chunked, {hsize_t(1) << 38}, H5T_STD_U8LE);
                 }, std::string("'") + k + "'"});
  }
  for (const char* k : {"observations", "actions", "next_observations"}) {
    c.push_back({std::string("chunked-huge-one-chunk-written-") + k, [k](D4rlSpec& s) {
                   H5Item i = kind_only(As::Chunked, {hsize_t(1) << 36, 3});
                   i.first_chunk = true;
                   s[k] = i;
                 }, std::string("'") + k + "'"});
  }
  c.push_back({"chunked-2^24-rows-one-chunk-written-rewards", [](D4rlSpec& s) {
                 H5Item i = kind_only(As::Chunked, {hsize_t(1) << 24});
                 i.first_chunk = true;
                 s["rewards"] = i;
               }, "'rewards'"});
  c.push_back({"unallocated-observations-2^28", [](D4rlSpec& s) {
                 s["observations"] = kind_only(As::Unallocated, {hsize_t(1) << 28, 3});
               }, "'observations'"});
  c.push_back({"chunked-observations-2^26", [](D4rlSpec& s) {
                 s["observations"] = kind_only(As::Chunked, {hsize_t(1) << 26, 3});
               }, "'observations'"});
  c.push_back({"observations-2^41-values", [](D4rlSpec& s) {
                 s["observations"] = kind_only(As::Chunked, {hsize_t(1) << 40, 2});
               }, "'observations'"});
  c.push_back({"unallocated-24-rows", [](D4rlSpec& s) { s["rewards"] = kind_only(As::Unallocated, {24}); }, "'rewards'"});
  // Links: an external link would open another file; a dangling soft link is no dataset.
  c.push_back({"external-link-observations", [dir](D4rlSpec& s) {
                 H5Item i = kind_only(As::ExternalLink);
                 i.text = dir + "/no-such-target.hdf5";
                 s["observations"] = i;
               }, "'observations'"});
  c.push_back({"external-link-metadata", [dir](D4rlSpec& s) {
                 s.erase("metadata/env");
                 s.erase("metadata/kind");
                 s.erase("metadata/seed");
                 s.erase("metadata/behavior_score");
                 H5Item i = kind_only(As::ExternalLink);
                 i.text = "/dev/zero";
                 s["metadata"] = i;
               }, "'metadata'"});
  c.push_back({"dangling-soft-link-actions", [](D4rlSpec& s) {
                 H5Item i = kind_only(As::SoftLink);
                 i.text = "/nowhere/actions";
                 s["actions"] = i;
               }, "'actions'"});
  // Metadata of the wrong type or size.
  c.push_back({"metadata-env-number", [](D4rlSpec& s) { s["metadata/env"] = numeric({}, {3.0}); }, "metadata/env"});
  c.push_back({"metadata-kind-array", [](D4rlSpec& s) {
                 H5Item i = text_item("a");
                 i.dims = {3};
                 s["metadata/kind"] = i;
               }, "metadata/kind"});
  c.push_back({"metadata-seed-string", [](D4rlSpec& s) { s["metadata/seed"] = text_item("7"); }, "metadata/seed"});
  c.push_back({"metadata-seed-float", [](D4rlSpec& s) { s["metadata/seed"] = numeric({}, {7.5}); }, "metadata/seed"});
  c.push_back({"metadata-seed-negative", [](D4rlSpec& s) { s["metadata/seed"] = numeric({}, {-3}, H5T_STD_I64LE); },
               "metadata/seed"});
  c.push_back({"metadata-seed-two-values", [](D4rlSpec& s) { s["metadata/seed"] = numeric({2}, {1, 2}, H5T_STD_U64LE); },
               "metadata/seed"});
  c.push_back({"metadata-score-string", [](D4rlSpec& s) { s["metadata/behavior_score"] = text_item("high"); },
               "metadata/behavior_score"});
  c.push_back({"metadata-env-group", [](D4rlSpec& s) { s["metadata/env"] = kind_only(As::Group); }, "metadata/env"});
  c.push_back({"metadata-env-huge-fixed-string", [](D4rlSpec& s) {
                 H5Item i = kind_only(As::FixedText);
                 i.fixed_size = std::size_t(1) << 31;
                 s["metadata/env"] = i;
               }, "metadata/env"});
  c.push_back({"metadata-env-attribute-number", [](D4rlSpec& s) {
                 s.erase("metadata/env");
                 H5Item i = kind_only(As::Attribute);
                 i.values = {1.0};
                 s["metadata/env"] = i;
               }, "metadata/env"});
  c.push_back({"metadata-seed-attribute-string", [](D4rlSpec& s) {
                 s.erase("metadata/seed");
                 H5Item i = kind_only(As::Attribute);
                 i.attr_is_text = true;
                 i.text = "seven";
                 s["metadata/seed"] = i;
               }, "metadata/seed"});
  // Every row is a timeout and there is no next_observations: nothing usable is left.
  c.push_back({"no-usable-rows", [](D4rlSpec& s) {
                 s.erase("next_observations");
                 s["terminals"].values.assign(24, 0.0);
                 s["timeouts"].values.assign(24, 1.0);
               }, "no transitions left"});
  return c;
}

/// Good files that must load (controls: the malformed cases differ from these in one thing).
inline std::vector<std::pair<std::string, D4rlSpec>> good_d4rl_specs() {
  std::vector<std::pair<std::string, D4rlSpec>> g;
  g.emplace_back("good", good_spec());
  g.emplace_back("good-no-next", good_spec(24, 3, 1, false));
  D4rlSpec bools = good_spec();
  bools["terminals"].h5py_bool = true;
  bools["timeouts"].h5py_bool = true;
  g.emplace_back("good-bool-flags", bools);
  D4rlSpec gz = good_spec(64);  // compressed as h5py's compression="gzip" writes
  for (const char* k : {"observations", "actions", "rewards", "terminals", "timeouts", "next_observations"})
    gz[k].deflate = true;
  g.emplace_back("good-gzip-chunked", gz);
  D4rlSpec ints = good_spec();
  ints["observations"].file_type = H5T_STD_I64LE;
  ints["rewards"] = numeric({24, 1}, std::vector<double>(24, -1.0));
  ints.erase("metadata/env");
  ints.erase("metadata/kind");
  ints.erase("metadata/seed");
  ints.erase("metadata/behavior_score");
  g.emplace_back("good-int-obs-no-metadata", ints);
  D4rlSpec attrs = good_spec(24, 3, 1, false);  // metadata as attributes of the group, vlen string
  attrs.erase("metadata/env");
  attrs.erase("metadata/seed");
  H5Item env = kind_only(H5Item::As::Attribute);
  env.attr_is_text = true;
  env.text = "walker2d-medium-v2";
  attrs["metadata/env"] = env;
  H5Item seed = kind_only(H5Item::As::Attribute, {}, H5T_STD_I64LE);
  seed.values = {3};
  attrs["metadata/seed"] = seed;
  g.emplace_back("good-attribute-metadata", attrs);
  return g;
}

#endif  // SDV_WITH_HDF5

}  // namespace sdv::bad_input
