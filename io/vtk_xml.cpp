// VTK XML (".vtp" PolyData and ".vtu" UnstructuredGrid: what ParaView and
// VTK write by default). Read:
// - PolyData: Polys (polygons as fans) and Strips; Verts and Lines skipped;
// - UnstructuredGrid: Cells (connectivity, offsets, types) as the legacy
//   reader takes them (io/vtk_cells.h): triangles, strips, polygons, pixels
//   and quads; vertex and line cells skipped; a volume or higher-order cell
//   refused, naming it;
// - every Piece (their points numbered one after the other, a point of a
//   later piece at exactly an earlier piece's point joined to it: the seams
//   of one surface split into pieces); a file of more than one piece has a
//   group per piece with triangles, "<stem>.piece<k>" (ParsedMesh::group:
//   one tow each when groups are split); ghost cells (vtkGhostType's
//   DUPLICATECELL bit, another piece's cells) dropped;
// - DataArrays in each of the three formats: ascii; binary (base64 inline);
//   appended (the AppendedData block, raw or base64), with header_type UInt32
//   (the default, file version 0.1) or UInt64, either byte order, and the
//   three compressors VTK offers (vtkZLibDataCompressor, vtkLZ4DataCompressor,
//   vtkLZMADataCompressor: a block header, then the blocks, each compressed
//   on its own; LZMA's as xz streams).
//   Base64 is decoded group by group, so a header encoded apart from its
//   data (VTK pads each) and one encoded with it read the same;
// - parallel files (.pvtp PPolyData, .pvtu PUnstructuredGrid): the pieces of
//   the files their Pieces name (Source), in order, as the pieces of one
//   file (groups numbered across the files, seams joined); the files are
//   checked first (piece_files) and read with their own encodings. The
//   inputs list them after the parallel file (parallel_piece_files).
// PointData, FieldData and CellData but vtkGhostType are skipped. Refused with a message:
// other dataset types (ImageData, StructuredGrid, ...), a parallel file
// without its extension (or that extension on one file's dataset),
// polyhedron cells.
// Written (.vtp, .vtu): version 1.0, little endian, UInt64 headers, one
// Piece, Float64 points and Int64 connectivity and offsets in raw appended
// data, uncompressed: the coordinates read back bit for bit.
//
// The XML is parsed by expat. Raw appended data are not XML: the parser gets
// the text up to the AppendedData start tag, closed by hand, and the data
// are read from the bytes after its '_' marker.
#include "io/mesh_codecs.h"
#include "io/vertex_weld.h"
#include "io/vtk_cells.h"

#include <expat.h>
#include <sys/stat.h>

#include <cerrno>
#include <lz4.h>
#include <lzma.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <filesystem>
#include <limits>
#include <map>
#include <cmath>
#include <cstring>
#include <optional>
#include <span>
#include <string>
#include <tuple>
#include <vector>

namespace rve::io::detail {

namespace {

enum class XType : uint8_t { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kInt64, kUInt64, kFloat32, kFloat64 };

std::optional<XType> xml_type(std::string_view s) {
  if (s == "Int8" || s == "Char") return XType::kInt8;
  if (s == "UInt8" || s == "UnsignedChar") return XType::kUInt8;
  if (s == "Int16") return XType::kInt16;
  if (s == "UInt16") return XType::kUInt16;
  if (s == "Int32") return XType::kInt32;
  if (s == "UInt32") return XType::kUInt32;
  if (s == "Int64") return XType::kInt64;
  if (s == "UInt64") return XType::kUInt64;
  if (s == "Float32") return XType::kFloat32;
  if (s == "Float64") return XType::kFloat64;
  return std::nullopt;
}

size_t size_of(XType t) {
  switch (t) {
    case XType::kInt8:
    case XType::kUInt8: return 1;
    case XType::kInt16:
    case XType::kUInt16: return 2;
    case XType::kInt32:
    case XType::kUInt32:
    case XType::kFloat32: return 4;
    case XType::kInt64:
    case XType::kUInt64:
    case XType::kFloat64: return 8;
  }
  return 1;
}

bool is_float(XType t) { return t == XType::kFloat32 || t == XType::kFloat64; }

// One DataArray of a section the reader needs.
struct Array {
  std::string section;  // Points, Polys, Strips, Cells
  std::string name;     // its Name (connectivity, offsets, types; any for Points)
  std::string type;     // its type, as written
  int64_t components = 1;
  std::string format;  // ascii, binary, appended
  int64_t offset = -1;  // appended: where its data start
  std::string text;     // ascii, binary: its content
  int64_t line = 0;     // its start tag's line
  int32_t piece = 0;    // its Piece
};

struct Piece {
  int64_t points = -1;  // NumberOfPoints (-1: not given)
  int64_t polys = 0, strips = 0, verts = 0, lines = 0, cells = 0;
  int64_t line = 0;
  std::vector<Array> arrays;
  const Array* find(std::string_view section, std::string_view name) const {
    for (const Array& a : arrays) {
      if (a.section == section && (section == "Points" || a.name == name)) return &a;
    }
    return nullptr;
  }
};

// The compressors of VTK's XML writers (vtkDataCompressor's subclasses):
// each array's data in blocks, every block compressed on its own.
enum class Compressor : uint8_t { kNone, kZlib, kLz4, kLzma };

// The most bytes one compressed byte can stand for, to bound what a block
// may claim before room is made for it: zlib 1032 (deflate's limit), LZ4
// 255 (a match's length grows by 255 per byte), LZMA (xz) 8192: LZMA2 codes
// at most 2 MiB a chunk and its range coder spends at least ~0.02 bit a
// decision; zeros pack 6787x at presets 0, 6 and 9e alike (measured: a
// review, 2026-12-25), the most of any data.
double largest_ratio(Compressor c) {
  switch (c) {
    case Compressor::kNone: return 1.0;
    case Compressor::kZlib: return 1032.0;
    case Compressor::kLz4: return 255.0;
    case Compressor::kLzma: return 8192.0;
  }
  return 1.0;
}

const char* compressor_name(Compressor c) {
  switch (c) {
    case Compressor::kNone: return "none";
    case Compressor::kZlib: return "zlib";
    case Compressor::kLz4: return "LZ4";
    case Compressor::kLzma: return "LZMA";
  }
  return "?";
}

struct Document {
  std::string type;  // VTKFile's type
  bool big_endian = false;
  bool header64 = false;
  Compressor compressor = Compressor::kNone;
  bool has_appended = false;
  bool appended_base64 = false;
  std::vector<Piece> pieces;
  // A parallel file (PPolyData, PUnstructuredGrid): its pieces' files
  // (<Piece Source=...>, as written) and their lines.
  bool parallel = false;
  std::vector<std::pair<std::string, int64_t>> sources;
};

// The expat handlers' state.
struct Reader {
  XML_Parser parser = nullptr;
  std::string_view bytes;  // the file (for the AppendedData tag's end)
  Document doc;
  std::vector<std::string> stack;  // open elements
  Array* text_to = nullptr;        // the DataArray whose content is being read
  size_t text_depth = 0;           // the stack's size while that DataArray is the innermost element
  std::string error;               // the first error (the parse stops)
  int64_t error_line = 0;
  bool piece_open = false;         // inside a Piece of the dataset
  int datasets = 0;                // dataset elements met
  int64_t appended_end = -1;       // where the AppendedData start tag ends (the parse stops there)
  bool appended_empty = false;     // <AppendedData/>
  int64_t appended_line = 0;

