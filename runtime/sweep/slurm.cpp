// `spreadsim sweep --slurm MODE` (see slurm.hpp): job scripts, sbatch/squeue/scontrol calls, case states.
#include "runtime/sweep/slurm.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pwd.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "runtime/sweep/sweep_grid.hpp"

namespace fs = std::filesystem;

namespace spreadsim::sweep::slurm {
namespace {

constexpr std::size_t kDefaultMaxArraySize = 1001;  // Slurm's default MaxArraySize
constexpr const char* kFollowupTime = "0:10:00";  // the follow-up job only parses the scene and calls sbatch

// ---- running a program ----

struct CommandResult {
  int code = -1;  // exit status; 127: could not be started; -1: killed by a signal
  std::string out, err;
};

std::string describe(const std::vector<std::string>& argv) {
  std::string s;
  for (const std::string& a : argv) {
    if (!s.empty()) s += ' ';
    s += shell_quote(a);
  }
  return s;
}

// Runs ARGV (looked up on PATH) and collects its output; no shell in between.
CommandResult run_command(const std::vector<std::string>& argv) {
  CommandResult r;
  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0)
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  if (::pipe2(err_pipe, O_CLOEXEC) != 0)
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::dup2(out_pipe[1], STDOUT_FILENO);
    ::dup2(err_pipe[1], STDERR_FILENO);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execvp(args[0], args.data());
    const std::string msg = "cannot run " + argv[0] + ": " + std::strerror(errno) + "\n";
    (void)!::write(STDERR_FILENO, msg.data(), msg.size());
    ::_exit(127);
  }
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&r.out, &r.err};
  int open = 2;
  while (open > 0) {
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
      char buf[4096];
      const ssize_t n = ::read(fds[i].fd, buf, sizeof buf);
      if (n > 0) {
        sinks[i]->append(buf, static_cast<std::size_t>(n));
      } else if (n == 0 || errno != EINTR) {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open;
      }
    }
  }
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string first_line(const std::string& s) {
  const std::string t = trim(s.substr(0, s.find('\n')));
  return t;
}

std::string failure_text(const std::vector<std::string>& argv, const CommandResult& r) {
  std::string why = trim(r.err.empty() ? r.out : r.err);
  while (!why.empty() && (why.back() == '\n' || why.back() == '\r')) why.pop_back();
  return "`" + describe(argv) + "` failed (exit " + std::to_string(r.code) + ")" +
         (why.empty() ? "" : ": " + why);
}

// ---- files ----

std::optional<std::string> read_marker(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return std::nullopt;
  std::string line;
  std::getline(in, line);
  return trim(line);
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// DIR/slurm/jobs.tsv: one line per submitted job (appended; the header first).
constexpr const char* kJobsHeader = "round\tkind\tjob_id\tcase_offset\tarray\tsubmitted_utc";

struct JobRecord {
  int round = 0;
  std::string kind;  // array, followup
  std::string job_id;
  std::size_t offset = 0;
  std::string array;
};

std::vector<JobRecord> read_jobs(const fs::path& file) {
  std::vector<JobRecord> jobs;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line.rfind("round\t", 0) == 0) continue;
    std::vector<std::string> f;
    std::istringstream ls(line);
    for (std::string cell; std::getline(ls, cell, '\t');) f.push_back(cell);
    if (f.size() < 5) continue;
    JobRecord j;
    try {
      j.round = std::stoi(f[0]);
      j.offset = std::stoul(f[3]);
    } catch (const std::exception&) {
      continue;  // a hand-edited line: ignore it
    }
    j.kind = f[1];
    j.job_id = f[2];
    j.array = f[4];
    jobs.push_back(std::move(j));
  }
  return jobs;
}

void append_job(const fs::path& file, const JobRecord& j) {
  const bool fresh = !fs::exists(file);
  std::ofstream out(file, std::ios::app);
  if (fresh) out << kJobsHeader << '\n';
  out << j.round << '\t' << j.kind << '\t' << j.job_id << '\t' << j.offset << '\t' << j.array << '\t'
      << utc_now() << '\n';
  out.flush();
  if (!out) throw std::runtime_error("cannot write " + file.string());
}

// ---- the queue ----

struct QueuedTask {
  std::string job;     // "123_4"
  std::string state;   // squeue %T: PENDING, RUNNING, ...
  std::string reason;  // squeue %r
};

