// Shared by the file-loader fuzz targets: the fuzzer's bytes as a file on disk (the loaders take
// paths), in a private folder of this process that also holds the shipped URDFs under the names
// robot.yaml files use (iiwa14.urdf, planar2.urdf, planar3.urdf, ../iiwa14/iiwa14.urdf).
#pragma once

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace torquelab::fuzz {

class FuzzFile {
 public:
  /// `name`: the file name the loader sees (robot.yaml, can.yaml, experiment.yaml).
  explicit FuzzFile(const std::string& name) {
    namespace fs = std::filesystem;
    root_ = fs::temp_directory_path() / ("torquelab-fuzz-" + std::to_string(::getpid()));
    const fs::path robots = std::string(TORQUELAB_SOURCE_DIR) + "/robots";
    fs::create_directories(root_ / "fuzz");
    fs::create_directories(root_ / "iiwa14");
    for (const char* urdf : {"iiwa14/iiwa14.urdf", "planar2/planar2.urdf", "planar3/planar3.urdf"}) {
      const fs::path src = robots / urdf;
      const fs::path link = root_ / "fuzz" / src.filename();
      std::error_code ec;
      fs::create_symlink(src, link, ec);
    }
    std::error_code ec;
    fs::create_symlink(robots / "iiwa14/iiwa14.urdf", root_ / "iiwa14/iiwa14.urdf", ec);
    path_ = root_ / "fuzz" / name;
  }
  ~FuzzFile() {
    std::error_code ec;
    std::filesystem::remove_all(root_, ec);
  }
  FuzzFile(const FuzzFile&) = delete;
  FuzzFile& operator=(const FuzzFile&) = delete;
  /// Writes the input and returns its path.
  const std::filesystem::path& write(const uint8_t* data, size_t size) {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    return path_;
  }

 private:
  std::filesystem::path root_, path_;
};

}  // namespace torquelab::fuzz
