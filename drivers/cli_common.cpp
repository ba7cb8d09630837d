#include "drivers/cli_common.h"

#include "io/atomic_file.h"
#include "io/read_inputs.h"
#include "parallel/mpi_context.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <utility>

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

namespace rve::cli {

void setup_logging(const GlobalOptions& g) {
  auto logger = spdlog::stderr_color_mt("rverepair");
  logger->set_pattern("[%T] %^%l%$ %v");
  logger->set_level(g.verbosity == Verbosity::kQuiet     ? spdlog::level::warn
                    : g.verbosity == Verbosity::kVerbose ? spdlog::level::debug
                                                         : spdlog::level::info);
  spdlog::set_default_logger(logger);
}

ThreadLimit::ThreadLimit(int threads)
    : threads_(threads > 0 ? threads : tbb::info::default_concurrency()) {
  control_ = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                   static_cast<size_t>(threads_));
}
ThreadLimit::~ThreadLimit() = default;

Progress::Progress(const GlobalOptions& g, std::string label, int64_t total)
    : g_(g),
      label_(std::move(label)),
      total_(total),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

Progress::~Progress() { finish(); }

void Progress::update(int64_t done) {
  done_ = done;
  draw(false);
}

void Progress::stage(const std::string& label, int64_t done, int64_t total) {
  if (label != label_ && tty_ && !finished_ && g_.verbosity != Verbosity::kQuiet) {
    draw(true);
    std::fputc('\n', stderr);
  }
  if (label != label_) {
    log_stage_time();
    staged_ = true;
    stage_start_ = std::chrono::steady_clock::now();
  }
  label_ = label;
  total_ = total;
  done_ = done;
  draw(false);
}

void Progress::draw(bool force) {
  if (g_.verbosity == Verbosity::kQuiet || finished_) return;
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_).count();
  double elapsed = std::chrono::duration<double>(now - start_).count();
  double frac = total_ > 0 ? static_cast<double>(done_) / static_cast<double>(total_) : 1.0;
  if (tty_) {
    if (!force && since < 0.1 && done_ < total_) return;
    const int width = 30;
    int fill = static_cast<int>(frac * width + 0.5);
    std::fprintf(stderr, "\r%-16s [%s%s] %5.1f%%  %.1fs", label_.c_str(), std::string(fill, '#').c_str(),
                 std::string(width - fill, ' ').c_str(), 100 * frac, elapsed);
    std::fflush(stderr);
  } else {
    if (!force && since < g_.progress_interval_s) return;
    spdlog::info("{}: {}/{} ({:.1f}%), {:.1f} s", label_, done_, total_, 100 * frac, elapsed);
  }
  last_ = now;
}

void Progress::finish() {
  if (finished_) return;
  if (tty_ && g_.verbosity != Verbosity::kQuiet) {
    done_ = total_;
    draw(true);
    std::fputc('\n', stderr);
  }
  log_stage_time();
  finished_ = true;
}

void Progress::log_stage_time() const {
  // (--verbose: each stage's wall time as it ends; a stage the caller
  // reports several times, as the quality stage's rounds, once per stretch.)
  if (!staged_ || finished_ || g_.verbosity != Verbosity::kVerbose) return;
  spdlog::debug("{}: {:.3f} s (peak memory {})", label_,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - stage_start_).count(),
                size_text(static_cast<uint64_t>(peak_memory_bytes())));
}

