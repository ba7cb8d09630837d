#include "drivers/batch_job.h"

#include "core/error.h"
#include "drivers/cli_common.h"
#include "io/gmsh.h"
#include "io/xdmf.h"
#include "io/read_inputs.h"
#include "io/sha256.h"
#include "parallel/repair.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <sys/stat.h>

namespace rve::cli {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Deeper than any job file or completion record nests (4 levels).
constexpr int kMaxJsonDepth = 64;

// json::parse with the nesting bounded: nlohmann's parser is iterative, but
// copying a document recurses per level, so 100,000 nested brackets
// overflowed the stack (a crash, not an error). Throws json::exception beyond
// kMaxJsonDepth, as for any malformed document.
json parse_bounded(std::istream& in) {
  return json::parse(in, [](int depth, json::parse_event_t, json&) {
    if (depth > kMaxJsonDepth) {
      throw json::out_of_range::create(406, "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels",
                                       static_cast<const json*>(nullptr));
    }
    return true;
  });
}

// Which command takes which key (besides name, command, inputs, threads).
struct KeySpec {
  const char* key;
  bool repair, detect, check;
};
constexpr KeySpec kKeys[] = {
    {"output", true, true, true},         {"json", true, true, true},
    {"export_dir", true, false, false},   {"export_format", true, false, false},
    {"gmsh", true, false, false},
    {"gzip", true, false, false},         {"split_shells", true, true, true},
    {"split_groups", true, true, true},   {"no_self_check", true, true, false},
    {"keep_unusable", true, true, false},
    {"self_intersections", false, false, true},
    {"quality", true, false, false},      {"tolerance", true, false, false},
    {"max_volume_change", true, false, false},
    {"resolve", true, false, false},      {"priority_order", true, false, false},
    {"no_verify", true, false, false},
};

[[noreturn]] void fail(const std::string& file, int index, const std::string& message) {
  throw Error(index < 0 ? message : "job " + std::to_string(index) + ": " + message, {.file = file});
}

std::string resolve(const fs::path& base, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (base / p).string();
}

std::string get_string(const json& j, const char* key, const std::string& file, int index) {
  if (!j.contains(key)) return {};
  if (!j[key].is_string() || j[key].get<std::string>().empty()) {
    fail(file, index, std::string("\"") + key + "\" must be a non-empty string");
  }
  return j[key].get<std::string>();
}

bool get_bool(const json& j, const char* key, const std::string& file, int index) {
  if (!j.contains(key)) return false;
  if (!j[key].is_boolean()) fail(file, index, std::string("\"") + key + "\" must be true or false");
  return j[key].get<bool>();
}

int get_int(const json& j, const char* key, int lo, int hi, const std::string& file, int index) {
  if (!j.contains(key)) return 0;
  if (!j[key].is_number_integer() || j[key].get<int64_t>() < lo || j[key].get<int64_t>() > hi) {
    fail(file, index, std::string("\"") + key + "\" must be an integer in [" + std::to_string(lo) + ", " +
                          std::to_string(hi) + "]");
  }
  return j[key].get<int>();
}

BatchJob parse_job(const json& j, int index, const fs::path& base, const std::string& file) {
  if (!j.is_object()) fail(file, index, "a job must be a JSON object");
  BatchJob job;
  job.index = index;
  if (j.contains("command")) job.command = get_string(j, "command", file, index);
  const bool repair = job.command == "repair", detect = job.command == "detect", check = job.command == "check";
  if (!repair && !detect && !check) fail(file, index, "unknown command \"" + job.command + "\" (repair, detect, check)");
  for (const auto& [key, value] : j.items()) {
    if (key == "name" || key == "command" || key == "inputs" || key == "threads") continue;
    const auto* spec = std::find_if(std::begin(kKeys), std::end(kKeys), [&](const KeySpec& s) { return key == s.key; });
    if (spec == std::end(kKeys)) fail(file, index, "unknown key \"" + key + "\"");
    if (!(repair ? spec->repair : detect ? spec->detect : spec->check)) {
      fail(file, index, "\"" + key + "\" is not an option of " + job.command);
    }
  }

  const json* in = j.contains("inputs") ? &j["inputs"] : nullptr;
  if (in && in->is_string()) {
    job.inputs.push_back(resolve(base, get_string(j, "inputs", file, index)));
  } else if (in && in->is_array() && !in->empty()) {
    for (const json& e : *in) {
      if (!e.is_string() || e.get<std::string>().empty()) fail(file, index, "\"inputs\" must hold non-empty strings");
      job.inputs.push_back(resolve(base, e.get<std::string>()));
    }
  } else {
    fail(file, index, "\"inputs\" (a path or a non-empty list of paths) is required");
  }
  job.output = resolve(base, get_string(j, "output", file, index));
  job.json = resolve(base, get_string(j, "json", file, index));
  job.export_dir = resolve(base, get_string(j, "export_dir", file, index));
  job.gmsh = resolve(base, get_string(j, "gmsh", file, index));
  if (const std::string why = job.output.empty() ? "" : io::xdmf_name_problem(job.output); !why.empty()) {
    fail(file, index, "\"output\": " + why);
  }
  if (const std::string why = job.gmsh.empty() ? "" : io::gmsh_path_problem(job.gmsh); !why.empty()) {
    fail(file, index, "\"gmsh\": " + why);
  }
  job.threads = get_int(j, "threads", 0, 1 << 16, file, index);
  if (repair && job.output.empty()) fail(file, index, "\"output\" is required for repair");
  if (job.output.empty() && job.json.empty()) fail(file, index, "a job needs \"output\" or \"json\"");
  job.name = j.contains("name") ? get_string(j, "name", file, index)
                                : (j.contains("output") ? j["output"] : j["json"]).get<std::string>();

  // The options in a fixed order, so the completion record is stable.
  std::vector<std::string>& o = job.options;
  if (!job.output.empty()) {
    if (check) o.insert(o.end(), {"--fix", "-o", job.output});
    if (detect) o.insert(o.end(), {"--curves", job.output});
    if (repair) o.insert(o.end(), {"-o", job.output});
  }
  if (!job.json.empty()) o.insert(o.end(), {"--json", job.json});
  if (!job.export_dir.empty()) {
    o.insert(o.end(), {"--export-dir", job.export_dir});
    const std::string format = j.contains("export_format") ? get_string(j, "export_format", file, index) : "obj";
    o.insert(o.end(), {"--export-format", format});
  } else if (j.contains("export_format")) {
    fail(file, index, "\"export_format\" needs \"export_dir\"");
  }
  if (!job.gmsh.empty()) o.insert(o.end(), {"--gmsh", job.gmsh});
  if (j.contains("gzip")) o.insert(o.end(), {"--gzip", std::to_string(get_int(j, "gzip", 0, 9, file, index))});
  if (j.contains("quality")) {
    const std::string q = get_string(j, "quality", file, index);
    if (std::find(parallel::kQualityModes.begin(), parallel::kQualityModes.end(), q) == parallel::kQualityModes.end()) {
      fail(file, index, "\"quality\" must be none, coarsen, snap, improve or all");
    }
    o.insert(o.end(), {"--quality", q});
  }
  if (j.contains("tolerance")) {
    if (!j["tolerance"].is_number() || j["tolerance"].get<double>() < 0 || j["tolerance"].get<double>() > 0.5) {
      fail(file, index, "\"tolerance\" must be a number in [0, 0.5]");
    }
    // The shortest decimal form that reads back as the same double.
    o.insert(o.end(), {"--tolerance", nlohmann::json(j["tolerance"].get<double>()).dump()});
  }
  if (j.contains("max_volume_change")) {
    const json& m = j["max_volume_change"];
    if (!m.is_number() || m.get<double>() < 0 || m.get<double>() > 0.01) {
      fail(file, index, "\"max_volume_change\" must be a number in [0, 0.01]");
    }
    o.insert(o.end(), {"--max-volume-change", nlohmann::json(m.get<double>()).dump()});
  }
  if (j.contains("resolve")) {
    const std::string r = get_string(j, "resolve", file, index);
    if (r != "none" && r != "priority" && r != "split") {
      fail(file, index, "\"resolve\" must be none, priority or split");
    }
    o.insert(o.end(), {"--resolve", r});
  }
  if (j.contains("priority_order")) {
    // Checked here as the command line checks it, so the job file is refused
    // before any job runs (the child used to refuse it, a failed job).
    const std::string order = get_string(j, "priority_order", file, index);
    for (const std::string& x : split_commas(order)) {
      if (x.empty()) fail(file, index, "\"priority_order\" has an empty name substring: '" + order + "'");
    }
    o.insert(o.end(), {"--priority-order", order});
  }
  if (get_bool(j, "split_shells", file, index)) o.emplace_back("--split-shells");
  if (get_bool(j, "split_groups", file, index)) o.emplace_back("--split-groups");
  if (get_bool(j, "no_self_check", file, index)) o.emplace_back("--no-self-check");
  if (get_bool(j, "keep_unusable", file, index)) o.emplace_back("--keep-unusable");
  if (get_bool(j, "no_verify", file, index)) o.emplace_back("--no-verify");
  if (get_bool(j, "self_intersections", file, index)) o.emplace_back("--self-intersections");
  return job;
}

uint64_t file_bytes(const std::string& path) {
  std::error_code ec;
  const uint64_t n = fs::file_size(path, ec);
  return ec ? 0 : n;
}

// The modification stamp of a file (file_clock ticks; 0 when unreadable).
int64_t file_stamp(const std::string& path) {
  std::error_code ec;
  const auto t = fs::last_write_time(path, ec);
  return ec ? 0 : static_cast<int64_t>(t.time_since_epoch().count());
}

// The file's inode number (0 when unreadable): every output is written to a
// new file renamed into place, so a rewrite changes it even where the file
// system keeps times to the second and the size stays.
uint64_t file_inode(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<uint64_t>(st.st_ino) : 0;
}

// The tow_* files in the job's export folder, sorted.
std::vector<std::string> export_files(const BatchJob& job) {
  std::vector<std::string> exported;
  if (job.export_dir.empty()) return exported;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(job.export_dir, ec)) {
    if (e.is_regular_file() && e.path().filename().string().rfind("tow_", 0) == 0) exported.push_back(e.path().string());
  }
  std::sort(exported.begin(), exported.end());
  return exported;
}