struct Queue {
  bool known = true;  // false: squeue failed (the warning is printed)
  std::map<std::size_t, QueuedTask> cases;
  std::map<std::string, QueuedTask> jobs;  // every listed job (array or not) by its (base) id
};

// The sweep's tasks in the queue: squeue lists this user's jobs, one line per array task (--array), and the
// array job ids recorded in jobs.tsv map them to cases. Works without accounting (no sacct).
Queue query_queue(const std::vector<JobRecord>& jobs) {
  Queue q;
  if (jobs.empty()) return q;
  std::map<std::string, std::size_t> offsets;
  for (const JobRecord& j : jobs)
    if (j.kind == "array") offsets[j.job_id] = j.offset;
  const passwd* pw = ::getpwuid(::getuid());
  std::vector<std::string> argv = {"squeue", "--array", "--noheader", "--format=%F|%K|%T|%r"};
  if (pw != nullptr) argv.push_back(std::string("--user=") + pw->pw_name);
  const CommandResult r = run_command(argv);
  if (r.code != 0) {
    std::fprintf(stderr, "warning: %s; queue states unknown\n", failure_text(argv, r).c_str());
    q.known = false;
    return q;
  }
  std::istringstream in(r.out);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::istringstream ls(line);
    for (std::string cell; std::getline(ls, cell, '|');) f.push_back(trim(cell));
    if (f.size() < 4) continue;
    QueuedTask t{f[0], f[2], f[3]};
    q.jobs.emplace(f[0], t);
    const auto it = offsets.find(f[0]);
    if (it == offsets.end() || f[1] == "N/A") continue;
    std::vector<std::size_t> idx;
    try {
      idx = parse_ranges(f[1]);
    } catch (const std::invalid_argument&) {
      continue;
    }
    for (std::size_t i : idx) {
      t.job = f[0] + "_" + std::to_string(i);
      q.cases[it->second + i] = t;
    }
  }
  return q;
}

bool is_running_state(const std::string& s) {
  return s == "RUNNING" || s == "COMPLETING" || s == "CONFIGURING" || s == "SUSPENDED" || s == "STOPPED" ||
         s == "SIGNALING" || s == "STAGE_OUT";
}

// ---- case states ----

enum class Kind { done, running, pending, stopped, failed, not_started };
const char* kind_name(Kind k) {
  switch (k) {
    case Kind::done:
      return "done";
    case Kind::running:
      return "running";
    case Kind::pending:
      return "pending";
    case Kind::stopped:
      return "stopped";
    case Kind::failed:
      return "failed";
    case Kind::not_started:
      return "not started";
  }
  return "?";
}

struct CaseState {
  Kind kind = Kind::not_started;
  std::string detail;
};

CaseState case_state(const fs::path& dir, std::size_t k, const Queue& q) {
  const fs::path cdir = dir / ("case_" + std::to_string(k));
  if (fs::exists(cdir / "COMPLETE")) return {Kind::done, ""};
  if (const auto it = q.cases.find(k); it != q.cases.end()) {
    const QueuedTask& t = it->second;
    if (is_running_state(t.state)) return {Kind::running, "job " + t.job};
    return {Kind::pending, "job " + t.job + ", " + t.state + (t.reason.empty() ? "" : ": " + t.reason)};
  }
  if (const auto failed = read_marker(cdir / "FAILED")) return {Kind::failed, *failed};
  if (const auto inc = read_marker(cdir / "INCOMPLETE")) {
    if (*inc == "running")  // the process never got to write its stop: killed, out of memory, node lost
      return {Kind::stopped, q.known ? "killed: no clean stop; resumes from its last checkpoint"
                                     : "running or killed (queue unknown)"};
    // A numerical failure recorded before FAILED markers existed (or FAILED removed by hand): it would fail
    // again.
    if (inc->rfind("numerical failure", 0) == 0) return {Kind::failed, *inc};
    return {Kind::stopped, *inc};
  }
  return {Kind::not_started, ""};
}

// ---- Slurm's limits and the scripts ----

std::size_t max_array_size() {
  const std::vector<std::string> argv = {"scontrol", "show", "config"};
  const CommandResult r = run_command(argv);
  if (r.code == 0) {
    std::istringstream in(r.out);
    for (std::string line; std::getline(in, line);) {
      if (line.rfind("MaxArraySize", 0) != 0) continue;
      const std::size_t eq = line.find('=');
      if (eq == std::string::npos) break;
      try {
        const long v = std::stol(line.substr(eq + 1));
        if (v >= 1) return static_cast<std::size_t>(v);
      } catch (const std::exception&) {
      }
      break;
    }
  }
  return kDefaultMaxArraySize;
}

