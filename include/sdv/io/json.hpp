#pragma once
// Minimal JSON writer for reports: objects, arrays, numbers (non-finite become null), strings.
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

namespace sdv::io {

class Json {
 public:
  static std::string str(const std::string& s) {
    std::string r = "\"";
    for (char c : s) {
      switch (c) {
        case '"': r += "\\\""; break;
        case '\\': r += "\\\\"; break;
        case '\n': r += "\\n"; break;
        case '\t': r += "\\t"; break;
        default:
          if (static_cast<unsigned char>(c) < 0x20) {
            char b[8];
            std::snprintf(b, sizeof b, "\\u%04x", c);
            r += b;
          } else {
            r += c;
          }
      }
    }
    return r + "\"";
  }
  static std::string num(double x) {
    if (!std::isfinite(x)) return "null";
    std::ostringstream os;
    os.precision(10);
    os << x;
    return os.str();
  }
  static std::string array(const std::vector<double>& xs) {
    std::string r = "[";
    for (std::size_t i = 0; i < xs.size(); ++i) r += (i ? ", " : "") + num(xs[i]);
    return r + "]";
  }
  /// An object from already-encoded values: {"k": v, ...}.
  static std::string object(const std::vector<std::pair<std::string, std::string>>& kv, int indent = 0) {
    const std::string pad(static_cast<std::size_t>(indent + 2), ' '), end(static_cast<std::size_t>(indent), ' ');
    std::string r = "{";
    for (std::size_t i = 0; i < kv.size(); ++i) r += (i ? ",\n" : "\n") + pad + str(kv[i].first) + ": " + kv[i].second;
    return r + "\n" + end + "}";
  }
  static std::string list(const std::vector<std::string>& items) {
    std::string r = "[";
    for (std::size_t i = 0; i < items.size(); ++i) r += (i ? ", " : "") + items[i];
    return r + "]";
  }
};

}  // namespace sdv::io
