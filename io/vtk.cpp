// Legacy VTK (".vtk", ParaView's and VTK's simple format: "# vtk DataFile
// Version x.y", a title line, ASCII or BINARY, then the dataset). Read:
// DATASET POLYDATA (POLYGONS as fans, TRIANGLE_STRIPS; VERTICES and LINES
// skipped) and DATASET UNSTRUCTURED_GRID (CELLS and CELL_TYPES: triangles,
// strips, polygons, pixels and quads; vertices, poly-vertices, lines and
// poly-lines skipped; a volume or higher-order cell is refused, naming it),
// both in the classic cell layout ("n size", then per cell a count and its
// indices) and in the layout of version 5.1 (OFFSETS and CONNECTIVITY
// arrays). POINTS of any numeric type. FIELD data (numeric and string
// arrays) and METADATA blocks are skipped; reading ends at POINT_DATA or
// CELL_DATA (attributes). Binary data are big endian, as the format says. Written: BINARY POLYDATA, POINTS as
// double (exact round trip), POLYGONS of 3 indices, version 3.0 (every VTK
// and ParaView reads it).
#include "io/mesh_codecs.h"
#include "io/vtk_cells.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <optional>
#include <span>
#include <string>
#include <type_traits>

namespace rve::io::detail {

namespace {

enum class VtkType : uint8_t { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kInt64, kUint64, kFloat32, kFloat64 };

std::optional<VtkType> vtk_type(std::string_view s) {
  std::string t(s);
  for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (t == "char" || t == "vtktypeint8" || t == "bit") return t == "bit" ? std::nullopt : std::optional(VtkType::kInt8);
  if (t == "unsigned_char" || t == "vtktypeuint8") return VtkType::kUint8;
  if (t == "short" || t == "vtktypeint16") return VtkType::kInt16;
  if (t == "unsigned_short" || t == "vtktypeuint16") return VtkType::kUint16;
  if (t == "int" || t == "vtktypeint32") return VtkType::kInt32;
  if (t == "unsigned_int" || t == "vtktypeuint32") return VtkType::kUint32;
  if (t == "long" || t == "vtktypeint64" || t == "vtkidtype") return VtkType::kInt64;
  if (t == "unsigned_long" || t == "vtktypeuint64") return VtkType::kUint64;
  if (t == "float" || t == "vtktypefloat32") return VtkType::kFloat32;
  if (t == "double" || t == "vtktypefloat64") return VtkType::kFloat64;
  return std::nullopt;
}

size_t type_size(VtkType t) {
  switch (t) {
    case VtkType::kInt8:
    case VtkType::kUint8: return 1;
    case VtkType::kInt16:
    case VtkType::kUint16: return 2;
    case VtkType::kInt32:
    case VtkType::kUint32:
    case VtkType::kFloat32: return 4;
    case VtkType::kInt64:
    case VtkType::kUint64:
    case VtkType::kFloat64: return 8;
  }
  return 1;
}

bool is_integer(VtkType t) { return t != VtkType::kFloat32 && t != VtkType::kFloat64; }

std::string upper(std::string_view s) {
  std::string u(s);
  for (char& c : u) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return u;
}

class VtkParser {
 public:
  VtkParser(std::string_view b, const Source& src) : b_(b), src_(src) {}