fs::path slurm_dir(const Sweep& s) { return fs::path(s.out_dir) / "slurm"; }

// The sweep's own arguments, as every task and the follow-up repeat them.
std::string sweep_command(const Sweep& s) {
  std::string cmd = "exec " + shell_quote(s.binary) + " sweep " + shell_quote(s.scene) + " \\\n";
  for (const std::string& v : s.sets) cmd += "  --set " + shell_quote(v) + " \\\n";
  for (const std::string& g : s.grids) cmd += "  --grid " + shell_quote(g) + " \\\n";
  cmd += "  --out " + shell_quote(s.out_dir);
  return cmd;
}

std::string array_spec(const Chunk& c, const Options& o) {
  return format_ranges(c.indices) + (o.max_running > 0 ? "%" + std::to_string(o.max_running) : "");
}

// The #SBATCH lines both scripts share.
std::string common_sbatch_lines(const Options& o) {
  std::string s;
  if (!o.partition.empty()) s += "#SBATCH --partition=" + o.partition + "\n";
  for (const std::string& a : o.sbatch_args) s += "#SBATCH " + a + "\n";
  return s;
}

std::vector<std::size_t> todo_cases(const Sweep& s, const Queue& q,
                                    std::vector<std::pair<std::size_t, std::string>>* failed,
                                    std::size_t* queued) {
  std::vector<std::size_t> todo;
  for (std::size_t k = 0; k < s.cases; ++k) {
    const CaseState st = case_state(s.out_dir, k, q);
    if (st.kind == Kind::failed && failed != nullptr) failed->emplace_back(k, st.detail);
    if ((st.kind == Kind::running || st.kind == Kind::pending) && queued != nullptr) ++*queued;
    if (st.kind == Kind::stopped || st.kind == Kind::not_started) todo.push_back(k);
  }
  return todo;
}

