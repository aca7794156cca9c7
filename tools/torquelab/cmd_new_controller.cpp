// `torquelab new-controller NAME [DIR]`: writes a controller project to build outside
// torquelab's tree, from the templates torquelab ships (tools/templates/controller, installed in
// PREFIX/share/torquelab): a CMakeLists.txt against the installed package (find_package(torquelab),
// torquelab_add_controller), src/NAME.cpp with the contract's life cycle filled in (a joint-space
// computed-torque law), test/test_NAME.cpp (loads the built plugin, checks it on the model) and a
// README. Refuses a bad name and a DIR that exists and is not empty.
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "robots/description/install_paths.h"
#include "torquelab/args.h"

namespace torquelab::cli {
namespace {
namespace fs = std::filesystem;

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
  return s;
}

/// joint_gain_sched -> JointGainSched (the class name in the generated source).
std::string class_name(const std::string& name) {
  std::string c;
  bool up = true;
  for (char ch : name) {
    if (ch == '_') {
      up = true;
      continue;
    }
    c += up ? static_cast<char>(std::toupper(static_cast<unsigned char>(ch))) : ch;
    up = false;
  }
  return c;
}

bool valid_name(const std::string& n) {
  if (n.empty() || n.size() > 64 || !std::islower(static_cast<unsigned char>(n[0]))) return false;
  for (char ch : n)
    if (!(std::islower(static_cast<unsigned char>(ch)) || std::isdigit(static_cast<unsigned char>(ch)) || ch == '_'))
      return false;
  return n.back() != '_';
}

}  // namespace

int cmd_new_controller(const Args& args) {
  const Options opt("new-controller", args);
  const auto& pos = opt.positional();
  if (pos.empty() || pos.size() > 2) throw UsageError{"new-controller: expected NAME [DIR]"};
  const std::string name = pos[0];
  if (!valid_name(name))
    throw UsageError{"new-controller: name '" + name +
                     "': expected a lower-case letter, then lower-case letters, digits and '_' (it becomes "
                     "lib" +
                     name + ".so and the name `torquelab switch` takes)"};
  const fs::path dir = pos.size() > 1 ? fs::path(pos[1]) : fs::path(name);
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec))
    throw UsageError{"new-controller: '" + dir.string() + "' exists and is not empty (expected a new folder)"};
  const fs::path templates = install::shipped_file("tools/templates/controller");
  if (!fs::is_directory(templates, ec)) {
    std::fprintf(stderr, "torquelab new-controller: the templates are missing (%s): reinstall torquelab\n",
                 templates.c_str());
    return 1;
  }
  const std::string cls = class_name(name);
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(templates)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = replace_all(fs::relative(e.path(), templates).string(), "@NAME@", name);
    std::ifstream in(e.path());
    std::stringstream text;
    text << in.rdbuf();
    fs::create_directories((dir / rel).parent_path());
    std::ofstream out(dir / rel);
    out << replace_all(replace_all(text.str(), "@NAME@", name), "@CLASS@", cls);
    if (!out) {
      std::fprintf(stderr, "torquelab new-controller: cannot write %s\n", (dir / rel).c_str());
      return 1;
    }
    std::printf("  wrote %s\n", (dir / rel).c_str());
    ++files;
  }
  std::string prefix_hint;
  if (const auto p = install::prefix(); p && *p != "/usr") prefix_hint = " -DCMAKE_PREFIX_PATH=" + p->string();
  std::printf(
      "new controller '%s' in %s (%d files). Next:\n"
      "  cmake -S %s -B %s/build%s && cmake --build %s/build && ctest --test-dir %s/build\n"
      "  torquelab load %s/build/lib%s.so && torquelab switch %s      (with a stack up)\n",
      name.c_str(), dir.c_str(), files, dir.c_str(), dir.c_str(), prefix_hint.c_str(), dir.c_str(), dir.c_str(),
      fs::absolute(dir).c_str(), name.c_str(), name.c_str());
  if (!install::prefix())
    std::printf(
        "  (this torquelab runs from its build tree: install it first, `cmake --install build --prefix P`, "
        "and build against P)\n");
  return 0;
}

}  // namespace torquelab::cli
