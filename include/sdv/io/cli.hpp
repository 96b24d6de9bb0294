#pragma once
// A small command-line parser for sdv's programs: --name value / --name=value / --flag, typed
// lookups with range checks, --help text generated from the declarations, and an InvalidArgument
// (exit code 2) for unknown flags, missing values and values that do not parse.
#include <sdv/core/error.hpp>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

namespace sdv::io {

class Cli {
 public:
  Cli(std::string program, std::string summary) : program_(std::move(program)), summary_(std::move(summary)) {}

  /// Declares an option with a default value ("" for none) and help text.
  Cli& option(const std::string& name, const std::string& def, const std::string& help) {
    opts_.push_back({name, def, help, false});
    values_[name] = def;
    return *this;
  }
  Cli& flag(const std::string& name, const std::string& help) {
    opts_.push_back({name, "", help, true});
    return *this;
  }

  /// The default to show in --help for an option whose default depends on other flags (a preset):
  /// the value that actually runs. It replaces a trailing "(...)" note of the help text.
  Cli& show_default(const std::string& name, const std::string& value) {
    shown_[checked(name)] = value;
    return *this;
  }

  /// What --version prints after the program's name (e.g. the build's commit). Without it,
  /// --version is an unknown flag.
  Cli& version(std::string text) {
    version_ = std::move(text);
    return *this;
  }

  /// True if argv asks for --help (so a program can resolve its defaults before printing it).
  static bool asks_for_help(int argc, char** argv) {
    for (int i = 1; i < argc; ++i)
      if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") return true;
    return false;
  }

  /// Parses argv. Returns false if --help was given (help already printed), unless `help` is
  /// false: then --help is skipped.
  bool parse(int argc, char** argv, bool help = true) {
    for (int i = 1; i < argc; ++i) {
      std::string a = argv[i];
      if (a == "--help" || a == "-h") {
        if (!help) continue;
        print_help(std::cout);
        return false;
      }
      if (a == "--version" && !version_.empty()) {
        if (!help) continue;
        std::cout << program_ << ": " << version_ << "\n";
        return false;
      }
      if (a.rfind("--", 0) != 0)
        throw InvalidArgument("unexpected argument '" + a + "'", program_, "--option value", a);
      std::string name = a.substr(2), value;
      bool has_value = false;
      if (auto eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        has_value = true;
      }
      const Opt* o = find(name);
      if (!o) throw InvalidArgument("unknown flag --" + name, program_, "one of the flags in --help", "--" + name);
      if (o->is_flag) {
        if (has_value) throw InvalidArgument("flag --" + name + " takes no value", program_, "--" + name, a);
        flags_[name] = true;
        continue;
      }
      if (!has_value) {
        if (i + 1 >= argc) throw InvalidArgument("missing value for --" + name, program_, "--" + name + " VALUE", "end of arguments");
        value = argv[++i];
      }
      values_[name] = value;
      given_[name] = true;
    }
    return true;
  }

  bool has(const std::string& name) const { return flags_.count(name) || given_.count(name); }
  std::string str(const std::string& name) const { return values_.at(checked(name)); }

  double num(const std::string& name, double lo = -1e300, double hi = 1e300) const {
    const std::string v = str(name);
    double x;
    std::size_t used = 0;
    try {
      x = std::stod(v, &used);
    } catch (...) {
      used = 0;
    }
    if (used == 0 || used != v.size() || !(x == x))
      throw InvalidArgument("--" + name + " is not a number", program_, "a number", "'" + v + "'");
    if (x < lo || x > hi)
      throw InvalidArgument("--" + name + " out of range", program_,
                            "[" + to_text(lo) + ", " + to_text(hi) + "]", v);
    return x;
  }
  std::int64_t integer(const std::string& name, std::int64_t lo = INT64_MIN, std::int64_t hi = INT64_MAX) const {
    const std::string v = str(name);
    std::int64_t x = 0;
    std::size_t used = 0;
    try {
      x = std::stoll(v, &used);
    } catch (...) {
      used = 0;
    }
    if (used == 0 || used != v.size())
      throw InvalidArgument("--" + name + " is not an integer", program_, "an integer", "'" + v + "'");
    if (x < lo || x > hi)
      throw InvalidArgument("--" + name + " out of range", program_,
                            "[" + to_text(lo) + ", " + to_text(hi) + "]", v);
    return x;
  }

  void print_help(std::ostream& os) const {
    os << "usage: " << program_ << " [options]\n\n" << summary_ << "\n\noptions:\n";
    for (const auto& o : opts_) {
      std::string left = "  --" + o.name + (o.is_flag ? "" : " VALUE");
      std::string help = o.help;
      std::string def = o.def;
      if (const auto it = shown_.find(o.name); it != shown_.end()) {
        def = it->second;
        if (!help.empty() && help.back() == ')')
          if (const auto open = help.rfind(" ("); open != std::string::npos) help.erase(open);
      }
      os << left << std::string(left.size() < 30 ? 30 - left.size() : 1, ' ') << help;
      if (!o.is_flag && !def.empty()) os << " (default: " << def << ")";
      os << "\n";
    }
    if (!version_.empty()) os << "  --version                   which build this is (sdv version, commit, compiler)\n";
    os << "  --help                      this text\n";
  }

