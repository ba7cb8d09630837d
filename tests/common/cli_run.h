// Running the rverepair binary from tests (path in the RVE_CLI definition of
// every test program) and reading what it wrote.
#pragma once

#include "io_test_util.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace rve::test {

struct CliResult {
  int rc = -1;      // exit status; -1 when the program did not exit normally
  std::string out;  // stdout
  std::string err;  // stderr
};

// `s` quoted for /bin/sh.
std::string shell_quoted(const std::string& s);

// Runs `cli` with `args` (each quoted), stdin from /dev/null, stdout and
// stderr captured through files in `dir`.
CliResult run_program(const std::string& cli, const TempDir& dir, const std::vector<std::string>& args);

// The JSON document in `path` (a gtest failure, and an exception from the
// parser, when it cannot be read).
nlohmann::json read_json_file(const std::string& path);

// The raw TexGen files of one set in tests/data: yarn_0.stl ... yarn_<tows-1>.stl.
std::vector<std::string> texgen_files(const std::string& set, int tows, bool clipped = false);

}  // namespace rve::test
