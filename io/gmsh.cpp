#include "io/gmsh.h"

#include "core/error.h"
#include "core/inside.h"
#include "io/atomic_file.h"
#include "io/mesh_codecs.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

namespace rve::io {
namespace {

// One shell of one tow: a discrete surface entity of the .msh.
struct Entity {
  int32_t tow = 0;
  std::vector<int32_t> triangles;  // in triangle order
  std::vector<int32_t> nodes;      // its vertices, ascending
  Box3 box;
  double volume = 0;  // signed, about the box's centre
};

// Buffered writing to a FILE, errors as rve::Error naming the file.
class Out {
 public:
  explicit Out(const std::string& path, const std::string& name) : name_(name) {
    f_ = std::fopen(path.c_str(), "wb");
    if (!f_) throw Error("cannot write", {.file = name_});
    buf_.reserve(kFlush + 256);
  }
  ~Out() {
    if (f_) std::fclose(f_);
  }
  Out(const Out&) = delete;
  Out& operator=(const Out&) = delete;
  Out& operator<<(std::string_view s) {
    buf_.append(s);
    return flushed_when_full();
  }
  Out& operator<<(int64_t x) {
    detail::append_int(buf_, x);
    return flushed_when_full();
  }
  Out& operator<<(double x) {  // the shortest form that reads back
    detail::append_shortest(buf_, x);
    return flushed_when_full();
  }
  void close() {
    flush();
    const bool failed = std::ferror(f_) != 0;
    const int rc = std::fclose(f_);
    f_ = nullptr;
    if (failed || rc != 0) throw Error("write failed (disk full?)", {.file = name_});
  }

