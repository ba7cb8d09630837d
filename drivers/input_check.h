// The validation `detect` and `repair` run on their inputs before any work:
// every tow through core/validate.h (the verdict `rverepair check` gives), a
// warning for each unusable one naming the tow and the first offending
// element, and the refusals the detection takes (parallel::DetectOptions::
// refuse): an unusable tow is left out of detection and repair and written
// unchanged, and the command exits with code 3 (findings). Unless
// `keep_unusable`: the tows are then processed as they are (the warnings and
// the exit code stay). Tows with broken data (indices out of range,
// coordinates not finite or beyond the float range; the readers refuse
// them) are not refused here: the detection raises its input error on them,
// as before.
#pragma once

#include "core/rve.h"

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace rve::cli {

class Findings;  // drivers/cli_common.h

struct InputCheck {
  std::vector<std::string> refuse;  // #tows: why tow t is left out ("" kept); DetectOptions::refuse
  std::vector<bool> closed;         // #tows: no boundary edge (DetectOptions::tow_closed)
  std::vector<int32_t> shells;      // #tows: shells of a tow with no unused vertex, else 0 (DetectOptions::tow_shells)
  int64_t unusable = 0;             // tows `check` calls unusable
  int64_t refused = 0;              // of them, left out (refuse non-empty)
  int64_t copies = 0;               // usable tows with the same triangles as an earlier one (left out)
  nlohmann::json tows = nlohmann::json::array();  // per unusable tow: index, name, refused, reasons
  nlohmann::json copy_list = nlohmann::json::array();  // per copy: index, name, copy_of, copy_of_name
  double seconds = 0;
};

// Validates every tow (in parallel, on the current TBB arena) and, with
// `log`, logs one warning per unusable tow. A usable tow whose triangles are
// exactly those of an earlier usable one (core/validate.h same_surface: the
// same coordinates, in any numbering and order; one file exported twice, or
// under two names) is a copy: refused whatever `keep_unusable` says (the two
// would lie on each other, and no repair of that means anything), with a
// warning naming both.
// `fate`: what the warning says becomes of a refused tow ("left out").
InputCheck check_inputs(const Rve& rve, bool keep_unusable, bool log = true, const char* fate = "left out");

// The copies among `tows` (InputCheck above): (copy, original) for each
// tow with usable[t] whose triangles are exactly those of an earlier usable
// one (the first of each group kept), ascending by copy.
std::vector<std::array<size_t, 2>> find_copies(const std::vector<Tow>& tows, const std::vector<char>& usable);

// A copy found by find_copies: its report entry {index, name, copy_of,
// copy_of_name}, and with `log` its warning, naming both tows (`fate`, when
// not empty, says what becomes of the copy).
nlohmann::json report_copy(const std::vector<Tow>& tows, size_t copy, size_t original, const char* fate, bool log);

// The findings of the input validation, in the order of the last warning:
// inputs given twice, unusable tows refused ("unusable tow (FATE)"), copies
// ("tow copying another (FATE)"), unusable tows kept ("unusable tow
// (KEPT_ONE)" / "unusable tows (KEPT_MANY)").
void add_input_findings(Findings& f, int64_t repeated, const InputCheck& c, const std::string& fate,
                        const std::string& kept_one, const std::string& kept_many);

// Files named more than once among `files` (io::expand_inputs of the
// command line; the same file by its canonical path): one warning each;
// returns how many such repeats there are (a finding: the tows would lie on
// each other).
int64_t warn_repeated_inputs(const std::vector<std::string>& files, bool log = true);

// The report's entry: {"unusable_tows": count, "tows": [...], "copied_tows":
// count, "copies": [...]}.
nlohmann::json input_check_json(const InputCheck& c);

}  // namespace rve::cli
