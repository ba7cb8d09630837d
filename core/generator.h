// Parametric textile RVE generator: woven tows as swept, capped tubes whose
// surfaces interpenetrate at the crossovers the way modeller output does.
//
// Coordinates (mm). Warp yarns run along x, weft yarns along y, the fabric's
// thickness is along z; s = spacing.
//   warp i (of any layer)   centre line at y = (i + 1/2) s
//   weft j (of any layer)   centre line at x = (j + 1/2) s
//   crossover (i, j)        at (x, y) = ((j + 1/2) s, (i + 1/2) s)
//   binder i (orthogonal)   runs along x at y = i s, between warp columns
// The domain is [0, weft_count s] x [0, warp_count s] x [fabric's z range],
// periodic in x and y (the weave repeats), not in z.
//
// Heights. Two tows crossing at a crossover have centre lines
//   d = (t_a + t_b) / 2 * (1 - overlap)
// apart (t: thicknesses), so overlap = 0 makes them touch there, 0.1 makes
// them interpenetrate by 10 % of the mean thickness, and overlap < 0 leaves a
// gap at the crossover. Away from it the flanks clear only when the
// transition leaves the crossing tow's shoulders alone: with negative overlap
// the tests find no contact at width 0.6 spacing (and transition 0.7 for the
// interlock's double-height steps); at width 0.8 the flanks of a cosine
// crimp touch even at overlap 0, as TexGen's do. `jitter` shifts the whole stack at each crossover (i, j) up or down by
// jitter * u(seed, i, j), u uniform in [-1, 1) from splitmix64, shared by
// every tow through that crossover, so the overlaps stay as specified.
//   plain / twill / satin   warp at +d/2 and weft at -d/2 where the warp is
//                           over, the reverse where it is under
//   orthogonal (L layers)   weft layers k = 0..L at 2 k d, straight warp
//                           layers l = 0..L-1 at (2 l + 1) d between them
//                           (both centred on z = 0), binders over the top
//                           weft layer at weft columns with (i + j) even and
//                           under the bottom one otherwise
//   interlock (L layers)    layer-to-layer angle interlock: weft layers
//                           k = 0..L+1 at 2 k d; warp l lies in the gap
//                           between weft layers l + p and l + p + 1,
//                           p = (i + j) mod 2, so it binds weft layer l + 1
//                           to its neighbours
//
// Paths. Warp and weft centre lines are graphs z(u) along their axis through
// the crossover heights: flat for (1 - transition) s around each crossover,
// then a half cosine over transition * s. A binder is flat over its weft
// column, bends down (or up) with radius binder_radius, runs straight through
// the thickness at the centre of the gap between weft columns, and bends
// back. Every curvature radius is checked to be >= 0.55 x the tow's thickness
// (its half-thickness plus 10 %), so the swept tube cannot fold on itself;
// otherwise rve::Error names the tow.
//
// Tubes. Sections are placed perpendicular to the path (the width along the
// lateral axis, the thickness in the bending plane), `points_per_section`
// points each, about `sections_per_spacing` sections per spacing. Each end
// is closed by a fan to a centre vertex. A tow is one closed, 2-manifold,
// outward-oriented shell: #V = S P + 2, #F = 2 (S - 1) P + 2 P for S sections
// of P points. Vertices are stored section by section (point k of section m
// is vertex m P + k), then the start and end cap centres.
//
// Ends. Warps and wefts run along their axis from -end_extension to the
// domain length + end_extension (0: the tows end on the domain faces, so the
// periodic copies would join end to end). Binders start and end at x = 0 and
// x = weft_count s, in the middle of a through-thickness run. Tows are not
// clipped to the domain box (not implemented); the periodic pattern is what
// the domain describes.
//
// Tow order and names: warps ("warp_<l warp_count + i>", layer-major), wefts
// ("weft_<k weft_count + j>"), binders ("binder_<i>").
//
// Determinism: every value is a pure function of the parameters (no global
// state, no std:: distributions); each tow is generated independently, so
// callers may generate tows in parallel and get the same bytes.
//
// Thread-safety: every function is reentrant.
#pragma once

#include "core/rve.h"
#include "core/types.h"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace rve {

enum class WeaveKind { kPlain, kTwill, kSatin, kOrthogonal, kAngleInterlock };
enum class SectionKind { kEllipse, kLenticular, kPowerEllipse };

