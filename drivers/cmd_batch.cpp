// rverepair batch JOBFILE [--json REPORT] [--jobs J] [--force] [--stop-on-error]
//                         [--log-dir DIR] [--timeout S]
//
// Runs the jobs of a job file (drivers/batch_job.h), each as a child process
// of this same executable (/proc/self/exe) running the subcommand, so a job
// that fails or crashes cannot take the batch down and every job gets exactly
// the code path, outputs and exit code of a direct `rverepair <command>`.
// Jobs whose outputs are complete (batch_job.h) are skipped; every other job
// runs, failed ones are reported with their exit code and error message, and
// the batch goes on.
//
// Ranks: under mpirun (OMPI_COMM_WORLD_RANK/SIZE, or PMI_RANK/PMI_SIZE, in the
// environment) rank r of K runs the jobs whose index i has i % K == r (a
// job reading another's products runs after it, on its rank: job_ranks in
// drivers/batch_job.h); the ranks gather their results to rank 0, which
// writes the one merged report.
// Children get the environment without the MPI launcher's variables, so a
// child is an ordinary single process.
//
// Threads: --jobs J children run at once on each rank; each gets --threads
// when given, else the job's "threads", else the cores of this process
// divided by J times the ranks on this node (OMPI_COMM_WORLD_LOCAL_SIZE).
//
// Exit code: 0 when every job ended with 0 (now, or in the run that made its
// skipped outputs), 3 when any job failed or reported findings (the report
// says which), 2 for an unreadable or invalid job file, 4 when the report
// cannot be written.
#include "drivers/batch_job.h"
#include "drivers/cli_common.h"
#include "drivers/commands.h"
#include "io/atomic_file.h"
#include "io/read_inputs.h"

#include <mpi.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace rve::cli {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct BatchArgs {
  std::string job_file;
  std::string json;
  std::string log_dir;
  int jobs = 1;
  double timeout_s = 0;
  bool force = false, stop_on_error = false, keep_going = false;
};

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : fallback;
}

struct Placement {
  int rank = 0, size = 1, local_size = 1;
};

Placement placement() {
  Placement p;
  p.rank = env_int("OMPI_COMM_WORLD_RANK", env_int("PMI_RANK", 0));
  p.size = std::max(1, env_int("OMPI_COMM_WORLD_SIZE", env_int("PMI_SIZE", 1)));
  p.local_size = std::max(1, env_int("OMPI_COMM_WORLD_LOCAL_SIZE", env_int("MPI_LOCALNRANKS", 1)));
  return p;
}

int cores() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof(set), &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

// This environment without the MPI launcher's variables.
std::vector<std::string> child_environment() {
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) {
    const std::string v = *e;
    const bool launcher = (v.rfind("OMPI_", 0) == 0 && v.rfind("OMPI_ALLOW_RUN_AS_ROOT", 0) != 0) ||
                          v.rfind("PMIX_", 0) == 0 || v.rfind("PMI_", 0) == 0;
    if (!launcher) env.push_back(v);
  }
  return env;
}

std::vector<char*> c_strings(std::vector<std::string>& v) {
  std::vector<char*> p;
  for (std::string& s : v) p.push_back(s.data());
  p.push_back(nullptr);
  return p;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The error lines of a child's log (else its last lines), at most ~2000 bytes.
std::string log_message(const std::string& log) {
  std::vector<std::string> lines, errors;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    lines.push_back(line);
    if (line.find(" error ") != std::string::npos || line.find(" critical ") != std::string::npos) {
      errors.push_back(line);
    }
  }
  const std::vector<std::string>& pick = errors.empty() ? lines : errors;
  std::string msg;
  for (size_t i = pick.size() > 5 ? pick.size() - 5 : 0; i < pick.size(); ++i) {
    // Drop the "[hh:mm:ss] level " prefix of spdlog lines (and colour codes).
    std::string l = pick[i];
    for (size_t p; (p = l.find('\x1b')) != std::string::npos;) {
      const size_t m = l.find('m', p);
      l.erase(p, m == std::string::npos ? std::string::npos : m - p + 1);
    }
    if (l.size() > 11 && l[0] == '[' && l[9] == ']') {
      const size_t sp = l.find(' ', 11);
      if (sp != std::string::npos) l = l.substr(sp + 1);
    }
    msg += (msg.empty() ? "" : "\n") + l;
  }
  if (msg.size() > 2000) msg = msg.substr(msg.size() - 2000);
  return msg;
}

