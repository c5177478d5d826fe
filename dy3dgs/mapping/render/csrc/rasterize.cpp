// Tile rasterizer of 3D Gaussians on the CPU with OpenMP: EWA projection, tile binning and alpha blending, with
// hand-written backward passes for the projection and the blending.
//
// The per-pixel rules are those of dy3dgs/mapping/render/base.py (classic 3DGS, as gsplat): front-to-back over a
// tile's depth-sorted list, alpha = min(alpha_max, o exp(-sigma)), skip sigma < 0 or alpha < alpha_min, stop
// before the Gaussian that takes T below t_min. Outputs are blended features (colours and/or depth) and T_final.
//
// Work is split by tile (one OpenMP task each, dynamically scheduled because list lengths vary a lot). Each Gaussian
// is first gathered into one Record (its ellipse of alpha >= alpha_min, colours, opacity: one cache line in float).
// A tile is then cut into cells of 8 pixels of one row (one AVX2 vector, Lanes); a cell's list holds, in depth
// order, the tile-list entries whose ellipse chord reaches those pixels (TileCells, Footprint), and each cell is
// blended over its list with its 8 pixels' state in registers: front to back in the forward pass, back to front in
// the backward pass, which reuses the forward pass's records and cells instead of building them again.
// Pixels outside an ellipse would be rejected by the alpha test anyway, so the result is that of gsplat's per-pixel
// loop, but a small Gaussian costs the few cells it covers instead of the whole tile.
//
// Backward is the standard reverse pass: T is recovered by dividing out each alpha, and the colour "behind"
// each Gaussian is accumulated as a scalar dot product with the pixel's output gradient. Each (tile, Gaussian)
// intersection accumulates its gradients in its own slot (lane-wise over the tile's cells, then over lanes), and
// slots are summed per Gaussian afterwards: no atomics, and results that do not depend on the number of threads.
//
// The projection repeats base.project_gaussians in double precision (one Gaussian per iteration, all cameras), and
// the binning produces exactly base.bin_gaussians' lists (stable depth order, then counting sort by tile).
//
// Exposed as torch.ops.dy3dgs.{project_forward, project_backward, rasterize_bin, rasterize_forward,
// rasterize_backward} (TORCH_LIBRARY), which keeps the build to the light ATen headers (no pybind11, no
// torch/extension.h).

#include <ATen/core/Tensor.h>
#include <ATen/ops/empty.h>
#include <ATen/ops/empty_like.h>
#include <ATen/ops/zeros.h>
#include <c10/util/Exception.h>
#include <torch/library.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>
#include <vector>

namespace {

constexpr int kMaxTile = 32;
constexpr int kMaxPixels = kMaxTile * kMaxTile;

struct Params {
  int64_t cameras, height, width, tile_size, tiles_x, tiles_y;
  double alpha_max, alpha_min, t_min;
};

// How far beyond sigma_max the chords reach (see Footprint).
constexpr double kChordMargin = 0.05;

// floor / ceil of a double known to lie within int64 range: plain conversions (std::floor is a libm call on
// baseline x86-64, and these run once per row of every intersection).
inline int64_t floor_to_int(double v) {
  const int64_t i = static_cast<int64_t>(v);
  return i - (v < static_cast<double>(i));
}
inline int64_t ceil_to_int(double v) {
  const int64_t i = static_cast<int64_t>(v);
  return i + (v > static_cast<double>(i));
}

// Eight pixels of a tile row as one value (GCC/Clang vector extensions): one AVX2 register for float, or two SSE2
// ones in the baseline build. Arithmetic is lane-wise IEEE: each lane computes what a per-pixel loop computes.
constexpr int kBlock = 8;
template <typename scalar_t>
struct LaneTypes;
template <>
struct LaneTypes<float> {
  typedef float V __attribute__((vector_size(kBlock * sizeof(float))));
  typedef int32_t I __attribute__((vector_size(kBlock * sizeof(int32_t))));
};
template <>
struct LaneTypes<double> {
  typedef double V __attribute__((vector_size(kBlock * sizeof(double))));
  typedef int64_t I __attribute__((vector_size(kBlock * sizeof(int64_t))));
};
template <typename scalar_t>
using Lanes = typename LaneTypes<scalar_t>::V;
// A comparison's result on Lanes: a signed integer per lane (-1 true, 0 false) of the same width.
template <typename scalar_t>
using LaneInts = typename LaneTypes<scalar_t>::I;

template <typename V>
inline V load_lanes(const void* from) {
  V v;
  std::memcpy(&v, from, sizeof(v));
  return v;
}

template <typename scalar_t>
inline Lanes<scalar_t> splat_lanes(scalar_t v) {
  return Lanes<scalar_t>{} + v;
}

template <typename I>
inline bool all_lanes_set(const I& m) {
  bool all = true;
  for (int j = 0; j < kBlock; ++j) all &= m[j] != 0;
  return all;
}

// exp(x) for x <= 0 in plain arithmetic, lane-wise (glibc's expf does not vectorise without -ffast-math).
// Cephes' expf: x = n ln2 + r, a polynomial for e^r, 2^n from the exponent bits; within 2 ulp of std::exp for
// x in [-87, 0], far below the 1e-5 the backends must agree to. Outside that range the value is meaningless
// (clamped exponent, no overflow traps), which is fine here: callers only use it after the sigma checks.
__attribute__((always_inline)) inline Lanes<float> exp_nonpositive(Lanes<float> x) {
  typedef LaneInts<float> I;
  const Lanes<float> n = (x * 1.44269504088896341f + 12582912.0f) - 12582912.0f;  // round to nearest
  const Lanes<float> r = (x - n * 0.693359375f) + n * 2.12194440e-4f;
  const Lanes<float> z = r * r;
  Lanes<float> y = r * 1.9875691500e-4f + 1.3981999507e-3f;
  y = y * r + 8.3334519073e-3f;
  y = y * r + 4.1665795894e-2f;
  y = y * r + 1.6666665459e-1f;
  y = y * r + 5.0000001201e-1f;
  y = y * z + r + 1.0f;
  I exponent = __builtin_convertvector(n, I);
  const I low = I{} - 126, high = I{} + 127;
  exponent = exponent < low ? low : exponent;
  exponent = exponent > high ? high : exponent;
  const I bits = (exponent + 127) << 23;
  return y * load_lanes<Lanes<float>>(&bits);
}
// float64 (the agreement tests' dtype): the library exp, lane by lane.
inline Lanes<double> exp_nonpositive(Lanes<double> x) {
  for (int j = 0; j < kBlock; ++j) x[j] = std::exp(x[j]);
  return x;
}

constexpr int kPlanes = 4;  // per-pixel feature planes in the lane loops (features padded with zeros to 4)
constexpr int kMaxBlocks = (kMaxTile + kBlock - 1) / kBlock;  // blocks per tile row
constexpr int kMaxCells = kMaxTile * kMaxBlocks;             // (row, block) cells per tile
constexpr int kPrefetch = 16;  // tile-list entries read ahead (TileCells::build)

// What the blending needs of one projected Gaussian, gathered once per call into one record (64 bytes in float: one
// cache line), because tile lists visit Gaussians in depth order, scattered over the input arrays. The alpha >=
// alpha_min ellipse is here too: it does not depend on the tile (a log and two square roots per Gaussian instead of
// per tile-list entry).
enum RecordKind : int32_t { kNever = 0, kEllipse = 1, kEveryPixel = 2 };

template <typename scalar_t>
struct alignas(16 * sizeof(scalar_t)) Record {
  scalar_t mx, my, a, b, c, opacity;
  scalar_t sigma_cut;  // sigma_max + 1e-3, sigma_max = ln(opacity / alpha_min): the lanes' first rejection test
  scalar_t feature[kPlanes];  // zero-padded
  scalar_t half_width, half_height;  // of the chord ellipse's bounding box around (mx, my), px
  scalar_t inv_a, two_a_sigma;       // for its chords (Footprint::row)
  int32_t kind;  // kNever: opacity < alpha_min; kEveryPixel: not an ellipse, every pixel is tested in full
};

template <typename scalar_t>
Record<scalar_t> record_of(const scalar_t* mean, const scalar_t* conic, scalar_t opacity, const scalar_t* feature,
                           int F, const Params& p) {
  Record<scalar_t> r{};
  r.mx = mean[0], r.my = mean[1], r.a = conic[0], r.b = conic[1], r.c = conic[2], r.opacity = opacity;
  for (int f = 0; f < kPlanes; ++f) r.feature[f] = f < F ? feature[f] : scalar_t(0);
  if (!(static_cast<double>(opacity) >= p.alpha_min)) return r;  // kNever (NaN too)
  const double sigma_max = std::log(static_cast<double>(opacity) / p.alpha_min);
  const double sigma_chord = sigma_max + kChordMargin;
  const double a = conic[0], b = conic[1], c = conic[2];
  const double det = a * c - b * b;
  if (!(det > 0.0 && a > 0.0 && c > 0.0)) {
    r.kind = kEveryPixel;
    r.sigma_cut = std::numeric_limits<scalar_t>::infinity();
    return r;
  }
  r.kind = kEllipse;
  r.sigma_cut = static_cast<scalar_t>(sigma_max + 1e-3);
  r.inv_a = static_cast<scalar_t>(1.0 / a);
  r.two_a_sigma = static_cast<scalar_t>(2.0 * a * sigma_chord);
  // The ellipse spans +-sqrt(2 sigma_chord cov_yy) in y around my and +-sqrt(2 sigma_chord cov_xx) in x around mx,
  // cov = conic^-1 (cov_yy = a / det, cov_xx = c / det).
  r.half_height = static_cast<scalar_t>(std::sqrt(2.0 * sigma_chord * a / det));
  r.half_width = static_cast<scalar_t>(std::sqrt(2.0 * sigma_chord * c / det));
  return r;
}

// Every Gaussian's Record into `out` (G of them), in parallel.
template <typename scalar_t>
void records_of(const scalar_t* means2d, const scalar_t* conics, const scalar_t* opacities,
                const scalar_t* features, int F, int64_t G, const Params& p, int threads, Record<scalar_t>* out) {
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int64_t g = 0; g < G; ++g) {
    out[g] = record_of(means2d + 2 * g, conics + 3 * g, opacities[g], features + F * g, F, p);
  }
}