  ParsedMesh parse() {
    header();
    bool have_points = false, have_cells = false;
    int64_t types_expected = -1;  // UNSTRUCTURED_GRID: CELLS' count, for CELL_TYPES (-1: none due)
    std::string_view line;
    while (content_line(line)) {
      std::string_view rest = line;
      const std::string key = upper(next_token(rest));
      section_line_ = line_;
      section_offset_ = static_cast<int64_t>(pos_);
      if (key == "POINTS") {
        if (have_points) bad("a second POINTS section");
        points(rest);
        have_points = true;
      } else if (polydata_ && (key == "POLYGONS" || key == "TRIANGLE_STRIPS" || key == "VERTICES" || key == "LINES")) {
        if (!have_points) bad(key + " before POINTS");
        const Cells c = cells(key, rest);
        const int kind = key == "POLYGONS" ? 7 : key == "TRIANGLE_STRIPS" ? 6 : 0;
        const auto n = static_cast<int64_t>(c.offsets.size()) - 1;
        if (kind == 0) skipped_ += n;
        at_section_ = true;
        for (int64_t i = 0; kind != 0 && i < n; ++i) add_cell(kind, c, i, key == "POLYGONS" ? "polygon" : "triangle strip");
        at_section_ = false;
        have_cells = true;
      } else if (!polydata_ && key == "CELLS") {
        if (!have_points) bad("CELLS before POINTS");
        if (have_cells) bad("a second CELLS section");
        grid_cells_ = cells(key, rest);
        types_expected = static_cast<int64_t>(grid_cells_.offsets.size()) - 1;
        have_cells = true;
      } else if (!polydata_ && key == "CELL_TYPES") {
        if (types_expected < 0) bad(have_cells ? "a second CELL_TYPES section" : "CELL_TYPES before CELLS");
        cell_types(rest, types_expected);
        types_expected = -1;
      } else if (key == "FIELD") {
        field(rest);
      } else if (key == "METADATA") {
        metadata();
      } else if (key == "POINT_DATA" || key == "CELL_DATA") {
        break;  // attributes: not needed
      } else {
        bad("unexpected keyword " + quote(key) + " in a " + std::string(polydata_ ? "POLYDATA" : "UNSTRUCTURED_GRID") +
            " dataset");
      }
    }
    if (!have_points) bad("no POINTS section");
    if (types_expected >= 0) bad("CELLS without CELL_TYPES");
    if (m_.triangles.empty()) {
      bad(std::string("no triangles (") +
          (skipped_ > 0 ? std::to_string(skipped_) + " vertex or line cells only" : "no surface cells") + ")");
    }
    return std::move(m_);
  }

 private:
  // Index arrays of one cell section: cell i is ids[offsets[i] .. offsets[i + 1]).
  struct Cells {
    std::vector<int64_t> offsets;  // #cells + 1
    std::vector<int64_t> ids;
    int64_t first_line = 0;  // where its data start (ASCII; for messages)
  };

  [[noreturn]] void bad(const std::string& why, const char* kind = nullptr, int64_t element = -1) {
    ErrorContext w;
    // (Past binary data lines mean little: the byte offset.)
    if (binary_ && data_seen_) {
      w.offset = static_cast<int64_t>(pos_);
    } else {
      w.line = in_data_ ? line_ + 1 : line_;  // a token on the current line, or the last line read
    }
    if (at_section_) {  // (the section's keyword line, or in a binary file where its data start)
      if (binary_ && data_seen_) {
        w.offset = section_offset_;
      } else {
        w.line = section_line_;
      }
    }
    if (kind != nullptr) {
      w.element = element;
      w.element_kind = kind;
    }
    fail(src_, why, std::move(w));
  }

  // The next text line (without '\r'), advancing past it (line_ counts the
  // newlines before pos_: the number of the line just read); false at the end.
  bool text_line(std::string_view& out) {
    if (pos_ >= b_.size()) return false;
    const size_t nl = b_.find('\n', pos_);
    const size_t end = nl == std::string_view::npos ? b_.size() : nl;
    out = b_.substr(pos_, end - pos_);
    if (!out.empty() && out.back() == '\r') out.remove_suffix(1);
    pos_ = nl == std::string_view::npos ? b_.size() : nl + 1;
    ++line_;
    return true;
  }
  bool content_line(std::string_view& out) {
    while (text_line(out)) {
      out = trim(out);
      if (!out.empty()) return true;
    }
    return false;
  }
  // The same, past METADATA blocks (VTK 9 writes one after an array that
  // has information or component names: FIELD arrays, OFFSETS too).
  bool data_line(std::string_view& out) {
    while (content_line(out)) {
      if (upper(out) != "METADATA") return true;
      metadata();
    }
    return false;
  }

  void header() {
    std::string_view l;
    line_ = 0;
    if (!text_line(l) || upper(trim(l)).rfind("# VTK DATAFILE VERSION", 0) != 0) {
      bad("not a legacy VTK file (its first line must be '# vtk DataFile Version x.y')");
    }
    if (!text_line(l)) bad("unexpected end of file after the version line (a title line follows it)");
    std::string_view fmt;
    if (!content_line(fmt)) bad("unexpected end of file, expected ASCII or BINARY");
    const std::string f = upper(fmt);
    if (f != "ASCII" && f != "BINARY") bad("expected ASCII or BINARY, found " + quote(fmt));
    binary_ = f == "BINARY";
    std::string_view ds;
    if (!content_line(ds)) bad("unexpected end of file, expected DATASET");
    std::string_view rest = ds;
    if (upper(next_token(rest)) != "DATASET") bad("expected DATASET, found " + quote(ds));
    const std::string kind = upper(next_token(rest));
    if (kind == "POLYDATA") {
      polydata_ = true;
    } else if (kind == "UNSTRUCTURED_GRID") {
      polydata_ = false;
    } else {
      bad("dataset " + quote(kind) + " is not a surface mesh (POLYDATA or UNSTRUCTURED_GRID expected)");
    }
  }

