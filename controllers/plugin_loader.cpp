#include <algorithm>
#include "controllers/plugin_loader.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cmath>
#include <set>

namespace torquelab {
namespace fs = std::filesystem;

PluginLoader::PluginLoader(fs::path private_dir) : dir_(std::move(private_dir)) { fs::create_directories(dir_); }

std::string validate_info(const ControllerInfo& info) {
  if (info.name.empty()) return "declares an empty controller name";
  for (char c : info.name)
    if (!(std::islower(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) || c == '_'))
      return "controller name '" + info.name + "' is not [a-z0-9_]+";
  std::set<std::string> seen;
  for (const ParamSpec& p : info.params) {
    if (p.name.empty() || !seen.insert(p.name).second) return "parameter name '" + p.name + "' empty or repeated";
    if (!std::isfinite(p.min_value) || !std::isfinite(p.max_value) || !std::isfinite(p.default_value) ||
        p.min_value > p.default_value || p.default_value > p.max_value)
      return "parameter '" + p.name + "': need finite min <= default <= max, got [" + std::to_string(p.min_value) +
             ", " + std::to_string(p.max_value) + "] default " + std::to_string(p.default_value);
  }
  return "";
}

LoadedController PluginLoader::load(const fs::path& file, const ControllerContext& ctx) {
  const std::string who = "plugin '" + file.string() + "': ";
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw PluginLoadError(who + "no such file");

  // Private copy under a name never used before, loaded, then unlinked (the mapping stays).
  const fs::path copy =
      dir_ / (file.stem().string() + "." + std::to_string(::getpid()) + "." + std::to_string(++counter_) + ".so");
  fs::copy_file(file, copy, fs::copy_options::overwrite_existing, ec);
  if (ec) throw PluginLoadError(who + "cannot copy to " + copy.string() + ": " + ec.message());
  boost::dll::shared_library lib;
  boost::dll::fs::error_code lec;
  lib.load(copy.string(), boost::dll::load_mode::rtld_now | boost::dll::load_mode::rtld_local, lec);
  if (lec || !lib.is_loaded()) {
    // Boost's error code says little; ask the dynamic loader itself for the reason.
    std::string reason = lec.message();
    if (void* h = ::dlopen(copy.c_str(), RTLD_NOW | RTLD_LOCAL)) {
      ::dlclose(h);
    } else if (const char* e = ::dlerror()) {
      reason = e;
      if (const auto at = reason.find(copy.string() + ": "); at != std::string::npos)
        reason.erase(at, copy.string().size() + 2);
    }
    fs::remove(copy, ec);
    throw PluginLoadError(who + "not a loadable shared library (" + reason + ")");
  }
  fs::remove(copy, ec);

  if (!lib.has("torquelab_controller_factory"))
    throw PluginLoadError(who +
                          "no controller factory (symbol '"
                          "torquelab_controller_factory"
                          "'; "
                          "a plugin ends with TORQUELAB_CONTROLLER(Class))");
  if (!lib.has("torquelab_controller_abi"))
    throw PluginLoadError(who +
                          "no controller ABI version (symbol '"
                          "torquelab_controller_abi"
                          "')");
  const int abi = lib.get_alias<const int>("torquelab_controller_abi");
  if (abi != kControllerAbiVersion)
    throw PluginLoadError(who + "controller ABI mismatch: built against version " + std::to_string(abi) +
                          ", this supervisor has version " + std::to_string(kControllerAbiVersion) +
                          " (rebuild the plugin against this controllers/controller.h)");

  ControllerFactory* make = &lib.get_alias<ControllerFactory>("torquelab_controller_factory");

  LoadedController out;
  out.library = std::make_shared<PluginLibrary>(std::move(lib), file);
  try {
    out.controller = make();
  } catch (const std::exception& e) {
    throw PluginLoadError(who + "factory threw: " + e.what());
  }
  if (!out.controller) throw PluginLoadError(who + "factory returned no controller");
  try {
    out.info = out.controller->info();
  } catch (const std::exception& e) {
    throw PluginLoadError(who + "info() threw: " + e.what());
  }
  if (const std::string bad = validate_info(out.info); !bad.empty()) throw PluginLoadError(who + bad);
  try {
    out.controller->configure(ctx);
  } catch (const std::exception& e) {
    throw ConfigureRefused(who + "configure() of '" + out.info.name + "' threw: " + e.what(), out.info, e.what());
  } catch (...) {
    throw PluginLoadError(who + "configure() of '" + out.info.name + "' threw a non-standard exception");
  }
  return out;
}

std::vector<std::filesystem::path> plugin_libraries(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.is_regular_file(ec) && e.path().extension() == ".so") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace torquelab