// Where in a tile a Gaussian can reach alpha >= alpha_min, i.e. sigma <= sigma_max = ln(opacity / alpha_min):
// the rows of that ellipse's bounding box and, per row, the columns of its chord, computed for the slightly larger
// ellipse sigma <= sigma_max + kChordMargin. A pixel outside it has sigma above sigma_max by more than float
// rounding could hide, so the per-pixel test would reject it anyway: visiting only the chord gives the per-pixel
// loop's result. The lanes' sigma_cut (sigma_max + 1e-3) lets a pixel skip the rest of the test when sigma alone
// rejects it.
template <typename scalar_t>
struct Footprint {
  const Record<scalar_t>* r;
  int64_t y_lo, y_hi;  // rows of the bounding box within the tile
  int64_t x_lo, x_hi;  // columns of the bounding box within the tile (the whole tile width if no ellipse)
  int64_t x0, x1;

  // Column range [*lo, *hi) of row y within the tile; empty when *lo >= *hi.
  void row(int64_t y, int64_t* lo, int64_t* hi) const {
    *lo = x0, *hi = x1;
    if (r->kind != kEllipse) return;
    // 0.5 a dx^2 + b dy dx + 0.5 c dy^2 <= sigma_chord with dx = mx - px, dy = my - py, pixel centre px = x + 0.5:
    // px in [mx + (b dy -+ sqrt(disc)) / a], disc = b^2 dy^2 - a (c dy^2 - 2 sigma_chord) = 2 a sigma - det dy^2.
    const double a = r->a, b = r->b, c = r->c, inv_a = r->inv_a;
    const double dy = r->my - (static_cast<double>(y) + 0.5);
    const double disc = (b * b - a * c) * dy * dy + static_cast<double>(r->two_a_sigma);
    if (disc < 0.0) {
      *hi = *lo;
      return;
    }
    const double half = std::sqrt(disc) * inv_a;
    const double centre = r->mx - 0.5 + b * inv_a * dy;  // integer x = px - 0.5
    const double left = std::max<double>(x0 - 1, std::min<double>(x1 + 1, centre - half));
    const double right = std::max<double>(x0 - 1, std::min<double>(x1 + 1, centre + half));
    *lo = std::max<int64_t>(x0, ceil_to_int(left));
    *hi = std::min<int64_t>(x1, floor_to_int(right) + 1);
  }
};

// The footprint of Gaussian `r` in tile [x0, x1) x [y0, y1); false when it cannot reach the tile.
template <typename scalar_t>
inline bool footprint(const Record<scalar_t>& r, int64_t x0, int64_t y0, int64_t x1, int64_t y1,
                      Footprint<scalar_t>* fp) {
  if (r.kind == kNever) return false;
  fp->r = &r;
  fp->x0 = x0, fp->x1 = x1, fp->y_lo = y0, fp->y_hi = y1, fp->x_lo = x0, fp->x_hi = x1;
  if (r.kind == kEveryPixel) return true;
  const double top = std::max<double>(y0 - 1, std::min<double>(y1 + 1, r.my - r.half_height - 0.5));
  const double bottom = std::max<double>(y0 - 1, std::min<double>(y1 + 1, r.my + r.half_height - 0.5));
  fp->y_lo = std::max<int64_t>(y0, ceil_to_int(top));
  fp->y_hi = std::min<int64_t>(y1, floor_to_int(bottom) + 1);
  const double left = std::max<double>(x0 - 1, std::min<double>(x1 + 1, r.mx - r.half_width - 0.5));
  const double right = std::max<double>(x0 - 1, std::min<double>(x1 + 1, r.mx + r.half_width - 0.5));
  fp->x_lo = std::max<int64_t>(x0, ceil_to_int(left));
  fp->x_hi = std::min<int64_t>(x1, floor_to_int(right) + 1);
  return fp->y_lo < fp->y_hi && fp->x_lo < fp->x_hi;
}

// A tile's work, cell by cell. A cell is kBlock pixels of one tile row; its list holds the tile-list entries whose
// ellipse reaches those pixels, in list (depth) order. Each cell is then blended with its pixels' state in
// registers over its whole list. Blending Gaussian by Gaussian instead kept that state in memory, and each Gaussian
// waited on the previous one's stores to the same pixels (results/mapping/rasterizer_cells.json). A pixel outside
// an entry's chord would be rejected by the alpha test anyway (see Footprint), so the lists give the per-pixel
// loop's result. One per thread, reused over tiles.
template <typename scalar_t>
struct TileCells {
  std::vector<const Record<scalar_t>*> splats;  // the entries that reach the tile, in list order
  std::vector<int32_t> positions;               // ... their list positions relative to the tile's first entry
  std::vector<int32_t> cell_items[kMaxCells];   // per cell: indices into splats, increasing
  int blocks = 0;                               // blocks per tile row

  // The cells of tile [x0, x1) x [y0, y1) for entries [begin, end) of the tile list (`records` per Gaussian).
  void build(const Record<scalar_t>* records, const int64_t* ids, int64_t begin, int64_t end, int64_t x0,
             int64_t y0, int64_t x1, int64_t y1) {
    blocks = static_cast<int>((x1 - x0 + kBlock - 1) / kBlock);
    splats.clear();
    positions.clear();
    for (int c = 0; c < kMaxCells; ++c) cell_items[c].clear();
    for (int64_t k = begin; k < end; ++k) {
      if (k + kPrefetch < end) __builtin_prefetch(records + ids[k + kPrefetch]);  // scattered: fetch ahead
      const Record<scalar_t>& r = records[ids[k]];
      Footprint<scalar_t> fp;
      if (!footprint(r, x0, y0, x1, y1, &fp)) continue;
      const int32_t index = static_cast<int32_t>(splats.size());
      splats.push_back(&r);
      positions.push_back(static_cast<int32_t>(k - begin));
      const int box_first = static_cast<int>((fp.x_lo - x0) / kBlock);
      const int box_last = static_cast<int>((fp.x_hi - 1 - x0) / kBlock);
      for (int64_t y = fp.y_lo; y < fp.y_hi; ++y) {
        int first = box_first, last = box_last;
        if (first != last) {  // only a box wider than one block needs the row's chord (a square root)
          int64_t lo, hi;
          fp.row(y, &lo, &hi);
          if (lo >= hi) continue;
          first = static_cast<int>((lo - x0) / kBlock), last = static_cast<int>((hi - 1 - x0) / kBlock);
        }
        std::vector<int32_t>* cell = cell_items + (y - y0) * blocks;
        for (int block = first; block <= last; ++block) cell[block].push_back(index);
      }
    }
  }

  // The cells of `rows` tile rows, flat, for the backward pass (CellsView): [splat count, cell count, positions
  // of the splats, item count per cell (row-major), the items of every cell in turn].
  void serialize(int64_t rows, std::vector<int32_t>* out) const {
    const int n_cells = static_cast<int>(rows) * blocks;
    size_t n_items = 0;
    for (int c = 0; c < n_cells; ++c) n_items += cell_items[c].size();
    out->clear();
    out->reserve(2 + positions.size() + n_cells + n_items);
    out->push_back(static_cast<int32_t>(positions.size()));
    out->push_back(n_cells);
    out->insert(out->end(), positions.begin(), positions.end());
    for (int c = 0; c < n_cells; ++c) out->push_back(static_cast<int32_t>(cell_items[c].size()));
    for (int c = 0; c < n_cells; ++c) out->insert(out->end(), cell_items[c].begin(), cell_items[c].end());
  }
};

