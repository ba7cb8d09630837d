// The option number checks of drivers/commands.h.
#include "drivers/commands.h"

#include "io/gmsh.h"
#include "io/mesh_codecs.h"
#include "io/xdmf.h"

#include <cmath>
#include <limits>
#include <string>

namespace rve::cli {
namespace {

// The shortest form of x that reads back ("0.5", "1e-09", "inf").
std::string short_form(double x) {
  std::string s;
  io::detail::append_shortest(s, x);
  return s;
}

// A validator refusing what is not a number, NaN, or a value `ok` refuses
// ("<value> is not <wanted>").
template <class Ok>
CLI::Validator number_check(std::string wanted, Ok ok) {
  return CLI::Validator(
      [wanted, ok](std::string& text) -> std::string {
        double x = 0;
        if (!CLI::detail::lexical_cast(text, x)) return "'" + text + "' is not a number";
        if (std::isnan(x) || !ok(x)) return "'" + text + "' is not " + wanted;
        return {};
      },
      wanted);
}

}  // namespace

CLI::Validator number_in(double lo, double hi) {
  return number_check("a number in [" + short_form(lo) + ", " + short_form(hi) + "]",
                      [lo, hi](double x) { return lo <= x && x <= hi; });
}

CLI::Validator positive_number() {
  return number_check("a finite number > 0", [](double x) { return x > 0 && std::isfinite(x); });
}

CLI::Validator non_negative_number() {
  return number_check("a finite number >= 0", [](double x) { return x >= 0 && std::isfinite(x); });
}

CLI::Validator xdmf_named_file() {
  return CLI::Validator([](std::string& path) { return io::xdmf_name_problem(path); }, "FILE.h5");
}

CLI::Validator gmsh_file() {
  return CLI::Validator([](std::string& path) { return io::gmsh_path_problem(path); }, "FILE.msh");
}

}  // namespace rve::cli