  int64_t line() const { return static_cast<int64_t>(XML_GetCurrentLineNumber(parser)); }
  void stop(std::string why) {
    if (error.empty()) {
      error = std::move(why);
      error_line = line();
    }
    XML_StopParser(parser, XML_FALSE);
  }
  bool parse_count(const char* value, const char* attr, int64_t& out) {
    int64_t v = 0;
    if (!parse_int64(trim(value), v) || v < 0) {
      stop(std::string(attr) + " " + quote(value) + " is not a count");
      return false;
    }
    out = v;
    return true;
  }

  void start(const char* name, const char** atts) {
    const std::string el = name;
    const std::string parent = stack.empty() ? "" : stack.back();
    const size_t depth = stack.size();
    stack.push_back(el);
    auto attr = [&](const char* key) -> const char* {
      for (const char** a = atts; *a; a += 2) {
        if (std::strcmp(a[0], key) == 0) return a[1];
      }
      return nullptr;
    };
    if (depth == 0) {
      if (el != "VTKFile") return stop("not a VTK XML file (its root element is <" + el + ">, not <VTKFile>)");
      const char* type = attr("type");
      doc.type = type ? type : "";
      if (doc.type.empty()) return stop("<VTKFile> has no type");
      doc.parallel = doc.type == "PPolyData" || doc.type == "PUnstructuredGrid";
      if (doc.type != "PolyData" && doc.type != "UnstructuredGrid" && !doc.parallel) {
        return stop("the dataset is " + quote(doc.type) +
                    ", not a surface mesh: rverepair reads PolyData (.vtp, .pvtp) and UnstructuredGrid (.vtu, .pvtu)");
      }
      if (const char* bo = attr("byte_order")) {
        const std::string_view b = bo;
        if (b != "LittleEndian" && b != "BigEndian") return stop("unknown byte_order " + quote(b));
        doc.big_endian = b == "BigEndian";
      }
      if (const char* ht = attr("header_type")) {
        const std::string_view h = ht;
        if (h != "UInt32" && h != "UInt64") return stop("unknown header_type " + quote(h) + " (UInt32 or UInt64)");
        doc.header64 = h == "UInt64";
      }
      if (const char* c = attr("compressor")) {
        const std::string_view cs = c;
        if (cs == "vtkZLibDataCompressor") {
          doc.compressor = Compressor::kZlib;
        } else if (cs == "vtkLZ4DataCompressor") {
          doc.compressor = Compressor::kLz4;
        } else if (cs == "vtkLZMADataCompressor") {
          doc.compressor = Compressor::kLzma;
        } else if (!cs.empty()) {
          return stop("compressor " + quote(cs) +
                      " is not supported (vtkZLibDataCompressor, vtkLZ4DataCompressor and vtkLZMADataCompressor are)");
        }
      }
      return;
    }
    if (depth == 1) {
      if (el == "AppendedData") {
        doc.has_appended = true;
        const char* enc = attr("encoding");
        const std::string_view e = enc ? enc : "";
        if (e != "raw" && e != "base64") return stop("AppendedData encoding " + quote(e) + " (raw or base64 expected)");
        doc.appended_base64 = e == "base64";
        // The data follow: nothing after them is read as XML.
        const XML_Index at = XML_GetCurrentByteIndex(parser);
        const int count = XML_GetCurrentByteCount(parser);
        appended_end = static_cast<int64_t>(at) + count;
        appended_empty = count >= 2 && appended_end <= static_cast<int64_t>(bytes.size()) &&
                         bytes[static_cast<size_t>(appended_end) - 2] == '/';
        appended_line = line();
        XML_StopParser(parser, XML_FALSE);
      } else if (el == doc.type && ++datasets > 1) {
        return stop("a second " + doc.type + " element (one dataset per file)");
      }
      // (FieldData and other blocks beside the dataset: skipped)
      return;
    }
    if (depth == 2 && parent == doc.type && el == "Piece" && doc.parallel) {
      // (A Piece with no Source: an empty piece, as a .vtm's empty DataSet.)
      if (const char* f = attr("Source"); f && *f) doc.sources.emplace_back(f, line());
      return;
    }
    if (depth == 2 && parent == doc.type && el == "Piece") {
      piece_open = true;
      Piece p;
      p.line = line();
      if (attr("Source")) {
        return stop("a Piece that names a file (Source) in a " + doc.type + " file: only a parallel file (P" + doc.type +
                    ") names its pieces' files");
      }
      const char* n = attr("NumberOfPoints");
      if (!n) return stop("a Piece without NumberOfPoints");
      if (!parse_count(n, "NumberOfPoints", p.points)) return;
      const bool poly = doc.type == "PolyData";
      for (const auto& [key, to] : poly ? std::vector<std::pair<const char*, int64_t*>>{{"NumberOfPolys", &p.polys},
                                                                                      {"NumberOfStrips", &p.strips},
                                                                                      {"NumberOfVerts", &p.verts},
                                                                                      {"NumberOfLines", &p.lines}}
                                        : std::vector<std::pair<const char*, int64_t*>>{{"NumberOfCells", &p.cells}}) {
        if (const char* v = attr(key)) {
          if (!parse_count(v, key, *to)) return;
        }
      }
      doc.pieces.push_back(std::move(p));
      return;
    }
    if (depth == 4 && el == "DataArray" && piece_open && stack[1] == doc.type && stack[2] == "Piece") {
      const char* nm = attr("Name");
      const bool ghosts = parent == "CellData" && nm && std::string_view(nm) == "vtkGhostType";
      const bool needed = parent == "Points" || parent == "Polys" || parent == "Strips" || parent == "Cells" || ghosts;
      if (!needed) return;  // PointData, other CellData, Verts, Lines, ...
      Array a;
      a.section = parent;
      a.line = line();
      a.piece = static_cast<int32_t>(doc.pieces.size()) - 1;
      a.name = nm ? nm : "";
      const char* tp = attr("type");
      if (!tp) return stop("a DataArray without a type");
      a.type = tp;
      if (const char* nc = attr("NumberOfComponents")) {
        if (!parse_count(nc, "NumberOfComponents", a.components)) return;
      }
      const char* f = attr("format");
      a.format = f ? f : "ascii";
      if (a.format != "ascii" && a.format != "binary" && a.format != "appended") {
        return stop("DataArray format " + quote(a.format) + " (ascii, binary or appended expected)");
      }
      if (a.format == "appended") {
        const char* off = attr("offset");
        if (!off) return stop("an appended DataArray without an offset");
        if (!parse_count(off, "offset", a.offset)) return;
      }
      doc.pieces.back().arrays.push_back(std::move(a));
      if (doc.pieces.back().arrays.back().format != "appended") {
        text_to = &doc.pieces.back().arrays.back();
        text_depth = stack.size();
      }
    }
  }
  void end() {
    if (text_to && stack.size() == text_depth) text_to = nullptr;
    if (stack.size() == 3 && stack[2] == "Piece") piece_open = false;
    if (!stack.empty()) stack.pop_back();
  }
  // (Only the DataArray's own text: VTK writes InformationKey elements in it.)
  void text(const char* s, int len) {
    if (text_to && stack.size() == text_depth) text_to->text.append(s, static_cast<size_t>(len));
  }
};

void XMLCALL on_start(void* r, const XML_Char* name, const XML_Char** atts) { static_cast<Reader*>(r)->start(name, atts); }
void XMLCALL on_end(void* r, const XML_Char*) { static_cast<Reader*>(r)->end(); }
void XMLCALL on_text(void* r, const XML_Char* s, int len) { static_cast<Reader*>(r)->text(s, len); }

// Bytes read one after the other from raw data or from base64 text. Base64
// is decoded in groups of four characters (whitespace skipped); a group with
// padding ends a stream and the next group starts another (VTK encodes a
// header apart from its data).
class ByteSource {
 public:
  ByteSource(std::string_view data, bool base64) : data_(data), base64_(base64) {}
  // Appends n bytes to `out`; false when the data end first. Throws the
  // reason (a message) on a bad base64 character.
  bool read(size_t n, std::string& out) {
    if (!base64_) {
      if (n > data_.size() - pos_) return false;
      out.append(data_.data() + pos_, n);
      pos_ += n;
      return true;
    }
    while (n > 0) {
      if (have_ == used_ && !group()) return false;
      const size_t take = std::min(n, have_ - used_);
      out.append(buf_ + used_, take);
      used_ += take;
      n -= take;
    }
    return true;
  }
  const std::string& problem() const { return problem_; }

