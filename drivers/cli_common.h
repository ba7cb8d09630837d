// Shared pieces of the command-line driver: exit codes, logging, progress,
// thread control, and atomic report files.
#pragma once

#include "core/error.h"

#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace rve::parallel {
class MpiContext;
}

namespace rve::cli {

// Exit codes (documented in the README and in `rverepair --help`).
enum ExitCode : int {
  kExitOk = 0,          // success; every tow usable
  kExitUsage = 1,       // bad command line
  kExitInput = 2,       // an input could not be read (malformed, missing)
  kExitFindings = 3,    // ran to the end, but the data has problems (unusable tows,
                        // self-intersections, open curves, failed repairs)
  kExitOutput = 4,      // an output could not be written
  kExitInternal = 5,    // unexpected internal error (a bug: please report)
};

enum class Verbosity { kQuiet, kNormal, kVerbose };

struct GlobalOptions {
  Verbosity verbosity = Verbosity::kNormal;
  int threads = 0;                  // 0: all cores
  double progress_interval_s = 10;  // batch (non-terminal) progress lines
};

// Configures spdlog (stderr) for the verbosity.
void setup_logging(const GlobalOptions& g);

// Limits TBB to g.threads (when > 0) for the object's lifetime.
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads);
  ~ThreadLimit();
  int threads() const { return threads_; }

 private:
  std::unique_ptr<tbb::global_control> control_;
  int threads_;
};

// Progress of a long stage: a bar on a terminal, a log line every
// `interval` seconds otherwise, nothing with --quiet; with --verbose a debug
// line with each stage's wall time as it ends. Call from one thread.
class Progress {
 public:
  Progress(const GlobalOptions& g, std::string label, int64_t total);
  ~Progress();
  void update(int64_t done);
  void stage(const std::string& label, int64_t done, int64_t total);
  void finish();

 private:
  void draw(bool force);
  void log_stage_time() const;
  const GlobalOptions& g_;
  std::string label_;
  int64_t total_, done_ = 0;
  bool tty_, finished_ = false, staged_ = false;
  std::chrono::steady_clock::time_point start_, last_, stage_start_;
};

// An rve::Error raised while writing an output (exit code kExitOutput).
class OutputError : public Error {
 public:
  explicit OutputError(const Error& e) : Error(e.message(), e.where()) {}
};

// Runs `write`, turning an rve::Error into an OutputError.
template <class F>
void as_output(F&& write) {
  try {
    write();
  } catch (const OutputError&) {
    throw;
  } catch (const Error& e) {
    throw OutputError(e);
  }
}

// Writes a JSON document atomically (pretty-printed, trailing newline).
void write_json(const std::string& path, const nlohmann::json& j,
                const std::vector<std::string>& protected_inputs = {});

// The findings of a run (exit code kExitFindings), as the last warning
// lists them: add() each count with its wording, line() joins those above 0.
class Findings {
 public:
  void add(int64_t n, const char* one, const char* many, const char* tail = "");
  bool any() const { return !parts_.empty(); }
  std::string line() const;  // "findings: 2 open curves, 1 input given twice (see the report)"
 private:
  std::vector<std::string> parts_;
};

// Round to `digits` significant figures for human tables.
std::string fmt_num(double v, int digits = 4);

// "1.41 MB", "24 GB": 3 significant figures in the largest unit below it.
std::string size_text(uint64_t bytes);

// The process's peak resident memory so far (bytes; getrusage), 0 where
// unknown.
int64_t peak_memory_bytes();

// The report's "resources": {"threads", "peak_memory_bytes"}; with the
// ranks' peaks of a distributed run (per_rank, in rank order) also "ranks"
// and "peak_memory_bytes_per_rank", and peak_memory_bytes their largest.
// Like timings_s, it depends on the run, not on the input: compare reports
// without both.
nlohmann::json resources_json(int threads, const std::vector<int64_t>& per_rank = {});

// Collective: every rank's peak_memory_bytes() so far, in rank order, on
// rank 0 (the others get an empty list).
std::vector<int64_t> gather_peak_memory(const parallel::MpiContext& mpi);

// SIGINT, SIGTERM and SIGHUP: the temporary files of the outputs being
// written are removed (io/atomic_file.h), the registered child processes
// (the batch runner's jobs) get SIGTERM, and the signal then takes its
// default action, so the exit status still says which signal stopped the
// program. Until 0.4.14 a stopped run left its ".<name>.tmp<pid>" files.
// SIGXFSZ is ignored, so a write past the file size limit fails (EFBIG) as
// on a full disk: an output error, exit code 4.
void install_signal_cleanup();
// The child processes the handler above passes SIGTERM on to (a fixed
// table of 1024; past it a child is not registered).
void register_child(int pid) noexcept;
void release_child(int pid) noexcept;

// The key under which two paths name one place: absolute, normalised
// ("a/b/../c" is "a/c", "t1/" is "t1"), through the links that exist; a bare
// file name's folder, "", is the working folder.
std::string path_key(const std::string& path);

