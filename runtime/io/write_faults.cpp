#include "runtime/io/write_faults.hpp"

#include <fcntl.h>
#include <fnmatch.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

namespace spreadsim {
namespace {

struct Rule {
  std::string glob;
  std::uint64_t first = 1, last = std::numeric_limits<std::uint64_t>::max();
  std::uint64_t seen = 0;
};

std::uint64_t parse_count(const std::string& text, const std::string& spec) {
  char* end = nullptr;
  const unsigned long long v = text.empty() ? 0 : std::strtoull(text.c_str(), &end, 10);
  if (v == 0 || end != text.c_str() + text.size())
    throw std::invalid_argument("SPREADSIM_FAIL_WRITES: '" + spec +
                                "' is not GLOB, GLOB@N, GLOB@N- or GLOB@N-M (N, M >= 1)");
  return v;
}

std::vector<Rule> parse_rules(std::string_view spec_view) {
  std::vector<Rule> rules;
  const std::string spec(spec_view);
  std::size_t pos = 0;
  while (pos <= spec.size() && !spec.empty()) {
    const std::size_t comma = spec.find(',', pos);
    const std::string item = spec.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    if (!item.empty()) {
      Rule r;
      const std::size_t at = item.rfind('@');
      r.glob = item.substr(0, at);
      if (at != std::string::npos) {
        const std::string range = item.substr(at + 1);
        const std::size_t dash = range.find('-');
        r.first = parse_count(range.substr(0, dash), item);
        if (dash == std::string::npos)
          r.last = r.first;
        else if (dash + 1 < range.size())
          r.last = parse_count(range.substr(dash + 1), item);
        if (r.last < r.first) throw std::invalid_argument("SPREADSIM_FAIL_WRITES: '" + item + "': M < N");
      }
      if (r.glob.empty()) throw std::invalid_argument("SPREADSIM_FAIL_WRITES: '" + item + "' has no GLOB");
      rules.push_back(std::move(r));
    }
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return rules;
}

struct Armed {
  std::mutex mutex;
  bool read_environment = false;
  std::vector<Rule> rules;
};

Armed& armed() {
  static Armed a;
  return a;
}

}  // namespace

void arm_write_failures(std::string_view spec) {
  std::vector<Rule> rules = parse_rules(spec);
  Armed& a = armed();
  const std::lock_guard<std::mutex> lock(a.mutex);
  a.rules = std::move(rules);
  a.read_environment = true;  // the explicit rules replace the environment's
}

bool write_failure_injected(const std::string& path) {
  Armed& a = armed();
  const std::lock_guard<std::mutex> lock(a.mutex);
  if (!a.read_environment) {
    a.read_environment = true;
    const char* env = std::getenv("SPREADSIM_FAIL_WRITES");
    if (env != nullptr && *env != '\0') a.rules = parse_rules(env);  // a bad spec throws: a test's mistake
  }
  if (a.rules.empty()) return false;
  std::error_code ec;
  const std::string absolute = std::filesystem::absolute(path, ec).lexically_normal().string();
  bool fail = false;
  for (Rule& r : a.rules) {
    if (::fnmatch(r.glob.c_str(), path.c_str(), 0) != 0 &&
        ::fnmatch(r.glob.c_str(), absolute.c_str(), 0) != 0)
      continue;
    ++r.seen;
    fail = fail || (r.seen >= r.first && r.seen <= r.last);
  }
  return fail;
}

void pause_before_commit(const std::string& path) {
  static const std::pair<std::string, long> pause = [] {
    const char* env = std::getenv("SPREADSIM_PAUSE_WRITES");
    const std::string spec = env != nullptr ? env : "";
    const std::size_t colon = spec.rfind(':');
    if (colon == std::string::npos) return std::pair<std::string, long>{"", 0};
    return std::pair<std::string, long>{spec.substr(0, colon), std::atol(spec.c_str() + colon + 1)};
  }();
  std::error_code ec;
  if (pause.second > 0 &&
      (::fnmatch(pause.first.c_str(), path.c_str(), 0) == 0 ||
       ::fnmatch(pause.first.c_str(), std::filesystem::absolute(path, ec).c_str(), 0) == 0))
    std::this_thread::sleep_for(std::chrono::milliseconds(pause.second));
}

bool point_descriptor_at_full_device(int fd) {
  const int full = ::open("/dev/full", O_RDWR | O_CLOEXEC);
  if (full < 0) return false;
  const bool ok = ::dup2(full, fd) >= 0;
  ::close(full);
  return ok;
}

}  // namespace spreadsim