 private:
  static int value(char c) {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  }
  // Decodes the next group into buf_; false at the end or on bad data
  // (problem_ says which).
  bool group() {
    int v[4];
    int n = 0, pad = 0;
    while (n < 4) {
      if (pos_ >= data_.size()) {
        if (n > 0) problem_ = "base64 data end inside a group of four characters";
        return false;
      }
      const char c = data_[pos_++];
      if (c == ' ' || c == '\n' || c == '\r' || c == '\t') continue;
      if (c == '=') {
        if (n < 2) {
          problem_ = "misplaced '=' in base64 data";
          return false;
        }
        v[n++] = 0, ++pad;
        continue;
      }
      const int x = value(c);
      if (x < 0 || pad > 0) {
        problem_ = x < 0 ? "invalid character " + quote(std::string(1, c)) + " in base64 data" : "misplaced '=' in base64 data";
        return false;
      }
      v[n++] = x;
    }
    const uint32_t w = (uint32_t(v[0]) << 18) | (uint32_t(v[1]) << 12) | (uint32_t(v[2]) << 6) | uint32_t(v[3]);
    buf_[0] = static_cast<char>(w >> 16);
    buf_[1] = static_cast<char>(w >> 8);
    buf_[2] = static_cast<char>(w);
    have_ = static_cast<size_t>(3 - pad);
    used_ = 0;
    return have_ > 0 || group();
  }
  std::string_view data_;
  bool base64_;
  size_t pos_ = 0;
  char buf_[3] = {0, 0, 0};
  size_t have_ = 0, used_ = 0;
  std::string problem_;
};

// What the pieces of one dataset add up to, from one file or from the piece
// files of a parallel one.
struct Gathered {
  ParsedMesh m;
  std::vector<int64_t> piece_first;  // each piece's first vertex
  std::vector<int32_t> group;        // per triangle, its group (a piece with triangles)
  int32_t groups = 0;
  size_t pieces = 0;                 // pieces met, in order (a group's name numbers them)
  int64_t skipped = 0;               // vertex and line cells
};

class XmlParser {
 public:
  // `tow`: the tow's name (the stem of the file given, a parallel file's
  // for its pieces), which names the groups.
  XmlParser(std::string_view bytes, const Source& src, Gathered& out) : bytes_(bytes), src_(src), out_(out) {}
  ~XmlParser() {
    if (lzma_used_) lzma_end(&lzma_);
  }
  XmlParser(const XmlParser&) = delete;
  XmlParser& operator=(const XmlParser&) = delete;

  // The XML: the document (and where raw appended data start).
  void read() {
    // Raw appended data are not XML: the parse stops at the AppendedData
    // start tag (Reader::start), whose end expat gives; the data start after
    // the '_' that follows it.
    const std::string_view xml = bytes_;
    Reader r;
    r.parser = XML_ParserCreate(nullptr);
    if (!r.parser) bad("cannot create an XML parser");
    struct Free {
      XML_Parser p;
      ~Free() { XML_ParserFree(p); }
    } free_parser{r.parser};
    r.bytes = bytes_;
    XML_SetUserData(r.parser, &r);
    XML_SetElementHandler(r.parser, on_start, on_end);
    XML_SetCharacterDataHandler(r.parser, on_text);
    bool ok = true;
    // (In pieces: expat takes an int length.)
    constexpr size_t kChunk = size_t{1} << 30;
    for (size_t p = 0; ok && r.appended_end < 0; p += kChunk) {
      const size_t n = std::min(kChunk, xml.size() - p);
      ok = XML_Parse(r.parser, xml.data() + p, static_cast<int>(n), p + n >= xml.size()) == XML_STATUS_OK;
      if (p + n >= xml.size()) break;
    }
    if (!r.error.empty()) fail(src_, r.error, {.line = r.error_line});
    if (r.appended_end >= 0) {
      ok = true;  // (stopped there on purpose)
      if (!r.appended_empty) {
        auto u = static_cast<size_t>(r.appended_end);
        while (u < bytes_.size() && (bytes_[u] == ' ' || bytes_[u] == '\n' || bytes_[u] == '\r' || bytes_[u] == '\t')) ++u;
        if (u >= bytes_.size() || bytes_[u] != '_') bad("the AppendedData block does not start with '_'", r.appended_line);
        appended_ = bytes_.substr(u + 1);
        appended_at_ = static_cast<int64_t>(u + 1);
      }
    }
    if (!ok) {
      fail(src_, std::string("not well-formed XML: ") + XML_ErrorString(XML_GetErrorCode(r.parser)),
           {.line = static_cast<int64_t>(XML_GetCurrentLineNumber(r.parser))});
    }
    doc_ = std::move(r.doc);
    if (doc_.type.empty()) bad("not a VTK XML file (no <VTKFile> element)");
    if (doc_.parallel) {
      if (doc_.sources.empty()) bad("the parallel " + doc_.type + " file names no piece file (<Piece Source=...>)");
    } else if (doc_.pieces.empty()) {
      bad("no Piece in the " + doc_.type + " dataset");
    }
  }
  const Document& doc() const { return doc_; }

  // The document's pieces, into the Gathered.
  void add_pieces() {
    for (size_t k = 0; k < doc_.pieces.size(); ++k) {
      const size_t before = out_.m.triangles.size();
      piece(doc_.pieces[k], out_.skipped);
      if (out_.m.triangles.size() > before) {
        out_.group.resize(out_.m.triangles.size(), out_.groups++);
        out_.m.group_names.push_back(src_.tow + ".piece" + std::to_string(out_.pieces));
      }
      ++out_.pieces;
    }
  }

  // The Gathered pieces as the mesh (src: the file given).
  static ParsedMesh finish(Gathered& g, const Source& src) {
    if (g.m.triangles.empty()) {
      fail(src, std::string("no triangles (") +
                    (g.skipped > 0 ? std::to_string(g.skipped) + " vertex or line cells only" : "no surface cells") + ")");
    }
    if (g.groups > 1) {
      g.m.group = std::move(g.group);
    } else {
      g.m.group_names.clear();
    }
    join_pieces(g);
    return std::move(g.m);
  }