// The files the job writes but its exports.
std::vector<std::string> fixed_products(const BatchJob& job) {
  std::vector<std::string> files;
  std::error_code ec;
  if (!job.output.empty()) {
    files.push_back(job.output);
    const std::string xmf = fs::path(job.output).replace_extension(".xmf").string();
    if (fs::exists(xmf, ec)) files.push_back(xmf);
  }
  if (!job.json.empty()) files.push_back(job.json);
  if (!job.gmsh.empty()) {
    files.insert(files.end(), {job.gmsh, io::gmsh_geo_path_for(job.gmsh), io::gmsh_ties_path_for(job.gmsh)});
  }
  return files;
}

json options_of(const BatchJob& job) {
  json args = json::array();
  args.push_back(job.command);
  for (const std::string& in : job.inputs) args.push_back(in);
  for (const std::string& o : job.options) args.push_back(o);
  return args;
}

}  // namespace

std::vector<BatchJob> read_job_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open the job file", {.file = path});
  json doc;
  try {
    doc = parse_bounded(in);
  } catch (const json::exception& e) {
    throw Error(std::string("the job file is not valid JSON: ") + e.what(), {.file = path});
  }
  json defaults = json::object();
  json list;
  if (doc.is_array()) {
    list = doc;
  } else if (doc.is_object() && doc.contains("jobs") && doc["jobs"].is_array()) {
    for (const auto& [key, value] : doc.items()) {
      if (key != "jobs" && key != "defaults") fail(path, -1, "unknown top-level key \"" + key + "\"");
    }
    list = doc["jobs"];
    if (doc.contains("defaults")) defaults = doc["defaults"];
    if (!defaults.is_object()) fail(path, -1, "\"defaults\" must be an object");
    for (const char* k : {"name", "inputs", "output", "json", "export_dir", "gmsh"}) {
      if (defaults.contains(k)) fail(path, -1, std::string("\"") + k + "\" cannot be a default");
    }
  } else {
    fail(path, -1, "expected an array of jobs or an object with \"jobs\"");
  }
  if (list.empty()) fail(path, -1, "the job file lists no job");

  // Absolute, so the completion records do not depend on the working folder.
  const fs::path base = fs::absolute(fs::path(path)).lexically_normal().parent_path();
  std::vector<BatchJob> jobs;
  std::map<std::string, int> written;  // path -> the job writing it
  std::map<std::string, int> exports;  // export folder -> the job writing into it
  for (size_t i = 0; i < list.size(); ++i) {
    json j = defaults;
    if (list[i].is_object()) {
      for (const auto& [key, value] : list[i].items()) j[key] = value;
    } else {
      j = list[i];
    }
    BatchJob job = parse_job(j, static_cast<int>(i), base, path);
    for (const std::string& out : planned_outputs(job)) {
      const auto [it, fresh] = written.emplace(output_key(out), job.index);  // (through links, as written)
      if (!fresh) {
        fail(path, job.index,
             "\"" + out + "\" is written " +
                 (it->second == job.index ? std::string("twice by this job (one product would overwrite another)")
                                          : "by job " + std::to_string(it->second) + " too"));
      }
    }
    if (!job.export_dir.empty()) {
      // Two jobs exporting into one folder write the same tow_<i> files
      // (at once with -j), and each one's record would list the other's.
      const auto [it, fresh] = exports.emplace(path_key(job.export_dir), job.index);
      if (!fresh) fail(path, job.index, "\"export_dir\" \"" + job.export_dir + "\" is job " + std::to_string(it->second) + "'s too");
    }
    jobs.push_back(std::move(job));
  }
  // Jobs reading the products of others run after them (with -j they ran at
  // once, and the reader met a missing or half-written file).
  for (BatchJob& job : jobs) {
    // Its inputs and, for a .vtm, .pvtp or .pvtu there already, the files
    // it names (which may be another job's exports, made or not yet).
    std::vector<std::string> named = job.inputs;
    for (const std::string& in : job.inputs) {
      std::error_code ec;
      if (!(io::is_multiblock(in) || io::is_parallel_vtk(in)) || !fs::is_regular_file(in, ec)) continue;
      try {
        for (std::string& f : io::is_multiblock(in) ? io::multiblock_files(in, false) : io::parallel_piece_files(in, false)) {
          named.push_back(std::move(f));
        }
      } catch (const Error&) {
        // a bad index file is the job's error, reported by it
      }
    }
    for (const std::string& in : named) {
      const std::string key = output_key(in);  // (a link to a product not made yet leads to it)
      std::vector<int> from;
      if (const auto w = written.find(key); w != written.end()) from.push_back(w->second);
      if (const auto e = exports.find(key); e != exports.end()) from.push_back(e->second);
      if (const auto e = exports.find(path_key(fs::path(in).parent_path().string())); e != exports.end()) {
        from.push_back(e->second);  // one exported file
      }
      // (A folder input reads the mesh files in it, .stl .obj .ply .off .vtk .vtp .vtu: of
      // the products only the exports, never the .h5, .xmf, json or Gmsh
      // files a job writes into the folder.)
      for (int i : from) {
        if (i == job.index) continue;  // (its own product: refused when the job runs)
        if (i > job.index) {
          fail(path, job.index,
               "input \"" + in + "\" is a product of job " + std::to_string(i) + " (" + jobs[i].name +
                   "), which comes after it: list that job first");
        }
        job.after.push_back(i);
      }
    }
    std::sort(job.after.begin(), job.after.end());
    job.after.erase(std::unique(job.after.begin(), job.after.end()), job.after.end());
  }
  return jobs;
}