void write_json(const std::string& path, const nlohmann::json& j,
                const std::vector<std::string>& protected_inputs) {
  as_output([&] { io::write_file_atomic(path, j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n", protected_inputs); });
}

void Findings::add(int64_t n, const char* one, const char* many, const char* tail) {
  if (n > 0) parts_.push_back(std::to_string(n) + " " + (n == 1 ? one : many) + tail);
}

std::string Findings::line() const {
  std::string all;
  for (const std::string& x : parts_) all += (all.empty() ? "" : ", ") + x;
  return "findings: " + all + " (see the report)";
}

std::string fmt_num(double v, int digits) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  if (s.empty()) return out;
  size_t b = 0;
  for (size_t e; (e = s.find(',', b)) != std::string::npos; b = e + 1) out.push_back(s.substr(b, e - b));
  out.push_back(s.substr(b));
  return out;
}

namespace {

constexpr int kChildSlots = 1024;
std::atomic<int> g_child[kChildSlots];

extern "C" void on_stop_signal(int sig) {
  io::remove_registered_temp_files();
  for (std::atomic<int>& c : g_child) {
    const int pid = c.load(std::memory_order_acquire);
    if (pid > 0) ::kill(pid, SIGTERM);
  }
  ::raise(sig);  // (SA_RESETHAND: the default action, once this returns)
}

}  // namespace

void install_signal_cleanup() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  // A signal ignored when the program started stays ignored (`nohup`, and
  // SIGINT for a job a shell starts in the background).
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction old {};
    if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    ::sigaction(sig, &sa, nullptr);
  }
  // A write past the file size limit (`ulimit -f`, which batch schedulers
  // set) fails with EFBIG instead of killing the process: the output error
  // then names the file and the reason, exit code 4, and the temporary file
  // goes. Until 0.4.15 SIGXFSZ killed the run (exit status 153, a core) and
  // left its temporary file.
  ::signal(SIGXFSZ, SIG_IGN);
}

void register_child(int pid) noexcept {
  for (std::atomic<int>& c : g_child) {
    int empty = 0;
    if (c.compare_exchange_strong(empty, pid, std::memory_order_acq_rel)) return;
  }
}

void release_child(int pid) noexcept {
  for (std::atomic<int>& c : g_child) {
    int mine = pid;
    if (c.compare_exchange_strong(mine, 0, std::memory_order_acq_rel)) return;
  }
}

namespace {

// `p` or the nearest folder above it that exists (links followed); empty
// when none does.
std::filesystem::path nearest_existing(std::filesystem::path p) {
  std::error_code ec;
  while (!p.empty() && !std::filesystem::exists(p, ec)) {
    if (p == p.parent_path()) return {};
    p = p.parent_path();
  }
  return p;
}

}  // namespace

std::string path_key(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  // ("" is the working folder: the folder of a bare file name.) Normalised
  // first, so that "in/nosuch/.." is "in", then through the links that exist,
  // and without a trailing separator ("t1/" is "t1").
  fs::path a = fs::absolute(path.empty() ? std::string(".") : path, ec);
  if (ec) a = fs::path(path);
  a = a.lexically_normal();
  fs::path c = fs::weakly_canonical(a, ec);
  if (ec) c = a;
  if (c.has_relative_path() && c.filename().empty()) c = c.parent_path();
  return c.string();
}

namespace {

// tow_<digits>.<ext>
bool export_name(const std::string& name, const std::string& ext) {
  const std::string tail = "." + ext;
  if (name.size() <= 4 + tail.size() || name.rfind("tow_", 0) != 0 ||
      name.compare(name.size() - tail.size(), tail.size(), tail) != 0) {
    return false;
  }
  for (size_t i = 4; i < name.size() - tail.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return false;
  }
  return true;
}

}  // namespace

std::string written_file(const std::string& path) {
  std::string target;
  return !io::output_place_problem(path, &target) ? target : path;  // (a problem: refused where written)
}

std::string output_key(const std::string& path) { return path_key(written_file(path)); }

void refuse_clashing_outputs(const std::vector<std::pair<std::string, std::string>>& outputs,
                             const std::string& export_dir,
                             const std::string& export_ext) {
  std::vector<std::pair<std::string, const std::pair<std::string, std::string>*>> seen;
  const std::string dir_key = export_dir.empty() ? std::string() : path_key(export_dir);
  for (const auto& o : outputs) {
    if (o.second.empty()) continue;
    const std::string file = written_file(o.second);
    const std::string key = path_key(file);
    for (const auto& [k, earlier] : seen) {
      if (k == key) {
        throw CLI::ValidationError(o.first, "'" + o.second + "' is also " + earlier->first + " ('" + earlier->second +
                                                "'): one output would overwrite the other");
      }
    }
    auto exported = [&](const std::filesystem::path& at) {
      return path_key(at.parent_path().string()) == dir_key && export_name(at.filename().string(), export_ext);
    };
    if (!dir_key.empty() && (exported(o.second) || exported(file))) {
      throw CLI::ValidationError(o.first, "'" + o.second + "' may be one of the files --export-dir writes (tow_<index>." +
                                              export_ext + " in '" + export_dir + "')");
    }
    seen.emplace_back(key, &o);
  }
}

