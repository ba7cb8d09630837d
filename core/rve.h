// The RVE data model: tows (closed triangle surfaces) and the cell they live in.
#pragma once

#include "core/types.h"

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace rve {

// One tow (fibre bundle): a closed, outward-oriented triangle surface, possibly
// of several shells (a clipped tow can fall apart into 2-3 pieces).
struct Tow {
  std::string name;
  std::vector<Vec3> vertices;  // #V by 3, double
  std::vector<Tri> triangles;  // #F by 3, 0-based indices into vertices

  size_t num_vertices() const { return vertices.size(); }
  size_t num_triangles() const { return triangles.size(); }
  Box3 bounds() const;
};

// Connected components of a tow's triangles (triangles sharing a vertex are
// connected). shell[f] in [0, count); shells are numbered by their smallest
// triangle index, so the numbering is deterministic.
struct Shells {
  std::vector<int32_t> shell;  // #F
  int32_t count = 0;
};
Shells compute_shells(const Tow& tow);

// Where the data came from, recorded in every output.
struct InputFile {
  std::string path;
  std::string sha256;  // hex digest of the file's bytes
  uint64_t bytes = 0;
};

struct Provenance {
  std::vector<InputFile> inputs;
  std::string tool_version = RVE_VERSION;
  // Parameters that produced the data (generator or command options), in a
  // fixed order, so outputs are byte-stable.
  std::vector<std::pair<std::string, std::string>> parameters;
};

// A representative volume element.
struct Rve {
  std::vector<Tow> tows;
  Box3 domain;                                    // the cell; tows' bounds if unknown
  std::array<bool, 3> periodic = {false, false, false};  // periodicity per axis
  std::string units = "mm";
  Provenance provenance;

  size_t num_triangles() const;
  size_t num_vertices() const;
  // Bounds of all tows (not the domain).
  Box3 bounds() const;
};

}  // namespace rve