std::vector<int> job_ranks(const std::vector<BatchJob>& jobs, int ranks) {
  // Union-find over `after`, each set led by its smallest index.
  std::vector<int> lead(jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i) lead[i] = static_cast<int>(i);
  auto find = [&](int x) {
    while (lead[x] != x) x = lead[x] = lead[lead[x]];
    return x;
  };
  for (const BatchJob& j : jobs) {
    for (int i : j.after) {
      const int a = find(i), b = find(j.index);
      if (a != b) lead[std::max(a, b)] = std::min(a, b);
    }
  }
  std::vector<int> rank(jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i) rank[i] = find(static_cast<int>(i)) % std::max(ranks, 1);
  return rank;
}

std::vector<std::string> job_arguments(const BatchJob& job, int threads, const std::vector<std::string>& globals) {
  std::vector<std::string> args = globals;
  if (threads > 0) args.insert(args.end(), {"--threads", std::to_string(threads)});
  args.push_back(job.command);
  args.insert(args.end(), job.inputs.begin(), job.inputs.end());
  args.insert(args.end(), job.options.begin(), job.options.end());
  return args;
}

std::string done_path(const BatchJob& job) { return (job.output.empty() ? job.json : job.output) + ".done"; }

std::vector<std::string> planned_outputs(const BatchJob& job) {
  std::vector<std::string> out;
  if (!job.output.empty()) out.insert(out.end(), {job.output, fs::path(job.output).replace_extension(".xmf").string()});
  if (!job.json.empty()) out.push_back(job.json);
  if (!job.output.empty()) out.push_back(done_path(job));
  if (!job.gmsh.empty()) {
    out.insert(out.end(), {job.gmsh, io::gmsh_geo_path_for(job.gmsh), io::gmsh_ties_path_for(job.gmsh)});
  }
  return out;
}