void write_scripts(const Sweep& s, const Options& o, const std::vector<Chunk>& chunks, std::size_t max_size) {
  const fs::path sd = slurm_dir(s);
  fs::create_directories(sd / "logs");  // Slurm opens the --output files there and does not create folders
  write_file_atomic_shared((sd / "array.sbatch").string(), array_script(s, o, chunks, max_size));
  write_file_atomic_shared((sd / "followup.sbatch").string(), followup_script(s, o));
  fs::permissions(sd / "array.sbatch", fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  fs::permissions(sd / "followup.sbatch", fs::perms::owner_exec | fs::perms::group_exec,
                  fs::perm_options::add);
}

void print_failed(const Sweep& s, const std::vector<std::pair<std::size_t, std::string>>& failed) {
  if (failed.empty()) return;
  std::string tsv = "case\treason\n";
  for (const auto& [k, why] : failed) {
    std::printf("case %zu: not submitted: failed: %s (remove %s/case_%zu to run it again)\n", k, why.c_str(),
                s.out_dir.c_str(), k);
    tsv += std::to_string(k) + "\t" + why + "\n";
  }
  fs::create_directories(slurm_dir(s));
  write_file_atomic_shared((slurm_dir(s) / "failed.tsv").string(), tsv);
}

// sbatch --parsable prints "JOBID" or "JOBID;CLUSTER".
std::optional<std::string> sbatch(const std::vector<std::string>& argv, std::string* error) {
  const CommandResult r = run_command(argv);
  const std::string id = first_line(r.out).substr(0, first_line(r.out).find(';'));
  if (r.code != 0 || id.empty() || id.find_first_not_of("0123456789") != std::string::npos) {
    *error = failure_text(argv, r);
    if (r.code == 0) *error += " (no job id in its output '" + first_line(r.out) + "')";
    return std::nullopt;
  }
  return id;
}

int cmd_script(const Sweep& s, const Options& o) {
  Queue none;
  std::vector<std::pair<std::size_t, std::string>> failed;
  const std::vector<std::size_t> todo = todo_cases(s, none, &failed, nullptr);
  print_failed(s, failed);
  const std::size_t max_size = max_array_size();
  const std::vector<Chunk> chunks = split_into_arrays(todo, max_size);
  write_scripts(s, o, chunks, max_size);
  const fs::path script = slurm_dir(s) / "array.sbatch";
  if (todo.empty()) {
    std::printf("%s: every case is complete or failed; the script has no array to run\n", script.c_str());
    return 0;
  }
  std::printf("%s: %zu of %zu cases in %zu job array%s; submit with:\n", script.c_str(), todo.size(), s.cases,
              chunks.size(), chunks.size() == 1 ? "" : "s");
  for (const Chunk& c : chunks)
    std::printf("  sbatch --array=%s %s %zu\n", array_spec(c, o).c_str(), script.c_str(), c.offset);
  return 0;
}

int cmd_submit(const Sweep& s, const Options& o) {
  const fs::path sd = slurm_dir(s);
  const fs::path jobs_file = sd / "jobs.tsv";
  const std::vector<JobRecord> jobs = read_jobs(jobs_file);
  const Queue q = query_queue(jobs);
  if (!q.known) {  // submitting blind could run a case twice at once
    std::fprintf(stderr,
                 "error: cannot tell which cases are queued or running (squeue failed); nothing submitted\n");
    return 1;
  }
  std::vector<std::pair<std::size_t, std::string>> failed;
  std::size_t queued = 0;
  const std::vector<std::size_t> todo = todo_cases(s, q, &failed, &queued);
  const char* tag = o.round > 1 ? "follow-up: " : "";
  if (o.round > 1) std::printf("%sround %d of at most %d\n", tag, o.round, o.max_rounds);
  print_failed(s, failed);

  if (todo.empty()) {
    std::printf("%snothing to submit: %zu cases queued or running, %zu failed, the others complete\n", tag,
                queued, failed.size());
    if (queued == 0 && s.collect) s.collect();
    return 0;
  }
  if (o.round > o.max_rounds) {
    std::printf("%sno more rounds (--max-rounds %d): %zu cases unfinished: %s\n", tag, o.max_rounds,
                todo.size(), format_ranges(todo).c_str());
    if (s.collect) s.collect();
    return 4;
  }

  const std::size_t max_size = max_array_size();
  const std::vector<Chunk> chunks = split_into_arrays(todo, max_size);
  write_scripts(s, o, chunks, max_size);
  std::vector<std::string> ids;
  for (const Chunk& c : chunks) {
    std::string error;
    const std::vector<std::string> argv = {"sbatch", "--parsable", "--array=" + array_spec(c, o),
                                           (sd / "array.sbatch").string(), std::to_string(c.offset)};
    const std::optional<std::string> id = sbatch(argv, &error);
    if (!id) {
      std::fprintf(stderr, "error: %s\n", error.c_str());
      if (!ids.empty())
        std::fprintf(stderr,
                     "  submitted before the error: job%s %s (in %s); run the same command again to submit "
                     "the rest\n",
                     ids.size() == 1 ? "" : "s", describe(ids).c_str(), jobs_file.c_str());
      return 1;
    }
    append_job(jobs_file, {o.round, "array", *id, c.offset, array_spec(c, o)});
    ids.push_back(*id);
    std::printf("%ssubmitted job array %s: cases %s\n", tag, id->c_str(),
                format_ranges([&] {
                  std::vector<std::size_t> cs;
                  for (std::size_t i : c.indices) cs.push_back(c.offset + i);
                  return cs;
                }())
                    .c_str());
  }

  // The follow-up starts when every array has ended, whatever their exit codes (afterany).
  std::string dep = "--dependency=afterany";
  for (const std::string& id : ids) dep += ":" + id;
  std::string error;
  const std::vector<std::string> argv = {"sbatch", "--parsable", dep, (sd / "followup.sbatch").string(),
                                         std::to_string(o.round + 1)};
  const std::optional<std::string> id = sbatch(argv, &error);
  if (!id) {
    std::fprintf(stderr,
                 "error: %s\n  the arrays are submitted; without the follow-up, cases cut off are not "
                 "resubmitted: run the same command again once they have ended\n",
                 error.c_str());
    return 1;
  }
  append_job(jobs_file, {o.round, "followup", *id, 0, ""});
  std::printf("%sfollow-up job %s (round %d of at most %d) resubmits what is unfinished when they end\n", tag,
              id->c_str(), o.round + 1, o.max_rounds);
  std::printf("%s%zu of %zu cases submitted; job ids in %s; logs in %s\n", tag, todo.size(), s.cases,
              jobs_file.c_str(), (sd / "logs").c_str());
  return 0;
}

int cmd_status(const Sweep& s, const Options&) {
  const std::vector<JobRecord> jobs = read_jobs(slurm_dir(s) / "jobs.tsv");
  const Queue q = query_queue(jobs);
  std::map<Kind, std::size_t> count;
  for (std::size_t k = 0; k < s.cases; ++k) {
    const CaseState st = case_state(s.out_dir, k, q);
    ++count[st.kind];
    std::printf("case %zu: %s%s\n", k, kind_name(st.kind),
                st.detail.empty() ? "" : (" (" + st.detail + ")").c_str());
  }
  std::string totals;
  for (Kind k : {Kind::done, Kind::running, Kind::pending, Kind::stopped, Kind::failed, Kind::not_started})
    if (count[k] > 0) {
      if (!totals.empty()) totals += ", ";
      totals += std::to_string(count[k]) + " " + kind_name(k);
    }
  std::printf("%zu cases: %s\n", s.cases, totals.c_str());
  for (const JobRecord& j : jobs) {
    if (j.kind != "followup") continue;
    const auto it = q.jobs.find(j.job_id);
    if (it != q.jobs.end())
      std::printf("follow-up job %s (round %d): %s%s\n", j.job_id.c_str(), j.round + 1,
                  it->second.state.c_str(),
                  it->second.reason.empty() || it->second.reason == "None"
                      ? ""
                      : (" (" + it->second.reason + ")").c_str());
  }
  if (jobs.empty()) std::printf("no jobs submitted yet (%s/jobs.tsv)\n", slurm_dir(s).c_str());
  return 0;
}

}  // namespace