void refuse_export_into_input(const std::vector<std::string>& inputs, const std::string& export_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (export_dir.empty()) return;
  for (const std::string& in : inputs) {
    if (fs::is_directory(in, ec) && path_key(in) == path_key(export_dir)) {
      throw CLI::ValidationError("--export-dir", "'" + export_dir +
                                                     "' is an input folder: the next run would read the exports as tows");
    }
  }
}

void refuse_unwritable_outputs(const std::vector<std::pair<std::string, std::string>>& outputs,
                               const std::vector<std::string>& inputs, const std::string& export_dir,
                               const std::vector<std::string>& made_folders, size_t made_from) {
  namespace fs = std::filesystem;
  std::error_code ec;
  refuse_export_into_input(inputs, export_dir);
  if (!export_dir.empty()) {
    // (Found only once the run had done its work until 0.4.15: "cannot
    // create the export folder: File exists", "Not a directory".)
    const fs::file_status own = fs::symlink_status(export_dir, ec), to = fs::status(export_dir, ec);
    auto refuse = [&](const std::string& why) { throw OutputError(Error(why + " (--export-dir)", {.file = export_dir})); };
    if (fs::is_symlink(own) && !fs::exists(to)) refuse("a symbolic link to a folder that does not exist");
    if (fs::exists(to) && !fs::is_directory(to)) refuse("not a folder");
    // A folder to be made below a file ("afile/sub") cannot be made.
    const fs::path up = nearest_existing(fs::absolute(fs::path(export_dir), ec).parent_path());
    if (!up.empty() && !fs::is_directory(up, ec)) refuse("below " + up.string() + ", which is not a folder");
  }
  std::vector<std::string> files;  // the input files (a folder's files too)
  for (size_t k = 0; k < outputs.size(); ++k) {
    const auto& [what, path] = outputs[k];
    if (path.empty()) continue;
    const fs::path p(path);
    const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    auto refuse = [&](const std::string& why) { throw OutputError(Error(why + " (" + what + ")", {.file = path})); };
    const bool made = k >= made_from && std::any_of(made_folders.begin(), made_folders.end(), [&](const std::string& m) {
      return !m.empty() && path_key(m) == path_key(dir.string());
    });
    if (!made && !fs::exists(dir, ec)) refuse("the output folder does not exist: " + dir.string());
    if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) refuse("not a folder: " + dir.string());
    if (fs::is_directory(p, ec)) refuse("is a folder, not a file");
    std::string target;
    if (const std::optional<std::string> why = io::output_place_problem(path, &target)) refuse(*why);
    if (fs::is_symlink(fs::symlink_status(path, ec))) {  // the folder of the file it names must be there too
      const fs::path t(target);
      const fs::path tdir = t.has_parent_path() ? t.parent_path() : fs::path(".");
      if (!fs::is_directory(tdir, ec)) refuse("a symbolic link into a folder that does not exist: " + tdir.string());
    }
    if (files.empty() && !inputs.empty()) files = io::expand_inputs(inputs);
    for (const std::string& in : files) {
      if (io::same_file(path, in)) refuse("refusing to overwrite an input file");
    }
  }
}

uint64_t estimated_rve_bytes(int64_t triangles, int64_t tows) {
  return 24 * static_cast<uint64_t>(std::max<int64_t>(triangles, 0)) + 4096 * static_cast<uint64_t>(std::max<int64_t>(tows, 0));
}