json hash_inputs(const BatchJob& job) {
  json files = json::array();
  for (const std::string& f : io::expand_inputs(job.inputs)) {
    const InputFile d = io::describe_input_file(f);
    files.push_back({{"path", d.path}, {"sha256", d.sha256}, {"bytes", d.bytes}});
  }
  return files;
}

ExportSnapshot snapshot_exports(const BatchJob& job) {
  ExportSnapshot s;
  for (const std::string& f : export_files(job)) s[f] = {file_bytes(f), file_stamp(f), file_inode(f)};
  return s;
}

json completion_record(const BatchJob& job, const json& inputs, int exit_code, const ExportSnapshot& before,
                       std::vector<std::string>* stale) {
  json made = json::array();
  auto add = [&](const std::string& f) {
    made.push_back({{"path", f}, {"bytes", file_bytes(f)}, {"stamp", file_stamp(f)}, {"inode", file_inode(f)}});
  };
  for (const std::string& f : fixed_products(job)) add(f);
  for (const std::string& f : export_files(job)) {
    // A file the run left as it found it is not its product (a tow of an
    // earlier run with more tows, or another program's file).
    const auto was = before.find(f);
    if (was != before.end() && was->second == ExportState{file_bytes(f), file_stamp(f), file_inode(f)}) {
      if (stale) stale->push_back(f);
      continue;
    }
    add(f);
  }
  return {{"tool_version", RVE_VERSION}, {"options", options_of(job)}, {"inputs", inputs},
          {"products", made},            {"exit_code", exit_code}};
}