// ---- public ----

std::string shell_quote(const std::string& s) {
  if (!s.empty() &&
      s.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-+=./:,@%") ==
          std::string::npos)
    return s;
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

long parse_time_limit(const std::string& text) {
  const std::string bad = "--time '" + text + "': expected [D-]H:MM:SS (for example 2:00:00 or 1-12:00:00)";
  std::string rest = text;
  long days = 0;
  if (const std::size_t dash = rest.find('-'); dash != std::string::npos) {
    const std::string d = rest.substr(0, dash);
    if (d.empty() || d.find_first_not_of("0123456789") != std::string::npos) throw std::invalid_argument(bad);
    days = std::stol(d);
    rest = rest.substr(dash + 1);
  }
  std::vector<long> parts;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t colon = rest.find(':', pos);
    const std::string p = rest.substr(pos, colon == std::string::npos ? std::string::npos : colon - pos);
    if (p.empty() || p.size() > 6 || p.find_first_not_of("0123456789") != std::string::npos)
      throw std::invalid_argument(bad);
    parts.push_back(std::stol(p));
    if (colon == std::string::npos) break;
    pos = colon + 1;
  }
  if (parts.size() != 3)
    throw std::invalid_argument(bad);  // H:MM:SS only: Slurm reads "MM:SS" and "MM" as minutes
  if (parts[1] >= 60 || parts[2] >= 60) throw std::invalid_argument(bad);
  const long s = ((days * 24 + parts[0]) * 60 + parts[1]) * 60 + parts[2];
  if (s <= 0) throw std::invalid_argument(bad);
  return s;
}

std::string format_hms(long s) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

StopTimes stop_times(long limit_s) {
  constexpr long kMinMargin = 60, kMaxMargin = 600, kMinLimit = 180;
  if (limit_s < kMinLimit)
    throw std::invalid_argument(
        "--time " + format_hms(limit_s) + " is too short: at least 0:03:00 (a task stops " +
        std::to_string(kMinMargin) + " s or more before its limit to write its checkpoint)");
  StopTimes t;
  t.signal_s = std::clamp(limit_s / 20, kMinMargin, kMaxMargin);  // 5 % of the limit, 1 to 10 minutes
  t.walltime_s = limit_s - t.signal_s;
  return t;
}

std::string format_ranges(const std::vector<std::size_t>& v) {
  std::string out;
  for (std::size_t i = 0; i < v.size();) {
    std::size_t j = i;
    while (j + 1 < v.size() && v[j + 1] == v[j] + 1) ++j;
    if (!out.empty()) out += ',';
    out += std::to_string(v[i]);
    if (j > i) out += "-" + std::to_string(v[j]);
    i = j + 1;
  }
  return out;
}

