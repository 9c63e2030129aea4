// Child processes and files for the tests that run programs (the CLI, cmake, a C compiler): shell quoting,
// a shell command line run with its output captured, a program spawned with its output appended to a log and
// waited for, files read and written whole, and the built spreadsim binary.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace spreadsim::testing {

// S as one word for sh: in single quotes, a ' as '\''.
inline std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
inline std::string quote(const std::filesystem::path& p) { return quote(p.string()); }
inline std::string quote(const char* s) { return quote(std::string(s)); }

// A waitpid status as a number: the exit status, or minus the signal that killed the process.
inline int exit_code(int wait_status) {
  if (WIFEXITED(wait_status)) return WEXITSTATUS(wait_status);
  if (WIFSIGNALED(wait_status)) return -WTERMSIG(wait_status);
  return -1;
}

struct Result {
  int code = -1;       // exit_code() of the shell; -1 when it could not be started
  std::string output;  // stdout and stderr
};

// Runs a shell command line (sh -c), its stdout and stderr together.
inline Result sh(const std::string& cmd) {
  Result r;
  FILE* p = ::popen(("(" + cmd + ") 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.output.append(buf, n);
  r.code = exit_code(::pclose(p));
  return r;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void spit(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p);
  out << text;
}

// The non-empty lines of S.
inline std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(line);
  return out;
}

// Starts PROGRAM with ARGS (argv[1]...), stdout and stderr appended to LOG; returns its pid (for wait_exit).
inline pid_t spawn(const std::string& program, const std::vector<std::string>& args, const std::string& log) {
  std::vector<char*> argv;  // built before fork: the child only execs
  std::string prog = program;
  std::vector<std::string> copy = args;
  argv.push_back(prog.data());
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (std::freopen(log.c_str(), "a", stdout) == nullptr) ::_exit(126);
    ::dup2(STDOUT_FILENO, STDERR_FILENO);
    ::execv(prog.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

// Waits for PID; its exit_code().
inline int wait_exit(pid_t pid) {
  int st = 0;
  ::waitpid(pid, &st, 0);
  return exit_code(st);
}

// The spreadsim CLI under test: SPREADSIM_BIN, or `spreadsim` next to the test executable.
inline std::string spreadsim_binary() {
  if (const char* env = std::getenv("SPREADSIM_BIN"); env != nullptr && *env != '\0') return env;
  return (std::filesystem::read_symlink("/proc/self/exe").parent_path() / "spreadsim").string();
}

}  // namespace spreadsim::testing
