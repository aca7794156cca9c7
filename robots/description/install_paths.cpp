#include "robots/description/install_paths.h"

#ifndef TORQUELAB_SOURCE_DIR
#define TORQUELAB_SOURCE_DIR ""
#endif
#ifndef TORQUELAB_BINARY_DIR
#define TORQUELAB_BINARY_DIR ""
#endif

namespace torquelab::install {
namespace fs = std::filesystem;

fs::path exe_dir() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : self.parent_path();
}

std::optional<fs::path> prefix() {
  const fs::path here = exe_dir();
  if (here.empty() || here.filename() != "bin") return std::nullopt;
  std::error_code ec;
  if (!fs::is_directory(here.parent_path() / "share" / "torquelab", ec)) return std::nullopt;
  return here.parent_path();
}

std::vector<fs::path> data_dirs() {
  std::vector<fs::path> dirs{fs::current_path()};
  if (const auto p = prefix()) dirs.push_back(*p / "share" / "torquelab");
  std::error_code ec;
  if (*TORQUELAB_SOURCE_DIR && fs::is_directory(TORQUELAB_SOURCE_DIR, ec)) dirs.emplace_back(TORQUELAB_SOURCE_DIR);
  return dirs;
}

fs::path data_file(const fs::path& path) {
  std::error_code ec;
  if (path.empty() || path.is_absolute() || fs::exists(path, ec)) return path;
  for (const fs::path& d : data_dirs())
    if (fs::exists(d / path, ec)) return d / path;
  return path;
}

std::string searched(const fs::path& path) {
  if (path.is_absolute()) return "";
  std::string s = " (looked in: ";
  const auto dirs = data_dirs();
  for (size_t i = 0; i < dirs.size(); ++i) s += (i ? ", " : "") + dirs[i].string();
  return s + ")";
}

fs::path shipped_file(const fs::path& rel) {
  std::vector<fs::path> candidates;
  if (const auto p = prefix()) candidates.push_back(*p / "share" / "torquelab" / rel);
  if (*TORQUELAB_SOURCE_DIR) candidates.push_back(fs::path(TORQUELAB_SOURCE_DIR) / rel);
  if (*TORQUELAB_BINARY_DIR) candidates.push_back(fs::path(TORQUELAB_BINARY_DIR) / rel);
  std::error_code ec;
  for (const fs::path& c : candidates)
    if (fs::exists(c, ec)) return c;
  return candidates.empty() ? rel : candidates.back();
}

fs::path plugin_dir() {
  if (const auto p = prefix()) return *p / "lib" / "torquelab" / "plugins";
  return fs::path(TORQUELAB_BINARY_DIR) / "plugins";
}

}  // namespace torquelab::install