  // The count on a keyword line, checked against what the bytes left can hold
  // (at least `min_bytes` each) before anything is allocated for it.
  int64_t count(std::string_view& rest, const std::string& what, double min_bytes) {
    const std::string_view tok = next_token(rest);
    uint64_t n = 0;
    if (!parse_uint64(tok, n)) bad("bad " + what + " count " + quote(tok));
    if (n > (uint64_t{1} << 48)) bad(what + " count " + std::to_string(n) + " is beyond what any file holds");
    const double left = static_cast<double>(b_.size() - std::min(b_.size(), pos_));
    if (static_cast<double>(n) * min_bytes > left + 1) {  // (+1: the last value needs no separator)
      bad(what + " count " + std::to_string(n) + " is more than the " + std::to_string(b_.size() - pos_) +
          " bytes left can hold");
    }
    return static_cast<int64_t>(n);
  }

  // Value i of `type` at p (big endian) as V: double (integers exactly up to
  // 2^53) or int64_t (exactly; an unsigned value past int64 is refused).
  template <class V>
  V load_value(const char* p, VtkType type, const char* kind, int64_t i) {
    switch (type) {
      case VtkType::kInt8: return static_cast<V>(load<int8_t>(p, true));
      case VtkType::kUint8: return static_cast<V>(load<uint8_t>(p, true));
      case VtkType::kInt16: return static_cast<V>(load<int16_t>(p, true));
      case VtkType::kUint16: return static_cast<V>(load<uint16_t>(p, true));
      case VtkType::kInt32: return static_cast<V>(load<int32_t>(p, true));
      case VtkType::kUint32: return static_cast<V>(load<uint32_t>(p, true));
      case VtkType::kInt64: return static_cast<V>(load<int64_t>(p, true));
      case VtkType::kUint64: {
        const uint64_t u = load<uint64_t>(p, true);
        if (std::is_integral_v<V> && u > static_cast<uint64_t>(INT64_MAX)) {
          bad("value " + std::to_string(u) + " beyond any index", kind, i);
        }
        return static_cast<V>(u);
      }
      case VtkType::kFloat32: return static_cast<V>(load<float>(p, true));  // (V = double: integers() refuses floats)
      case VtkType::kFloat64: return static_cast<V>(load<double>(p, true));
    }
    return V{};
  }

  // n values of `type` (ASCII tokens, or big-endian binary), each passed to
  // `take(i, value)` as V (load_value).
  template <class V, class F>
  void values(int64_t n, VtkType type, const char* kind, F&& take) {
    in_data_ = true;
    if (binary_) {
      data_seen_ = true;
      const size_t sz = type_size(type);
      if (static_cast<unsigned __int128>(n) * sz > b_.size() - pos_) {
        bad("the file ends inside binary data (" + std::to_string(n) + " values of " + std::to_string(sz) +
            " bytes expected)");
      }
      for (int64_t i = 0; i < n; ++i, pos_ += sz) take(i, load_value<V>(b_.data() + pos_, type, kind, i));
      skip_block_newline();
    } else {
      for (int64_t i = 0; i < n; ++i) {
        const std::string_view tok = ascii_token();
        if (tok.empty()) bad("unexpected end of file (" + std::to_string(n) + " values expected)", kind, i);
        if (is_integer(type)) {
          int64_t x = 0;
          if (!parse_int64(tok, x)) bad("bad integer " + quote(tok), kind, i);
          take(i, static_cast<V>(x));
        } else {
          double x = 0;
          if (!parse_double(tok, x)) bad("bad number " + quote(tok), kind, i);
          take(i, static_cast<V>(x));
        }
      }
      // The rest of the line holds nothing more (none read: pos_ is at the
      // next line already).
      while (n > 0 && pos_ < b_.size() && is_space(b_[pos_])) ++pos_;
      if (n > 0 && pos_ < b_.size() && b_[pos_] != '\n') {
        const size_t nl = b_.find('\n', pos_);
        bad("unexpected data after the " + std::to_string(n) + " values the section gives: " +
            quote(trim(b_.substr(pos_, nl == std::string_view::npos ? b_.size() - pos_ : nl - pos_))));
      }
    }
    in_data_ = false;
  }