struct WeaveParams {
  WeaveKind weave = WeaveKind::kPlain;
  int twill_over = 2;     // twill n/m: the warp floats over n wefts ...
  int twill_under = 2;    // ... then under m; the pattern shifts by one weft per warp
  int satin_harness = 5;  // n-harness satin: the warp goes under one weft in n
  int satin_step = 0;  // shift of that weft from warp to warp; 0: smallest valid (coprime to n, 1 < k < n - 1), else 1
  int warp_count = 8;  // warp yarns per layer (along y); a multiple of the weave's repeat
  int weft_count = 8;  // weft yarns per layer (along x); a multiple of the weave's repeat
  int layers = 3;      // orthogonal and interlock: warp layers L (>= 1); ignored by 2D weaves
  double spacing = 1.0;            // centre distance of neighbouring yarns, both directions (mm)
  double width = 0.8;              // warp and weft width (mm)
  double thickness = 0.2;          // warp and weft thickness (mm)
  double binder_width = 0.16;      // orthogonal binders: width (along y, mm)
  double binder_thickness = 0.12;  // orthogonal binders: thickness (mm)
  double binder_radius = 0;        // bend radius of the binders' centre line; 0: binder_thickness
  SectionKind section = SectionKind::kEllipse;
  double power = 0.5;            // power ellipse exponent in (0, 2]: z = t/2 sign(sin a) |sin a|^power
  double transition = 1.0;       // fraction of the spacing over which a crimp changes height, (0, 1]
  int points_per_section = 16;   // >= 6 (even puts points on the lenticular corners)
  int sections_per_spacing = 8;  // >= 1
  double overlap = 0.1;          // interpenetration at crossovers as a fraction of the mean thickness; < 0: gap
  double jitter = 0;             // amplitude (mm) of the random vertical shift of each crossover; >= 0
  uint64_t seed = 1;             // seed of the jitter
  double end_extension = 0;      // how far warps and wefts run past the domain faces (mm); >= 0
  // 0: the cell's tows only. 1: also a copy of every tow shifted by each of
  // the 8 periods (+-x, +-y, and the diagonals): a 3 x 3 block of cells, so
  // the crossings of tows with their periodic neighbours across the cell's
  // faces are in the model. Copies follow the cell's tows, shift by shift in
  // the order (-1,-1), (0,-1), (1,-1), (-1,0), (1,0), (-1,1), (0,1), (1,1),
  // and are named "<name>@<i>,<j>". The domain stays the cell.
  int periodic_copies = 0;
};

// "plain", "twill", "satin", "orthogonal", "interlock" and back. The parser
// throws rve::Error on an unknown name.
std::string weave_name(WeaveKind kind);
WeaveKind parse_weave(const std::string& name);
// "ellipse", "lenticular", "power" and back.
std::string section_name(SectionKind kind);
SectionKind parse_section(const std::string& name);

// Throws rve::Error saying which parameter is out of range or does not fit
// the weave (counts not multiples of the repeat, non-positive sizes, ...).
void check_params(const WeaveParams& p);

// Number of tows (see the order above). Throws as check_params.
int64_t tow_count(const WeaveParams& p);

// Tow i in [0, tow_count(p)). Throws rve::Error (naming the tow) when the
// parameters are invalid or a path bends tighter than the tow allows.
Tow generate_tow(const WeaveParams& p, int64_t i);

// Triangle count of tow i and of the whole weave, without building meshes.
int64_t tow_triangle_count(const WeaveParams& p, int64_t i);
int64_t triangle_count(const WeaveParams& p);

// The periodic cell: x, y as above, z the fabric's nominal range (tow
// centres +- half-thickness, binders included, widened by the jitter).
Box3 weave_domain(const WeaveParams& p);

// A reasonable weave of each kind (2-3 repeats, coarse resolution).
WeaveParams preset_params(WeaveKind kind);

// The built-in default RVE: a 3-layer 3D orthogonal weave, 8 x 8 yarns with
// binders, overlap 0.1 and a little jitter, about 1.1 M triangles.
WeaveParams default_rve_params();

// `base` with its resolution (points per section, sections per spacing, in
// the ratio that gives near-equilateral triangles) and, where the resolution
// would exceed 64 points per section, its yarn counts (whole repeats, up to
// 1000 tows) scaled so that triangle_count is close to `target` (within a
// few per cent for targets >= 10^5).
WeaveParams scale_to_triangles(const WeaveParams& base, int64_t target);
// scale_to_triangles(preset_params(kind), target).
WeaveParams params_for_triangles(WeaveKind kind, int64_t target);

// Every parameter as key=value strings in a fixed order (for
// Provenance::parameters); doubles in the shortest form that reads back
// exactly, so parse_params(format_params(p)) == p.
std::vector<std::pair<std::string, std::string>> format_params(const WeaveParams& p);
// Starts from WeaveParams{} and applies the pairs; throws rve::Error on an
// unknown key or a malformed value. Does not check ranges (check_params does).
WeaveParams parse_params(const std::vector<std::pair<std::string, std::string>>& kv);

}  // namespace rve
