#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "torquelab/export_writers.h"

namespace torquelab::cli {
namespace {

void put_text(std::ostream& o, const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) {
    o << s;
    return;
  }
  o << '"';
  for (char c : s) o << (c == '"' ? "\"\"" : std::string(1, c));
  o << '"';
}

void put_real(std::ostream& o, double v) {
  if (std::isnan(v)) return;  // empty field: pandas and spreadsheets read it as missing
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  o << b;
}

}  // namespace

std::string write_csv(const Export& e, const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create the export folder '" + dir + "': " + ec.message());
  std::string written;
  for (const Table& t : e.tables) {
    if (t.columns.empty()) {  // not one message decoded: nothing to lay out (metadata.json says why)
      written += t.channel + ": no rows (" + std::to_string(t.malformed) + " messages did not decode), no file\n";
      continue;
    }
    const std::string file = (fs::path(dir) / (t.channel + ".csv")).string();
    std::ofstream o(file);
    if (!o) throw std::runtime_error("cannot write '" + file + "'");
    for (size_t c = 0; c < t.columns.size(); ++c) {
      if (c) o << ',';
      put_text(o, t.columns[c].name);
    }
    o << '\n';
    for (size_t r = 0; r < t.rows; ++r) {
      for (size_t c = 0; c < t.columns.size(); ++c) {
        if (c) o << ',';
        const Column& col = t.columns[c];
        switch (col.kind) {
          case Column::Kind::Real: put_real(o, col.real[r]); break;
          case Column::Kind::Integer: o << col.integer[r]; break;
          case Column::Kind::Text: put_text(o, col.text[r]); break;
        }
      }
      o << '\n';
    }
    if (!o) throw std::runtime_error("writing '" + file + "' failed");
    written += file + "  (" + std::to_string(t.rows) + " rows, " + std::to_string(t.columns.size()) + " columns)\n";
  }
  const std::string meta = (fs::path(dir) / "metadata.json").string();
  std::ofstream m(meta);
  m << e.metadata.dump(2) << '\n';
  if (!m) throw std::runtime_error("cannot write '" + meta + "'");
  written += meta + "\n";
  return written;
}

}  // namespace torquelab::cli