bool is_complete(const BatchJob& job, const json& inputs, int* exit_code) {
  std::ifstream in(done_path(job), std::ios::binary);
  if (!in) return false;
  json rec;
  try {
    rec = parse_bounded(in);
    if (rec.value("tool_version", "") != RVE_VERSION) return false;
    if (rec.value("options", json()) != options_of(job)) return false;
    if (rec.value("inputs", json()) != inputs) return false;
    const json& made = rec.at("products");
    if (!made.is_array() || made.empty()) return false;
    // The fixed products first, as the record lists them; then the exports
    // the run wrote (files added to the folder since are none of its).
    const std::vector<std::string> expected = fixed_products(job);
    if (made.size() < expected.size()) return false;
    for (size_t i = 0; i < made.size(); ++i) {
      const std::string p = made[i].at("path").get<std::string>();
      // (An export: a file of the export folder, whichever way the job file
      // spells it, "tows" or "tows/".)
      if (i < expected.size() ? p != expected[i]
                              : job.export_dir.empty() ||
                                    path_key(fs::path(p).parent_path().string()) != path_key(job.export_dir)) {
        return false;
      }
      // Size, modification stamp and inode: a product rewritten (the same
      // size) is changed too (until 0.4.15 only sizes were compared).
      if (!fs::is_regular_file(p) || file_bytes(p) != made[i].at("bytes").get<uint64_t>() ||
          file_stamp(p) != made[i].at("stamp").get<int64_t>() || file_inode(p) != made[i].at("inode").get<uint64_t>()) {
        return false;
      }
    }
    *exit_code = rec.at("exit_code").get<int>();
  } catch (const json::exception&) {
    return false;  // a damaged record: run the job again
  }
  return true;
}

}  // namespace rve::cli