// One tile's serialized cells (TileCells::serialize), read in place.
struct CellsView {
  int32_t n_splats, n_cells;
  const int32_t* positions;  // n_splats
  const int32_t* counts;     // n_cells
  const int32_t* items;      // the cells' items in turn

  explicit CellsView(const int32_t* data)
      : n_splats(data[0]), n_cells(data[1]), positions(data + 2), counts(data + 2 + data[0]),
        items(data + 2 + data[0] + data[1]) {}
};

// Tile `tile` of a call (tiles numbered camera by camera, row-major): its camera and pixel box [x0, x1) x [y0, y1).
struct TileBox {
  int64_t camera, x0, y0, x1, y1;
};
inline TileBox tile_box(int64_t tile, const Params& p) {
  const int64_t tiles_per_camera = p.tiles_x * p.tiles_y;
  const int64_t camera = tile / tiles_per_camera, within = tile % tiles_per_camera;
  const int64_t x0 = (within % p.tiles_x) * p.tile_size, y0 = (within / p.tiles_x) * p.tile_size;
  return {camera, x0, y0, std::min(x0 + p.tile_size, p.width), std::min(y0 + p.tile_size, p.height)};
}

// 0, 1, ..., kBlock - 1: each lane's column within its cell.
template <typename scalar_t>
inline Lanes<scalar_t> lane_indices() {
  Lanes<scalar_t> lane;
  for (int j = 0; j < kBlock; ++j) lane[j] = scalar_t(j);
  return lane;
}

// sigma of splat s at the lanes' pixel centres (x = x_first + lane + 0.5, y fixed: dy = my - (y + 0.5)).
template <typename scalar_t>
inline Lanes<scalar_t> lane_sigma(const Record<scalar_t>& s, const Lanes<scalar_t>& pixel_x, scalar_t pixel_y,
                                  Lanes<scalar_t>* dx, scalar_t* dy) {
  *dx = s.mx - pixel_x;
  *dy = s.my - pixel_y;
  return scalar_t(0.5) * (s.a * *dx * *dx + s.c * *dy * *dy) + s.b * *dx * *dy;
}

template <typename scalar_t, int F>
void forward_kernel(const Record<scalar_t>* records, const scalar_t* backgrounds, const int64_t* ids,
                    const int64_t* offsets, const Params& p, int threads, scalar_t* out, scalar_t* alphas,
                    scalar_t* t_final, int64_t* last, std::vector<std::vector<int32_t>>* tile_cells) {
  typedef Lanes<scalar_t> V;
  typedef LaneInts<scalar_t> I;
  const int64_t n_tiles = p.cameras * p.tiles_x * p.tiles_y;
  const scalar_t alpha_max = p.alpha_max, alpha_min = p.alpha_min, t_min = p.t_min;
  const V lane = lane_indices<scalar_t>();
  tile_cells->resize(n_tiles);
#pragma omp parallel num_threads(threads)
  {
    TileCells<scalar_t> cells;
#pragma omp for schedule(dynamic, 1)
    for (int64_t tile = 0; tile < n_tiles; ++tile) {
      const auto [camera, x0, y0, x1, y1] = tile_box(tile, p);
      const int64_t begin = offsets[tile];
      cells.build(records, ids, begin, offsets[tile + 1], x0, y0, x1, y1);
      cells.serialize(y1 - y0, &(*tile_cells)[tile]);
      for (int64_t y = y0; y < y1; ++y) {
        const scalar_t pixel_y = static_cast<scalar_t>(y) + scalar_t(0.5);
        for (int block = 0; block < cells.blocks; ++block) {
          const int64_t xb = x0 + block * kBlock;
          const int cell = static_cast<int>(y - y0) * cells.blocks + block;
          const V pixel_x = (static_cast<scalar_t>(xb) + lane) + scalar_t(0.5);
          V T = splat_lanes<scalar_t>(1), acc0 = V{}, acc1 = V{}, acc2 = V{}, acc3 = V{};
          I stop = I{};
          I done = I{};  // lanes past the image's right edge start done: they never blend
          for (int j = 0; j < kBlock; ++j) done[j] = xb + j < x1 ? 0 : -1;
          const std::vector<int32_t>& items = cells.cell_items[cell];
          for (size_t it = 0; it < items.size(); ++it) {
            const Record<scalar_t>& s = *cells.splats[items[it]];
            const int32_t position = cells.positions[items[it]];
            V dx;
            scalar_t dy;
            const V sigma = lane_sigma(s, pixel_x, pixel_y, &dx, &dy);
            V alpha = s.opacity * exp_nonpositive(-sigma);
            alpha = alpha > alpha_max ? splat_lanes(alpha_max) : alpha;
            const V next_t = T * (scalar_t(1) - alpha);
            const I use = (done == 0) & (sigma >= scalar_t(0)) & (sigma <= s.sigma_cut) & (alpha >= alpha_min);
            const I halt = use & (next_t < t_min);
            const I add = use & ~halt;
            const V w = add ? alpha * T : V{};
            acc0 += w * s.feature[0];
            acc1 += w * s.feature[1];
            acc2 += w * s.feature[2];
            acc3 += w * s.feature[3];
            T = add ? next_t : T;
            stop = add ? I{} + (position + 1) : stop;
            done |= halt;
            // every 8 entries: stop once all lanes are done (later entries would change nothing)
            if ((it & 7) == 7 && all_lanes_set(done)) break;
          }
          const V planes[kPlanes] = {acc0, acc1, acc2, acc3};
          for (int j = 0; j < kBlock && xb + j < x1; ++j) {
            const int64_t pixel = (camera * p.height + y) * p.width + xb + j;
            for (int f = 0; f < F; ++f) {
              const scalar_t bg = backgrounds ? backgrounds[camera * F + f] : scalar_t(0);
              out[pixel * F + f] = planes[f][j] + T[j] * bg;
            }
            t_final[pixel] = T[j];
            alphas[pixel] = 1 - T[j];
            last[pixel] = begin + stop[j];
          }
        }
      }
    }
  }
}

// Gradient slots per intersection: d/dmean (2), d/dconic (3), d/dopacity (1), d/dfeature (F).
template <int F>
constexpr int kSlot = 6 + F;

constexpr int kTerms = 6 + kPlanes;  // per-lane gradient terms: mean x, y; conic a, b, c; opacity; 4 planes