 private:
  [[noreturn]] void bad(const std::string& why, int64_t line = 0, const char* kind = nullptr, int64_t element = -1) {
    ErrorContext w;
    if (line > 0) w.line = line;
    if (kind) {
      w.element_kind = kind;
      w.element = element;
    }
    fail(src_, why, std::move(w));
  }
  std::string where(const Array& a) const {
    return piece_prefix(static_cast<size_t>(a.piece)) + a.section + (a.name.empty() ? "" : " " + quote(a.name));
  }
  // "piece k: " when the file has several (indices are then the piece's own).
  std::string piece_prefix(size_t k) const { return doc_.pieces.size() > 1 ? "piece " + std::to_string(k) + ": " : ""; }

  uint64_t word(ByteSource& in, const Array& a, const char* what) {
    std::string b;
    const size_t n = doc_.header64 ? 8 : 4;
    if (!in.read(n, b)) bad(where(a) + ": " + ended(in, what), a.line);
    return n == 8 ? load<uint64_t>(b.data(), doc_.big_endian) : load<uint32_t>(b.data(), doc_.big_endian);
  }
  static std::string ended(const ByteSource& in, const char* what) {
    return in.problem().empty() ? std::string("the data end inside ") + what : in.problem();
  }

  // Appends block `packed`, uncompressed, to `out`; "" when it gives exactly
  // `want` bytes, else what went wrong.
  std::string inflate(const std::string& packed, size_t want, std::string& out) {
    const size_t at = out.size();
    const auto* src = reinterpret_cast<const uint8_t*>(packed.data());
    switch (doc_.compressor) {
      case Compressor::kZlib: {
        out.resize(at + want);
        uLongf got = static_cast<uLongf>(want);
        uLong used = static_cast<uLong>(packed.size());
        const int rc = uncompress2(reinterpret_cast<Bytef*>(out.data() + at), &got, src, &used);
        if (rc == Z_BUF_ERROR) return "the stream gives more than " + std::to_string(want) + " bytes, or ends early";
        if (rc != Z_OK) return zError(rc);
        if (used != packed.size()) return std::to_string(packed.size() - used) + " bytes after the zlib stream";
        return got == want ? "" : "size " + std::to_string(got);
      }
      case Compressor::kLz4: {
        // (LZ4's sizes are ints: a larger block is no block LZ4 wrote.)
        constexpr size_t kMax = static_cast<size_t>(std::numeric_limits<int>::max());
        if (want > kMax || packed.size() > kMax) return "a block over 2 GB";
        out.resize(at + want);
        const int got = LZ4_decompress_safe(packed.data(), out.data() + at, static_cast<int>(packed.size()),
                                            static_cast<int>(want));
        if (got < 0) return "corrupt data";
        return static_cast<size_t>(got) == want ? "" : "size " + std::to_string(got);
      }
      case Compressor::kLzma: {
        // An xz stream (lzma_easy_buffer_encode), decoded by one decoder
        // re-started per block: liblzma keeps its dictionary when the next
        // block's is the same size (a fresh decoder per block mapped and
        // unmapped VTK level 9's 64 MiB dictionary for every 32 KiB block:
        // 9.5 s for a 4 MB file). The output grows as it is decoded (a
        // corrupt block claiming 8192 times its bytes costs only what it
        // decodes to), to one byte more than `want`, so that a stream giving
        // more is seen.
        if (lzma_stream_decoder(&lzma_, kLzmaMemory, 0) != LZMA_OK) return "cannot start the decoder";
        lzma_used_ = true;
        constexpr size_t kStep = size_t{1} << 20;
        out.resize(at + std::min(want + 1, kStep));
        lzma_.next_in = src;
        lzma_.avail_in = packed.size();
        lzma_.next_out = reinterpret_cast<uint8_t*>(out.data() + at);
        lzma_.avail_out = out.size() - at;
        lzma_ret rc = LZMA_OK;
        size_t got = 0;
        // (Each call makes progress or says why not: BUF_ERROR ends a stall.)
        while (true) {
          rc = lzma_code(&lzma_, LZMA_FINISH);
          got = out.size() - at - lzma_.avail_out;
          if (rc != LZMA_OK || got > want) break;
          if (lzma_.avail_out == 0) {
            out.resize(at + std::min(want + 1, std::max(kStep, 2 * got)));
            lzma_.next_out = reinterpret_cast<uint8_t*>(out.data() + at + got);
            lzma_.avail_out = out.size() - at - got;
          }
        }
        out.resize(at + std::min(got, want));
        if (got > want) return "more than " + std::to_string(want) + " bytes";
        if (rc == LZMA_BUF_ERROR) return "the stream ends early";
        if (rc != LZMA_STREAM_END) return lzma_message(rc);
        if (lzma_.avail_in != 0) return std::to_string(lzma_.avail_in) + " bytes after the xz stream";
        return got == want ? "" : "size " + std::to_string(got);
      }
      case Compressor::kNone: break;
    }
    return "not compressed";
  }
  static std::string lzma_message(lzma_ret rc) {
    switch (rc) {
      case LZMA_MEM_ERROR: return "out of memory";
      case LZMA_MEMLIMIT_ERROR: return "it needs more than 256 MB to decode (a larger dictionary than VTK writes)";
      case LZMA_FORMAT_ERROR: return "not an xz stream";
      case LZMA_OPTIONS_ERROR: return "unsupported options";
      case LZMA_DATA_ERROR: return "corrupt data";
      case LZMA_BUF_ERROR: return "the stream ends early";
      default: return "error " + std::to_string(static_cast<int>(rc));
    }
  }

  // The data bytes of an array of `expected` bytes (binary or appended),
  // uncompressed.
  std::string payload(const Array& a, size_t expected) {
    std::string_view data;
    bool base64 = true;
    if (a.format == "binary") {
      data = a.text;
    } else {
      if (!doc_.has_appended || appended_at_ < 0) bad(where(a) + ": an appended DataArray and no AppendedData block", a.line);
      if (static_cast<uint64_t>(a.offset) > appended_.size()) {
        bad(where(a) + ": offset " + std::to_string(a.offset) + " is past the appended data (" +
                std::to_string(appended_.size()) + " bytes)",
            a.line);
      }
      data = appended_.substr(static_cast<size_t>(a.offset));
      base64 = doc_.appended_base64;
    }
    ByteSource in(data, base64);
    std::string out;
    if (doc_.compressor == Compressor::kNone) {
      const uint64_t n = word(in, a, "the size header");
      if (n != expected) {
        bad(where(a) + ": its header gives " + std::to_string(n) + " bytes, " + std::to_string(expected) + " expected",
            a.line);
      }
      out.reserve(expected);
      if (!in.read(expected, out)) bad(where(a) + ": " + ended(in, "the values"), a.line);
      return out;
    }
    // Compressed: blocks, block size, last block's size, then each block's compressed size.
    const uint64_t blocks = word(in, a, "the compression header");
    const uint64_t block = word(in, a, "the compression header");
    const uint64_t last = word(in, a, "the compression header");
    uint64_t total = 0;
    if (blocks > 0) {
      if (block == 0 || last > block || blocks - 1 > expected / block) {
        bad(where(a) + ": a compression header of " + std::to_string(blocks) + " blocks of " + std::to_string(block) +
                " bytes (last " + std::to_string(last) + ") does not hold " + std::to_string(expected) + " bytes",
            a.line);
      }
      total = (blocks - 1) * block + (last == 0 ? block : last);
    }
    if (total != expected) {
      bad(where(a) + ": its compression header gives " + std::to_string(total) + " bytes, " + std::to_string(expected) +
              " expected",
          a.line);
    }
    std::vector<uint64_t> sizes;
    for (uint64_t b = 0; b < blocks; ++b) sizes.push_back(word(in, a, "the compression header"));
    std::string packed;
    for (uint64_t b = 0; b < blocks; ++b) {
      packed.clear();
      if (sizes[b] > data.size() || !in.read(static_cast<size_t>(sizes[b]), packed)) {
        bad(where(a) + ": " + ended(in, "a compressed block"), a.line);
      }
      const size_t want = b + 1 < blocks || last == 0 ? static_cast<size_t>(block) : static_cast<size_t>(last);
      // A block that claims more than its compressor can make of its size
      // is refused before room is made for it.
      if (static_cast<double>(want) > largest_ratio(doc_.compressor) * static_cast<double>(sizes[b]) + 64) {
        bad(where(a) + ": compressed block " + std::to_string(b) + " of " + std::to_string(sizes[b]) +
                " bytes cannot inflate to " + std::to_string(want),
            a.line);
      }
      // (Grown block by block: a header that lies fails at its first block.)
      const std::string why = inflate(packed, want, out);
      if (!why.empty()) {
        bad(where(a) + ": compressed block " + std::to_string(b) + " does not inflate to " + std::to_string(want) +
                " bytes (" + compressor_name(doc_.compressor) + ": " + why + ")",
            a.line);
      }
    }
    return out;
  }