std::string safe_name(const std::string& s) {
  std::string r;
  for (char c : s) r += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  return r.substr(0, 80);
}

// Where --log-dir keeps a job's log.
std::string log_path(const std::string& log_dir, const BatchJob& job) {
  return (fs::path(log_dir) / (std::to_string(job.index) + "_" + safe_name(job.name) + ".log")).string();
}

struct Running {
  BatchJob job;
  json inputs;  // hashes before the run; null when an input could not be hashed
  std::string log;
  bool keep_log = false;
  std::chrono::steady_clock::time_point start;
  bool killed = false;  // past --timeout: sent SIGTERM
  std::chrono::steady_clock::time_point term_sent;
  bool hard_killed = false;  // still running kTimeoutGrace after it: SIGKILL
  int log_slot = -1;  // io::register_temp_file of a temporary log
  ExportSnapshot exports_before;  // the export folder's tow_* files before the run
};

// "a: 2 files in DIR not written by this run (first DIR/tow_9.obj): not its products"
std::string stale_line(const std::string& job, const std::string& dir, const std::vector<std::string>& stale) {
  return fmt::format("{}: {} file{} in {} not written by this run (first {}): not its products", job, stale.size(),
                     stale.size() == 1 ? "" : "s", dir, stale.empty() ? std::string() : stale.front());
}

// Whether a job's result says it left its products (ran to the end, with or
// without findings, or was complete already).
bool wrote_products(const json& result) {
  const std::string st = result.value("status", "");
  return st == "ok" || st == "findings" || st == "skipped";
}

// The reason a job is not run: `dep`, whose products it reads, left none.
std::string not_run_after(const BatchJob& dep, const json& dep_result) {
  const std::string st = dep_result.value("status", "");
  return "not run: job " + std::to_string(dep.index) + " (" + dep.name + "), whose products it reads, " +
         (st == "timeout" ? "timed out" : st == "not_run" ? "was not run" : st);
}

// A job's exit_code in the report when --timeout stopped it (as timeout(1)).
constexpr int kJobTimedOut = 124;

// How long a job past --timeout has, after SIGTERM, to remove its temporary
// files and end before it gets SIGKILL.
constexpr double kTimeoutGrace = 10.0;

class Batch {
 public:
  Batch(const BatchArgs& a, const GlobalOptions& g, Placement p) : a_(a), g_(g), p_(p), env_(child_environment()) {
    std::error_code ec;
    exe_ = fs::read_symlink("/proc/self/exe", ec).string();
    if (ec) throw Error("cannot find this executable (/proc/self/exe): " + ec.message());
    if (g.verbosity == Verbosity::kQuiet) globals_.emplace_back("--quiet");
    if (g.verbosity == Verbosity::kVerbose) globals_.emplace_back("--verbose");
    globals_.insert(globals_.end(), {"--progress-interval", fmt_num(g.progress_interval_s, 6)});
    default_threads_ = std::max(1, cores() / (a.jobs * p.local_size));
    if (!a.log_dir.empty()) {
      fs::create_directories(a.log_dir, ec);
      if (ec) throw OutputError(Error("cannot create the log folder: " + ec.message(), {.file = a.log_dir}));
    }
  }

