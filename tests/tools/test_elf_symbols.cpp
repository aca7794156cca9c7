// The ELF reader of `torquelab check-plugin` against binutils' readelf (an independent decoder of
// the same files), its errors on files that are not plugins, and the command itself on a sound
// plugin, a plugin with an STB_GNU_UNIQUE symbol and one of another controller ABI version.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <tuple>

#include "model/model.h"
#include "torquelab/elf_symbols.h"

namespace {
using namespace torquelab::cli;

const std::string kJointPd = std::string(TORQUELAB_BINARY_DIR) + "/plugins/libjoint_pd.so";
const std::string kCli = std::string(TORQUELAB_BINARY_DIR) + "/bin/torquelab";

std::pair<int, std::string> run(const std::string& cmd) {
  std::unique_ptr<FILE, int (*)(FILE*)> p(::popen((cmd + " 2>&1").c_str(), "r"), ::pclose);
  std::string out;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p.get())) out += buf;
  const int status = ::pclose(p.release());
  return {WEXITSTATUS(status), out};
}

/// (name, binding, defined) of every .dynsym entry, as readelf --dyn-syms prints them.
std::multiset<std::tuple<std::string, std::string, bool>> readelf_symbols(const std::string& file) {
  const auto [rc, out] = run("readelf --dyn-syms -W '" + file + "'");
  EXPECT_EQ(rc, 0) << out;
  std::multiset<std::tuple<std::string, std::string, bool>> s;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    std::istringstream f(line);
    std::string num, value, size, type, bind, vis, ndx, name;
    if (!(f >> num >> value >> size >> type >> bind >> vis >> ndx) || num == "Num:" || num.back() != ':') continue;
    f >> name;                              // empty for entry 0
    name = name.substr(0, name.find('@'));  // readelf appends the symbol version
    s.insert({name, bind, ndx != "UND"});
  }
  return s;
}

std::multiset<std::tuple<std::string, std::string, bool>> ours(const std::string& file) {
  std::multiset<std::tuple<std::string, std::string, bool>> s;
  for (const ElfSymbol& e : dynamic_symbols(std::filesystem::path(file))) {
    const char* bind = e.binding == 0    ? "LOCAL"
                       : e.binding == 1  ? "GLOBAL"
                       : e.binding == 2  ? "WEAK"
                       : e.binding == 10 ? "UNIQUE"
                                         : "OTHER";
    s.insert({e.name, bind, e.defined});
  }
  return s;
}

std::vector<unsigned char> bytes(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(ElfSymbols, ReadsTheSameDynamicSymbolsAsReadelf) {
  const auto expected = readelf_symbols(kJointPd);
  ASSERT_GT(expected.size(), 10u);
  EXPECT_EQ(ours(kJointPd), expected);
  // The two symbols the supervisor's loader looks up are there and defined (BOOST_DLL_ALIAS makes
  // them weak).
  EXPECT_EQ(expected.count({"torquelab_controller_factory", "WEAK", true}), 1u);
  EXPECT_EQ(expected.count({"torquelab_controller_abi", "WEAK", true}), 1u);
  EXPECT_TRUE(gnu_unique_symbols(dynamic_symbols(std::filesystem::path(kJointPd))).empty());
}

TEST(ElfSymbols, FindsTheGnuUniqueSymbolsReadelfShows) {
  const auto expected = readelf_symbols(TORQUELAB_GNU_UNIQUE_PLUGIN);
  EXPECT_EQ(ours(TORQUELAB_GNU_UNIQUE_PLUGIN), expected);
  std::set<std::string> unique_readelf;
  for (const auto& [name, bind, defined] : expected)
    if (bind == "UNIQUE" && defined) unique_readelf.insert(name);
  ASSERT_FALSE(unique_readelf.empty()) << "the test plugin was meant to have an STB_GNU_UNIQUE symbol";
  const auto found = gnu_unique_symbols(dynamic_symbols(std::filesystem::path(TORQUELAB_GNU_UNIQUE_PLUGIN)));
  EXPECT_EQ(std::set<std::string>(found.begin(), found.end()), unique_readelf);
}

TEST(ElfSymbols, RefusesAFileThatIsNotAnElfSharedObject) {
  const std::string text = "#!/bin/sh\necho not a plugin\n";
  try {
    dynamic_symbols(std::vector<unsigned char>(text.begin(), text.end()), "script.so");
    FAIL() << "no error";
  } catch (const ElfError& e) {
    EXPECT_NE(std::string(e.what()).find("script.so: not an ELF file"), std::string::npos) << e.what();
  }
  // A program is ELF but not ET_DYN... except a PIE, which is; a relocatable object is not.
  std::vector<unsigned char> b = bytes(kJointPd);
  b[16] = 1;  // e_type = ET_REL
  try {
    dynamic_symbols(b, "obj.o");
    FAIL() << "no error";
  } catch (const ElfError& e) {
    EXPECT_NE(std::string(e.what()).find("not a shared object"), std::string::npos) << e.what();
  }
  b = bytes(kJointPd);
  b[4] = 1;  // ELFCLASS32
  EXPECT_THROW(dynamic_symbols(b, "x32.so"), ElfError);
}

TEST(ElfSymbols, RefusesATruncatedFileInsteadOfReadingPastItsEnd) {
  std::vector<unsigned char> b = bytes(kJointPd);
  for (size_t keep : {size_t{20}, size_t{64}, b.size() / 2, b.size() - 1}) {
    std::vector<unsigned char> cut(b.begin(), b.begin() + static_cast<long>(keep));
    try {
      dynamic_symbols(cut, "cut.so");
      // The section headers sit at the end of the file: any cut loses them.
      FAIL() << "no error with " << keep << " of " << b.size() << " bytes";
    } catch (const ElfError& e) {
      EXPECT_NE(std::string(e.what()).find("cut.so"), std::string::npos) << e.what();
    }
  }
}

TEST(CheckPlugin, PassesAShippedPlugin) {
  const auto [rc, out] = run(kCli + " check-plugin " + kJointPd);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("controller 'joint_pd' version 1.0, controller ABI 1"), std::string::npos) << out;
  EXPECT_NE(out.find("|tau - g(q)| = "), std::string::npos) << out;
}