  // `count` values of array `a` as V (double, or int64 for indices: an
  // integer type only).
  template <class V>
  std::vector<V> values(const Array& a, size_t count) {
    const std::optional<XType> t = xml_type(a.type);
    if (!t) bad(where(a) + ": unsupported type " + quote(a.type), a.line);
    if constexpr (std::is_integral_v<V>) {
      if (is_float(*t)) bad(where(a) + ": indices of type " + a.type + " (an integer type expected)", a.line);
    }
    // What the data can hold, before anything is allocated for them: a value
    // per two characters of ASCII, or its bytes (raw or base64), times
    // the compressor's largest ratio (largest_ratio).
    {
      const size_t w = size_of(*t);
      const size_t from = std::min(appended_.size(), static_cast<size_t>(std::max<int64_t>(a.offset, 0)));
      const size_t have = a.format == "appended" ? appended_.size() - from : a.text.size();  // characters or bytes
      const double room = a.format == "ascii" ? have / 2.0 + 1
                                              : have * (a.format == "binary" || doc_.appended_base64 ? 0.75 : 1.0) / w;
      if (static_cast<double>(count) > (a.format != "ascii" ? largest_ratio(doc_.compressor) : 1.0) * room + 1) {
        bad(where(a) + ": " + std::to_string(count) + " values expected, more than its data can hold (" +
                std::to_string(have) + (a.format == "appended" ? " bytes from its offset" : " characters") + ")",
            a.line);
      }
    }
    std::vector<V> out;
    if (a.format == "ascii") {
      out.reserve(count);  // (at most a value per two characters: checked above)
      std::string_view s = a.text;
      size_t i = 0;
      // The declared type's range (integers; UInt64 up to int64's).
      int64_t lo = std::numeric_limits<int64_t>::min(), hi = std::numeric_limits<int64_t>::max();
      switch (*t) {
        case XType::kInt8: lo = -128, hi = 127; break;
        case XType::kUInt8: lo = 0, hi = 255; break;
        case XType::kInt16: lo = -32768, hi = 32767; break;
        case XType::kUInt16: lo = 0, hi = 65535; break;
        case XType::kInt32: lo = std::numeric_limits<int32_t>::min(), hi = std::numeric_limits<int32_t>::max(); break;
        case XType::kUInt32: lo = 0, hi = std::numeric_limits<uint32_t>::max(); break;
        case XType::kUInt64: lo = 0; break;
        default: break;
      }
      while (true) {
        while (i < s.size() && (is_space(s[i]) || s[i] == '\n')) ++i;
        if (i >= s.size()) break;
        size_t j = i;
        while (j < s.size() && !is_space(s[j]) && s[j] != '\n') ++j;
        const std::string_view tok = s.substr(i, j - i);
        i = j;
        if (out.size() == count) {
          bad(where(a) + ": more than the " + std::to_string(count) + " values expected" +
                  (a.name == "offsets" ? " (VTK XML offsets are the cells' ends: one per cell, no leading 0)" : ""),
              a.line);
        }
        if constexpr (std::is_integral_v<V>) {
          int64_t v = 0;
          if (!parse_int64(tok, v) || v < lo || v > hi) bad(where(a) + ": bad " + a.type + " " + quote(tok), a.line);
          out.push_back(v);
        } else if (*t == XType::kFloat32) {
          float v = 0;  // (as the same value stored in binary reads)
          if (!parse_float(tok, v)) bad(where(a) + ": bad Float32 " + quote(tok), a.line);
          out.push_back(static_cast<double>(v));
        } else {
          double v = 0;
          if (!parse_double(tok, v)) bad(where(a) + ": bad number " + quote(tok), a.line);
          out.push_back(v);
        }
      }
      if (out.size() != count) {
        bad(where(a) + ": " + std::to_string(out.size()) + " values, " + std::to_string(count) + " expected", a.line);
      }
      return out;
    }
    const size_t w = size_of(*t);
    if (count > std::numeric_limits<size_t>::max() / w) bad(where(a) + ": too many values", a.line);
    const std::string bytes = payload(a, count * w);
    out.reserve(count);  // (the bytes are there)
    for (size_t i = 0; i < count; ++i) {
      const char* p = bytes.data() + i * w;
      auto get = [&](auto x) { return load<decltype(x)>(p, doc_.big_endian); };
      V v{};
      switch (*t) {
        case XType::kInt8: v = static_cast<V>(get(int8_t{})); break;
        case XType::kUInt8: v = static_cast<V>(get(uint8_t{})); break;
        case XType::kInt16: v = static_cast<V>(get(int16_t{})); break;
        case XType::kUInt16: v = static_cast<V>(get(uint16_t{})); break;
        case XType::kInt32: v = static_cast<V>(get(int32_t{})); break;
        case XType::kUInt32: v = static_cast<V>(get(uint32_t{})); break;
        case XType::kInt64: v = static_cast<V>(get(int64_t{})); break;
        case XType::kUInt64: {
          const uint64_t u = get(uint64_t{});
          if constexpr (std::is_integral_v<V>) {
            if (u > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
              bad(where(a) + ": index " + std::to_string(u) + " out of range", a.line, "value", static_cast<int64_t>(i));
            }
          }
          v = static_cast<V>(u);
          break;
        }
        case XType::kFloat32: v = static_cast<V>(get(float{})); break;
        case XType::kFloat64: v = static_cast<V>(get(double{})); break;
      }
      out.push_back(v);
    }
    return out;
  }

  const Array& need(const Piece& p, size_t k, const char* section, const char* name) {
    const Array* a = p.find(section, name);
    if (!a) {
      bad(std::string("piece ") + std::to_string(k) + ": no " + section +
              (std::string_view(section) == "Points" ? "" : std::string(" ") + quote(name)) + " DataArray",
          p.line);
    }
    return *a;
  }