  // Runs this rank's jobs; returns their results in job order.
  json run(const std::vector<BatchJob>& jobs) {
    std::vector<const BatchJob*> mine;
    const std::vector<int> rank_of = job_ranks(jobs, p_.size);
    for (const BatchJob& j : jobs) {
      if (rank_of[j.index] == p_.rank) mine.push_back(&j);
    }
    total_ = static_cast<int>(jobs.size());
    // A job starts once the jobs whose products it reads (BatchJob::after,
    // all on this rank: job_ranks) have ended; when one of them wrote no
    // products (failed, timed out, not run), it is not run either. Otherwise
    // in file order, --jobs at a time.
    std::vector<char> started(mine.size(), 0);
    auto ended = [&](int i) { return results_.count(i) > 0; };
    auto usable = [&](int i) { return wrote_products(results_.at(i)); };
    for (;;) {
      bool waiting = false;
      for (size_t k = 0; k < mine.size(); ++k) {
        if (started[k]) continue;
        if (static_cast<int>(running_.size()) >= a_.jobs || (a_.stop_on_error && failed_)) {
          waiting = true;
          break;
        }
        const BatchJob& job = *mine[k];
        if (!std::all_of(job.after.begin(), job.after.end(), ended)) {
          waiting = true;
          continue;
        }
        started[k] = 1;
        const auto bad = std::find_if_not(job.after.begin(), job.after.end(), usable);
        if (bad != job.after.end()) {
          json res = base_result(job);
          res["status"] = "not_run";
          res["message"] = not_run_after(jobs[static_cast<size_t>(*bad)], results_.at(*bad));
          spdlog::warn("[{}/{}] {}: {}", job.index + 1, total_, job.name, res["message"].get<std::string>());
          results_[job.index] = std::move(res);
          continue;
        }
        start(job);
      }
      if (running_.empty()) {
        if (!waiting || (a_.stop_on_error && failed_)) break;
        continue;  // (a job just marked not run may free the ones after it)
      }
      reap();
    }
    for (size_t k = 0; k < mine.size(); ++k) {
      if (started[k]) continue;
      // (--stop-on-error: named by the first of its own jobs that failed, if one did)
      std::string why = "not run: an earlier job failed";
      for (int i : mine[k]->after) {
        const auto r = results_.find(i);
        if (r != results_.end() && !wrote_products(r->second)) {
          why = not_run_after(jobs[static_cast<size_t>(i)], r->second);
          break;
        }
      }
      results_[mine[k]->index] = {{"index", mine[k]->index}, {"name", mine[k]->name},
                                  {"command", mine[k]->command}, {"rank", p_.rank},
                                  {"status", "not_run"}, {"message", why}};
    }
    json out = json::array();
    for (auto& [index, r] : results_) out.push_back(std::move(r));
    return out;
  }

 private:
  json base_result(const BatchJob& job) const {
    return {{"index", job.index}, {"name", job.name}, {"command", job.command},
            {"output", job.output.empty() ? job.json : job.output}, {"rank", p_.rank}};
  }