std::vector<std::size_t> parse_ranges(std::string_view text) {
  std::string t(text);
  if (!t.empty() && t.front() == '[') t.erase(0, 1);
  if (!t.empty() && t.back() == ']') t.pop_back();
  if (const std::size_t pct = t.find('%'); pct != std::string::npos) t.erase(pct);
  const std::string bad = "bad array index list '" + std::string(text) + "'";
  std::vector<std::size_t> out;
  std::istringstream in(t);
  for (std::string item; std::getline(in, item, ',');) {
    const std::size_t dash = item.find('-');
    const std::string a = item.substr(0, dash), b = dash == std::string::npos ? a : item.substr(dash + 1);
    if (a.empty() || b.empty() || (a + b).find_first_not_of("0123456789") != std::string::npos)
      throw std::invalid_argument(bad);
    const std::size_t lo = std::stoul(a), hi = std::stoul(b);
    if (hi < lo) throw std::invalid_argument(bad);
    for (std::size_t i = lo; i <= hi; ++i) out.push_back(i);
  }
  if (out.empty()) throw std::invalid_argument(bad);
  return out;
}

std::vector<Chunk> split_into_arrays(const std::vector<std::size_t>& cases, std::size_t max_array_size) {
  // Array indices must be below MaxArraySize: case k goes to array floor(k / max) with index k mod max, so a
  // sweep of up to max cases is one array whose indices are the case numbers.
  std::vector<Chunk> chunks;
  for (std::size_t k : cases) {
    const std::size_t offset = k / max_array_size * max_array_size;
    if (chunks.empty() || chunks.back().offset != offset) chunks.push_back({offset, {}});
    chunks.back().indices.push_back(k - offset);
  }
  return chunks;
}

std::string array_script(const Sweep& s, const Options& o, const std::vector<Chunk>& chunks,
                         std::size_t max_array_size) {
  const long limit = parse_time_limit(o.time);
  const StopTimes stop = stop_times(limit);
  const fs::path sd = slurm_dir(s);
  std::size_t n = 0;
  for (const Chunk& c : chunks) n += c.indices.size();

  std::string t = "#!/bin/bash\n";
  t += "# A spreadsim sweep as a Slurm job array: one array task per case, each case on one node with " +
       std::to_string(o.cpus) + (o.cpus == 1 ? " thread.\n" : " threads.\n");
  t += "# Written by `spreadsim sweep --slurm script|submit` (edit freely; both write it anew).\n#\n";
  t += "#   scene: " + s.scene + "\n#   sweep: " + s.out_dir + " (" + std::to_string(s.cases) +
       " cases, case_K/)\n";
  t += "#   to run: " + std::to_string(n) + " cases (those without COMPLETE or FAILED)\n#\n";
  t += "# Submit (array indices stay below the cluster's MaxArraySize = " + std::to_string(max_array_size) +
       ", so a larger\n# sweep is several arrays; the argument is the case of index 0):\n";
  for (const Chunk& c : chunks)
    t += "#   sbatch --array=" + array_spec(c, o) + " " + (sd / "array.sbatch").string() + " " +
         std::to_string(c.offset) + "\n";
  if (chunks.empty()) t += "#   (nothing: every case is complete or failed)\n";
  t += "#\n# A task runs its case with `spreadsim sweep --case K`: it resumes from case_K/checkpoint.h5 when "
       "one\n";
  t += "# exists, writes a checkpoint every " + s.checkpoint_every +
       ", and stops cleanly (checkpoint, incomplete "
       "result,\n";
  t += "# INCOMPLETE, exit 4) on Slurm's warning signal " + std::to_string(stop.signal_s) +
       " s before the time limit (it may come up to 60 s\n";
  t += "# earlier) or at --walltime, whichever comes first. The next submission continues it. Threads: the\n";
  t += "# --cpus-per-task cores (SLURM_CPUS_PER_TASK). Exit codes: 0 done, 2 bad input, 3 numerical "
       "failure,\n";
  t += "# 4 stopped; 2 and 3 leave case_K/FAILED, and such a case is not resubmitted.\n";
  t += "#SBATCH --job-name=spreadsim-" + s.name + "\n";
  if (!chunks.empty()) t += "#SBATCH --array=" + array_spec(chunks.front(), o) + "\n";
  t += "#SBATCH --time=" + format_hms(limit) + "\n";
  t += "#SBATCH --nodes=1\n#SBATCH --ntasks=1\n";
  t += "#SBATCH --cpus-per-task=" + std::to_string(o.cpus) + "\n";
  t += "#SBATCH --signal=B:TERM@" + std::to_string(stop.signal_s) + "\n";
  t += "#SBATCH --output=" + (sd / "logs" / "%A_%a.out").string() + "\n";
  t += common_sbatch_lines(o);
  t += "\nset -u\ncase_index=$(( ${1:-0} + SLURM_ARRAY_TASK_ID ))\n";
  t += "# exec: the warning signal goes to the batch shell (--signal=B:), so spreadsim must be that "
       "process.\n";
  t += sweep_command(s) + " \\\n";
  t += "  --case \"$case_index\" --walltime " + format_hms(stop.walltime_s) + " --checkpoint-every " +
       shell_quote(s.checkpoint_every) + "\n";
  return t;
}

