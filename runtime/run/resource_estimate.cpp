#include "runtime/run/resource_estimate.hpp"

#include <sys/statvfs.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "runtime/errors.hpp"

namespace fs = std::filesystem;

namespace spreadsim {
namespace {

// The model's constants (resource_estimate.hpp says where they come from).
constexpr double kBaseBytes = 20e6;
constexpr double kBytesPerParticle = 1150.0;
constexpr double kSeriesBytesPerSample = 80.0;  // time, force, torque, position of one body
constexpr double kVectorGrowth = 1.5;
constexpr double kSnapshotBytesPerParticle = 64.0;  // position, velocity, radius, id
// Files: a checkpoint holds the particle table (about 170 B), the contacts' histories and the list's
// reference (about 4 a particle at 90 B) and the series; the result the final particles (150 B), the series,
// the field and the snapshots. Both with HDF5's metadata (64 kB).
constexpr double kCheckpointBytesPerParticle = 530.0;
constexpr double kResultBytesPerParticle = 150.0;
constexpr double kFileOverheadBytes = 64e3;

// The stages' expected simulated time from the scene (as Simulation's estimate, with the settle at its
// limit: its end is not known before the run), capped at stages.max_time.
double expected_simulated_time(const SceneSpec& spec) {
  if (spec.stages.fixed_steps) return 0.0;
  double t = spec.stages.settle_max_time_s;
  if (!spec.geometry.floor_only) {
    t += spec.geometry.reservoir_depth_m / std::max(spec.stages.piston_speed_m_s, 1e-9);
    for (const ToolSpec& tool : spec.tools)
      t += std::abs(tool.end_x_m - tool.start_x_m) / std::max(std::abs(tool.motion.velocity_m_s[0]), 1e-9);
    t += spec.stages.final_settle_time_s;
  }
  return std::min(t, spec.stages.max_time_s);
}

// A number from the first line of FILE; false when it cannot be read or is "max".
bool read_number_file(const std::string& file, double* out) {
  std::ifstream in(file);
  std::string word;
  if (!(in >> word) || word == "max") return false;
  char* end = nullptr;
  const double v = std::strtod(word.c_str(), &end);
  if (end == word.c_str() || !(v > 0)) return false;
  *out = v;
  return true;
}

// This process's cgroup path ("/user.slice/...") for the v2 hierarchy ("0::PATH") or a v1 controller.
std::string cgroup_path(const std::string& controller) {
  std::ifstream in("/proc/self/cgroup");
  for (std::string line; std::getline(in, line);) {
    const auto a = line.find(':'), b = line.find(':', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    const std::string list = line.substr(a + 1, b - a - 1);
    if (controller.empty() ? list.empty()
                           : (("," + list + ",").find("," + controller + ",") != std::string::npos))
      return line.substr(b + 1);
  }
  return "";
}

void consider(MemoryLimit& best, double bytes, const std::string& source) {
  if (bytes > 0 && (best.bytes == 0 || bytes < best.bytes)) best = {bytes, source};
}

double env_number(const char* name) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return 0;
  char* end = nullptr;
  const double x = std::strtod(v, &end);
  return end != v && x > 0 ? x : 0;
}

}  // namespace

RunEstimate estimate_run(const SceneSpec& spec) {
  RunEstimate e;
  e.particles = static_cast<std::uint64_t>(spec.powder ? std::max<std::int64_t>(spec.powder->count, 0) : 0) +
                spec.particles.size();
  e.simulated_time_s = expected_simulated_time(spec);
  const double n = static_cast<double>(e.particles);
  // Bodies: the tools, and the substrate, reservoir walls, piston and fill walls of a spreading scene.
  const double bodies = static_cast<double>(spec.tools.size()) + (spec.geometry.floor_only ? 1.0 : 5.0);
  const double samples = spec.output.tool_force_interval_s > 0
                             ? std::ceil(e.simulated_time_s / spec.output.tool_force_interval_s) + 1
                             : 0.0;
  const double series = bodies * samples * kSeriesBytesPerSample;
  const double snapshots = spec.output.snapshot_interval_s > 0
                               ? std::floor(e.simulated_time_s / spec.output.snapshot_interval_s) + 1
                               : 0.0;
  e.peak_memory_bytes =
      kBaseBytes + n * kBytesPerParticle + kVectorGrowth * series + snapshots * n * kSnapshotBytesPerParticle;
  e.checkpoint_bytes = kFileOverheadBytes + n * kCheckpointBytesPerParticle + series +
                       snapshots * n * kSnapshotBytesPerParticle;
  e.result_bytes =
      kFileOverheadBytes + n * kResultBytesPerParticle + series + snapshots * n * kSnapshotBytesPerParticle;
  return e;
}

MemoryLimit available_memory() {
  MemoryLimit best;
  {
    std::ifstream in("/proc/meminfo");
    for (std::string line; std::getline(in, line);)
      if (line.rfind("MemAvailable:", 0) == 0) {
        std::istringstream ss(line.substr(13));
        double kb = 0;
        if (ss >> kb) consider(best, kb * 1024.0, "MemAvailable");
      }
  }
  double limit = 0;
  const std::string v2 = cgroup_path("");
  if (!v2.empty() && read_number_file("/sys/fs/cgroup" + v2 + "/memory.max", &limit))
    consider(best, limit, "cgroup memory.max");
  const std::string v1 = cgroup_path("memory");
  if (!v1.empty() && read_number_file("/sys/fs/cgroup/memory" + v1 + "/memory.limit_in_bytes", &limit) &&
      limit < 1e18)  // "no limit" is a huge number in v1
    consider(best, limit, "cgroup memory.limit_in_bytes");
  const double per_node_mb = env_number("SLURM_MEM_PER_NODE");
  if (per_node_mb > 0) consider(best, per_node_mb * 1048576.0, "SLURM_MEM_PER_NODE");
  const double per_cpu_mb = env_number("SLURM_MEM_PER_CPU");
  if (per_cpu_mb > 0) {
    double cpus = env_number("SLURM_CPUS_ON_NODE");
    if (cpus == 0) cpus = env_number("SLURM_CPUS_PER_TASK");
    if (cpus == 0) cpus = 1;
    consider(best, per_cpu_mb * 1048576.0 * cpus, "SLURM_MEM_PER_CPU x cpus");
  }
  return best;
}

double parse_byte_size(const std::string& text) {
  const std::string bad =
      "'" + text + "' is not a size: expected bytes or a number with k, M, G or T (8G, 512M)";
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || !std::isfinite(v) || !(v > 0)) throw InputError(bad);
  std::string unit(end);
  for (const char* suffix : {"iB", "B"})
    if (unit.size() > 1 && unit.size() >= std::string(suffix).size() &&
        unit.compare(unit.size() - std::string(suffix).size(), std::string::npos, suffix) == 0) {
      unit.erase(unit.size() - std::string(suffix).size());
      break;
    }
  double scale = 1;
  if (unit == "k" || unit == "K")
    scale = 1024.0;
  else if (unit == "M")
    scale = 1048576.0;
  else if (unit == "G")
    scale = 1073741824.0;
  else if (unit == "T")
    scale = 1099511627776.0;
  else if (!unit.empty() && unit != "B")
    throw InputError(bad);
  return v * scale;
}

std::string format_bytes(double bytes) {
  char buf[48];
  if (bytes >= 1e9)
    std::snprintf(buf, sizeof buf, "%.3g GB", bytes / 1e9);
  else if (bytes >= 1e6)
    std::snprintf(buf, sizeof buf, "%.3g MB", bytes / 1e6);
  else
    std::snprintf(buf, sizeof buf, "%.3g kB", bytes / 1e3);
  return buf;
}

double free_disk_bytes(const std::string& dir) {
  std::error_code ec;
  fs::path p = fs::absolute(dir, ec);
  while (!p.empty() && !fs::exists(p, ec)) p = p.parent_path();
  struct statvfs st {};
  if (p.empty() || ::statvfs(p.c_str(), &st) != 0) return -1;
  return static_cast<double>(st.f_bavail) * static_cast<double>(st.f_frsize);
}

}  // namespace spreadsim
