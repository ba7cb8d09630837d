#include "cli_run.h"

#include "test_common.h"

#include <cstdlib>
#include <fstream>

#include <sys/wait.h>

namespace rve::test {

std::string shell_quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

CliResult run_program(const std::string& cli, const TempDir& dir, const std::vector<std::string>& args) {
  std::string cmd = shell_quoted(cli);
  for (const std::string& a : args) cmd += " " + shell_quoted(a);
  const std::string out = dir.file("stdout.txt"), err = dir.file("stderr.txt");
  cmd += " >" + shell_quoted(out) + " 2>" + shell_quoted(err) + " </dev/null";
  const int status = std::system(cmd.c_str());
  CliResult r;
  if (status != -1 && WIFEXITED(status)) r.rc = WEXITSTATUS(status);
  r.out = read_bytes(out);
  r.err = read_bytes(err);
  return r;
}

nlohmann::json read_json_file(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return nlohmann::json::parse(in);
}

std::vector<std::string> texgen_files(const std::string& set, int tows, bool clipped) {
  std::vector<std::string> files;
  for (int i = 0; i < tows; ++i) {
    files.push_back(
        data_path("texgen/" + set + (clipped ? "/clipped" : "") + "/yarn_" + std::to_string(i) + ".stl"));
  }
  return files;
}

}  // namespace rve::test