// Before, check-plugin ran one cycle: a plugin that allocates on the control path, or damps a
// light joint into a limit cycle, passed.
TEST(CheckPlugin, FailsAPluginThatAllocatesInUpdate) {
  const auto [rc, out] = run(kCli + " check-plugin " + TORQUELAB_ALLOCATING_PLUGIN);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("update() allocated 1000 times in 1000 cycles"), std::string::npos) << out;
  const auto [rc2, out2] = run(kCli + " check-plugin " + kJointPd);
  EXPECT_NE(out2.find("0 allocations"), std::string::npos) << out2;
}

TEST(CheckPlugin, WarnsAboutADampingTheJointCannotTakeAtOneKilohertz) {
  const auto [rc, out] = run(kCli + " check-plugin " + TORQUELAB_HEAVY_DAMPER_PLUGIN);
  EXPECT_EQ(rc, 0) << out;  // legal: a warning, not a failure
  // The expectation from the model: b = 2 N·m·s/rad on joint 7 of the iiwa14 at home, a = dt b M⁻¹_77.
  const auto robot = torquelab::load_robot(std::string(TORQUELAB_SOURCE_DIR) + "/robots/iiwa14/robot.yaml");
  torquelab::Model model(robot);
  torquelab::ModelData d = model.make_data();
  torquelab::VectorN q(7), qd = torquelab::VectorN::Zero(7);
  for (int i = 0; i < 7; ++i) q[i] = robot.config.home[i];
  model.compute(q, qd, d);
  const double a = 1e-3 * 2 * d.M_inv(6, 6);
  ASSERT_GT(a, 0.5) << "the premise: joint 7 is light";
  char expect[64];
  std::snprintf(expect, sizeof expect, "warning: joint 7 is damped with a = %.3g", a);
  EXPECT_NE(out.find(expect), std::string::npos) << expect << "\n" << out;
  // joint_pd's defaults stay below the bound.
  const auto [rc2, out2] = run(kCli + " check-plugin " + kJointPd);
  EXPECT_EQ(out2.find("warning: joint"), std::string::npos) << out2;
}

TEST(CheckPlugin, FailsAPluginWithAGnuUniqueSymbolAndSaysWhy) {
  const auto [rc, out] = run(kCli + " check-plugin " + TORQUELAB_GNU_UNIQUE_PLUGIN);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("STB_GNU_UNIQUE"), std::string::npos) << out;
  EXPECT_NE(out.find("-fno-gnu-unique"), std::string::npos) << out;
}

TEST(CheckPlugin, FailsAPluginOfAnotherControllerAbi) {
  const auto [rc, out] =
      run(kCli + " check-plugin " + std::string(TORQUELAB_BINARY_DIR) + "/tests/supervisor/plugins/libbad_abi.so");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("ABI mismatch"), std::string::npos) << out;
}

TEST(CheckPlugin, FailsWhatIsNotAPlugin) {
  const auto [rc, out] = run(kCli + " check-plugin " + std::string(TORQUELAB_SOURCE_DIR) + "/README.md");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("not an ELF file"), std::string::npos) << out;
  const auto [rc2, out2] = run(kCli + " check-plugin /nonexistent/libx.so");
  EXPECT_EQ(rc2, 1) << out2;
  EXPECT_NE(out2.find("no such file"), std::string::npos) << out2;
}

}  // namespace
