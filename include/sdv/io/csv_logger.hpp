#pragma once
// A CSV file with a fixed header, flushed after every row so a crashed run keeps its log.
#include <sdv/core/error.hpp>

#include <algorithm>
#include <fstream>
#include <initializer_list>
#include <string>
#include <vector>

namespace sdv::io {

class CsvLogger {
 public:
  CsvLogger() = default;
  CsvLogger(CsvLogger&&) = default;
  CsvLogger& operator=(CsvLogger&&) = default;
  CsvLogger(const std::string& path, std::vector<std::string> columns) : path_(path), columns_(std::move(columns)) {
    out_.open(path);
    if (!out_) throw IoError("cannot open CSV file for writing", path);
    for (std::size_t i = 0; i < columns_.size(); ++i) out_ << (i ? "," : "") << columns_[i];
    out_ << '\n';
    out_.precision(10);
    out_.flush();
  }
  /// Continues the log of a resumed run: keeps the header and the rows whose first column is at
  /// most `last_step` (rows written after the checkpoint are recomputed), then appends.
  static CsvLogger resume(const std::string& path, std::vector<std::string> columns, double last_step) {
    std::ifstream in(path);
    std::vector<std::string> keep;
    std::string line;
    bool header = true;
    std::string padding;
    while (std::getline(in, line)) {
      if (header) {
        header = false;
        // A log begun by an older program with fewer columns (new ones are appended at the end):
        // its rows get NaN in the columns it did not have, so every row has the header's width.
        const auto old_cols = static_cast<std::size_t>(std::count(line.begin(), line.end(), ',')) + 1;
        for (std::size_t c = old_cols; c < columns.size(); ++c) padding += ",nan";
        continue;
      }
      if (!line.empty() && std::stod(line.substr(0, line.find(','))) <= last_step) keep.push_back(line + padding);
    }
    CsvLogger log(path, std::move(columns));
    for (const auto& l : keep) log.out_ << l << '\n';
    log.out_.flush();
    return log;
  }

  bool is_open() const { return out_.is_open(); }
  void row(std::initializer_list<double> values) {
    if (!out_.is_open()) return;
    if (values.size() != columns_.size())
      throw Error("CSV row has the wrong number of values", path_, to_text(columns_.size()), to_text(values.size()));
    std::size_t i = 0;
    for (double v : values) out_ << (i++ ? "," : "") << v;
    out_ << '\n';
    out_.flush();
  }

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::ofstream out_;
};

}  // namespace sdv::io