// The file writing `path` replaces: through its symbolic links, also those
// that name a file not there yet (io::AtomicFile writes through them: `--json
// l.json`, l.json a link to the -o file still to be made, overwrote it
// until 0.4.16); `path` itself where it is no place for a file
// (io::output_place_problem: refused where it is written). output_key: its
// path_key, what two outputs (or an output and an input) compare by.
std::string written_file(const std::string& path);
std::string output_key(const std::string& path);

// Refuses, before anything runs, two outputs of one command that name the
// same file (one would overwrite the other: `repair -o c_ties.inp --gmsh
// c.msh` lost the HDF5 output) and an output that may be one of the files
// `export_dir` receives (tow_<digits>.<export_ext>). `outputs`: {what,
// path}, e.g. {"-o", "r.h5"}, {"the .xmf beside -o", "r.xmf"}; empty paths
// are skipped; paths compare as weakly canonical ones. Throws
// CLI::ValidationError (exit code 1) naming both. (An output naming an
// input is refused where it is written: io/atomic_file.h, exit code 4.)
void refuse_clashing_outputs(const std::vector<std::pair<std::string, std::string>>& outputs,
                             const std::string& export_dir = "", const std::string& export_ext = "");

// Refuses, before anything runs, what the write would refuse at the end of
// the run (until 0.4.14 found there, after hours on a large RVE): an output
// whose folder does not exist or is not a folder, one that is an existing
// folder, and one that names an input file (`inputs` as given: files and
// folders). Throws OutputError (exit code 4) naming the output. With
// `export_dir`, also refuses (CLI::ValidationError, exit code 1) an export
// folder that is an input folder: the next run would read the exports as tows.
// `made_folders`: folders the run creates (--export-dir, --log-dir): the
// missing folder of outputs[made_from], outputs[made_from + 1], ... (those
// written after the folders are made) is accepted when it is one of them.
// The usage part of it alone (CLI::ValidationError, exit code 1): an export
// folder that is an input folder. Path logic only: under mpirun every rank
// runs it, so every rank ends with the usage error's code (the file system
// checks run on rank 0, whose error the others receive as a copy).
void refuse_export_into_input(const std::vector<std::string>& inputs, const std::string& export_dir);
void refuse_unwritable_outputs(const std::vector<std::pair<std::string, std::string>>& outputs,
                               const std::vector<std::string>& inputs, const std::string& export_dir = "",
                               const std::vector<std::string>& made_folders = {}, size_t made_from = 0);

// Warns when `bytes` (an estimate of what `what` needs: 360 bytes per input
// triangle for repair, measured peaks 273-363; 32 for generate, measured
// 25.6-28) is more than the memory available to the process: Linux's
// MemAvailable, or less where a cgroup (Slurm, a container) limits it
// (memory.max - memory.current; v1 limit_in_bytes - usage_in_bytes), saying
// the system may stop the run. Returns whether it warned.
bool warn_if_short_of_memory(uint64_t bytes, const std::string& what);
inline constexpr uint64_t kRepairBytesPerTriangle = 360, kGenerateBytesPerTriangle = 32;

// Lower bounds of what outputs take (the disk check refuses only a run
// that cannot fit): the repaired HDF5 32 bytes per input triangle
// uncompressed (measured 35.3 on the default RVE with --resolve none, 39.3
// resolved, 44-81 on smaller RVEs; nothing is assumed with --gzip), a Gmsh
// .msh 56 (measured 62).
inline constexpr uint64_t kRepairedBytesPerTriangle = 32, kGmshBytesPerTriangle = 56;

// About how many bytes an RVE of `triangles` triangles in `tows` tows takes
// as HDF5 (24 per triangle, measured on generated weaves) and as one file
// per tow in `format` ("ply", "obj", ...: PLY 26, OBJ 42, OFF 41, STL 51 per
// triangle, within 7 % on generated weaves).
uint64_t estimated_rve_bytes(int64_t triangles, int64_t tows);
uint64_t estimated_export_bytes(int64_t triangles, int64_t tows, const std::string& format);

// What one output needs on its file system: at least `bytes`; `folder`: the
// path is a folder (the export folder; it may not exist yet), whose files
// named in `replaced` are rewritten one by one (temporary file, rename), so
// their sizes are counted back, less the largest one (`largest`: a new file's
// size), as a rerun into the same folder needs little more room.
struct RoomNeed {
  std::string what, path;
  uint64_t bytes = 0;
  bool folder = false;
  std::vector<std::string> replaced;
  uint64_t largest = 0;
};

// Refuses (OutputError, exit code kExitOutput) when the needs on one file
// system (the nearest existing folder of each path, following links) add up
// to more than its free room: a run that cannot fit is stopped before it
// starts, not after its computation. Unknown room (the query fails) refuses
// nothing.
void refuse_if_no_room(const std::vector<RoomNeed>& needs);

// The comma-separated parts of `s` (none when s is empty; "a,,b" has an
// empty one): --priority-order and the batch key priority_order.
std::vector<std::string> split_commas(const std::string& s);

}  // namespace rve::cli