// The standard reverse pass, cell by cell: each cell's list is walked back from its pixels' last blended entry,
// T recovered by dividing out each alpha and the "behind" light accumulated; a splat's gradient terms are added
// lane-wise into its own kTerms vectors (`sums`, memory per tile, no dependency between consecutive entries) and
// summed over lanes once per splat, after all cells, into its intersection's slot.
template <typename scalar_t, int F>
void backward_kernel(const Record<scalar_t>* records, const int32_t* cells_data, const int64_t* cells_offsets,
                     const scalar_t* backgrounds, const int64_t* ids, const int64_t* offsets, const scalar_t* t_final,
                     const int64_t* last, const scalar_t* grad_out, const scalar_t* grad_alpha, const Params& p,
                     int threads, scalar_t* slots) {
  typedef Lanes<scalar_t> V;
  typedef LaneInts<scalar_t> I;
  const int64_t n_tiles = p.cameras * p.tiles_x * p.tiles_y;
  const scalar_t alpha_max = p.alpha_max, alpha_min = p.alpha_min;
  const V lane = lane_indices<scalar_t>();
#pragma omp parallel num_threads(threads)
  {
    std::vector<V> sums;
#pragma omp for schedule(dynamic, 1)
    for (int64_t tile = 0; tile < n_tiles; ++tile) {
      const auto [camera, x0, y0, x1, y1] = tile_box(tile, p);
      const int64_t begin = offsets[tile];
      // This tile owns slots [begin, offsets[tile + 1]); clearing them here keeps the work in parallel.
      std::fill(slots + begin * kSlot<F>, slots + offsets[tile + 1] * kSlot<F>, scalar_t(0));
      // the forward pass's cells of this tile
      const CellsView cells(cells_data + cells_offsets[tile]);
      const int blocks = static_cast<int>((x1 - x0 + kBlock - 1) / kBlock);
      sums.assign(static_cast<size_t>(cells.n_splats) * kTerms, V{});
      const int32_t* items = cells.items;
      for (int64_t y = y0; y < y1; ++y) {
        const scalar_t pixel_y = static_cast<scalar_t>(y) + scalar_t(0.5);
        for (int block = 0; block < blocks; ++block) {
          const int64_t xb = x0 + block * kBlock;
          const int cell = static_cast<int>(y - y0) * blocks + block;
          const int32_t n_items = cells.counts[cell];
          const int32_t* cell_items = items;
          items += n_items;
          if (n_items == 0) continue;
          const V pixel_x = (static_cast<scalar_t>(xb) + lane) + scalar_t(0.5);
          // the cell's pixels; lanes past the image's right edge stay inactive (stop 0) with zero gradients
          V T{}, behind{}, o0{}, o1{}, o2{}, o3{};
          I stop{};
          int32_t max_stop = 0;
          for (int j = 0; j < kBlock && xb + j < x1; ++j) {
            const int64_t pixel = (camera * p.height + y) * p.width + xb + j;
            T[j] = t_final[pixel];
            stop[j] = static_cast<int32_t>(last[pixel] - begin);
            max_stop = std::max<int32_t>(max_stop, static_cast<int32_t>(stop[j]));
            scalar_t g[kPlanes] = {0, 0, 0, 0}, bg_dot = 0;
            for (int f = 0; f < F; ++f) {
              g[f] = grad_out[pixel * F + f];
              if (backgrounds) bg_dot += backgrounds[camera * F + f] * g[f];
            }
            o0[j] = g[0], o1[j] = g[1], o2[j] = g[2], o3[j] = g[3];
            // alpha = 1 - T_final: its gradient enters like a background of value -grad_alpha.
            behind[j] = T[j] * (bg_dot - grad_alpha[pixel]);
          }
          for (int32_t it = n_items; it-- > 0;) {
            const int32_t index = cell_items[it];
            const int32_t position = cells.positions[index];
            if (position >= max_stop) continue;  // behind every pixel's last blended entry
            const Record<scalar_t>& s = records[ids[begin + position]];
            V dx;
            scalar_t dy;
            const V sigma = lane_sigma(s, pixel_x, pixel_y, &dx, &dy);
            const V gauss = exp_nonpositive(-sigma);
            const V raw = s.opacity * gauss;
            const V alpha = raw > alpha_max ? splat_lanes(alpha_max) : raw;
            const I active = (position < stop) & (sigma >= scalar_t(0)) & (sigma <= s.sigma_cut) &
                             (alpha >= alpha_min);
            const V inv_one_minus = scalar_t(1) / (scalar_t(1) - alpha);  // one division for both uses
            const V t_front = T * inv_one_minus;
            const V w = active ? alpha * t_front : V{};
            const V feature_dot = s.feature[0] * o0 + s.feature[1] * o1 + s.feature[2] * o2 + s.feature[3] * o3;
            const V g_alpha = t_front * feature_dot - behind * inv_one_minus;
            behind += w * feature_dot;
            T = active ? t_front : T;
            const I unclamped = active & (raw <= alpha_max);  // the clamp passes no gradient
            const V g_sigma = unclamped ? -alpha * g_alpha : V{};
            V* sum = sums.data() + static_cast<size_t>(index) * kTerms;
            sum[0] += (s.a * dx + s.b * dy) * g_sigma;
            sum[1] += (s.c * dy + s.b * dx) * g_sigma;
            sum[2] += scalar_t(0.5) * dx * dx * g_sigma;
            sum[3] += dx * dy * g_sigma;
            sum[4] += scalar_t(0.5) * dy * dy * g_sigma;
            sum[5] += unclamped ? gauss * g_alpha : V{};
            sum[6] += w * o0;
            sum[7] += w * o1;
            sum[8] += w * o2;
            sum[9] += w * o3;
          }
        }
      }
      for (int32_t index = 0; index < cells.n_splats; ++index) {
        scalar_t* slot = slots + (begin + cells.positions[index]) * kSlot<F>;
        const V* sum = sums.data() + index * kTerms;
        for (int t = 0; t < kSlot<F>; ++t) {
          scalar_t total = 0;
          for (int j = 0; j < kBlock; ++j) total += sum[t][j];
          slot[t] = total;
        }
      }
    }
  }
}

Params make_params(int64_t cameras, int64_t height, int64_t width, int64_t tile_size, double alpha_max,
                   double alpha_min, double t_min) {
  TORCH_CHECK(tile_size > 0 && tile_size <= kMaxTile, "tile_size must be in 1..", kMaxTile, ", got ", tile_size);
  Params p;
  p.cameras = cameras, p.height = height, p.width = width, p.tile_size = tile_size;
  p.tiles_x = (width + tile_size - 1) / tile_size, p.tiles_y = (height + tile_size - 1) / tile_size;
  p.alpha_max = alpha_max, p.alpha_min = alpha_min, p.t_min = t_min;
  return p;
}

void check_inputs(const at::Tensor& means2d, const at::Tensor& conics, const at::Tensor& opacities,
                  const at::Tensor& features, const c10::optional<at::Tensor>& backgrounds, const at::Tensor& ids,
                  const at::Tensor& offsets, const Params& p) {
  const auto dtype = means2d.scalar_type();
  TORCH_CHECK(dtype == at::kFloat || dtype == at::kDouble, "rasterize: float32 or float64 tensors expected");
  for (const at::Tensor* t : {&means2d, &conics, &opacities, &features}) {
    TORCH_CHECK(t->is_cpu() && t->is_contiguous() && t->scalar_type() == dtype,
                "rasterize: inputs must be contiguous CPU tensors of one dtype");
  }
  const int64_t G = means2d.size(0);
  TORCH_CHECK(means2d.dim() == 2 && means2d.size(1) == 2 && conics.size(0) == G && conics.size(1) == 3 &&
                  opacities.numel() == G && features.dim() == 2 && features.size(0) == G,
              "rasterize: means2d (G,2), conics (G,3), opacities (G,), features (G,F) expected");
  if (backgrounds) {
    TORCH_CHECK(backgrounds->is_contiguous() && backgrounds->scalar_type() == dtype &&
                    backgrounds->numel() == p.cameras * features.size(1),
                "rasterize: backgrounds must be contiguous (C,F)");
  }
  TORCH_CHECK(ids.scalar_type() == at::kLong && offsets.scalar_type() == at::kLong && ids.is_contiguous() &&
                  offsets.is_contiguous() && offsets.numel() == p.cameras * p.tiles_x * p.tiles_y + 1,
              "rasterize: gaussian_ids and tile_offsets must be contiguous int64, offsets (C*tiles+1,)");
}

#define DY3DGS_DISPATCH_FEATURES(F_RUNTIME, ...)                                        \
  switch (F_RUNTIME) {                                                                 \
    case 1: { constexpr int F = 1; __VA_ARGS__(); break; }                             \
    case 2: { constexpr int F = 2; __VA_ARGS__(); break; }                             \
    case 3: { constexpr int F = 3; __VA_ARGS__(); break; }                             \
    case 4: { constexpr int F = 4; __VA_ARGS__(); break; }                             \
    default: TORCH_CHECK(false, "rasterize: 1 to 4 feature channels supported, got ", F_RUNTIME); \
  }

// The per-Gaussian records of a call, in a byte tensor (the autograd function keeps it for the backward pass).
template <typename scalar_t>
at::Tensor records_tensor(const at::Tensor& means2d, const at::Tensor& conics, const at::Tensor& opacities,
                          const at::Tensor& features, const Params& p, int threads) {
  const int64_t G = means2d.size(0);
  auto bytes = at::empty({G * static_cast<int64_t>(sizeof(Record<scalar_t>))}, means2d.options().dtype(at::kByte));
  records_of(means2d.data_ptr<scalar_t>(), conics.data_ptr<scalar_t>(), opacities.data_ptr<scalar_t>(),
             features.data_ptr<scalar_t>(), static_cast<int>(features.size(1)), G, p, threads,
             reinterpret_cast<Record<scalar_t>*>(bytes.data_ptr()));
  return bytes;
}

// The tiles' serialized cells, concatenated -> (int32 data, int64 offsets per tile + 1).
std::tuple<at::Tensor, at::Tensor> cells_tensors(const std::vector<std::vector<int32_t>>& tile_cells,
                                                 const at::Tensor& ids) {
  auto offsets = at::empty({static_cast<int64_t>(tile_cells.size()) + 1}, ids.options());
  int64_t* o = offsets.data_ptr<int64_t>();
  o[0] = 0;
  for (size_t t = 0; t < tile_cells.size(); ++t) o[t + 1] = o[t] + static_cast<int64_t>(tile_cells[t].size());
  auto data = at::empty({o[tile_cells.size()]}, ids.options().dtype(at::kInt));
  int32_t* d = data.data_ptr<int32_t>();
  for (size_t t = 0; t < tile_cells.size(); ++t) {
    std::memcpy(d + o[t], tile_cells[t].data(), tile_cells[t].size() * sizeof(int32_t));
  }
  return {data, offsets};
}