std::string followup_script(const Sweep& s, const Options& o) {
  const fs::path sd = slurm_dir(s);
  std::string t = "#!/bin/bash\n";
  t += "# The follow-up of a spreadsim sweep on Slurm: runs when the round's job arrays have ended "
       "(submitted with\n";
  t += "# --dependency=afterany:<arrays>) and submits again what is unfinished: round $1 of at most " +
       std::to_string(o.max_rounds) + ".\n";
  t += "# A case that failed (case_K/FAILED: bad input, numerical failure) is not resubmitted. After the "
       "last\n";
  t += "# round it writes sweep.csv from the complete cases. Written by `spreadsim sweep --slurm submit`.\n";
  t += "#SBATCH --job-name=spreadsim-" + s.name + "-next\n";
  t += std::string("#SBATCH --time=") + kFollowupTime + "\n";
  t += "#SBATCH --nodes=1\n#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n";
  t += "#SBATCH --output=" + (sd / "logs" / "followup_%j.out").string() + "\n";
  t += common_sbatch_lines(o);
  t += "\nset -u\n";
  t += sweep_command(s) + " \\\n";
  t += "  --slurm submit --slurm-round \"$1\" --max-rounds " + std::to_string(o.max_rounds) + " --time " +
       o.time + " --cpus " + std::to_string(o.cpus);
  if (!o.partition.empty()) t += " --partition " + shell_quote(o.partition);
  if (o.max_running > 0) t += " --max-running " + std::to_string(o.max_running);
  t += " --checkpoint-every " + shell_quote(s.checkpoint_every);
  for (const std::string& a : o.sbatch_args) t += " \\\n  " + shell_quote("--sbatch-arg=" + a);
  return t + "\n";
}

std::string validate(const Options& o) {
  static const char* const kModes[] = {"submit", "script", "status", "collect"};
  if (std::find(std::begin(kModes), std::end(kModes), o.mode) == std::end(kModes))
    return "--slurm '" + o.mode + "': expected submit, script, status or collect";
  try {
    stop_times(parse_time_limit(o.time));
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  if (o.cpus < 1) return "--cpus " + std::to_string(o.cpus) + ": at least 1";
  if (o.max_running < 0) return "--max-running " + std::to_string(o.max_running) + ": 0 (no limit) or more";
  if (o.max_rounds < 1) return "--max-rounds " + std::to_string(o.max_rounds) + ": at least 1";
  if (o.round < 1) return "--slurm-round " + std::to_string(o.round) + ": at least 1";
  if (o.partition.find_first_of(" \t\n'\"") != std::string::npos)
    return "--partition '" + o.partition + "': a partition name has no spaces or quotes";
  for (const std::string& a : o.sbatch_args)
    if (a.size() < 2 || a[0] != '-' || a.find('\n') != std::string::npos)
      return "--sbatch-arg '" + a + "': expected one sbatch option such as --sbatch-arg=--account=NAME";
  return "";
}

int run(const Sweep& sweep, const Options& o) {
  if (o.mode == "script") return cmd_script(sweep, o);
  if (o.mode == "submit") return cmd_submit(sweep, o);
  if (o.mode == "status") return cmd_status(sweep, o);
  throw std::logic_error("slurm::run: mode " + o.mode);
}

}  // namespace spreadsim::sweep::slurm