 private:
  static constexpr size_t kFlush = size_t{1} << 20;
  Out& flushed_when_full() {
    if (buf_.size() >= kFlush) flush();
    return *this;
  }
  void flush() {
    if (!buf_.empty() && std::fwrite(buf_.data(), 1, buf_.size(), f_) != buf_.size()) {
      throw Error("write failed (disk full?)", {.file = name_});
    }
    buf_.clear();
  }
  std::FILE* f_ = nullptr;
  std::string name_;
  std::string buf_;
};

// "tow<t>_<name>" with every character but ASCII letters, digits and '_'
// replaced by '_': a physical group's name is a quoted string in the .geo,
// and an element set's label in the deck Gmsh writes, where Abaqus wants a
// letter first and takes '.' for an instance's set.
std::string group_name(size_t t, const std::string& name) {
  std::string s = "tow" + std::to_string(t) + "_" + name;
  for (char& c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (!(u < 0x80 && std::isalnum(u)) && c != '_') c = '_';
  }
  return s;
}

bool box_holds(const Box3& outer, const Box3& inner) {
  for (int k = 0; k < 3; ++k) {
    if (inner.min[k] < outer.min[k] || inner.max[k] > outer.max[k]) return false;
  }
  return true;
}

// A reason on one line (the .geo comment).
std::string one_line(std::string s) {
  for (char& c : s) {
    if (static_cast<unsigned char>(c) < 0x20) c = ' ';
  }
  return s;
}

// The entities (shells) of every tow, checked.
std::vector<Entity> entities_of(const std::vector<Tow>& tows, const std::string& file) {
  std::vector<Entity> out;
  for (size_t t = 0; t < tows.size(); ++t) {
    const Tow& tow = tows[t];
    const auto nv = static_cast<int64_t>(tow.vertices.size());
    for (size_t f = 0; f < tow.triangles.size(); ++f) {
      for (int32_t v : tow.triangles[f]) {
        if (v < 0 || v >= nv) {
          throw Error("cannot write Gmsh: vertex index " + std::to_string(v) + " out of range",
                      {.file = file, .tow = tow.name, .element = static_cast<int64_t>(f), .element_kind = "triangle"});
        }
        if (!tow.vertices[v].allFinite()) {
          throw Error("cannot write Gmsh: non-finite coordinate",
                      {.file = file, .tow = tow.name, .element = v, .element_kind = "vertex"});
        }
      }
    }
    if (tow.triangles.empty()) continue;
    const Shells shells = compute_shells(tow);
    const size_t first = out.size();
    out.resize(first + static_cast<size_t>(shells.count));
    for (int32_t s = 0; s < shells.count; ++s) out[first + s].tow = static_cast<int32_t>(t);
    for (size_t f = 0; f < tow.triangles.size(); ++f) {
      Entity& e = out[first + static_cast<size_t>(shells.shell[f])];
      e.triangles.push_back(static_cast<int32_t>(f));
      for (int32_t v : tow.triangles[f]) e.nodes.push_back(v), e.box.extend(tow.vertices[v]);
    }
    for (size_t s = first; s < out.size(); ++s) {
      Entity& e = out[s];
      std::sort(e.nodes.begin(), e.nodes.end());
      e.nodes.erase(std::unique(e.nodes.begin(), e.nodes.end()), e.nodes.end());
      const Vec3 c = 0.5 * (e.box.min + e.box.max);
      for (int32_t f : e.triangles) {
        const Tri& tr = tow.triangles[f];
        e.volume += (tow.vertices[tr[0]] - c).dot((tow.vertices[tr[1]] - c).cross(tow.vertices[tr[2]] - c)) / 6.0;
      }
    }
  }
  if (out.empty()) throw Error("cannot write Gmsh: no tow has a triangle", {.file = file});
  return out;
}

// For each entity of negative signed volume (a cavity), the entity that
// holds it: of the outward shells of its tow whose box holds its box, the
// one of least volume with a vertex of the cavity strictly inside it (exact
// ray parity, core/inside.h: the first vertex the test decides; a shell
// whose box merely overlaps, or another outward shell whose box is smaller,
// is not taken). -1 for the others and for a cavity no shell holds.
std::vector<int64_t> cavity_hosts(const std::vector<Tow>& tows, const std::vector<Entity>& ents) {
  std::vector<int64_t> host(ents.size(), -1);
  std::map<size_t, std::pair<Tow, TriangleTree>> shell_of;  // entity -> its triangles alone, and their tree
  auto shell = [&](size_t j) -> const std::pair<Tow, TriangleTree>& {
    auto it = shell_of.find(j);
    if (it == shell_of.end()) {
      Tow t;
      t.vertices = tows[static_cast<size_t>(ents[j].tow)].vertices;
      for (int32_t f : ents[j].triangles) t.triangles.push_back(tows[static_cast<size_t>(ents[j].tow)].triangles[f]);
      TriangleTree tree = build_triangle_tree(t);
      it = shell_of.emplace(j, std::pair(std::move(t), std::move(tree))).first;
    }
    return it->second;
  };
  for (size_t k = 0; k < ents.size(); ++k) {
    if (!(ents[k].volume < 0)) continue;
    std::vector<size_t> around;
    for (size_t j = 0; j < ents.size(); ++j) {
      if (j != k && ents[j].tow == ents[k].tow && ents[j].volume > 0 && box_holds(ents[j].box, ents[k].box)) {
        around.push_back(j);
      }
    }
    std::stable_sort(around.begin(), around.end(), [&](size_t a, size_t b) { return ents[a].volume < ents[b].volume; });
    const Tow& tow = tows[static_cast<size_t>(ents[k].tow)];
    for (size_t j : around) {
      const auto& [surface, tree] = shell(j);
      PointSide side = PointSide::kUndecided;
      for (int32_t v : ents[k].nodes) {
        side = classify_point(surface, tree, tow.vertices[v]);
        if (side == PointSide::kInside || side == PointSide::kOutside) break;
      }
      if (side == PointSide::kInside) {
        host[k] = static_cast<int64_t>(j);
        break;
      }
    }
  }
  return host;
}

}  // namespace

std::string gmsh_geo_path_for(const std::string& msh_path) {
  return std::filesystem::path(msh_path).replace_extension(".geo").string();
}

std::string gmsh_ties_path_for(const std::string& msh_path) {
  std::filesystem::path p(msh_path);
  return (p.parent_path() / (p.stem().string() + "_ties.inp")).string();
}

std::string gmsh_path_problem(const std::string& msh_path) {
  const std::filesystem::path p(msh_path);
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext != ".msh") return "a Gmsh file must end in .msh (its .geo and _ties.inp go beside it)";
  for (const char c : p.filename().string()) {
    if (c == '"' || static_cast<unsigned char>(c) < 0x20) {
      return "a Gmsh file's name may not hold a double quote or a control character (the .geo names it in quotes)";
    }
  }
  return {};
}

