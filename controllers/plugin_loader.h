// Loading controller plugins with Boost.DLL (docs/architecture.md, docs/sdk.md).
//
// Every load maps a private copy of the library file (copied to a fresh name in the
// loader's private directory, then loaded, then the copy's name is removed), so a rebuild
// that rewrites the build's file can neither crash the running process nor be silently
// ignored by dlopen's per-path cache. Plugins are built with -fno-gnu-unique, so unloading
// really unmaps the old code.
#pragma once

#include <boost/dll/shared_library.hpp>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "controllers/controller.h"

namespace torquelab {

/// A refused plugin: the message names the file and the reason.
class PluginLoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The library is a sound plugin, but its controller's configure() refused this robot (e.g. a
/// task space it does not support). Carries the controller's description, so the supervisor
/// can list it as unavailable with `reason` instead of forgetting it.
class ConfigureRefused : public PluginLoadError {
 public:
  ConfigureRefused(const std::string& what, ControllerInfo info, std::string reason)
      : PluginLoadError(what), info(std::move(info)), reason(std::move(reason)) {}
  ControllerInfo info;
  std::string reason;  // configure()'s own message
};

/// One mapped private copy of a plugin library. Unmapped on destruction: destroy every
/// object created by its code first.
class PluginLibrary {
 public:
  PluginLibrary(boost::dll::shared_library lib, std::filesystem::path source)
      : lib_(std::move(lib)), source_(std::move(source)) {}
  ~PluginLibrary() { lib_.unload(); }
  const std::filesystem::path& source() const { return source_; }

 private:
  boost::dll::shared_library lib_;
  std::filesystem::path source_;
};

/// A configured controller instance and the library that holds its code. Member order
/// matters: the controller is destroyed before the library is unmapped.
struct LoadedController {
  std::shared_ptr<PluginLibrary> library;
  std::unique_ptr<Controller> controller;
  ControllerInfo info;

  LoadedController() = default;
  LoadedController(LoadedController&&) noexcept = default;
  /// Destroys the old controller before its library can be unmapped (a member-wise move would
  /// release the library first and then run the controller's destructor from unmapped code).
  LoadedController& operator=(LoadedController&& o) noexcept {
    controller.reset();
    library = std::move(o.library);
    controller = std::move(o.controller);
    info = std::move(o.info);
    return *this;
  }
};

class PluginLoader {
 public:
  /// `private_dir` receives the temporary copies (created if missing).
  explicit PluginLoader(std::filesystem::path private_dir);

  /// Loads `file`, checks the factory and ABI symbols, creates the controller, validates
  /// its info() and calls configure(ctx). Throws PluginLoadError naming `file` and the
  /// reason: no such file, not a loadable library, no factory, no/mismatched ABI version,
  /// bad declared parameters, configure() threw. Not for the control path.
  LoadedController load(const std::filesystem::path& file, const ControllerContext& ctx);

 private:
  std::filesystem::path dir_;
  unsigned counter_ = 0;
};

/// Checks a declared info(): name [a-z0-9_]+, unique parameter names, min ≤ default ≤ max,
/// all finite. Returns "" or what is wrong.
std::string validate_info(const ControllerInfo& info);

/// The plugin libraries in `dir` (its regular *.so files) in name order, the order the supervisor
/// loads them in; empty when `dir` cannot be read.
std::vector<std::filesystem::path> plugin_libraries(const std::filesystem::path& dir);

}  // namespace torquelab
