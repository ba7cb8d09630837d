// Batch jobs: the job file of `rverepair batch`, the command line each job
// runs, and the completion record that lets a rerun skip finished jobs.
//
// Job file (JSON): either an array of jobs or an object
//   {"defaults": {...}, "jobs": [{...}, ...]}
// whose "defaults" are merged into every job (the job's own keys win).
// Keys of a job:
//   name           string, for the report (default: the output, else the json path)
//   command        "repair" (default), "detect" or "check"
//   inputs         string or list of strings: mesh files, folders, RVE .h5 (required)
//   output         repair: the repaired RVE (.h5, required); detect: the curves
//                  file (--curves); check: the fixed RVE (--fix -o)
//   json           the job's report (--json)
//   export_dir, export_format   repair only (--export-dir, --export-format)
//   gmsh           repair only (--gmsh: the .msh; its .geo and _ties.inp are products too)
//   gzip           repair only (--gzip)
//   quality        repair only (--quality none|coarsen|snap|improve|all)
//   tolerance      repair only (--tolerance, a number in [0, 0.5])
//   max_volume_change  repair only (--max-volume-change, a number in [0, 0.01])
//   resolve        repair only (--resolve none|priority|split)
//   priority_order repair only (--priority-order, comma-separated tow-name substrings)
//   split_shells, split_groups  all commands (booleans)
//   no_self_check  repair and detect (boolean)
//   keep_unusable  repair and detect (boolean: --keep-unusable)
//   no_verify      repair only (boolean: --no-verify)
//   self_intersections          check only (boolean)
//   threads        worker threads of this job (default: the batch's choice)
// Relative paths are relative to the folder of the job file. Unknown keys, a
// key the command does not take, a job without output or json, and two jobs
// writing the same file are errors (rve::Error naming the job file and job).
//
// Completion: after a job exits with 0 or 3 (it ran to the end and wrote its
// outputs; 3 means findings in the data), `<record>.done` is written
// atomically, where <record> is the output (or the json report when the job
// has no output). It holds the tool version, the job's options (its command
// line without threads or verbosity), the SHA-256 and size of every input file
// and the size and modification stamp of every product (output, its .xmf, the
// json, the Gmsh files, the files it exported). A job is complete when the
// record exists, its version and options equal the job's, every input hashes
// to the recorded digest and every product exists with its recorded size and
// stamp. The record is removed before a job runs.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace rve::cli {

struct BatchJob {
  int index = 0;                     // position in the job file
  std::string name;                  // for the report
  std::string command = "repair";    // repair, detect or check
  std::vector<std::string> inputs;   // resolved paths
  std::string output;                // resolved; may be empty for detect/check
  std::string json;                  // resolved; may be empty
  std::string export_dir;            // resolved; repair only
  std::string gmsh;                  // resolved; repair only (--gmsh)
  std::vector<std::string> options;  // command-line arguments after the inputs
  int threads = 0;                   // 0: the batch decides
  std::vector<int> after;            // the earlier jobs whose products it reads (sorted)
};

// Reads and validates the job file. Throws rve::Error naming the file (and the
// job index) when it cannot be read, is not valid JSON or a job is invalid.
// A job reading another's product (an input that is its output, .xmf, json
// or Gmsh file, its export folder or a file in it) runs after it
// (BatchJob::after); that job must come first in the file (otherwise an
// error naming both).
std::vector<BatchJob> read_job_file(const std::string& path);

// The rank that runs each job of a batch spread over `ranks` ranks: jobs
// joined by BatchJob::after (directly or through others) share one, that of
// the first of them, job index modulo ranks (so a job never waits for a job
// on another rank); the others, index modulo ranks as before.
std::vector<int> job_ranks(const std::vector<BatchJob>& jobs, int ranks);

// The arguments of the child process after the executable: global options
// (threads, verbosity) first, then the command, the inputs and the options.
std::vector<std::string> job_arguments(const BatchJob& job, int threads, const std::vector<std::string>& globals);

// Path of the completion record: <output>.done, else <json>.done.
std::string done_path(const BatchJob& job);

// Every file the job will write, but its export folder's: the output and the
// .xmf beside it, the report, the completion record, and the Gmsh files.
std::vector<std::string> planned_outputs(const BatchJob& job);

// SHA-256 and size of every file the job reads (folders expanded), in order.
// Throws rve::Error when an input is missing or unreadable.
nlohmann::json hash_inputs(const BatchJob& job);

// The tow_* files in the job's export folder before it runs: path -> (size,
// modification stamp, inode).
struct ExportState {
  uint64_t bytes = 0;
  int64_t stamp = 0;
  uint64_t inode = 0;
  bool operator==(const ExportState&) const = default;
};
using ExportSnapshot = std::map<std::string, ExportState>;
ExportSnapshot snapshot_exports(const BatchJob& job);

// The completion record of a finished job, from the input hashes taken
// before it ran; the products are measured now: the fixed ones (output, its
// .xmf, json, Gmsh files) and the export folder's tow_* files the run wrote
// or changed (those as `before` had them are left out, and listed in
// *stale: until 0.4.15 they were products, and a later change to them made
// the job run again).
nlohmann::json completion_record(const BatchJob& job, const nlohmann::json& inputs, int exit_code,
                                 const ExportSnapshot& before = {}, std::vector<std::string>* stale = nullptr);

// True when the job is complete (see above), given the hash_inputs() of its
// inputs now. Sets *exit_code to the recorded exit code of the run that made
// the outputs.
bool is_complete(const BatchJob& job, const nlohmann::json& inputs, int* exit_code);

}  // namespace rve::cli