  /// The resolved options as a JSON object (for a run's config file).
  std::string to_json() const {
    std::ostringstream os;
    os << "{";
    bool first = true;
    for (const auto& o : opts_) {
      os << (first ? "" : ",") << "\n  \"" << o.name << "\": ";
      first = false;
      if (o.is_flag) os << (flags_.count(o.name) ? "true" : "false");
      else os << "\"" << escape(values_.at(o.name)) << "\"";
    }
    os << "\n}\n";
    return os.str();
  }

  static std::string escape(const std::string& s) {
    std::string r;
    for (char c : s) {
      if (c == '"' || c == '\\') r += '\\', r += c;
      else if (c == '\n') r += "\\n";
      else if (static_cast<unsigned char>(c) < 0x20) { char b[8]; std::snprintf(b, sizeof b, "\\u%04x", c); r += b; }
      else r += c;
    }
    return r;
  }

 private:
  struct Opt {
    std::string name, def, help;
    bool is_flag;
  };
  const Opt* find(const std::string& n) const {
    for (const auto& o : opts_)
      if (o.name == n) return &o;
    return nullptr;
  }
  const std::string& checked(const std::string& n) const {
    if (!values_.count(n)) throw Error("option --" + n + " was never declared", program_);
    return n;
  }
  std::string program_, summary_, version_;
  std::vector<Opt> opts_;
  std::map<std::string, std::string> values_, shown_;
  std::map<std::string, bool> given_, flags_;
};

/// An output directory given on the command line (`flag`, e.g. "--out"), made and checked for
/// writability up front, so that a bad path fails in milliseconds instead of after minutes of
/// work. Until keep() is called the guard removes the directories it created: a run rejected
/// before it starts (bad dataset, dimensions, ...) leaves nothing behind.
class OutputDir {
 public:
  OutputDir(const std::string& dir, const std::string& flag, const std::string& program) : dir_(dir) {
    namespace fs = std::filesystem;
    if (dir.empty()) throw InvalidArgument(flag + " is empty", program, "a directory path", "''");
    std::error_code ec;
    // The outermost directory this call creates: what to remove if the run is rejected. Only
    // paths that certainly do not exist are claimed (a status error stops the walk).
    for (fs::path p = fs::absolute(dir, ec); !ec && !p.empty(); p = p.parent_path()) {
      std::error_code st_ec;  // set for "not found" too: the type tells
      if (fs::symlink_status(p, st_ec).type() != fs::file_type::not_found) break;
      created_ = p;
      if (p == p.parent_path()) break;
    }
    ec.clear();
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir))
      throw IoError("cannot create output directory (" + flag + ")", dir, "a writable directory",
                    ec ? ec.message() : "exists and is not a directory");
    const std::string probe = (fs::path(dir) / (".sdv_write_test_" + std::to_string(::getpid()))).string();
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
    if (fd < 0) {
      const std::string why = std::strerror(errno);
      remove_created();
      throw IoError("output directory is not writable (" + flag + ")", dir, "a writable directory", why);
    }
    ::close(fd);
    ::unlink(probe.c_str());
  }
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;
  ~OutputDir() {
    if (!kept_) remove_created();
  }
  /// The run has started: keep the directory whatever happens next.
  void keep() { kept_ = true; }
  const std::string& path() const { return dir_; }

 private:
  void remove_created() {
    std::error_code ec;
    if (!created_.empty()) std::filesystem::remove_all(created_, ec);
    created_.clear();
  }
  std::string dir_;
  std::filesystem::path created_;
  bool kept_ = false;
};

/// Checks that an output file named by `flag` can be written, before any work: it is not a
/// directory and a file can be created next to it (the check leaves nothing behind).
inline void check_output_file(const std::string& path, const std::string& flag, const std::string& program) {
  namespace fs = std::filesystem;
  if (path.empty()) throw InvalidArgument(flag + " is empty", program, "a file path", "''");
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw IoError("output file is a directory (" + flag + ")", path, "a file path", "a directory");
  const fs::path parent = fs::path(path).parent_path().empty() ? fs::path(".") : fs::path(path).parent_path();
  if (!fs::is_directory(parent, ec))
    throw IoError("directory of output file does not exist (" + flag + ")", path, "an existing directory",
                  parent.string());
  const std::string probe = path + ".sdv_write_test_" + std::to_string(::getpid());
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0)
    throw IoError("cannot write output file (" + flag + ")", path, "a writable location", std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
}

/// Runs a program's body, mapping sdv errors to exit codes: 2 bad input, 1 runtime failure.
template <class F>
int run_main(const char* program, F&& body) {
  // An error located at the program itself ("sdv_train: ...") would name the program twice.
  auto text = [program](const Error& e) -> std::string {
    if (e.where() != program) return e.what();
    return Error(e.problem(), "", e.expected(), e.got()).what();
  };
  try {
    return body();
  } catch (const InvalidArgument& e) {
    std::cerr << program << ": error: " << text(e) << "\n";
    return 2;
  } catch (const Error& e) {
    std::cerr << program << ": error: " << text(e) << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << program << ": error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace sdv::io