uint64_t estimated_export_bytes(int64_t triangles, int64_t tows, const std::string& format) {
  // (Binary VTK: 24-byte points, half a point per triangle, and 16 bytes of
  // cell; VTK XML: 8-byte indices and an offset, and a type byte in .vtu.)
  const uint64_t per = format == "ply"   ? 26
                       : format == "stl" ? 51
                       : format == "obj" ? 42
                       : format == "vtk" ? 28
                       : format == "vtp" ? 44
                       : format == "vtu" ? 45
                                         : 41;
  return per * static_cast<uint64_t>(std::max<int64_t>(triangles, 0)) + 512 * static_cast<uint64_t>(std::max<int64_t>(tows, 0));
}

namespace {

// The free bytes of the file system holding `path` (a file's folder, or the
// nearest folder that exists above a folder to be made); nullopt when unknown.
// The file system holding `path` (a file's folder, or the nearest folder that
// exists above a folder to be made; links followed): its device and free
// bytes; nullopt when unknown.
struct Room {
  uint64_t device = 0, available = 0;
};
std::optional<Room> room_for(const std::string& path, bool is_folder) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path p = fs::absolute(fs::path(path), ec);
  if (ec) return std::nullopt;
  p = nearest_existing(is_folder ? p : p.parent_path());
  if (p.empty()) return std::nullopt;
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return std::nullopt;
  const fs::space_info s = fs::space(p, ec);
  if (ec || s.available == static_cast<std::uintmax_t>(-1)) return std::nullopt;
  return Room{static_cast<uint64_t>(st.st_dev), static_cast<uint64_t>(s.available)};
}

}  // namespace

std::string size_text(uint64_t b) {
  const double x = static_cast<double>(b);
  // (The unit after rounding to 3 digits: 999.7 MB printed "1e+03 MB".)
  if (x >= 999.5e9) return fmt_num(x / 1e12, 3) + " TB";
  if (x >= 999.5e6) return fmt_num(x / 1e9, 3) + " GB";
  if (x >= 999.5e3) return fmt_num(x / 1e6, 3) + " MB";
  return fmt_num(x / 1e3, 3) + " kB";
}

int64_t peak_memory_bytes() {
  struct rusage ru {};
  if (getrusage(RUSAGE_SELF, &ru) != 0) return 0;
#if defined(__APPLE__)
  return static_cast<int64_t>(ru.ru_maxrss);  // bytes there
#else
  return static_cast<int64_t>(ru.ru_maxrss) * 1024;  // KiB on Linux
#endif
}

std::vector<int64_t> gather_peak_memory(const parallel::MpiContext& mpi) {
  const int64_t mine = peak_memory_bytes();
  std::vector<char> bytes(sizeof mine);
  std::memcpy(bytes.data(), &mine, sizeof mine);
  std::vector<int64_t> out;
  for (const std::vector<char>& b : mpi.gather(bytes, 0)) {
    int64_t v = 0;
    if (b.size() == sizeof v) std::memcpy(&v, b.data(), sizeof v);
    out.push_back(v);
  }
  return out;
}

nlohmann::json resources_json(int threads, const std::vector<int64_t>& per_rank) {
  nlohmann::json j = {{"threads", threads}, {"peak_memory_bytes", peak_memory_bytes()}};
  if (!per_rank.empty()) {
    j["ranks"] = per_rank.size();
    j["peak_memory_bytes_per_rank"] = per_rank;
    j["peak_memory_bytes"] = *std::max_element(per_rank.begin(), per_rank.end());
  }
  return j;
}