// -> (image, alphas, t_final, last, records, cells, cell_offsets); the last three are for rasterize_backward.
std::tuple<at::Tensor, at::Tensor, at::Tensor, at::Tensor, at::Tensor, at::Tensor, at::Tensor> rasterize_forward(
    const at::Tensor& means2d, const at::Tensor& conics, const at::Tensor& opacities, const at::Tensor& features,
    const c10::optional<at::Tensor>& backgrounds, const at::Tensor& ids, const at::Tensor& offsets,
    int64_t cameras, int64_t height, int64_t width, int64_t tile_size, double alpha_max, double alpha_min,
    double t_min, int64_t threads) {
  const Params p = make_params(cameras, height, width, tile_size, alpha_max, alpha_min, t_min);
  check_inputs(means2d, conics, opacities, features, backgrounds, ids, offsets, p);
  const int64_t F_runtime = features.size(1);
  auto out = at::empty({cameras, height, width, F_runtime}, means2d.options());
  auto alphas = at::empty({cameras, height, width, 1}, means2d.options());
  auto t_final = at::empty({cameras, height, width}, means2d.options());
  auto last = at::empty({cameras, height, width}, ids.options());
  const int n_threads = static_cast<int>(std::max<int64_t>(1, threads));
  std::vector<std::vector<int32_t>> tile_cells;
  at::Tensor records;
  auto run = [&](auto zero) {
    using scalar_t = decltype(zero);
    records = records_tensor<scalar_t>(means2d, conics, opacities, features, p, n_threads);
    DY3DGS_DISPATCH_FEATURES(F_runtime, [&] {
      forward_kernel<scalar_t, F>(reinterpret_cast<const Record<scalar_t>*>(records.data_ptr()),
                                  backgrounds ? backgrounds->data_ptr<scalar_t>() : nullptr, ids.data_ptr<int64_t>(),
                                  offsets.data_ptr<int64_t>(), p, n_threads, out.data_ptr<scalar_t>(),
                                  alphas.data_ptr<scalar_t>(), t_final.data_ptr<scalar_t>(), last.data_ptr<int64_t>(),
                                  &tile_cells);
    });
  };
  if (means2d.scalar_type() == at::kFloat) {
    run(0.0f);
  } else {
    run(0.0);
  }
  auto [cells, cell_offsets] = cells_tensors(tile_cells, ids);
  return {out, alphas, t_final, last, records, cells, cell_offsets};
}

template <typename scalar_t, int F>
void sum_slots(const scalar_t* slots, const int64_t* ids, int64_t M, scalar_t* g_means, scalar_t* g_conics,
               scalar_t* g_opacities, scalar_t* g_features) {
  for (int64_t k = 0; k < M; ++k) {
    const scalar_t* slot = slots + k * kSlot<F>;
    const int64_t g = ids[k];
    g_means[2 * g] += slot[0], g_means[2 * g + 1] += slot[1];
    g_conics[3 * g] += slot[2], g_conics[3 * g + 1] += slot[3], g_conics[3 * g + 2] += slot[4];
    g_opacities[g] += slot[5];
    for (int f = 0; f < F; ++f) g_features[F * g + f] += slot[6 + f];
  }
}

std::tuple<at::Tensor, at::Tensor, at::Tensor, at::Tensor> rasterize_backward(
    const at::Tensor& means2d, const at::Tensor& conics, const at::Tensor& opacities, const at::Tensor& features,
    const c10::optional<at::Tensor>& backgrounds, const at::Tensor& ids, const at::Tensor& offsets,
    const at::Tensor& t_final, const at::Tensor& last, const at::Tensor& records, const at::Tensor& cells,
    const at::Tensor& cell_offsets, const at::Tensor& grad_out, const at::Tensor& grad_alpha, int64_t cameras,
    int64_t height, int64_t width, int64_t tile_size, double alpha_max, double alpha_min, double t_min,
    int64_t threads) {
  const Params p = make_params(cameras, height, width, tile_size, alpha_max, alpha_min, t_min);
  check_inputs(means2d, conics, opacities, features, backgrounds, ids, offsets, p);
  TORCH_CHECK(grad_out.is_contiguous() && grad_alpha.is_contiguous() && t_final.is_contiguous() &&
                  last.is_contiguous() && grad_out.scalar_type() == means2d.scalar_type() &&
                  grad_alpha.scalar_type() == means2d.scalar_type(),
              "rasterize_backward: gradients must be contiguous and of the inputs' dtype");
  const size_t record_size = means2d.scalar_type() == at::kFloat ? sizeof(Record<float>) : sizeof(Record<double>);
  TORCH_CHECK(records.scalar_type() == at::kByte && records.is_contiguous() &&
                  records.numel() == static_cast<int64_t>(means2d.size(0) * record_size) &&
                  cells.scalar_type() == at::kInt && cells.is_contiguous() && cell_offsets.is_contiguous() &&
                  cell_offsets.scalar_type() == at::kLong && cell_offsets.numel() == offsets.numel(),
              "rasterize_backward: records, cells and cell_offsets must be rasterize_forward's for these inputs");
  const int64_t F_runtime = features.size(1);
  const int64_t M = ids.numel();
  // Plain serial fills: at::zeros would start a parallel region per tensor, which costs far more than the fill
  // itself on a busy machine.
  auto g_means = at::empty_like(means2d), g_conics = at::empty_like(conics);
  auto g_opacities = at::empty_like(opacities), g_features = at::empty_like(features);
  auto slots = at::empty({M, 6 + F_runtime}, means2d.options());
  const int n_threads = static_cast<int>(std::max<int64_t>(1, threads));
  auto run = [&](auto zero) {
    using scalar_t = decltype(zero);
    for (at::Tensor* t : {&g_means, &g_conics, &g_opacities, &g_features}) {
      std::fill(t->data_ptr<scalar_t>(), t->data_ptr<scalar_t>() + t->numel(), scalar_t(0));
    }
    DY3DGS_DISPATCH_FEATURES(F_runtime, [&] {
      backward_kernel<scalar_t, F>(
          reinterpret_cast<const Record<scalar_t>*>(records.data_ptr()), cells.data_ptr<int32_t>(),
          cell_offsets.data_ptr<int64_t>(), backgrounds ? backgrounds->data_ptr<scalar_t>() : nullptr,
          ids.data_ptr<int64_t>(), offsets.data_ptr<int64_t>(), t_final.data_ptr<scalar_t>(),
          last.data_ptr<int64_t>(), grad_out.data_ptr<scalar_t>(), grad_alpha.data_ptr<scalar_t>(), p, n_threads,
          slots.data_ptr<scalar_t>());
      sum_slots<scalar_t, F>(slots.data_ptr<scalar_t>(), ids.data_ptr<int64_t>(), M, g_means.data_ptr<scalar_t>(),
                             g_conics.data_ptr<scalar_t>(), g_opacities.data_ptr<scalar_t>(),
                             g_features.data_ptr<scalar_t>());
    });
  };
  if (means2d.scalar_type() == at::kFloat) {
    run(0.0f);
  } else {
    run(0.0);
  }
  return {g_means, g_conics, g_opacities, g_features};
}

// `order` (Gaussian indices) sorted by depth, ties in index order (the order std::stable_sort gives).
template <typename scalar_t>
void stable_sort_by_depth(const scalar_t* depth, std::vector<int64_t>* order) {
  std::stable_sort(order->begin(), order->end(), [depth](int64_t l, int64_t r) { return depth[l] < depth[r]; });
}

template <typename scalar_t>
void sort_by_depth(const scalar_t* depth, std::vector<int64_t>* order) {
  stable_sort_by_depth(depth, order);
}

// float depths: a stable least-significant-digit radix sort on the bit patterns, 3 passes of 11 bits, several times
// faster than the comparison sort on a mapping step's ~100k Gaussians. Binned Gaussians lie in front of the near
// plane, so their depths are positive and their IEEE bit patterns order like the values; the comparison sort stays
// for anything else (NaN cannot reach here: its radius is 0).
template <>
void sort_by_depth<float>(const float* depth, std::vector<int64_t>* order) {
  const size_t n = order->size();
  for (const int64_t g : *order) {
    if (!(depth[g] > 0.0f)) {
      stable_sort_by_depth(depth, order);
      return;
    }
  }
  constexpr int kBits = 11, kBuckets = 1 << kBits;
  std::vector<uint32_t> keys(n), keys_next(n);
  std::vector<int64_t> next(n);
  for (size_t i = 0; i < n; ++i) std::memcpy(&keys[i], &depth[(*order)[i]], sizeof(uint32_t));
  std::vector<size_t> count(kBuckets);
  for (int shift = 0; shift < 32; shift += kBits) {
    std::fill(count.begin(), count.end(), 0);
    for (size_t i = 0; i < n; ++i) ++count[(keys[i] >> shift) & (kBuckets - 1)];
    size_t sum = 0;
    for (auto& c : count) {
      const size_t here = c;
      c = sum;
      sum += here;
    }
    for (size_t i = 0; i < n; ++i) {
      const size_t slot = count[(keys[i] >> shift) & (kBuckets - 1)]++;
      next[slot] = (*order)[i];
      keys_next[slot] = keys[i];
    }
    order->swap(next);
    keys.swap(keys_next);
  }
}