void write_gmsh(const std::string& msh_path, const std::vector<Tow>& tows, const std::vector<VertexTie>& ties,
                const std::vector<std::string>& protected_inputs, const std::vector<std::string>& no_volume) {
  if (const std::string why = gmsh_path_problem(msh_path); !why.empty()) throw Error(why, {.file = msh_path});
  auto volumeless = [&](int32_t t) { return static_cast<size_t>(t) < no_volume.size() && !no_volume[t].empty(); };
  const std::string geo_path = gmsh_geo_path_for(msh_path);
  const std::vector<Entity> ents = entities_of(tows, msh_path);
  // Node tags 1, 2, ...: the used vertices, in tow order, then vertex order
  // (dense: Gmsh then keeps them when it meshes the volumes).
  std::vector<std::vector<int64_t>> tag(tows.size());
  int64_t nodes = 0;
  for (size_t t = 0; t < tows.size(); ++t) {
    tag[t].assign(tows[t].vertices.size(), 0);
    for (const Tri& tr : tows[t].triangles) {
      for (int32_t v : tr) tag[t][v] = 1;
    }
    for (int64_t& x : tag[t]) x = x ? ++nodes : 0;
  }
  // Element tags 1, 2, ...: the triangles in tow, then triangle order (a
  // shell's block lists its own, so its tags need not be consecutive).
  std::vector<int64_t> first_element(tows.size() + 1, 0);
  for (size_t t = 0; t < tows.size(); ++t) {
    first_element[t + 1] = first_element[t] + static_cast<int64_t>(tows[t].triangles.size());
  }
  const int64_t elements = first_element[tows.size()];
  // Ties: groups of coincident nodes (union-find over the node tags, the
  // smallest tag the root).
  std::vector<int64_t> root(static_cast<size_t>(nodes) + 1);
  for (size_t i = 0; i < root.size(); ++i) root[i] = static_cast<int64_t>(i);
  auto find = [&](int64_t x) {
    while (root[static_cast<size_t>(x)] != x) x = root[static_cast<size_t>(x)] = root[static_cast<size_t>(root[static_cast<size_t>(x)])];
    return x;
  };
  int64_t unused_ties = 0;      // naming a vertex no triangle uses: no node to tie
  // Nodes of tows without a volume are in no deck: they join their groups
  // (so that two tows tied through one keep their tie) but are written in no
  // equation, and no group is tied to one.
  std::vector<char> dead(static_cast<size_t>(nodes) + 1, 0);
  for (size_t t = 0; t < tows.size(); ++t) {
    if (!volumeless(static_cast<int32_t>(t))) continue;
    for (const int64_t x : tag[t]) {
      if (x > 0) dead[static_cast<size_t>(x)] = 1;
    }
  }
  for (const VertexTie& t : ties) {
    int64_t n[2] = {0, 0};
    for (int s = 0; s < 2; ++s) {
      const int32_t tow = t[2 * s], v = t[2 * s + 1];
      if (tow < 0 || static_cast<size_t>(tow) >= tows.size() || v < 0 ||
          static_cast<size_t>(v) >= tag[static_cast<size_t>(tow)].size()) {
        throw Error("cannot write Gmsh ties: vertex " + std::to_string(v) + " of tow " + std::to_string(tow) +
                        " out of range",
                    {.file = msh_path});
      }
      n[s] = tag[static_cast<size_t>(tow)][v];
    }
    if (n[0] == 0 || n[1] == 0) {
      ++unused_ties;
      continue;
    }
    const int64_t r0 = find(n[0]), r1 = find(n[1]);
    if (r0 != r1) root[static_cast<size_t>(std::max(r0, r1))] = std::min(r0, r1);
  }
  const auto n_ent = static_cast<int64_t>(ents.size());

  AtomicFile msh(msh_path, protected_inputs);
  AtomicFile geo(geo_path, protected_inputs);
  const std::string ties_path = gmsh_ties_path_for(msh_path);
  AtomicFile tie(ties_path, protected_inputs);
  {
    Out o(msh.temp_path(), msh_path);
    o << "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";
    o << "$Entities\n0 0 " << n_ent << " 0\n";
    for (int64_t k = 0; k < n_ent; ++k) {
      const Entity& e = ents[static_cast<size_t>(k)];
      o << k + 1;
      for (int c = 0; c < 3; ++c) o << " " << e.box.min[c];
      for (int c = 0; c < 3; ++c) o << " " << e.box.max[c];
      o << " 0 0\n";
    }
    o << "$EndEntities\n";
    o << "$Nodes\n" << n_ent << " " << nodes << " 1 " << nodes << "\n";
    for (int64_t k = 0; k < n_ent; ++k) {
      const Entity& e = ents[static_cast<size_t>(k)];
      const Tow& tow = tows[static_cast<size_t>(e.tow)];
      o << "2 " << k + 1 << " 0 " << static_cast<int64_t>(e.nodes.size()) << "\n";
      for (int32_t v : e.nodes) o << tag[e.tow][v] << "\n";
      for (int32_t v : e.nodes) {
        const Vec3& p = tow.vertices[v];
        o << p.x() << " " << p.y() << " " << p.z() << "\n";
      }
    }
    o << "$EndNodes\n";
    o << "$Elements\n" << n_ent << " " << elements << " 1 " << elements << "\n";
    for (int64_t k = 0; k < n_ent; ++k) {
      const Entity& e = ents[static_cast<size_t>(k)];
      const Tow& tow = tows[static_cast<size_t>(e.tow)];
      o << "2 " << k + 1 << " 2 " << static_cast<int64_t>(e.triangles.size()) << "\n";
      for (int32_t f : e.triangles) {
        const Tri& tr = tow.triangles[f];
        o << first_element[static_cast<size_t>(e.tow)] + f + 1;
        for (int32_t v : tr) o << " " << tag[e.tow][v];
        o << "\n";
      }
    }
    o << "$EndElements\n";
    o.close();
  }
  {
    Out o(geo.temp_path(), geo_path);
    o << "// RVE-Repair: one volume per outward shell of each tow, bounded by the surfaces of\n"
         "// " << std::filesystem::path(msh_path).filename().string()
      << " (a shell of negative signed volume is a hole). Mesh with: gmsh -3 "
      << std::filesystem::path(geo_path).filename().string() << "\n";
    o << "Merge \"" << std::filesystem::path(msh_path).filename().string() << "\";\n";
    // Holes: each cavity goes to the smallest outward shell of its tow that
    // holds it (exact inside test of its vertices; none: a volume of its own,
    // as written).
    const std::vector<int64_t> host = cavity_hosts(tows, ents);
    for (int64_t k = 0; k < n_ent; ++k) o << "Surface Loop(" << k + 1 << ") = {" << k + 1 << "};\n";
    std::vector<std::vector<int64_t>> volumes_of(tows.size());
    for (size_t t = 0; t < tows.size(); ++t) {
      if (t < no_volume.size() && !no_volume[t].empty()) {
        o << "// tow " << static_cast<int64_t>(t) << " (" << group_name(t, tows[t].name) << "): no volume, "
          << one_line(no_volume[t]) << "\n";
      }
    }
    for (size_t k = 0; k < ents.size(); ++k) {
      if (host[k] >= 0 || volumeless(ents[k].tow)) continue;
      o << "Volume(" << static_cast<int64_t>(k + 1) << ") = {" << static_cast<int64_t>(k + 1);
      for (size_t j = 0; j < ents.size(); ++j) {
        if (host[j] == static_cast<int64_t>(k)) o << ", " << static_cast<int64_t>(j + 1);
      }
      o << "};\n";
      volumes_of[static_cast<size_t>(ents[k].tow)].push_back(static_cast<int64_t>(k + 1));
    }
    for (size_t t = 0; t < tows.size(); ++t) {
      if (volumes_of[t].empty()) continue;
      o << "Physical Volume(\"" << group_name(t, tows[t].name) << "\", " << static_cast<int64_t>(t + 1) << ") = {";
      for (size_t i = 0; i < volumes_of[t].size(); ++i) o << (i ? ", " : "") << volumes_of[t][i];
      o << "};\n";
    }
    o.close();
  }
  {
    Out o(tie.temp_path(), ties_path);
    const std::string deck = std::filesystem::path(geo_path).stem().string();
    o << "** RVE-Repair: the ties of " << std::filesystem::path(msh_path).filename().string()
      << " for Abaqus or CalculiX; *INCLUDE, INPUT=" << std::filesystem::path(ties_path).filename().string()
      << "\n** in the model data of the deck `gmsh -3 " << deck << ".geo -format inp` writes (Gmsh keeps the\n"
         "** node numbers). Each group of coincident nodes of different tows is tied to its smallest node:\n"
         "** the three displacements of every other node equal its.\n";
    if (unused_ties > 0) o << "** " << unused_ties << " vertex pairs left out: a vertex no triangle uses.\n";
    // Each group's master: its smallest node of a tow with a volume.
    std::vector<int64_t> master(static_cast<size_t>(nodes) + 1, 0);
    for (int64_t n = 1; n <= nodes; ++n) {
      int64_t& m = master[static_cast<size_t>(find(n))];
      if (!dead[static_cast<size_t>(n)] && m == 0) m = n;
    }
    int64_t tied = 0, dropped = 0;
    for (int64_t n = 1; n <= nodes; ++n) {
      const int64_t g = find(n);
      if (dead[static_cast<size_t>(n)]) {
        dropped += g != n || master[static_cast<size_t>(g)] != 0;  // (a tied node of a tow without a volume)
      } else {
        tied += master[static_cast<size_t>(g)] != n;
      }
    }
    if (dropped > 0) o << "** " << dropped << " tied nodes left out: their tow has no volume (see the .geo).\n";
    if (tied > 0) o << "*EQUATION\n";
    for (int64_t n = 1; n <= nodes; ++n) {
      if (dead[static_cast<size_t>(n)]) continue;
      const int64_t r = master[static_cast<size_t>(find(n))];
      if (r == n) continue;
      for (int64_t dof = 1; dof <= 3; ++dof) o << "2\n" << n << ", " << dof << ", 1., " << r << ", " << dof << ", -1.\n";
    }
    o.close();
  }
  msh.commit();
  geo.commit();
  tie.commit();
}

}  // namespace rve::io