  // Next ASCII token, across lines (counting them).
  std::string_view ascii_token() {
    while (pos_ < b_.size() && (is_space(b_[pos_]) || b_[pos_] == '\n')) {
      if (b_[pos_] == '\n') ++line_;
      ++pos_;
    }
    const size_t start = pos_;
    while (pos_ < b_.size() && !is_space(b_[pos_]) && b_[pos_] != '\n') ++pos_;
    return b_.substr(start, pos_ - start);
  }

  void points(std::string_view rest) {
    const int64_t n = count(rest, "POINTS", binary_ ? 3.0 : 6.0);
    if (n > kMaxVertices) bad("POINTS count " + std::to_string(n) + " is more than a tow can index (2^31-1)");
    const std::string_view tname = next_token(rest);
    const std::optional<VtkType> t = vtk_type(tname);
    if (!t) bad("unsupported POINTS data type " + quote(tname));
    m_.vertices.resize(static_cast<size_t>(n));
    double* out = m_.vertices.empty() ? nullptr : m_.vertices[0].data();
    values<double>(3 * n, *t, "vertex", [&](int64_t i, double v) {
      if (!std::isfinite(v)) bad("non-finite coordinate", "vertex", i / 3);
      out[(i / 3) * 3 + i % 3] = v;  // (Vec3 is 3 contiguous doubles)
    });
    static_assert(sizeof(Vec3) == 3 * sizeof(double));
  }

  // An index array's values (cell counts, indices, offsets), exactly.
  std::vector<int64_t> integers(int64_t n, VtkType t, const char* kind) {
    if (!is_integer(t)) bad("cell data of a floating-point type");
    std::vector<int64_t> v(static_cast<size_t>(n));
    values<int64_t>(n, t, kind, [&](int64_t i, int64_t x) { v[static_cast<size_t>(i)] = x; });
    return v;
  }

  // A cell section: "KEY n size" then the classic layout, or (version 5.1)
  // "KEY n_offsets n_connectivity", then OFFSETS and CONNECTIVITY arrays.
  Cells cells(const std::string& key, std::string_view rest) {
    Cells c;
    // (Binary values of 5.1's OFFSETS and CONNECTIVITY may take 1 byte each.)
    const int64_t n = count(rest, key, binary_ ? 1.0 : 2.0);
    const int64_t size = count(rest, key + " size", binary_ ? 1.0 : 2.0);
    // Version 5.1: the next line is "OFFSETS type".
    size_t save = pos_;
    const int64_t save_line = line_;
    std::string_view probe;
    const bool modern = content_line(probe) && upper(probe).rfind("OFFSETS", 0) == 0;
    c.first_line = line_;
    if (modern) {
      // The type on an OFFSETS or CONNECTIVITY line ("OFFSETS vtktypeint64").
      auto type_of = [&](std::string_view line, const char* keyword) {
        next_token(line);
        const std::string_view name = next_token(line);
        const std::optional<VtkType> t = vtk_type(name);
        if (!t) bad(std::string("unsupported ") + keyword + " type " + quote(name));
        return *t;
      };
      c.offsets = integers(n, type_of(probe, "OFFSETS"), "offset");
      std::string_view l;
      if (!data_line(l) || upper(l).rfind("CONNECTIVITY", 0) != 0) bad("expected CONNECTIVITY after OFFSETS");
      c.ids = integers(size, type_of(l, "CONNECTIVITY"), "index");
      if (c.offsets.empty()) bad(key + ": no offsets (at least one, 0, is written)");
      if (c.offsets.front() != 0 || c.offsets.back() != size) {
        bad(key + ": offsets must run from 0 to the connectivity's size " + std::to_string(size));
      }
      for (size_t i = 1; i < c.offsets.size(); ++i) {
        if (c.offsets[i] < c.offsets[i - 1]) bad(key + ": offsets decrease", "cell", static_cast<int64_t>(i - 1));
      }
    } else {
      pos_ = save, line_ = save_line;
      const std::vector<int64_t> raw = integers(size, binary_ ? VtkType::kInt32 : VtkType::kInt64, "index");
      at_section_ = true;
      c.offsets.reserve(static_cast<size_t>(n) + 1);
      c.offsets.push_back(0);
      size_t at = 0;
      for (int64_t i = 0; i < n; ++i) {
        if (at >= raw.size()) bad(key + ": the size " + std::to_string(size) + " ends inside the cells", "cell", i);
        const int64_t k = raw[at++];
        if (k < 0 || static_cast<uint64_t>(k) > raw.size() - at) {
          bad(key + ": a cell of " + std::to_string(k) + " points does not fit in the size given", "cell", i);
        }
        for (int64_t j = 0; j < k; ++j) c.ids.push_back(raw[at++]);
        c.offsets.push_back(static_cast<int64_t>(c.ids.size()));
      }
      if (at != raw.size()) bad(key + ": the size " + std::to_string(size) + " does not match its cells");
    }
    const auto nv = static_cast<int64_t>(m_.vertices.size());
    at_section_ = true;  // (what follows is about the section's cells: its keyword's line names them)
    for (size_t i = 0; i + 1 < c.offsets.size(); ++i) {
      for (int64_t j = c.offsets[i]; j < c.offsets[i + 1]; ++j) {
        const int64_t v = c.ids[static_cast<size_t>(j)];
        if (v < 0 || v >= nv) {
          bad(key + ": point index " + std::to_string(v) + " out of range (" + std::to_string(nv) + " points)", "cell",
              static_cast<int64_t>(i));
        }
      }
    }
    at_section_ = false;
    return c;
  }