// Tile lists: Gaussians in (stable) depth order, distributed by counting sort over the tiles their 3-sigma square
// touches; the same lists, in the same order, as base.bin_gaussians.
template <typename scalar_t>
void bin_typed(const at::Tensor& means2d, const at::Tensor& radii, const at::Tensor& depths, int64_t n_per_camera,
               const Params& p, at::Tensor* ids_out, at::Tensor* offsets_out) {
  const int64_t G = means2d.size(0);
  const scalar_t* mean = means2d.data_ptr<scalar_t>();
  const scalar_t* depth = depths.data_ptr<scalar_t>();
  const int32_t* radius = radii.data_ptr<int32_t>();
  const int64_t tiles_per_camera = p.tiles_x * p.tiles_y;
  const scalar_t ts = static_cast<scalar_t>(p.tile_size);
  std::vector<int64_t> rect(4 * G, 0), order;
  order.reserve(G);
  for (int64_t g = 0; g < G; ++g) {
    if (radius[g] <= 0) continue;
    const scalar_t r = static_cast<scalar_t>(radius[g]);
    auto clamp_tile = [](scalar_t v, int64_t hi) {
      return static_cast<int64_t>(std::min<scalar_t>(std::max<scalar_t>(v, 0), static_cast<scalar_t>(hi)));
    };
    rect[4 * g] = clamp_tile(std::floor((mean[2 * g] - r) / ts), p.tiles_x);
    rect[4 * g + 1] = clamp_tile(std::floor((mean[2 * g + 1] - r) / ts), p.tiles_y);
    rect[4 * g + 2] = clamp_tile(std::ceil((mean[2 * g] + r) / ts), p.tiles_x);
    rect[4 * g + 3] = clamp_tile(std::ceil((mean[2 * g + 1] + r) / ts), p.tiles_y);
    if (rect[4 * g] < rect[4 * g + 2] && rect[4 * g + 1] < rect[4 * g + 3]) order.push_back(g);
  }
  sort_by_depth(depth, &order);
  const int64_t n_tiles = p.cameras * tiles_per_camera;
  *offsets_out = at::zeros({n_tiles + 1}, radii.options().dtype(at::kLong));
  int64_t* offsets = offsets_out->data_ptr<int64_t>();
  for (const int64_t g : order) {
    const int64_t base = (g / n_per_camera) * tiles_per_camera;
    for (int64_t ty = rect[4 * g + 1]; ty < rect[4 * g + 3]; ++ty)
      for (int64_t tx = rect[4 * g]; tx < rect[4 * g + 2]; ++tx) ++offsets[base + ty * p.tiles_x + tx + 1];
  }
  for (int64_t t = 0; t < n_tiles; ++t) offsets[t + 1] += offsets[t];
  *ids_out = at::empty({offsets[n_tiles]}, radii.options().dtype(at::kLong));
  int64_t* ids = ids_out->data_ptr<int64_t>();
  std::vector<int64_t> fill(offsets, offsets + n_tiles);
  for (const int64_t g : order) {
    const int64_t base = (g / n_per_camera) * tiles_per_camera;
    for (int64_t ty = rect[4 * g + 1]; ty < rect[4 * g + 3]; ++ty)
      for (int64_t tx = rect[4 * g]; tx < rect[4 * g + 2]; ++tx) ids[fill[base + ty * p.tiles_x + tx]++] = g;
  }
}

std::tuple<at::Tensor, at::Tensor> rasterize_bin(const at::Tensor& means2d, const at::Tensor& radii,
                                                 const at::Tensor& depths, int64_t cameras, int64_t height,
                                                 int64_t width, int64_t tile_size) {
  const Params p = make_params(cameras, height, width, tile_size, 0.0, 0.0, 0.0);
  TORCH_CHECK(means2d.is_contiguous() && radii.is_contiguous() && depths.is_contiguous() &&
                  radii.scalar_type() == at::kInt && depths.scalar_type() == means2d.scalar_type() &&
                  means2d.size(0) == radii.numel() && depths.numel() == radii.numel() && cameras > 0,
              "rasterize_bin: contiguous means2d (G,2), int32 radii (G,), depths (G,) of means2d's dtype expected");
  at::Tensor ids, offsets;
  const int64_t n_per_camera = radii.numel() / cameras;
  if (means2d.scalar_type() == at::kFloat) {
    bin_typed<float>(means2d, radii, depths, n_per_camera, p, &ids, &offsets);
  } else {
    TORCH_CHECK(means2d.scalar_type() == at::kDouble, "rasterize_bin: float32 or float64 expected");
    bin_typed<double>(means2d, radii, depths, n_per_camera, p, &ids, &offsets);
  }
  return {ids, offsets};
}

// ---------------------------------------------------------------------------------------------------------------
// EWA projection (the same math as base.project_gaussians), forward and backward, one Gaussian per iteration.

struct Camera {
  double R[9], t[3], fx, fy, cx, cy, lim_x_neg, lim_x_pos, lim_y_neg, lim_y_pos;
};

template <typename scalar_t>
Camera make_camera(const scalar_t* view, const scalar_t* K, int64_t width, int64_t height) {
  Camera cam;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) cam.R[3 * i + j] = view[4 * i + j];
    cam.t[i] = view[4 * i + 3];
  }
  cam.fx = K[0], cam.fy = K[4], cam.cx = K[2], cam.cy = K[5];
  const double tan_fovx = 0.5 * width / cam.fx, tan_fovy = 0.5 * height / cam.fy;
  cam.lim_x_neg = cam.cx / cam.fx + 0.3 * tan_fovx;
  cam.lim_x_pos = (width - cam.cx) / cam.fx + 0.3 * tan_fovx;
  cam.lim_y_neg = cam.cy / cam.fy + 0.3 * tan_fovy;
  cam.lim_y_pos = (height - cam.cy) / cam.fy + 0.3 * tan_fovy;
  return cam;
}

// Rotation of the normalised quaternion (w, x, y, z), row-major.
inline void quat_to_rotation(const double* q, double* R) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  R[0] = 1 - 2 * (y * y + z * z), R[1] = 2 * (x * y - w * z), R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z), R[4] = 1 - 2 * (x * x + z * z), R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y), R[7] = 2 * (y * z + w * x), R[8] = 1 - 2 * (x * x + y * y);
}

// Everything the forward pass computes for one Gaussian in one camera (kept in double: the backward recomputes).
struct Projected {
  double mc[3];        // camera-frame mean
  double cov_c[9];     // camera-frame covariance
  double J[6];         // 2x3 projection Jacobian
  double tx, ty;       // the (possibly clamped) x, y used by J
  bool clamp_x, clamp_y;
  double cov2d[3];     // a, b, c of the blurred 2D covariance
  double det;
  bool in_range;
};

template <typename scalar_t>
void project_one(const scalar_t* mean, const double* M /* R_q diag(s) */, const Camera& cam, double near_plane,
                 double far_plane, double eps2d, Projected* out) {
  for (int i = 0; i < 3; ++i) {
    out->mc[i] = cam.R[3 * i] * mean[0] + cam.R[3 * i + 1] * mean[1] + cam.R[3 * i + 2] * mean[2] + cam.t[i];
  }
  const double z = out->mc[2];
  out->in_range = z >= near_plane && z <= far_plane;
  if (!out->in_range) return;
  double cov[9], RM[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) cov[3 * i + j] = M[3 * i] * M[3 * j] + M[3 * i + 1] * M[3 * j + 1] + M[3 * i + 2] * M[3 * j + 2];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      RM[3 * i + j] = cam.R[3 * i] * cov[j] + cam.R[3 * i + 1] * cov[3 + j] + cam.R[3 * i + 2] * cov[6 + j];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      out->cov_c[3 * i + j] = RM[3 * i] * cam.R[3 * j] + RM[3 * i + 1] * cam.R[3 * j + 1] + RM[3 * i + 2] * cam.R[3 * j + 2];
  const double rz = 1.0 / z, rz2 = rz * rz;
  const double u = out->mc[0] * rz, v = out->mc[1] * rz;
  const double uc = std::min(cam.lim_x_pos, std::max(-cam.lim_x_neg, u));
  const double vc = std::min(cam.lim_y_pos, std::max(-cam.lim_y_neg, v));
  out->clamp_x = uc != u, out->clamp_y = vc != v;
  out->tx = z * uc, out->ty = z * vc;
  double* J = out->J;
  J[0] = cam.fx * rz, J[1] = 0, J[2] = -cam.fx * out->tx * rz2;
  J[3] = 0, J[4] = cam.fy * rz, J[5] = -cam.fy * out->ty * rz2;
  double JS[6];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j)
      JS[3 * i + j] = J[3 * i] * out->cov_c[j] + J[3 * i + 1] * out->cov_c[3 + j] + J[3 * i + 2] * out->cov_c[6 + j];
  out->cov2d[0] = JS[0] * J[0] + JS[1] * J[1] + JS[2] * J[2] + eps2d;
  out->cov2d[1] = JS[0] * J[3] + JS[1] * J[4] + JS[2] * J[5];
  out->cov2d[2] = JS[3] * J[3] + JS[4] * J[4] + JS[5] * J[5] + eps2d;
  out->det = out->cov2d[0] * out->cov2d[2] - out->cov2d[1] * out->cov2d[1];
}

