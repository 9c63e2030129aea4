// `spreadsim sweep --slurm MODE`: a sweep as Slurm job arrays, one array task per case, each case on one node
// with its threads (the task runs `spreadsim sweep ... --case K`, see cmd_sweep).
//
//   script   writes DIR/slurm/array.sbatch for the cases without COMPLETE (and not failed)
//   submit   writes it, submits it with `sbatch --parsable` (several arrays past the cluster's MaxArraySize),
//            records the job ids in DIR/slurm/jobs.tsv, and submits a follow-up job
//            (DIR/slurm/followup.sbatch,
//            --dependency=afterany:<arrays>) that runs `--slurm submit` again for the next round: what is
//            still unfinished is resubmitted, up to --max-rounds rounds; a failed case (bad input, numerical
//            failure: case_K/FAILED) is not, and the reason is printed and listed in DIR/slurm/failed.tsv
//   status   per case: done / running / pending / stopped (reason) / failed (reason) / not started, from the
//            markers and `squeue` (no accounting needed)
//   collect  sweep.csv from the complete cases (the CLI does it; the last follow-up round does it too)
//
// Markers a case leaves (written by the task): COMPLETE; INCOMPLETE holding "running" while it runs (so a
// process killed outright leaves "running") or the stop reason; FAILED holding why it cannot succeed.
#pragma once
#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace spreadsim::sweep::slurm {

struct Options {
  std::string mode;              // submit, script, status, collect
  std::string time = "2:00:00";  // --time: each task's time limit, [D-]H:MM:SS
  int cpus = 4;                  // --cpus: cores (and threads) per case
  std::string partition;         // --partition (empty: the cluster's default)
  int max_running = 0;           // --max-running: at most this many tasks of an array at once (0: no limit)
  std::vector<std::string> sbatch_args;  // --sbatch-arg: extra sbatch options, as #SBATCH lines
  int max_rounds = 3;  // --max-rounds: submissions in all (the first and the follow-ups' resubmissions)
  int round = 1;       // --slurm-round: set by the follow-up job
};

// The sweep as every task must repeat it. Paths are absolute: jobs start in other directories, on other
// nodes.
struct Sweep {
  std::string binary;  // this spreadsim
  std::string scene;
  std::string out_dir;
  std::string name;                // the scene's name, for job names
  std::vector<std::string> sets;   // --set, in order
  std::vector<std::string> grids;  // --grid texts, in order
  std::size_t cases = 0;
  std::string checkpoint_every;   // passed on to each task
  std::function<void()> collect;  // writes DIR/sweep.csv from the complete cases
};

// Checks the options of MODE (script, submit, status, collect); returns the error text, empty when fine.
std::string validate(const Options& o);

// `--slurm script|submit|status` (collect is the CLI's): the exit code (0; 1 when sbatch or squeue fails;
// 4 when the last round ends with cases unfinished).
int run(const Sweep& sweep, const Options& o);

// ---- pieces, exposed for the tests ----

// "[D-]H:MM:SS" (also "M:SS", "MM") -> seconds; throws std::invalid_argument.
long parse_time_limit(const std::string& text);
std::string format_hms(long seconds);  // H:MM:SS

// When a task stops itself: the scheduler's warning signal `--signal=B:TERM@signal_s` and, as a second guard
// (a site may ignore --signal), `--walltime walltime` (limit - signal_s). Slurm may send the warning up to 60
// s earlier than asked, so signal_s leaves at least a minute for the checkpoint and the result after that.
struct StopTimes {
  long signal_s = 0;    // seconds before the limit
  long walltime_s = 0;  // the task's --walltime
};
StopTimes stop_times(long limit_s);  // throws std::invalid_argument for a limit too short to leave a margin

// Sorted indices <-> Slurm's array syntax: {0,1,2,5} <-> "0-2,5". parse_ranges also takes "[0-2,5%4]"
// (squeue).
std::string format_ranges(const std::vector<std::size_t>& sorted);
std::vector<std::size_t> parse_ranges(std::string_view text);

// One job array: its tasks run cases offset + index (array indices must stay below MaxArraySize).
struct Chunk {
  std::size_t offset = 0;
  std::vector<std::size_t> indices;
};
std::vector<Chunk> split_into_arrays(const std::vector<std::size_t>& cases, std::size_t max_array_size);

std::string array_script(const Sweep& s, const Options& o, const std::vector<Chunk>& chunks,
                         std::size_t max_array_size);
std::string followup_script(const Sweep& s, const Options& o);

std::string shell_quote(const std::string& s);

}  // namespace spreadsim::sweep::slurm
