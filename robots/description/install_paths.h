// Where an installed or a built torquelab finds its data: robots/, experiments/, plugins, the
// lcm-spy jar. Nothing is compiled in for an installed copy: every program looks relative to its
// own executable (/proc/self/exe), so a prefix can be moved (`cmake --install --prefix P`, the
// .deb's /usr, an unpacked package) and a build tree works without installing.
//
//   installed:   P/bin/torquelab         P/lib/torquelab/plugins/   P/share/torquelab/robots/…
//   build tree:  build/bin/torquelab   build/plugins/             (source tree)/robots/…
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace torquelab::install {

/// The install prefix P of the running program when it runs from P/bin and P/share/torquelab
/// exists; nullopt for a program in a build tree (or elsewhere).
std::optional<std::filesystem::path> prefix();

/// The folders a relative data path is looked up in, in order: the working directory, then
/// P/share/torquelab (installed), then the source tree the program was built from (if it still
/// exists).
std::vector<std::filesystem::path> data_dirs();

/// `path` as given if it exists or is absolute; else the first data_dirs() entry holding it;
/// else `path` unchanged (the caller's "not found" then names it, see searched()).
std::filesystem::path data_file(const std::filesystem::path& path);

/// " (looked in: A, B, C)" for a relative path, to append to a "not found" ("" for an absolute one).
std::string searched(const std::filesystem::path& path);

/// A file torquelab ships (not the user's): P/share/torquelab/REL when installed, else REL in the
/// source tree, else in the build tree (e.g. lcmtypes/torquelab_lcmtypes.jar); the last candidate
/// if none exists.
std::filesystem::path shipped_file(const std::filesystem::path& rel);

/// The shipped plugins' folder: P/lib/torquelab/plugins, or the build tree's plugins/.
std::filesystem::path plugin_dir();

/// The folder of the running executable ("" if /proc/self/exe cannot be read).
std::filesystem::path exe_dir();

}  // namespace torquelab::install