namespace {

// One number from a file ("max" or anything unreadable: nullopt).
std::optional<uint64_t> number_in(const std::string& path) {
  std::ifstream f(path);
  uint64_t v = 0;
  if (!(f >> v)) return std::nullopt;
  return v;
}

// What the cgroup of this process may still take, when it is limited (v2:
// memory.max - memory.current of its own group; v1: the memory controller's
// limit_in_bytes - usage_in_bytes, where a limit of 2^60 or more is none).
std::optional<uint64_t> cgroup_room() {
  std::ifstream f("/proc/self/cgroup");
  std::string line;
  while (std::getline(f, line)) {
    const size_t a = line.find(':'), b = line.find(':', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    const std::string controllers = line.substr(a + 1, b - a - 1), group = line.substr(b + 1);
    const bool v2 = controllers.empty(), v1 = ("," + controllers + ",").find(",memory,") != std::string::npos;
    if (!v2 && !v1) continue;
    // The group and every group above it (Slurm puts the limit on the job's
    // or step's group, above the task's): the least room of any.
    std::optional<uint64_t> least;
    for (std::string g = group;; g = g.substr(0, g.rfind('/'))) {
      std::optional<uint64_t> limit, used;
      if (v2) {
        limit = number_in("/sys/fs/cgroup" + g + "/memory.max");
        used = number_in("/sys/fs/cgroup" + g + "/memory.current");
      } else {
        limit = number_in("/sys/fs/cgroup/memory" + g + "/memory.limit_in_bytes");
        used = number_in("/sys/fs/cgroup/memory" + g + "/memory.usage_in_bytes");
        if (limit && *limit >= (uint64_t{1} << 60)) limit.reset();
      }
      if (limit && used) {
        const uint64_t room = *limit > *used ? *limit - *used : 0;
        least = least ? std::min(*least, room) : room;
      }
      if (g.empty() || g == "/") break;
    }
    if (least) return least;
  }
  return std::nullopt;
}

std::optional<uint64_t> available_memory() {
  std::optional<uint64_t> free;
  std::ifstream f("/proc/meminfo");
  std::string key;
  uint64_t kb = 0;
  std::string unit;
  while (f >> key >> kb >> unit) {
    if (key == "MemAvailable:") {
      free = kb * 1024;
      break;
    }
  }
#if defined(_SC_AVPHYS_PAGES)
  if (!free) {
    const long pages = sysconf(_SC_AVPHYS_PAGES), size = sysconf(_SC_PAGESIZE);
    if (pages > 0 && size > 0) free = static_cast<uint64_t>(pages) * static_cast<uint64_t>(size);
  }
#endif
  if (const std::optional<uint64_t> c = cgroup_room()) free = free ? std::min(*free, *c) : *c;
  return free;
}

}  // namespace

bool warn_if_short_of_memory(uint64_t bytes, const std::string& what) {
  const std::optional<uint64_t> free = available_memory();
  if (!free || bytes <= *free) return false;
  spdlog::warn("{} may need about {} of memory, and {} are available: the system may stop it (exit status 137)",
               what, size_text(bytes), size_text(*free));
  return true;
}

void refuse_if_no_room(const std::vector<RoomNeed>& needs) {
  namespace fs = std::filesystem;
  struct Device {
    uint64_t available = 0, bytes = 0;
    std::vector<const RoomNeed*> needs;
  };
  std::map<uint64_t, Device> devices;  // (in device order: the first refused is the same every run)
  for (const RoomNeed& n : needs) {
    if (n.path.empty() || n.bytes == 0) continue;
    // (A file output that is a link is written where the link points.)
    std::string target = n.path;
    if (!n.folder && io::output_place_problem(n.path, &target)) continue;  // (refused elsewhere)
    const std::optional<Room> room = room_for(target, n.folder);
    if (!room) continue;
    uint64_t bytes = n.bytes, back = 0;
    std::error_code ec;
    for (const std::string& f : n.replaced) {
      const auto size = fs::file_size(f, ec);
      if (!ec && fs::is_regular_file(f, ec)) back += size;
    }
    back = back > n.largest ? back - n.largest : 0;
    bytes = bytes > back ? bytes - back : 0;
    Device& d = devices[room->device];
    d.available = room->available;
    d.bytes += bytes;
    d.needs.push_back(&n);
  }
  for (const auto& [dev, d] : devices) {
    if (d.bytes <= d.available) continue;
    std::string what;
    for (size_t k = 0; k < d.needs.size(); ++k) {
      what += (k == 0 ? "" : k + 1 == d.needs.size() ? " and " : ", ") + d.needs[k]->what;
    }
    throw OutputError(Error("not enough room: " + what + (d.needs.size() > 1 ? " take" : " takes") + " at least " +
                                size_text(d.bytes) + (d.needs.size() > 1 ? " together" : "") + ", and " +
                                size_text(d.available) + " are free there",
                            {.file = d.needs.front()->path}));
  }
}

}  // namespace rve::cli