  void start(const BatchJob& job) {
    Running r;
    r.job = job;
    try {
      r.inputs = hash_inputs(job);
    } catch (const Error&) {
      r.inputs = nullptr;  // the child reports the error
    }
    int recorded = 0;
    if (!a_.force && !r.inputs.is_null() && is_complete(job, r.inputs, &recorded)) {
      json res = base_result(job);
      res["status"] = "skipped";
      res["exit_code"] = recorded;
      spdlog::info("[{}/{}] {}: complete, skipped", job.index + 1, total_, job.name);
      results_[job.index] = std::move(res);
      return;
    }
    std::error_code ec;
    fs::remove(done_path(job), ec);
    r.exports_before = snapshot_exports(job);

    r.keep_log = !a_.log_dir.empty();
    r.log = r.keep_log ? log_path(a_.log_dir, job)
                       : (fs::temp_directory_path() / ("rverepair-batch-" + std::to_string(::getpid()) + "-" +
                                                       std::to_string(job.index) + ".log"))
                             .string();
    std::vector<std::string> argv = {exe_};
    const std::vector<std::string> args =
        job_arguments(job, g_.threads > 0 ? g_.threads : job.threads > 0 ? job.threads : default_threads_, globals_);
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> cargv = c_strings(argv);
    std::vector<std::string> env = env_;
    std::vector<char*> cenv = c_strings(env);

    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 1, r.log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    // SIGTERM at its default in the job (were it ignored here, --timeout's
    // SIGTERM would be too, and the job's temporary files would stay after
    // the SIGKILL); the others as this process has them (nohup's SIGHUP).
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    sigset_t defaults;
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGTERM);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGDEF);
    pid_t pid = 0;
    const int rc = posix_spawn(&pid, exe_.c_str(), &fa, &attr, cargv.data(), cenv.data());
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&attr);
    if (rc != 0) {
      json res = base_result(job);
      res["status"] = "failed";
      res["exit_code"] = kExitInternal;
      res["message"] = std::string("cannot start the job: ") + std::strerror(rc);
      failed_ = true;
      results_[job.index] = std::move(res);
      return;
    }
    spdlog::info("[{}/{}] {}: started ({} {})", job.index + 1, total_, job.name, job.command,
                 job.output.empty() ? job.json : job.output);
    register_child(pid);
    if (!r.keep_log) r.log_slot = io::register_temp_file(r.log);
    r.start = std::chrono::steady_clock::now();
    running_.emplace(pid, std::move(r));
  }

  // Waits for one child to end (killing those past --timeout) and records it.
  void reap() {
    for (;;) {
      int status = 0;
      struct rusage ru {};
      const pid_t pid = ::wait4(-1, &status, WNOHANG, &ru);  // (waitpid, with the job's peak memory)
      if (pid > 0 && running_.count(pid)) {
        finish(pid, status, ru);
        return;
      }
      if (pid < 0 && errno != EINTR) throw Error(std::string("wait4: ") + std::strerror(errno));
      const auto now = std::chrono::steady_clock::now();
      for (auto& [cpid, r] : running_) {
        // Past --timeout: SIGTERM (the job removes its temporary files and
        // ends), then SIGKILL if it is still there kTimeoutGrace later.
        if (a_.timeout_s > 0 && !r.killed && std::chrono::duration<double>(now - r.start).count() > a_.timeout_s) {
          ::kill(cpid, SIGTERM);
          r.killed = true;
          r.term_sent = now;
        } else if (r.killed && !r.hard_killed && std::chrono::duration<double>(now - r.term_sent).count() > kTimeoutGrace) {
          ::kill(cpid, SIGKILL);
          r.hard_killed = true;
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  void finish(pid_t pid, int status, const struct rusage& ru) {
    Running r = std::move(running_.at(pid));
    running_.erase(pid);
    release_child(pid);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - r.start).count();
    const std::string log = read_file(r.log);
    std::error_code ec;
    if (!r.keep_log) fs::remove(r.log, ec);
    io::release_temp_file(r.log_slot);

    json res = base_result(r.job);
    res["seconds"] = seconds;
    // The job's peak resident memory (its process, as its report's
    // resources; also for a job the system killed for memory).
#if defined(__APPLE__)
    res["peak_memory_bytes"] = static_cast<int64_t>(ru.ru_maxrss);
#else
    res["peak_memory_bytes"] = static_cast<int64_t>(ru.ru_maxrss) * 1024;
#endif
    if (r.keep_log) res["log"] = r.log;
    int code = kExitInternal;
    std::string message;
    if (r.killed) {  // (whatever it ended with once told to stop)
      code = kJobTimedOut;
      message = std::string(r.hard_killed ? "killed (SIGKILL)" : "stopped (SIGTERM)") + " after the --timeout of " +
                fmt_num(a_.timeout_s) + " s";
    } else if (WIFEXITED(status)) {
      code = WEXITSTATUS(status);
    } else if (WIFSIGNALED(status)) {
      message = std::string("crashed: signal ") + std::to_string(WTERMSIG(status)) + " (" +
                strsignal(WTERMSIG(status)) + ")";
    }
    res["exit_code"] = code;
    if (code == kExitOk || code == kExitFindings) {
      // Ran to the end and wrote its outputs: record them (unless an input
      // could not be hashed before the run, so the record would be wrong).
      res["status"] = code == kExitOk ? "ok" : "findings";
      if (!r.inputs.is_null()) {
        try {
          std::vector<std::string> stale;
          write_json(done_path(r.job), completion_record(r.job, r.inputs, code, r.exports_before, &stale));
          if (!stale.empty()) {
            // (In the report too: under mpirun only rank 0 logs, and it
            // repeats the other ranks' in its summary.)
            res["stale_exports"] = stale;
            spdlog::warn("{}", stale_line(r.job.name, r.job.export_dir, stale));
          }
        } catch (const Error& e) {
          spdlog::warn("{}: cannot write the completion record: {}", r.job.name, e.what());
        }
      }
    } else {
      res["status"] = code == kJobTimedOut ? "timeout" : "failed";
    }
    if (code != kExitOk) {
      if (message.empty()) message = log_message(log);
      res["message"] = message;
      if (code != kExitFindings) failed_ = true;
      spdlog::warn("[{}/{}] {}: exit code {} after {:.2f} s (peak memory {}): {}", r.job.index + 1, total_, r.job.name,
                   code, seconds, size_text(res["peak_memory_bytes"].get<uint64_t>()), message);
    } else {
      spdlog::info("[{}/{}] {}: done in {:.2f} s (peak memory {})", r.job.index + 1, total_, r.job.name, seconds,
                   size_text(res["peak_memory_bytes"].get<uint64_t>()));
    }
    results_[r.job.index] = std::move(res);
  }

  const BatchArgs& a_;
  const GlobalOptions& g_;
  Placement p_;
  std::vector<std::string> env_;
  std::string exe_;
  std::vector<std::string> globals_;
  int default_threads_ = 1;
  int total_ = 0;
  bool failed_ = false;
  std::map<pid_t, Running> running_;
  std::map<int, json> results_;
};

// Gathers every rank's results (a JSON array as text) to rank 0; returns the
// merged array there and the local one elsewhere.
json gather_results(const json& mine, const Placement& p) {
  if (p.size == 1) return mine;
  int initialized = 0;
  MPI_Initialized(&initialized);
  const bool own = !initialized;
  if (own) MPI_Init(nullptr, nullptr);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const std::string text = mine.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  int len = static_cast<int>(text.size());
  std::vector<int> lens(size), offsets(size + 1, 0);
  MPI_Gather(&len, 1, MPI_INT, lens.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  for (int r = 0; r < size; ++r) offsets[r + 1] = offsets[r] + lens[r];
  std::string all(rank == 0 ? offsets[size] : 0, '\0');
  MPI_Gatherv(text.data(), len, MPI_CHAR, all.data(), lens.data(), offsets.data(), MPI_CHAR, 0, MPI_COMM_WORLD);
  json merged = json::array();
  if (rank == 0) {
    for (int r = 0; r < size; ++r) {
      for (json& e : json::parse(all.substr(offsets[r], lens[r]))) merged.push_back(std::move(e));
    }
    std::sort(merged.begin(), merged.end(),
              [](const json& x, const json& y) { return x["index"].get<int>() < y["index"].get<int>(); });
  }
  MPI_Barrier(MPI_COMM_WORLD);
  if (own) MPI_Finalize();
  return rank == 0 ? merged : mine;
}

int run_batch(const BatchArgs& a, const GlobalOptions& g) {
  const auto t0 = std::chrono::steady_clock::now();
  const Placement p = placement();
  const std::vector<BatchJob> jobs = read_job_file(a.job_file);
  if (!a.json.empty()) {
    // The batch report may not take the place of the job file, a job's
    // product or input (until 0.4.14 `--json jobs.json` replaced the job
    // file), and its folder must be there before the jobs run.
    std::vector<std::pair<std::string, std::string>> outs = {{"--json", a.json}, {"the job file", a.job_file}};
    for (const BatchJob& j : jobs) {
      for (const std::string& f : planned_outputs(j)) outs.emplace_back("a product of job " + std::to_string(j.index), f);
      if (!a.log_dir.empty()) outs.emplace_back("the log of job " + std::to_string(j.index), log_path(a.log_dir, j));
    }
    refuse_clashing_outputs(outs);
    std::vector<std::string> inputs;  // every job's input files, folders expanded
    for (const BatchJob& j : jobs) {
      for (const std::string& in : j.inputs) {
        try {
          for (std::string& f : io::expand_inputs({in})) inputs.push_back(std::move(f));
        } catch (const Error&) {
          // a missing or unreadable input is the job's error, reported by it
        }
      }
    }
    refuse_unwritable_outputs({{"--json", a.json}}, inputs, "", {a.log_dir});
  }
  spdlog::info("{} jobs in {}{}", jobs.size(), a.job_file,
               p.size > 1 ? fmt::format(" (rank {} of {})", p.rank, p.size) : std::string());
  Batch batch(a, g, p);
  const json results = gather_results(batch.run(jobs), p);

  json ok = json::array(), findings = json::array(), failed = json::array(), skipped = json::array(),
       not_run = json::array();
  bool all_ok = true;
  for (const json& r : results) {
    const std::string s = r["status"];
    (s == "ok" ? ok : s == "findings" ? findings : s == "skipped" ? skipped : s == "not_run" ? not_run : failed)
        .push_back(r["name"]);
    if (s == "not_run" || r.value("exit_code", kExitInternal) != kExitOk) all_ok = false;
  }
  // Every rank returns the same code (mpirun reports the worst anyway).
  const int code = all_ok ? kExitOk : kExitFindings;
  if (p.rank != 0) return code;

  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!a.json.empty()) {
    const json report = {{"job_file", a.job_file}, {"tool_version", RVE_VERSION}, {"ranks", p.size},
                         {"jobs_total", jobs.size()}, {"ok", ok}, {"findings", findings}, {"failed", failed},
                         {"skipped", skipped}, {"not_run", not_run}, {"exit_code", code},
                         {"jobs", results}, {"seconds", seconds}};
    write_json(a.json, report);
  }
  if (g.verbosity != Verbosity::kQuiet) {
    std::printf("%zu jobs: %zu ok, %zu with findings, %zu failed, %zu skipped (complete), %zu not run; %.2f s\n",
                jobs.size(), ok.size(), findings.size(), failed.size(), skipped.size(), not_run.size(), seconds);
    for (const json& r : results) {
      if (r["status"] == "failed" || r["status"] == "findings" || r["status"] == "timeout") {
        std::printf("  %s: %s, exit code %d: %s\n", r["name"].get<std::string>().c_str(),
                    r["status"].get<std::string>().c_str(), r.value("exit_code", -1),
                    r.value("message", std::string()).c_str());
      } else if (r["status"] == "not_run") {
        std::printf("  %s: %s\n", r["name"].get<std::string>().c_str(), r.value("message", std::string()).c_str());
      }
    }
  }
  for (const json& r : results) {  // (rank 0's own were logged as they ended)
    if (r.value("rank", 0) != 0 && r.contains("stale_exports")) {
      const BatchJob& j = jobs[r["index"].get<size_t>()];
      spdlog::warn("{}", stale_line(j.name, j.export_dir, r["stale_exports"].get<std::vector<std::string>>()));
    }
  }
  return code;
}

}  // namespace

Command register_batch(CLI::App& app, const GlobalOptions& g) {
  auto args = std::make_shared<BatchArgs>();
  CLI::App* sub = app.add_subcommand(
      "batch", "Run the jobs of a job file (JSON: repair/detect/check of many RVEs); skip complete ones");
  sub->add_option("jobfile", args->job_file, "The job file (JSON, see drivers/batch_job.h)")->required();
  sub->add_option("--json", args->json, "Write the batch report as JSON to FILE");
  sub->add_option("-j,--jobs", args->jobs, "Jobs run at once (per rank)")->check(positive_number());
  sub->add_option("--log-dir", args->log_dir, "Keep each job's output as DIR/<index>_<name>.log");
  sub->add_option("--timeout", args->timeout_s, "Kill a job after S seconds (0: never)")
      ->check(non_negative_number());
  sub->add_flag("--force", args->force, "Run every job, complete or not");
  CLI::Option* stop = sub->add_flag("--stop-on-error", args->stop_on_error, "Start no further job after one fails");
  sub->add_flag("--continue", args->keep_going, "Go on after a failed job (the default)")->excludes(stop);
  return [args, &g] { return run_batch(*args, g); };
}

}  // namespace rve::cli