  // A section's cells: offsets (VTK's ends of the cells, no leading 0) and
  // connectivity, as starts and ids; the ids checked against the piece.
  struct Cells {
    std::vector<int64_t> start;  // #cells + 1
    std::vector<int64_t> ids;
  };
  Cells cells(const Piece& p, size_t k, const char* section, int64_t n) {
    Cells c;
    c.start.push_back(0);
    if (n == 0 && !p.find(section, "offsets")) return c;  // (an empty section may be left out)
    const Array& off = need(p, k, section, "offsets");
    const Array& con = need(p, k, section, "connectivity");
    const std::vector<int64_t> ends = values<int64_t>(off, static_cast<size_t>(n));
    int64_t prev = 0;
    for (int64_t i = 0; i < n; ++i) {
      const int64_t e = ends[static_cast<size_t>(i)];
      if (e < prev) bad(where(off) + ": offsets decrease", off.line, "cell", i);
      prev = e;
      c.start.push_back(e);
    }
    // (The connectivity's size is the last offset, checked against its data by values().)
    c.ids = values<int64_t>(con, static_cast<size_t>(prev));
    for (size_t j = 0; j < c.ids.size(); ++j) {
      if (c.ids[j] < 0 || c.ids[j] >= p.points) {
        const auto cell = std::upper_bound(c.start.begin() + 1, c.start.end(), static_cast<int64_t>(j)) - c.start.begin() - 1;
        bad(where(con) + ": point index " + std::to_string(c.ids[j]) + " out of range (" + std::to_string(p.points) +
                " points in piece " + std::to_string(k) + ")",
            con.line, "cell", cell);
      }
    }
    return c;
  }

  void add(int64_t type, const Cells& c, int64_t i, int64_t base, const Array& at, const char* what, int64_t& skipped,
           const std::vector<int64_t>& ghost = {}, int64_t first = 0) {
    // A ghost cell (vtkGhostType's DUPLICATECELL bit): another piece's.
    if (!ghost.empty() && (ghost[static_cast<size_t>(first + i)] & 1)) return;
    const auto b = static_cast<size_t>(c.start[static_cast<size_t>(i)]);
    const auto n = static_cast<size_t>(c.start[static_cast<size_t>(i) + 1]) - b;
    scratch_.assign(c.ids.begin() + static_cast<std::ptrdiff_t>(b), c.ids.begin() + static_cast<std::ptrdiff_t>(b + n));
    for (int64_t& v : scratch_) v += base;
    const VtkCell r = vtk_cell_triangles(type, scratch_, out_.m.triangles);
    if (r == VtkCell::kSkipped) ++skipped;
    if (r == VtkCell::kBadCount || r == VtkCell::kUnsupported) {
      bad(piece_prefix(static_cast<size_t>(at.piece)) + vtk_cell_message(type, n, r, what), at.line, "cell", i);
    }
  }

  void piece(const Piece& p, int64_t& skipped) {
    const size_t k = static_cast<size_t>(&p - doc_.pieces.data());
    const auto base = static_cast<int64_t>(out_.m.vertices.size());
    out_.piece_first.push_back(base);
    if (p.points > kMaxVertices - base) bad("more than " + std::to_string(kMaxVertices) + " points", p.line);
    if (p.points > 0) {
      const Array& pts = need(p, k, "Points", "");
      if (pts.components != 3) bad("Points: " + std::to_string(pts.components) + " components (3 expected)", pts.line);
      const std::vector<double> xyz = values<double>(pts, static_cast<size_t>(p.points) * 3);
      for (int64_t i = 0; i < p.points; ++i) {
        const Vec3 v(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
        if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])) {
          bad(piece_prefix(k) + "non-finite coordinate", pts.line, "vertex", i);
        }
        out_.m.vertices.push_back(v);
      }
    }
    if (doc_.type == "PolyData") {
      // (Counts from the attributes, saturated: their data are not read.)
      auto plus = [](int64_t x, int64_t y) {
        int64_t s = 0;
        return __builtin_add_overflow(x, y, &s) ? std::numeric_limits<int64_t>::max() : s;
      };
      skipped = plus(plus(skipped, p.verts), p.lines);
      // The ghost flags, one per cell: verts, lines, polys, strips (VTK's cell order).
      const Array* g = p.find("CellData", "vtkGhostType");
      const int64_t all = plus(plus(p.verts, p.lines), plus(p.polys, p.strips));
      const std::vector<int64_t> ghost = g ? values<int64_t>(*g, static_cast<size_t>(all)) : std::vector<int64_t>();
      int64_t first = plus(p.verts, p.lines);
      for (const auto& [section, n, type, what] : {std::tuple{"Polys", p.polys, 7, "polygon"},
                                                   std::tuple{"Strips", p.strips, 6, "triangle strip"}}) {
        if (n == 0) continue;
        const Cells c = cells(p, k, section, n);
        const Array& con = need(p, k, section, "connectivity");
        for (int64_t i = 0; i < n; ++i) add(type, c, i, base, con, what, skipped, ghost, first);
        first += n;
      }
      return;
    }
    const Cells c = cells(p, k, "Cells", p.cells);
    if (p.cells == 0) return;
    const Array& types = need(p, k, "Cells", "types");
    const std::vector<int64_t> t = values<int64_t>(types, static_cast<size_t>(p.cells));
    const Array* g = p.find("CellData", "vtkGhostType");
    const std::vector<int64_t> ghost = g ? values<int64_t>(*g, static_cast<size_t>(p.cells)) : std::vector<int64_t>();
    for (int64_t i = 0; i < p.cells; ++i) {
      const int64_t ty = t[static_cast<size_t>(i)];
      add(ty, c, i, base, types, vtk_cell_type_name(ty) ? vtk_cell_type_name(ty) : "cell", skipped, ghost);
    }
  }

  // Pieces of one dataset share the points on their seams, each with its own
  // copy: a point of a later piece at exactly the coordinates of one of an
  // earlier piece becomes that point (the first one; -0 as 0), so that the
  // pieces join into one surface. Points repeated within a piece stay apart,
  // as the file gives them. The vertices keep their order, the merged ones
  // dropped.
  static void join_pieces(Gathered& g) {
    if (g.piece_first.size() < 2) return;
    const size_t n = g.m.vertices.size();
    VertexWelder<double> weld(n);
    std::vector<int32_t> first_of;  // welded id -> the vertex it first appeared as
    std::vector<int32_t> to(n);
    size_t piece = 0;
    std::vector<size_t> piece_of_first;  // welded id -> the piece of that vertex
    std::vector<size_t> joined_from;     // welded id -> the last piece a point was joined from (+1; 0: none)
    for (size_t v = 0; v < n; ++v) {
      while (piece + 1 < g.piece_first.size() && static_cast<int64_t>(v) >= g.piece_first[piece + 1]) ++piece;
      const Vec3& p = g.m.vertices[v];
      const auto id = static_cast<size_t>(
          weld.insert({std::bit_cast<uint64_t>(p[0]), std::bit_cast<uint64_t>(p[1]), std::bit_cast<uint64_t>(p[2])}));
      if (id == first_of.size()) {
        first_of.push_back(static_cast<int32_t>(v)), piece_of_first.push_back(piece), joined_from.push_back(0);
      }
      // The first copy in a later piece joins; a repeat within that piece
      // stays apart from it, as the file gives it.
      const bool join = piece_of_first[id] < piece && joined_from[id] != piece + 1;
      if (join) joined_from[id] = piece + 1;
      to[v] = join ? first_of[id] : static_cast<int32_t>(v);
    }
    std::vector<int32_t> index(n, -1);
    std::vector<Vec3> kept;
    for (size_t v = 0; v < n; ++v) {
      if (to[v] != static_cast<int32_t>(v)) continue;
      index[v] = static_cast<int32_t>(kept.size());
      kept.push_back(g.m.vertices[v]);
    }
    if (kept.size() == n) return;
    for (Tri& t : g.m.triangles) {
      for (int32_t& c : t) c = index[to[c]];
    }
    g.m.vertices = std::move(kept);
  }

