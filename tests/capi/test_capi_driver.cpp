// Drives the C API test through the installed library, as a downstream user would see it:
//   cmake --install BUILD --prefix TMP --component spreadsim_capi
//   cmake -S tests/capi/consumer -B TMP/consumer -DCMAKE_PREFIX_PATH=TMP && cmake --build TMP/consumer
//   TMP/consumer/test_capi (exit status 0)
// plus the same program built by hand with pkg-config flags, and a check that libspreadsim.so exports the C
// API and nothing else.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "../support/process.hpp"

namespace fs = std::filesystem;

#ifndef SPREADSIM_CMAKE_COMMAND
#define SPREADSIM_CMAKE_COMMAND "cmake"
#endif
#ifndef SPREADSIM_C_COMPILER
#define SPREADSIM_C_COMPILER "cc"
#endif
#ifndef SPREADSIM_CAPI_SANITIZE
#define SPREADSIM_CAPI_SANITIZE 0
#endif

namespace {

// The build tree: the test executable lives at its top.
fs::path build_dir() {
#ifdef SPREADSIM_BUILD_DIR
  return SPREADSIM_BUILD_DIR;
#else
  return fs::read_symlink("/proc/self/exe").parent_path();
#endif
}

using spreadsim::testing::quote;
using spreadsim::testing::slurp;

// Runs a shell command, its output into `log`; returns the exit status.
int sh(const std::string& cmd, const fs::path& log) {
  const spreadsim::testing::Result r = spreadsim::testing::sh(cmd);
  spreadsim::testing::spit(log, r.output);
  return r.code;
}

// The sanitizer runtimes must be in the consumer too when the library has them.
std::string sanitize_flags() { return SPREADSIM_CAPI_SANITIZE ? "-fsanitize=address,undefined" : ""; }

struct Prefix {
  fs::path dir;
  Prefix() {
    std::string templ = (fs::temp_directory_path() / "spreadsim_capi_XXXXXX").string();
    if (!mkdtemp(templ.data())) throw std::runtime_error("mkdtemp failed");
    dir = templ;
  }
  ~Prefix() {
    std::error_code ec;
    if (!std::getenv("SPREADSIM_KEEP_TMP")) fs::remove_all(dir, ec);
  }
};

void install_into(const Prefix& p) {
  const fs::path log = p.dir / "install.log";
  ASSERT_EQ(sh(std::string(SPREADSIM_CMAKE_COMMAND) + " --install " + quote(build_dir()) + " --prefix " +
                   quote(p.dir / "usr") + " --component spreadsim_capi",
               log),
            0)
      << slurp(log);
}

}  // namespace

TEST(CApi, InstalledPackageBuildsAndPassesTheCTest) {
  Prefix p;
  ASSERT_NO_FATAL_FAILURE(install_into(p));
  const fs::path prefix = p.dir / "usr";
  ASSERT_TRUE(fs::exists(prefix / "include/spreadsim/spreadsim.h"));
  const fs::path src = fs::path(SPREADSIM_SOURCE_DIR) / "tests/capi/consumer";
  const fs::path bin = p.dir / "consumer";
  const std::string flags = sanitize_flags();
  const fs::path log = p.dir / "consumer.log";
  ASSERT_EQ(sh(std::string(SPREADSIM_CMAKE_COMMAND) + " -S " + quote(src) + " -B " + quote(bin) +
                   " -DCMAKE_BUILD_TYPE=Debug -DCMAKE_C_COMPILER=" + quote(SPREADSIM_C_COMPILER) +
                   " -DCMAKE_PREFIX_PATH=" + quote(prefix) + " '-DCMAKE_C_FLAGS=" + flags +
                   "' '-DCMAKE_EXE_LINKER_FLAGS=" + flags + "'",
               log),
            0)
      << slurp(log);
  ASSERT_EQ(sh(std::string(SPREADSIM_CMAKE_COMMAND) + " --build " + quote(bin), log), 0) << slurp(log);
  const fs::path run_log = p.dir / "run.log";
  EXPECT_EQ(sh(quote(bin / "test_capi"), run_log), 0) << slurp(run_log);
  std::printf("%s", slurp(run_log).c_str());
}

TEST(CApi, PkgConfigBuildOfTheCTestPasses) {
  ASSERT_EQ(sh("command -v pkg-config", "/dev/null"), 0)
      << "pkg-config is missing: apt-get install pkg-config (tools/setup.sh does)";
  Prefix p;
  ASSERT_NO_FATAL_FAILURE(install_into(p));
  const fs::path prefix = p.dir / "usr";
  fs::path pc_dir;
  for (const auto& e : fs::recursive_directory_iterator(prefix))
    if (e.path().filename() == "spreadsim.pc") pc_dir = e.path().parent_path();
  ASSERT_FALSE(pc_dir.empty());
  const fs::path exe = p.dir / "test_capi_pc";
  const fs::path log = p.dir / "pc.log";
  const std::string pc = "PKG_CONFIG_PATH=" + quote(pc_dir) + " pkg-config";
  ASSERT_EQ(sh(std::string(SPREADSIM_C_COMPILER) + " -std=c99 -D_POSIX_C_SOURCE=200809L -Wall -Werror " +
                   sanitize_flags() + " -o " + quote(exe) + " " +
                   quote(fs::path(SPREADSIM_SOURCE_DIR) / "tests/capi/test_capi.c") + " $(" + pc +
                   " --cflags --libs spreadsim) -lpthread -lm",
               log),
            0)
      << slurp(log);
  // pkg-config gives no run path: the loader finds the library through LD_LIBRARY_PATH.
  const fs::path run_log = p.dir / "run.log";
  EXPECT_EQ(sh("LD_LIBRARY_PATH=" + quote(pc_dir.parent_path()) + " " + quote(exe), run_log), 0)
      << slurp(run_log);
  ASSERT_EQ(sh(pc + " --modversion spreadsim", log), 0);
  EXPECT_EQ(slurp(log), std::string(SPREADSIM_VERSION) + "\n");
}

#ifdef SPREADSIM_C_LIBRARY
// The dynamic symbol table holds exactly the functions the header declares SPREADSIM_API.
TEST(CApi, ExportsExactlyTheDeclaredApi) {
  ASSERT_EQ(sh("command -v nm", "/dev/null"), 0) << "nm is missing: apt-get install binutils";
  std::set<std::string> declared;
  {
    const std::string header = slurp(fs::path(SPREADSIM_SOURCE_DIR) / "runtime/capi/spreadsim.h");
    const std::regex decl(R"(SPREADSIM_API[^;(]*\b(spreadsim_\w+)\s*\()");
    for (auto it = std::sregex_iterator(header.begin(), header.end(), decl); it != std::sregex_iterator();
         ++it)
      declared.insert((*it)[1]);
  }
  ASSERT_GE(declared.size(), 25u);
  Prefix p;
  const fs::path log = p.dir / "nm.log";
  ASSERT_EQ(sh("nm -D --defined-only " + quote(SPREADSIM_C_LIBRARY), log), 0) << slurp(log);
  std::istringstream lines(slurp(log));
  std::set<std::string> exported;
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream fields(line);
    std::string address, type, name;
    fields >> address >> type >> name;
    if (type == "A") continue;  // version-node symbols
    exported.insert(name);
  }
  EXPECT_EQ(exported, declared);
}
#endif