  // Cell i of `c` as triangles, by VTK cell type (io/vtk_cells.h).
  void add_cell(int type, const Cells& c, int64_t i, const char* what) {
    const auto b = static_cast<size_t>(c.offsets[static_cast<size_t>(i)]);
    const auto k = static_cast<size_t>(c.offsets[static_cast<size_t>(i) + 1]) - b;
    const VtkCell r = vtk_cell_triangles(type, std::span<const int64_t>(c.ids).subspan(b, k), m_.triangles);
    if (r == VtkCell::kSkipped) ++skipped_;
    if (r == VtkCell::kBadCount || r == VtkCell::kUnsupported) bad(vtk_cell_message(type, k, r, what), "cell", i);
  }

  void cell_types(std::string_view rest, int64_t expected) {
    const int64_t n = count(rest, "CELL_TYPES", binary_ ? 4.0 : 2.0);
    if (n != expected) {
      bad("CELL_TYPES lists " + std::to_string(n) + " cells, CELLS " + std::to_string(expected));
    }
    const std::vector<int64_t> types = integers(n, binary_ ? VtkType::kInt32 : VtkType::kInt64, "cell");
    at_section_ = true;
    for (int64_t i = 0; i < n; ++i) {
      const int64_t type = types[static_cast<size_t>(i)];
      if (type < 0 || type > 255) bad("cell type " + std::to_string(type) + " (VTK's are 0 to 255)", "cell", i);
      add_cell(static_cast<int>(type), grid_cells_, i, vtk_cell_type_name(type) ? vtk_cell_type_name(type) : "cell");
    }
    at_section_ = false;
  }

  // "FIELD name n": n arrays "name components tuples type" with their data.
  void field(std::string_view rest) {
    next_token(rest);  // its name
    const int64_t arrays = count(rest, "FIELD array", 8.0);
    for (int64_t a = 0; a < arrays; ++a) {
      std::string_view l;
      if (!data_line(l)) bad("unexpected end of file inside FIELD data");
      std::string_view r = l;
      next_token(r);  // the array's name
      const int64_t comps = count(r, "FIELD components", 0.0);
      const int64_t tuples = count(r, "FIELD tuples", 0.0);
      const std::string_view tname = next_token(r);
      const unsigned __int128 n = static_cast<unsigned __int128>(comps) * static_cast<unsigned __int128>(tuples);
      const std::string tu = upper(tname);
      if (tu == "STRING" || tu == "UTF8_STRING") {
        skip_strings(n);
        continue;
      }
      const std::optional<VtkType> t = vtk_type(tname);
      if (!t) bad("FIELD array of unsupported type " + quote(tname) + " (not skipped: its size is unknown)");
      if (n * (binary_ ? type_size(*t) : 2) > b_.size() - pos_ + 1) bad("FIELD array larger than the file");
      values<double>(static_cast<int64_t>(n), *t, "value", [](int64_t, double) {});
    }
  }

