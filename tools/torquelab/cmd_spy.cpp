// `torquelab spy`: lcm-spy with torquelab's types on the class path, so every channel decodes.
// Debian's /usr/bin/lcm-spy passes -Xincgc, which Java 17 rejects; start the class directly.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "robots/description/install_paths.h"
#include "torquelab/args.h"

namespace torquelab::cli {

int cmd_spy(const Args& args) {
  const Options opt("spy", args);
  const std::string jar = install::shipped_file("lcmtypes/torquelab_lcmtypes.jar").string();
  for (const std::string& f : {std::string("/usr/share/java/lcm.jar"), jar})
    if (!std::filesystem::exists(f)) {
      std::fprintf(stderr, "torquelab spy: %s missing (liblcm-java, or a build with a JDK: scripts/setup)\n",
                   f.c_str());
      return 1;
    }
  // lcm-spy is a window: without a display Java would only print a HeadlessException's trace.
  const char* display = std::getenv("DISPLAY");
  const char* wayland = std::getenv("WAYLAND_DISPLAY");
  if ((!display || !*display) && (!wayland || !*wayland)) {
    std::fprintf(stderr,
                 "torquelab spy: no display (DISPLAY is not set): lcm-spy opens a window. Run it on the desktop, "
                 "or over `ssh -X`; here, `torquelab status --watch` shows the stack and `lcm-logger` records "
                 "every channel\n");
    return 1;
  }
  std::string cp = "/usr/share/java/lcm.jar:" + jar;
  if (std::filesystem::exists("/usr/share/java/jchart2d.jar")) cp += ":/usr/share/java/jchart2d.jar";
  std::vector<std::string> argv = {"java", "-Djava.net.preferIPv4Stack=true", "-Xmx256m", "-cp", cp, "lcm.spy.Spy"};
  if (auto url = opt.get("lcm-url")) argv.insert(argv.end(), {"--lcm-url", *url});
  std::vector<char*> c;
  for (auto& a : argv) c.push_back(a.data());
  c.push_back(nullptr);
  execvp("java", c.data());
  std::perror("torquelab spy: java");
  return 1;
}

}  // namespace torquelab::cli