  std::string_view bytes_;
  const Source& src_;
  std::string_view appended_;
  int64_t appended_at_ = -1;
  Gathered& out_;
  Document doc_;
  std::vector<int64_t> scratch_;
  // LZMA's decoder, kept from block to block (inflate).
  static constexpr uint64_t kLzmaMemory = uint64_t{256} << 20;  // (VTK's level 9 needs ~65 MiB)
  lzma_stream lzma_ = LZMA_STREAM_INIT;
  bool lzma_used_ = false;
};

std::string encode_xml(const Tow& tow, bool grid) {
  const size_t nv = tow.vertices.size(), nf = tow.triangles.size();
  // The appended block: per array a UInt64 byte count, then the values.
  std::string data;
  std::vector<uint64_t> offsets;
  offsets.push_back(data.size());
  append_le(data, uint64_t{nv * 3 * 8});
  for (const Vec3& p : tow.vertices) {
    for (int k = 0; k < 3; ++k) append_le(data, p[k]);
  }
  offsets.push_back(data.size());
  append_le(data, uint64_t{nf * 3 * 8});
  for (const Tri& t : tow.triangles) {
    for (int k = 0; k < 3; ++k) append_le(data, int64_t{t[k]});
  }
  offsets.push_back(data.size());
  append_le(data, uint64_t{nf * 8});
  for (size_t f = 0; f < nf; ++f) append_le(data, static_cast<int64_t>(3 * (f + 1)));
  if (grid) {
    offsets.push_back(data.size());
    append_le(data, uint64_t{nf});
    data.append(nf, static_cast<char>(5));
  }
  auto arr = [&](const char* type, const char* name, int comps, size_t k) {
    std::string s = "        <DataArray type=\"" + std::string(type) + "\" Name=\"" + name + "\"";
    if (comps > 1) s += " NumberOfComponents=\"" + std::to_string(comps) + "\"";
    return s + " format=\"appended\" offset=\"" + std::to_string(offsets[k]) + "\"/>\n";
  };
  const char* kind = grid ? "UnstructuredGrid" : "PolyData";
  std::string x = "<?xml version=\"1.0\"?>\n<VTKFile type=\"" + std::string(kind) +
                  "\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <" + kind + ">\n";
  x += "    <Piece NumberOfPoints=\"" + std::to_string(nv) + "\" ";
  x += grid ? "NumberOfCells=\"" + std::to_string(nf) + "\">\n"
            : "NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"" + std::to_string(nf) + "\">\n";
  x += "      <Points>\n" + arr("Float64", "Points", 3, 0) + "      </Points>\n";
  x += grid ? "      <Cells>\n" : "      <Polys>\n";
  x += arr("Int64", "connectivity", 1, 1) + arr("Int64", "offsets", 1, 2);
  if (grid) x += arr("UInt8", "types", 1, 3);
  x += grid ? "      </Cells>\n" : "      </Polys>\n";
  x += "    </Piece>\n  </" + std::string(kind) + ">\n  <AppendedData encoding=\"raw\">\n   _";
  x += data;
  x += "\n  </AppendedData>\n</VTKFile>\n";
  return x;
}

}  // namespace

namespace {

// The piece files a parallel document names, relative ones taken from the
// folder of `src`'s file. With `check`, each must be a regular .vtp or .vtu
// file (the content decides which dataset it holds), no index of files, and
// named once: the same file twice, by any path or hard link, would lay its
// surface on itself (the first repeat is refused as it is met); at most
// kMaxNamedFiles of them.
constexpr size_t kMaxNamedFiles = 1000000;

std::vector<std::string> piece_files(const Document& d, const Source& src, bool check) {
  const std::filesystem::path dir = std::filesystem::path(src.path).parent_path();
  std::vector<std::string> out;
  std::map<std::pair<dev_t, ino_t>, int64_t> seen;  // file -> the line naming it first
  for (const auto& [f, line] : d.sources) {
    const std::filesystem::path p = std::filesystem::path(f).is_absolute() ? std::filesystem::path(f) : dir / f;
    out.push_back(p.string());
    if (!check) continue;
    const ErrorContext at{.line = line};
    if (out.size() > kMaxNamedFiles) fail(src, "more than " + std::to_string(kMaxNamedFiles) + " piece files", at);
    if (is_multiblock(out.back()) || is_parallel_vtk(out.back())) {
      fail(src, "piece file " + quote(f) + " is itself an index of files (.vtm, .pvtp, .pvtu), not a piece", at);
    }
    const std::optional<MeshFormat> fmt = format_from_extension(out.back());
    if (fmt != MeshFormat::kVtp && fmt != MeshFormat::kVtu) {
      fail(src, "piece file " + quote(f) + " is not a .vtp or .vtu file", at);
    }
    // (Before anything reads it: a FIFO has no end. The same stat gives
    // the file's identity for the repeats below.)
    struct stat st {};
    if (::stat(out.back().c_str(), &st) != 0) {
      fail(src, "piece file " + quote(f) + (errno == ENOENT ? ": no such file" : ": cannot be read (stat failed)"), at);
    }
    if (!S_ISREG(st.st_mode)) {
      fail(src, "piece file " + quote(f) + ": not a regular file (a folder, device, FIFO or socket)", at);
    }
    const auto [it, fresh] = seen.emplace(std::pair(st.st_dev, st.st_ino), line);
    if (!fresh) {
      fail(src, "piece file " + quote(f) + " is named twice (lines " + std::to_string(it->second) + " and " +
                    std::to_string(line) + ", by this path or another, or a hard link): its surface would lie on itself",
           at);
    }
  }
  return out;
}

}  // namespace