inline void scaled_rotation(const double* q_raw, const double* s, double* qn, double* Rq, double* M) {
  const double norm = std::sqrt(q_raw[0] * q_raw[0] + q_raw[1] * q_raw[1] + q_raw[2] * q_raw[2] + q_raw[3] * q_raw[3]);
  for (int i = 0; i < 4; ++i) qn[i] = q_raw[i] / norm;
  quat_to_rotation(qn, Rq);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) M[3 * i + j] = Rq[3 * i + j] * s[j];
}

template <typename scalar_t>
void project_forward_typed(const at::Tensor& means, const at::Tensor& quats, const at::Tensor& scales,
                           const at::Tensor& viewmats, const at::Tensor& Ks, int64_t width, int64_t height,
                           double near_plane, double far_plane, double eps2d, int threads, at::Tensor& means2d,
                           at::Tensor& conics, at::Tensor& depths, at::Tensor& radii) {
  const int64_t N = means.size(0), C = viewmats.size(0);
  const scalar_t *mean = means.data_ptr<scalar_t>(), *quat = quats.data_ptr<scalar_t>(),
                 *scale = scales.data_ptr<scalar_t>();
  std::vector<Camera> cams;
  for (int64_t c = 0; c < C; ++c)
    cams.push_back(make_camera(viewmats.data_ptr<scalar_t>() + 16 * c, Ks.data_ptr<scalar_t>() + 9 * c, width, height));
  scalar_t *m2d = means2d.data_ptr<scalar_t>(), *con = conics.data_ptr<scalar_t>(), *dep = depths.data_ptr<scalar_t>();
  int32_t* rad = radii.data_ptr<int32_t>();
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int64_t n = 0; n < N; ++n) {
    double q[4] = {quat[4 * n], quat[4 * n + 1], quat[4 * n + 2], quat[4 * n + 3]};
    double s[3] = {scale[3 * n], scale[3 * n + 1], scale[3 * n + 2]};
    double qn[4], Rq[9], M[9];
    scaled_rotation(q, s, qn, Rq, M);
    for (int64_t c = 0; c < C; ++c) {
      const int64_t g = c * N + n;
      const Camera& cam = cams[c];
      Projected pr;
      project_one(mean + 3 * n, M, cam, near_plane, far_plane, eps2d, &pr);
      dep[g] = static_cast<scalar_t>(pr.mc[2]);
      rad[g] = 0;
      m2d[2 * g] = m2d[2 * g + 1] = 0;
      con[3 * g] = con[3 * g + 1] = con[3 * g + 2] = 0;
      if (!pr.in_range || !(pr.det > 0)) continue;
      const double rz = 1.0 / pr.mc[2];
      const double u = cam.fx * pr.mc[0] * rz + cam.cx, v = cam.fy * pr.mc[1] * rz + cam.cy;
      const double a = pr.cov2d[0], b = pr.cov2d[1], cc = pr.cov2d[2];
      m2d[2 * g] = u, m2d[2 * g + 1] = v;
      con[3 * g] = cc / pr.det, con[3 * g + 1] = -b / pr.det, con[3 * g + 2] = a / pr.det;
      const double mid = 0.5 * (a + cc);
      const double lambda_max = mid + std::sqrt(std::max(mid * mid - pr.det, 0.01));
      const double radius = std::ceil(3.0 * std::sqrt(std::max(lambda_max, 0.0)));
      if (radius <= 0 || u + radius <= 0 || u - radius >= width || v + radius <= 0 || v - radius >= height) continue;
      rad[g] = static_cast<int32_t>(std::min(radius, 1e9));
    }
  }
}

std::tuple<at::Tensor, at::Tensor, at::Tensor, at::Tensor> project_forward(
    const at::Tensor& means, const at::Tensor& quats, const at::Tensor& scales, const at::Tensor& viewmats,
    const at::Tensor& Ks, int64_t width, int64_t height, double near_plane, double far_plane, double eps2d,
    int64_t threads) {
  const auto dtype = means.scalar_type();
  for (const at::Tensor* t : {&means, &quats, &scales, &viewmats, &Ks}) {
    TORCH_CHECK(t->is_cpu() && t->is_contiguous() && t->scalar_type() == dtype,
                "project_forward: contiguous CPU tensors of one dtype expected");
  }
  const int64_t N = means.size(0), C = viewmats.size(0);
  auto means2d = at::empty({C, N, 2}, means.options());
  auto conics = at::empty({C, N, 3}, means.options());
  auto depths = at::empty({C, N}, means.options());
  auto radii = at::empty({C, N}, means.options().dtype(at::kInt));
  const int n_threads = static_cast<int>(std::max<int64_t>(1, threads));
  if (dtype == at::kFloat) {
    project_forward_typed<float>(means, quats, scales, viewmats, Ks, width, height, near_plane, far_plane, eps2d,
                                 n_threads, means2d, conics, depths, radii);
  } else {
    TORCH_CHECK(dtype == at::kDouble, "project_forward: float32 or float64 expected");
    project_forward_typed<double>(means, quats, scales, viewmats, Ks, width, height, near_plane, far_plane, eps2d,
                                  n_threads, means2d, conics, depths, radii);
  }
  return {means2d, conics, depths, radii};
}

