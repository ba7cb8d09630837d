// OFF (Object File Format, Geomview): a keyword line, "nv nf ne", nv vertex
// lines, nf face lines "n i0 .. in-1". Line based so that the optional colour
// or normal values after a vertex's coordinates or a face's indices can be
// skipped without knowing how many there are.
#include "io/mesh_codecs.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rve::io::detail {

namespace {

class OffParser {
 public:
  OffParser(std::string_view b, const Source& src) : b_(b), lines_(b, '#'), src_(src) {}

  ParsedMesh parse() {
    std::string_view rest = header();
    counts(rest);
    m_.vertices.resize(static_cast<size_t>(nv_));
    for (int64_t i = 0; i < nv_; ++i) vertex(i);
    m_.triangles.reserve(static_cast<size_t>(nf_));
    for (int64_t i = 0; i < nf_; ++i) face(i);
    std::string_view line;
    while (lines_.next(line)) {
      if (!trim(line).empty()) {
        fail_at_line(src_, lines_.line_number(),
                     "unexpected data after the last face (the header claims " +
                         std::to_string(nf_) + " faces)");
      }
    }
    return std::move(m_);
  }

 private:
  // Next line with something on it; false at the end of the file.
  bool content_line(std::string_view& line) {
    while (lines_.next(line)) {
      if (!trim(line).empty()) return true;
    }
    return false;
  }

  [[noreturn]] void bad(const std::string& why, const char* kind = nullptr, int64_t element = -1) {
    ErrorContext w{.line = lines_.line_number()};
    if (kind != nullptr) {
      w.element = element;
      w.element_kind = kind;
    }
    fail(src_, why, std::move(w));
  }

  // The keyword line; returns what follows the keyword on it.
  std::string_view header() {
    std::string_view line;
    if (!content_line(line)) bad("not an OFF file (no 'OFF' keyword)");
    std::string_view rest = line;
    std::string_view key = next_token(rest);
    // [ST][C][N][4][n]OFF
    bool ok = key.size() >= 3 && key.substr(key.size() - 3) == "OFF";
    std::string_view prefix = ok ? key.substr(0, key.size() - 3) : std::string_view();
    if (ok && !prefix.empty() && prefix.substr(0, 2) == "ST") prefix.remove_prefix(2);
    if (ok && !prefix.empty() && prefix[0] == 'C') prefix.remove_prefix(1);
    if (ok && !prefix.empty() && prefix[0] == 'N') prefix.remove_prefix(1);
    if (ok && !prefix.empty() && (prefix[0] == '4' || prefix[0] == 'n')) {
      bad("OFF variant " + quote(key) + " (not 3-dimensional) is not supported");
    }
    if (!ok || !prefix.empty()) bad("not an OFF file: expected 'OFF', found " + quote(key));
    std::string_view probe = rest;
    if (next_token(probe) == "BINARY") bad("binary OFF is not supported");
    return rest;
  }

  void counts(std::string_view rest) {
    if (trim(rest).empty()) {
      std::string_view line;
      if (!content_line(line)) bad("unexpected end of file, expected the counts 'nv nf ne'");
      rest = line;
    }
    uint64_t c[2];
    for (uint64_t& x : c) {
      std::string_view tok = next_token(rest);
      if (!parse_uint64(tok, x)) bad("bad OFF counts (expected 'nv nf ne'), found " + quote(tok));
    }
    // ne, when present, is not used: OFF stores no edges.
    if (c[0] > static_cast<uint64_t>(kMaxVertices)) {
      bad("OFF header claims " + std::to_string(c[0]) +
          " vertices, more than a tow can index (2^31-1)");
    }
    // A vertex line takes at least 5 bytes ("0 0 0"), a face line at least 7
    // ("3 0 1 2"): check the claim before allocating for it.
    const size_t left = b_.size() - std::min(b_.size(), lines_.offset());
    const unsigned __int128 need = static_cast<unsigned __int128>(c[0]) * 5 +
                                   static_cast<unsigned __int128>(c[1]) * 7;
    if (need > left) {
      bad("OFF header claims " + std::to_string(c[0]) + " vertices and " + std::to_string(c[1]) +
          " faces, but the " + std::to_string(left) + " bytes after it cannot hold them");
    }
    if (c[1] == 0) bad("OFF file has no faces");
    nv_ = static_cast<int64_t>(c[0]);
    nf_ = static_cast<int64_t>(c[1]);
  }

  void vertex(int64_t i) {
    std::string_view line;
    if (!content_line(line)) {
      bad("unexpected end of file (the header claims " + std::to_string(nv_) + " vertices)",
          "vertex", i);
    }
    Vec3& v = m_.vertices[static_cast<size_t>(i)];
    for (int k = 0; k < 3; ++k) {
      std::string_view tok = next_token(line);
      if (tok.empty()) bad("vertex with " + std::to_string(k) + " coordinates (expected 3)", "vertex", i);
      if (!parse_double(tok, v[k])) bad("bad vertex coordinate " + quote(tok), "vertex", i);
      if (!std::isfinite(v[k])) bad("non-finite vertex coordinate " + quote(tok), "vertex", i);
    }
  }

  void face(int64_t i) {
    std::string_view line;
    if (!content_line(line)) {
      bad("unexpected end of file (the header claims " + std::to_string(nf_) + " faces)", "face",
          i);
    }
    std::string_view tok = next_token(line);
    int64_t n;
    if (!parse_int64(tok, n)) bad("bad face vertex count " + quote(tok), "face", i);
    if (n < 3) bad("face with " + std::to_string(n) + " vertices (at least 3 needed)", "face", i);
    poly_.clear();
    for (int64_t j = 0; j < n; ++j) {
      tok = next_token(line);
      int64_t v;
      if (tok.empty()) {
        bad("face lists " + std::to_string(j) + " of its " + std::to_string(n) + " vertices",
            "face", i);
      }
      if (!parse_int64(tok, v)) bad("bad vertex index " + quote(tok), "face", i);
      if (v < 0 || v >= nv_) {
        bad("vertex index " + std::to_string(v) + " out of range (" + std::to_string(nv_) +
                " vertices)",
            "face", i);
      }
      poly_.push_back(static_cast<int32_t>(v));
    }
    // Anything after the indices is a colour.
    for (size_t k = 1; k + 1 < poly_.size(); ++k) {
      m_.triangles.push_back({poly_[0], poly_[k], poly_[k + 1]});
    }
  }

  std::string_view b_;
  LineReader lines_;
  const Source& src_;
  ParsedMesh m_;
  int64_t nv_ = 0;
  int64_t nf_ = 0;
  std::vector<int32_t> poly_;
};

}  // namespace

ParsedMesh parse_off(std::string_view bytes, const Source& src) {
  if (bytes.empty()) fail(src, "empty file");
  return OffParser(bytes, src).parse();
}

std::string encode_off(const Tow& tow) {
  std::string out = "OFF\n" + std::to_string(tow.vertices.size()) + " " +
                    std::to_string(tow.triangles.size()) + " 0\n";
  out.reserve(out.size() + tow.vertices.size() * 64 + tow.triangles.size() * 30);
  for (const Vec3& p : tow.vertices) {
    for (int k = 0; k < 3; ++k) {
      append_shortest(out, p[k]);
      out += k < 2 ? ' ' : '\n';
    }
  }
  for (const Tri& t : tow.triangles) {
    out += '3';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_int(out, t[k]);
    }
    out += '\n';
  }
  return out;
}

}  // namespace rve::io::detail