ParsedMesh parse_vtk_xml(std::string_view bytes, const Source& src) {
  Gathered g;
  XmlParser top(bytes, src, g);
  top.read();
  const Document& d = top.doc();
  if (!d.parallel) {
    // (A .pvtp holding one file's dataset: refused as a .vtp holding a
    // parallel one is, so that the extension says what the inputs list.)
    if (is_parallel_vtk(src.path)) {
      fail(src, std::string(d.type == "PolyData" ? "a " : "an ") + d.type + " file with the " +
                    std::filesystem::path(src.path).extension().string() +
                    " extension of a parallel file: it names no piece file; rename it " +
                    (d.type == "PolyData" ? ".vtp" : ".vtu"));
    }
    top.add_pieces();
    return XmlParser::finish(g, src);
  }
  // A parallel file: the pieces of its piece files, in its order, joined
  // at their seams as the pieces of one file are. It must be named as one
  // (.pvtp, .pvtu), so that the inputs list its piece files (recorded,
  // protected from the outputs).
  if (src.path.empty()) fail(src, "a parallel VTK file (" + d.type + ") not read from a file: its piece files lie beside it");
  if (!is_parallel_vtk(src.path)) {
    fail(src, "a parallel VTK file (" + d.type + ") without the " + (d.type == "PPolyData" ? ".pvtp" : ".pvtu") +
                  " extension: rename it so (its piece files are then read with it, and recorded as inputs)");
  }
  const std::string serial = d.type.substr(1);
  for (const std::string& f : piece_files(d, src, true)) {
    const FileBytes b = FileBytes::read(f);
    const Source ps{f, src.tow};
    XmlParser p(b.view(), ps, g);
    p.read();
    if (p.doc().parallel || p.doc().type != serial) {
      fail(ps, "a piece of the parallel file " + quote(src.path) + " holds " +
                   (p.doc().parallel ? "another parallel file" : quote(p.doc().type)) + ", not " + serial);
    }
    p.add_pieces();
  }
  return XmlParser::finish(g, src);
}

std::string encode_vtp(const Tow& tow) { return encode_xml(tow, false); }
std::string encode_vtu(const Tow& tow) { return encode_xml(tow, true); }

}  // namespace rve::io::detail

namespace rve::io {

namespace {

using detail::quote;

// The expat handlers of a multiblock file: the DataSet elements' files.
struct BlockReader {
  XML_Parser parser = nullptr;
  int depth = 0;
  std::string type;
  struct Entry {
    std::string file, name;
    int64_t line;
  };
  std::vector<Entry> files;
  std::string error;
  int64_t error_line = 0;
  void start(const char* name, const char** atts) {
    const std::string_view el = name;
    auto attr = [&](const char* key) -> const char* {
      for (const char** a = atts; *a; a += 2) {
        if (std::strcmp(a[0], key) == 0) return a[1];
      }
      return nullptr;
    };
    const int64_t line = static_cast<int64_t>(XML_GetCurrentLineNumber(parser));
    if (depth++ == 0) {
      const char* t = attr("type");
      type = t ? t : "";
      if (el != "VTKFile" || (type != "vtkMultiBlockDataSet" && type != "vtkMultiPieceDataSet")) {
        error = el != "VTKFile" ? "not a VTK XML file (its root element is <" + std::string(el) + ">, not <VTKFile>)"
                                : "a .vtm file holds a vtkMultiBlockDataSet, not " + quote(type);
        error_line = line;
        XML_StopParser(parser, XML_FALSE);
      }
      return;
    }
    if (el == "DataSet") {
      const char* name = attr("name");
      if (const char* f = attr("file"); f && *f) files.push_back({f, name ? name : "", line});  // (no file: an empty block)
    }
  }
};

void XMLCALL block_start(void* r, const XML_Char* name, const XML_Char** atts) {
  static_cast<BlockReader*>(r)->start(name, atts);
}
void XMLCALL block_end(void* r, const XML_Char*) { --static_cast<BlockReader*>(r)->depth; }

constexpr size_t kMaxMultiblockFiles = detail::kMaxNamedFiles;

void multiblock_into(const std::string& path, int level, std::vector<MultiblockEntry>& out, bool check) {
  const std::string tow;  // (an index of files: no tow of its own)
  const detail::Source src{path, tow};
  if (level > 8) detail::fail(src, "multiblock files nested more than 8 deep (a cycle?)");
  const detail::FileBytes bytes = detail::FileBytes::read(path);
  BlockReader r;
  r.parser = XML_ParserCreate(nullptr);
  if (!r.parser) detail::fail(src, "cannot create an XML parser");
  struct Free {
    XML_Parser p;
    ~Free() { XML_ParserFree(p); }
  } free_parser{r.parser};
  XML_SetUserData(r.parser, &r);
  XML_SetElementHandler(r.parser, block_start, block_end);
  const std::string_view b = bytes.view();
  if (b.size() > static_cast<size_t>(std::numeric_limits<int>::max())) detail::fail(src, "a multiblock file over 2 GB");
  const bool ok = XML_Parse(r.parser, b.data(), static_cast<int>(b.size()), XML_TRUE) == XML_STATUS_OK;
  if (!r.error.empty()) detail::fail(src, r.error, {.line = r.error_line});
  if (!ok) {
    detail::fail(src, std::string("not well-formed XML: ") + XML_ErrorString(XML_GetErrorCode(r.parser)),
                 {.line = static_cast<int64_t>(XML_GetCurrentLineNumber(r.parser))});
  }
  if (r.type.empty()) detail::fail(src, "not a VTK XML file (no <VTKFile> element)");
  if (r.files.empty()) detail::fail(src, "the multiblock file names no data set file");
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  for (const auto& [f, name, line] : r.files) {
    const std::filesystem::path p = std::filesystem::path(f).is_absolute() ? std::filesystem::path(f) : dir / f;
    const std::string s = p.string();
    std::error_code ec;
    const bool there = std::filesystem::exists(p, ec);
    if (!check && !there) {
      out.push_back({s, name});  // (a file still to be made: listed as named)
      continue;
    }
    if (!is_multiblock(s) && !format_from_extension(s)) {
      detail::fail(src, "data set " + quote(f) + " is not a surface mesh file (.vtp, .vtu or another mesh format expected)",
                   {.line = line});
    }
    if (!there) detail::fail(src, "data set " + quote(f) + ": no such file", {.line = line});
    // (Before anything reads it: a FIFO has no end.)
    if (!std::filesystem::is_regular_file(p, ec)) {
      detail::fail(src, "data set " + quote(f) + ": not a regular file (a folder, device, FIFO or socket)", {.line = line});
    }
    // (Files pointing at each other, a few deep, could name millions.)
    if (out.size() >= kMaxMultiblockFiles) {
      detail::fail(src, "the multiblock files name more than " + std::to_string(kMaxMultiblockFiles) + " files", {.line = line});
    }
    if (is_multiblock(s)) {
      out.push_back({s, ""});  // itself, then what it names (an input too: recorded and protected)
      multiblock_into(s, level + 1, out, check);
      continue;
    }
    out.push_back({s, name});
    if (is_parallel_vtk(s)) {
      for (std::string& piece : parallel_piece_files(s, check)) out.push_back({std::move(piece), ""});  // (recorded only)
    }
  }
}

}  // namespace

std::vector<MultiblockEntry> multiblock_entries(const std::string& path, bool check) {
  std::vector<MultiblockEntry> out;
  multiblock_into(path, 0, out, check);
  return out;
}

std::vector<std::string> parallel_piece_files(const std::string& path, bool check) {
  const std::string tow;
  const detail::Source src{path, tow};
  std::error_code ec;
  if (!check && !std::filesystem::is_regular_file(path, ec)) return {};  // (still to be made)
  const detail::FileBytes bytes = detail::FileBytes::read(path);
  detail::Gathered unused;
  detail::XmlParser x(bytes.view(), src, unused);
  x.read();
  return x.doc().parallel ? detail::piece_files(x.doc(), src, check) : std::vector<std::string>();
}

std::vector<std::string> multiblock_files(const std::string& path, bool check) {
  std::vector<std::string> out;
  for (MultiblockEntry& e : multiblock_entries(path, check)) out.push_back(std::move(e.file));
  return out;
}

}  // namespace rve::io