template <typename scalar_t>
void project_backward_typed(const at::Tensor& means, const at::Tensor& quats, const at::Tensor& scales,
                            const at::Tensor& viewmats, const at::Tensor& Ks, int64_t width, int64_t height,
                            double near_plane, double far_plane, double eps2d, const at::Tensor& v_means2d,
                            const at::Tensor& v_conics, const at::Tensor& v_depths, int threads,
                            at::Tensor& v_means, at::Tensor& v_quats, at::Tensor& v_scales) {
  const int64_t N = means.size(0), C = viewmats.size(0);
  const scalar_t *mean = means.data_ptr<scalar_t>(), *quat = quats.data_ptr<scalar_t>(),
                 *scale = scales.data_ptr<scalar_t>();
  const scalar_t *vm2d = v_means2d.data_ptr<scalar_t>(), *vcon = v_conics.data_ptr<scalar_t>(),
                 *vdep = v_depths.data_ptr<scalar_t>();
  std::vector<Camera> cams;
  for (int64_t c = 0; c < C; ++c)
    cams.push_back(make_camera(viewmats.data_ptr<scalar_t>() + 16 * c, Ks.data_ptr<scalar_t>() + 9 * c, width, height));
  scalar_t *out_m = v_means.data_ptr<scalar_t>(), *out_q = v_quats.data_ptr<scalar_t>(),
           *out_s = v_scales.data_ptr<scalar_t>();
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int64_t n = 0; n < N; ++n) {
    double q[4] = {quat[4 * n], quat[4 * n + 1], quat[4 * n + 2], quat[4 * n + 3]};
    double s[3] = {scale[3 * n], scale[3 * n + 1], scale[3 * n + 2]};
    double qn[4], Rq[9], M[9];
    scaled_rotation(q, s, qn, Rq, M);
    double g_mean[3] = {0, 0, 0}, g_cov[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};  // world-frame gradients
    for (int64_t c = 0; c < C; ++c) {
      const int64_t g = c * N + n;
      const Camera& cam = cams[c];
      Projected pr;
      project_one(mean + 3 * n, M, cam, near_plane, far_plane, eps2d, &pr);
      double v_mc[3] = {0, 0, static_cast<double>(vdep[g])};
      double v_cov_c[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
      if (pr.in_range && pr.det > 0) {
        const double z = pr.mc[2], rz = 1.0 / z, rz2 = rz * rz, rz3 = rz2 * rz;
        const double vu = vm2d[2 * g], vv = vm2d[2 * g + 1];
        v_mc[0] += vu * cam.fx * rz;
        v_mc[1] += vv * cam.fy * rz;
        v_mc[2] += -(vu * cam.fx * pr.mc[0] + vv * cam.fy * pr.mc[1]) * rz2;
        // conic = cov2d^-1: dL/dcov2d = -Q V Q with V the symmetric gradient (off-diagonal split in two).
        const double Q[4] = {pr.cov2d[2] / pr.det, -pr.cov2d[1] / pr.det, -pr.cov2d[1] / pr.det, pr.cov2d[0] / pr.det};
        const double V[4] = {vcon[3 * g], 0.5 * vcon[3 * g + 1], 0.5 * vcon[3 * g + 1], vcon[3 * g + 2]};
        double QV[4], G[4];
        QV[0] = Q[0] * V[0] + Q[1] * V[2], QV[1] = Q[0] * V[1] + Q[1] * V[3];
        QV[2] = Q[2] * V[0] + Q[3] * V[2], QV[3] = Q[2] * V[1] + Q[3] * V[3];
        G[0] = -(QV[0] * Q[0] + QV[1] * Q[2]), G[1] = -(QV[0] * Q[1] + QV[1] * Q[3]);
        G[2] = -(QV[2] * Q[0] + QV[3] * Q[2]), G[3] = -(QV[2] * Q[1] + QV[3] * Q[3]);
        const double* J = pr.J;
        // cov2d = J cov_c J^T: dL/dcov_c = J^T G J, dL/dJ = 2 G J cov_c.
        double GJ[6];
        for (int i = 0; i < 2; ++i)
          for (int j = 0; j < 3; ++j) GJ[3 * i + j] = G[2 * i] * J[j] + G[2 * i + 1] * J[3 + j];
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) v_cov_c[3 * i + j] = J[i] * GJ[j] + J[3 + i] * GJ[3 + j];
        double vJ[6];
        for (int i = 0; i < 2; ++i)
          for (int j = 0; j < 3; ++j)
            vJ[3 * i + j] = 2.0 * (GJ[3 * i] * pr.cov_c[j] + GJ[3 * i + 1] * pr.cov_c[3 + j] + GJ[3 * i + 2] * pr.cov_c[6 + j]);
        const double v_tx = -vJ[2] * cam.fx * rz2, v_ty = -vJ[5] * cam.fy * rz2;
        v_mc[2] += -vJ[0] * cam.fx * rz2 - vJ[4] * cam.fy * rz2 + 2.0 * vJ[2] * cam.fx * pr.tx * rz3 +
                   2.0 * vJ[5] * cam.fy * pr.ty * rz3;
        // tx = z clamp(x / z): x itself when inside the limits, z * limit otherwise.
        if (pr.clamp_x) v_mc[2] += v_tx * pr.tx * rz; else v_mc[0] += v_tx;
        if (pr.clamp_y) v_mc[2] += v_ty * pr.ty * rz; else v_mc[1] += v_ty;
      }
      // mean_c = R mean + t, cov_c = R cov R^T.
      for (int j = 0; j < 3; ++j)
        g_mean[j] += cam.R[j] * v_mc[0] + cam.R[3 + j] * v_mc[1] + cam.R[6 + j] * v_mc[2];
      double RtV[9];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          RtV[3 * i + j] = cam.R[i] * v_cov_c[j] + cam.R[3 + i] * v_cov_c[3 + j] + cam.R[6 + i] * v_cov_c[6 + j];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          g_cov[3 * i + j] += RtV[3 * i] * cam.R[j] + RtV[3 * i + 1] * cam.R[3 + j] + RtV[3 * i + 2] * cam.R[6 + j];
    }
    // cov = M M^T: dL/dM = 2 dL/dcov M (dL/dcov symmetric); M = R_q diag(s).
    double vM[9], vR[9];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        vM[3 * i + j] = 2.0 * (g_cov[3 * i] * M[j] + g_cov[3 * i + 1] * M[3 + j] + g_cov[3 * i + 2] * M[6 + j]);
    for (int j = 0; j < 3; ++j) {
      double vs = 0;
      for (int i = 0; i < 3; ++i) {
        vR[3 * i + j] = vM[3 * i + j] * s[j];
        vs += vM[3 * i + j] * Rq[3 * i + j];
      }
      out_s[3 * n + j] = static_cast<scalar_t>(vs);
    }
    const double w = qn[0], x = qn[1], y = qn[2], z = qn[3];
    double vq[4];
    vq[0] = 2 * (-z * vR[1] + y * vR[2] + z * vR[3] - x * vR[5] - y * vR[6] + x * vR[7]);
    vq[1] = 2 * (y * vR[1] + z * vR[2] + y * vR[3] - 2 * x * vR[4] - w * vR[5] + z * vR[6] + w * vR[7] - 2 * x * vR[8]);
    vq[2] = 2 * (-2 * y * vR[0] + x * vR[1] + w * vR[2] + x * vR[3] + z * vR[5] - w * vR[6] + z * vR[7] - 2 * y * vR[8]);
    vq[3] = 2 * (-2 * z * vR[0] - w * vR[1] + x * vR[2] + w * vR[3] - 2 * z * vR[4] + y * vR[5] + x * vR[6] + y * vR[7]);
    // q_hat = q / |q|: remove the radial part and divide by the norm.
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const double radial = qn[0] * vq[0] + qn[1] * vq[1] + qn[2] * vq[2] + qn[3] * vq[3];
    for (int i = 0; i < 4; ++i) out_q[4 * n + i] = static_cast<scalar_t>((vq[i] - qn[i] * radial) / norm);
    for (int j = 0; j < 3; ++j) out_m[3 * n + j] = static_cast<scalar_t>(g_mean[j]);
  }
}

std::tuple<at::Tensor, at::Tensor, at::Tensor> project_backward(
    const at::Tensor& means, const at::Tensor& quats, const at::Tensor& scales, const at::Tensor& viewmats,
    const at::Tensor& Ks, int64_t width, int64_t height, double near_plane, double far_plane, double eps2d,
    const at::Tensor& v_means2d, const at::Tensor& v_conics, const at::Tensor& v_depths, int64_t threads) {
  const auto dtype = means.scalar_type();
  for (const at::Tensor* t : {&means, &quats, &scales, &viewmats, &Ks, &v_means2d, &v_conics, &v_depths}) {
    TORCH_CHECK(t->is_cpu() && t->is_contiguous() && t->scalar_type() == dtype,
                "project_backward: contiguous CPU tensors of one dtype expected");
  }
  auto v_means = at::empty_like(means), v_quats = at::empty_like(quats), v_scales = at::empty_like(scales);
  const int n_threads = static_cast<int>(std::max<int64_t>(1, threads));
  if (dtype == at::kFloat) {
    project_backward_typed<float>(means, quats, scales, viewmats, Ks, width, height, near_plane, far_plane, eps2d,
                                  v_means2d, v_conics, v_depths, n_threads, v_means, v_quats, v_scales);
  } else {
    project_backward_typed<double>(means, quats, scales, viewmats, Ks, width, height, near_plane, far_plane, eps2d,
                                   v_means2d, v_conics, v_depths, n_threads, v_means, v_quats, v_scales);
  }
  return {v_means, v_quats, v_scales};
}

}  // namespace

TORCH_LIBRARY(dy3dgs, m) {
  m.def(
      "project_forward(Tensor means, Tensor quats, Tensor scales, Tensor viewmats, Tensor Ks, int width, "
      "int height, float near_plane, float far_plane, float eps2d, int threads) -> (Tensor, Tensor, Tensor, Tensor)");
  m.def(
      "project_backward(Tensor means, Tensor quats, Tensor scales, Tensor viewmats, Tensor Ks, int width, "
      "int height, float near_plane, float far_plane, float eps2d, Tensor v_means2d, Tensor v_conics, "
      "Tensor v_depths, int threads) -> (Tensor, Tensor, Tensor)");
  m.def(
      "rasterize_bin(Tensor means2d, Tensor radii, Tensor depths, int cameras, int height, int width, "
      "int tile_size) -> (Tensor, Tensor)");
  m.def(
      "rasterize_forward(Tensor means2d, Tensor conics, Tensor opacities, Tensor features, Tensor? backgrounds, "
      "Tensor gaussian_ids, Tensor tile_offsets, int cameras, int height, int width, int tile_size, "
      "float alpha_max, float alpha_min, float t_min, int threads) -> (Tensor, Tensor, Tensor, Tensor, Tensor, Tensor, "
      "Tensor)");
  m.def(
      "rasterize_backward(Tensor means2d, Tensor conics, Tensor opacities, Tensor features, Tensor? backgrounds, "
      "Tensor gaussian_ids, Tensor tile_offsets, Tensor t_final, Tensor last, Tensor records, Tensor cells, "
      "Tensor cell_offsets, Tensor grad_out, Tensor grad_alpha, int cameras, int height, int width, int tile_size, "
      "float alpha_max, float alpha_min, float t_min, "
      "int threads) -> (Tensor, Tensor, Tensor, Tensor)");
}

TORCH_LIBRARY_IMPL(dy3dgs, CPU, m) {
  m.impl("project_forward", &project_forward);
  m.impl("project_backward", &project_backward);
  m.impl("rasterize_bin", &rasterize_bin);
  m.impl("rasterize_forward", &rasterize_forward);
  m.impl("rasterize_backward", &rasterize_backward);
}