  // The n strings of a string array, skipped as VTK writes them
  // (vtkDataWriter::WriteArray): in ASCII one a line (encoded, so an empty
  // line is an empty string); in binary each after its length, big endian,
  // whose first byte's top two bits give its size (11: that byte's other 6
  // bits, 10: 2 bytes' 14, 01: 4 bytes' 30, 00: 8 bytes), then a newline
  // after the last.
  void skip_strings(unsigned __int128 n) {
    if (n > b_.size() - std::min(b_.size(), pos_) + 1) bad("FIELD string array larger than the file");  // (a byte each)
    for (unsigned __int128 i = 0; i < n; ++i) {
      if (!binary_) {
        std::string_view l;
        if (!text_line(l)) bad("unexpected end of file inside a FIELD string array");
        continue;
      }
      if (pos_ >= b_.size()) bad("the file ends inside a FIELD string array");
      const int tag = static_cast<uint8_t>(b_[pos_]) >> 6;
      const size_t width = tag == 3 ? 1 : tag == 2 ? 2 : tag == 1 ? 4 : 8;
      if (b_.size() - pos_ < width) bad("the file ends inside a FIELD string's length");
      const char* p = b_.data() + pos_;
      const uint64_t len = width == 1   ? load<uint8_t>(p, true) & 0x3Fu
                           : width == 2 ? load<uint16_t>(p, true) & 0x3FFFu
                           : width == 4 ? load<uint32_t>(p, true) & 0x3FFFFFFFu
                                        : load<uint64_t>(p, true);
      pos_ += width;
      if (len > b_.size() - pos_) bad("a FIELD string of " + std::to_string(len) + " bytes runs past the file's end");
      pos_ += len;
    }
    if (binary_) skip_block_newline();
  }

  // The newline VTK writes after a binary block.
  void skip_block_newline() {
    if (pos_ < b_.size() && b_[pos_] == '\r') ++pos_;
    if (pos_ < b_.size() && b_[pos_] == '\n') ++pos_, ++line_;
  }

  // "METADATA", then lines up to an empty one.
  void metadata() {
    std::string_view l;
    while (text_line(l) && !trim(l).empty()) {
    }
  }

  std::string_view b_;
  const Source& src_;
  size_t pos_ = 0;
  int64_t line_ = 0;  // of the last text line read
  bool binary_ = false, polydata_ = true, in_data_ = false, data_seen_ = false;
  // Errors about a section's cells, once read, name its keyword's line.
  bool at_section_ = false;
  int64_t section_line_ = 0, section_offset_ = 0;
  Cells grid_cells_;
  int64_t skipped_ = 0;  // vertex and line cells
  ParsedMesh m_;
};

}  // namespace

ParsedMesh parse_vtk(std::string_view bytes, const Source& src) {
  if (bytes.empty()) fail(src, "empty file");
  return VtkParser(bytes, src).parse();
}

std::string encode_vtk(const Tow& tow) {
  std::string title = "rverepair tow " + tow.name;
  for (char& c : title) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  if (title.size() > 255) title.resize(255);
  std::string out = "# vtk DataFile Version 3.0\n" + title + "\nBINARY\nDATASET POLYDATA\nPOINTS " +
                    std::to_string(tow.vertices.size()) + " double\n";
  out.reserve(out.size() + tow.vertices.size() * 24 + tow.triangles.size() * 16 + 64);
  auto be = [&](auto v) {
    if constexpr (std::endian::native == std::endian::little) v = byte_swap(v);
    char b[sizeof(v)];
    std::memcpy(b, &v, sizeof(v));
    out.append(b, sizeof(v));
  };
  for (const Vec3& p : tow.vertices) {
    for (int k = 0; k < 3; ++k) be(p[k]);
  }
  out += "\nPOLYGONS " + std::to_string(tow.triangles.size()) + " " + std::to_string(4 * tow.triangles.size()) + "\n";
  for (const Tri& t : tow.triangles) {
    be(int32_t{3});
    for (int k = 0; k < 3; ++k) be(static_cast<int32_t>(t[k]));
  }
  out += "\n";
  return out;
}

}  // namespace rve::io::detail
