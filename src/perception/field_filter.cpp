// Stage 3b: per-pixel validity (paper section 4.1): height above the fitted floor, inside the field, not
// masked.
#include "kp/field_filter.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <utility>

#include "kp/simd.hpp"

namespace kp {

namespace {

constexpr float kWallBin = 5.0f;  // histogram bin of the face search (mm)
constexpr int kMaxWallBins = 128;

using simd::I8;
using simd::V8;

// Inward distance of a field point from each border (mm).
inline void border_distances(float fx, float fy, float length, float width, float s[kBorders]) {
  s[0] = fx;
  s[1] = length - fx;
  s[2] = fy;
  s[3] = width - fy;
}

// Histograms of the wall-top samples by inward distance from each border where the pose puts it.
struct WallHistograms {
  float search;
  int bins;
  int hist[kBorders][kMaxWallBins] = {};
  void add(const float s[kBorders]) {
    for (int b = 0; b < kBorders; ++b) {
      if (s[b] < -search || s[b] > search) continue;
      const int bin = static_cast<int>((s[b] + search) / kWallBin);
      if (bin >= 0 && bin < bins) ++hist[b][bin];
    }
  }
  // The face: the centroid of the histogram's peak (depth noise spreads it symmetrically).
  void estimate(int min_points, WallEstimate walls[kBorders]) const {
    for (int b = 0; b < kBorders; ++b) {
      int peak = 0;
      for (int k = 1; k < bins; ++k)
        if (hist[b][k] > hist[b][peak]) peak = k;
      // three bins around the peak hold the face's samples
      const int around =
          hist[b][peak] + (peak > 0 ? hist[b][peak - 1] : 0) + (peak + 1 < bins ? hist[b][peak + 1] : 0);
      walls[b] = {};
      if (around < min_points) continue;
      double sum = 0.0, n = 0.0;
      for (int k = std::max(0, peak - 3); k <= std::min(bins - 1, peak + 3); ++k) {
        sum += static_cast<double>(hist[b][k]) * (k + 0.5);
        n += hist[b][k];
      }
      walls[b].found = true;
      walls[b].offset_mm = -search + static_cast<float>(sum / n) * kWallBin;
      walls[b].points = static_cast<std::uint32_t>(around);
    }
  }
};

// Pass 1, over every pixel, branch-free so the compiler vectorises it: a superset of the pixels whose height
// above the floor lies in [lo, hi]. Along a pixel's ray the height is h = h0 + D k (PixelGeometry), and
// D = S / t with t = offset - raw, so lo < h <= hi is (lo - h0) t < S k <= (hi - h0) t: no division and no
// vertex. The band is widened by kSlack so that float rounding here never drops a pixel the exact test of
// pass 2 keeps. Returns the pixels with a valid raw value.
constexpr float kSlack = 1.0f;  // mm

// The constants of pass 1 (below), made once per frame.
struct CandidateTest {
  float scale, lo_t, hi_t, off, sa;
  std::uint16_t rmin, rmax;
  float xu_min, xu_max;       // range of x_u over the columns (1)
  double inv_lo_t, inv_hi_t;  // 1 / lo_t, 1 / hi_t (1 / mm)
  CandidateTest(const DepthModel& model, const PixelGeometry& g, float lo, float hi) {
    scale = model.depth_scale_f();  // D (mm) = scale / t
    lo_t = lo - kSlack - g.h0;
    hi_t = hi + kSlack - g.h0;
    off = model.depth_offset_f();
    rmin = model.raw_valid_min();
    rmax = model.raw_valid_max();
    sa = scale * g.ah;
    xu_min = model.ray_x_min();  // (g.xu is the model's table)
    xu_max = model.ray_x_max();
    inv_lo_t = lo_t != 0.0f ? 1.0 / lo_t : 0.0;
    inv_hi_t = hi_t != 0.0f ? 1.0 / hi_t : 0.0;
  }

  // The raw values [qa, qb] outside which no pixel of a row passes the test (false: none passes): for some
  // S k of the row's range [s_lo, s_hi], lo_t t < S k and S k <= hi_t t, so lo_t t < s_hi and
  // hi_t t >= s_lo, each a half-line of t = offset - raw; in double, widened by kWindowSlack raw steps
  // (float rounding in the exact test moves a threshold by far less).
  bool window(float sb, std::uint16_t& qa, std::uint16_t& qb) const {
    constexpr double kWindowSlack = 2.0;  // raw
    const double s1 = double{sa} * xu_min + sb, s2 = double{sa} * xu_max + sb;
    const double s_lo = std::min(s1, s2), s_hi = std::max(s1, s2);
    double t_lo = -1e9, t_hi = 1e9;
    // (by reciprocals made once: a double's rounding is far below the slack)
    if (lo_t > 0.0f) t_hi = std::min(t_hi, s_hi * inv_lo_t);
    if (lo_t < 0.0f) t_lo = std::max(t_lo, s_hi * inv_lo_t);
    if (hi_t > 0.0f) t_lo = std::max(t_lo, s_lo * inv_hi_t);
    if (hi_t < 0.0f) t_hi = std::min(t_hi, s_lo * inv_hi_t);
    const double q_lo = std::max(static_cast<double>(rmin), off - t_hi - kWindowSlack);
    const double q_hi = std::min(static_cast<double>(rmax), off - t_lo + kWindowSlack);
    if (!(q_lo <= q_hi)) return false;
    qa = static_cast<std::uint16_t>(std::floor(q_lo));
    qb = static_cast<std::uint16_t>(std::ceil(q_hi));
    return true;
  }

  // One row's bitset; counts the row's pixels with a valid raw value in valid (per lane; at most kHeight *
  // kWidth / 16 = 19 200). Blocks of 32 pixels none of whose raw values lies in the row's window are cleared
  // without the exact test. The window holds valid raw values only (window() clamps it to [rmin, rmax]) and
  // every raw value that passes, so a pixel passes when it is in the window and passes the exact test.
  void row(const std::uint16_t* __restrict r, const float* __restrict xu, float bh, MaskRow& bits,
           simd::S16& valid) const {
    using simd::S16;
    using simd::U16;
    constexpr int kBlock = 32;
    const float sb = scale * bh;
    std::uint16_t qa = 0, qb = 0;
    const bool open = window(sb, qa, qb);
    // a <= q <= b as one subtract and one signed compare: with wrap-around it is q - a <= b - a unsigned, and
    // an unsigned x <= y is the signed x - 0x8000 <= y - 0x8000 (mod 2^16); the tests give the lanes outside
    const auto biased = [](unsigned a) { return static_cast<std::uint16_t>(a - 0x8000u); };
    const U16 none = {};
    const U16 vmin = none + biased(rmin), va = none + biased(qa);
    const S16 snone = {};
    const S16 vspan = snone + static_cast<std::int16_t>(biased(rmax - rmin)),
              vwin = snone + static_cast<std::int16_t>(biased(qb - qa));
    bits = {};
    const V8 vzero = {};
    const V8 voff = vzero + off, vsa = vzero + sa, vsb = vzero + sb, vlo = vzero + lo_t, vhi = vzero + hi_t;
    S16 row_out = {};  // (a local sum: valid may alias bits)
    for (int c = 0; c < kWidth; c += kBlock) {
      U16 q0, q1;
      simd::load(r + c, q0);
      simd::load(r + c + 16, q1);
      row_out -= (simd::as_signed(q0 - vmin) > vspan) + (simd::as_signed(q1 - vmin) > vspan);
      const S16 out0 = simd::as_signed(q0 - va) > vwin, out1 = simd::as_signed(q1 - va) > vwin;
      if (!open || simd::all(out0 & out1)) continue;
      std::uint32_t block = 0;
      for (int j = 0; j < kBlock; j += 8) {  // the exact test, eight pixels at a time
        V8 q, x8;
        simd::floats_from_raw(r + c + j, q);
        simd::load(xu + c + j, x8);
        const V8 t = voff - q;
        const V8 sk = vsa * x8 + vsb;
        const I8 in = (vlo * t < sk) & (sk <= vhi * t);
        block |= simd::bits_from_lanes(in) << j;
      }
      block &= ~simd::bits_from_lanes(out0, out1);
      bits[static_cast<std::size_t>(c / 64)] |= std::uint64_t{block} << (c % 64);
    }
    valid += (snone + static_cast<std::int16_t>(kWidth / 16)) - row_out;  // each lane sees kWidth / 16 pixels
  }
};

constexpr int kGroup = 8;  // pixels tested together: a group without a candidate costs one load

// robot_to_field eight points at a time, in the same order of operations (the same floats); len and wid are
// the field's size, for border_distances.
struct FieldFrame8 {
  V8 px, py, c, s, len, wid;
  FieldFrame8(const std::optional<Pose2D>& pose, float length, float width) {
    const V8 zero = {};
    px = zero + (pose ? pose->x_mm : 0.0f);
    py = zero + (pose ? pose->y_mm : 0.0f);
    c = zero + (pose ? std::cos(pose->heading_rad) : 1.0f);
    s = zero + (pose ? std::sin(pose->heading_rad) : 0.0f);
    len = zero + length;
    wid = zero + width;
  }
  void to_field(const V8& x, const V8& y, V8& fx, V8& fy) const {
    fx = px + c * x - s * y;
    fy = py + s * x + c * y;
  }
};

}  // namespace

void mask_bytes_from_bits(const MaskRow* bits, std::uint8_t* mask) {
  std::memset(mask, 0, kPixels);
  for (int v = 0; v < kHeight; ++v) {
    simd::for_each_busy_group_in_bits(bits[v], [&](int g, std::uint32_t bits8) {
      const std::uint64_t bytes = simd::bytes_from_bits(bits8);
      std::memcpy(mask + v * kWidth + g * kGroup, &bytes, sizeof bytes);
    });
  }
}

namespace {

// Replaces the bits bits8 of every group g of kGroup pixels (first pixel index i) that holds a set bit by
// f(g, i, bits8), row by row, in order.
template <class F>
inline void rewrite_busy_groups(MaskRow* bits, F&& f) {
  for (int v = 0; v < kHeight; ++v) {
    simd::rewrite_busy_groups_in_bits(
        bits[v], [&](int g, std::uint32_t bits8) { return f(g, v * kWidth + g * kGroup, bits8); });
  }
}

}  // namespace

PixelGeometry::PixelGeometry(const DepthModel& model, const RobotRays& rays, const FloorPlane& floor)
    : xu(model.ray_x_table()) {
  const double inv = 1.0 / std::sqrt(1.0 + double{floor.a} * floor.a + double{floor.b} * floor.b);
  const Eigen::Matrix3d& r = rays.rotation();
  // height = (z - a x - b y - c) inv: the normal n = (-a, -b, 1) inv; per camera ray component: R^T n
  const Eigen::Vector3d n = Eigen::Vector3d(-double{floor.a}, -double{floor.b}, 1.0) * inv;
  const Eigen::Vector3d rn = r.transpose() * n;
  const Vec3f& o = rays.origin();
  ox = o.x;
  oy = o.y;
  h0 = static_cast<float>(n.x() * o.x + n.y() * o.y + n.z() * o.z - floor.c_mm * inv);
  ax = rays.column_term().x;  // x and y exactly as RobotRays::point computes them
  ay = rays.column_term().y;
  ah = static_cast<float>(rn.x());
  const float* yv = model.ray_y_table();
  for (std::size_t v = 0; v < static_cast<std::size_t>(kHeight); ++v) {
    bx[v] = rays.row_term(static_cast<int>(v)).x;
    by[v] = rays.row_term(static_cast<int>(v)).y;
    bh[v] = static_cast<float>(rn.y() * yv[v] - rn.z());
  }
}

namespace {

// The per-frame constants of the filter, derived once from the config, the pose and the floor.
struct FilterSetup {
  float h_lo, h_hi;     // height band (mm)
  float lim[kBorders];  // field margins as lower bounds of fx, -fx, fy, -fy (mm)
  float range, half_w;  // the no-pose window (mm)
  float inflate;        // static-map growth (mm)
  float w_lo, w_hi;     // wall-top band (mm)
  float search;         // face search distance (mm)
  bool walls, boxes, window_in_pass2;
  FilterSetup(const FieldFilterConfig& cfg, const std::optional<Pose2D>& pose) {
    h_lo = static_cast<float>(cfg.floor_margin_mm);
    h_hi = static_cast<float>(cfg.max_height_mm);
    const auto m = static_cast<float>(cfg.margin_mm);
    const float fx_hi = static_cast<float>(cfg.field_length_mm) - m;
    const float fy_hi = static_cast<float>(cfg.field_width_mm) - m;
    lim[0] = m;
    lim[1] = -fx_hi;
    lim[2] = m;
    lim[3] = -fy_hi;
    range = static_cast<float>(cfg.no_pose_max_range_mm);
    half_w = static_cast<float>(cfg.no_pose_half_width_mm);
    inflate = static_cast<float>(cfg.static_map_inflate_mm);
    w_lo = static_cast<float>(cfg.wall_height_mm) - 15.0f;
    w_hi = static_cast<float>(cfg.wall_height_mm) + 10.0f;
    search = static_cast<float>(cfg.wall_search_mm);
    walls = pose && cfg.walls_enabled;
    boxes = !cfg.static_map.empty() || !cfg.self_mask.empty();
    window_in_pass2 = !pose && !boxes;
  }
};

// The pixel counters of passes 2 and 3.
struct FilterCounts {
  std::uint32_t wall_masked = 0, kept = 0, in_height = 0;
  // the vector passes' counts lane by lane, as minus the sums of their lane masks (true is -1) (a vector
  // subtract where a bit count costs a table walk on the x86-64 baseline and a round trip through a vector
  // register on ARM); at most kPixels / 8 per lane
  I8 lanes_wall_masked{}, lanes_kept{}, lanes_in_height{};
  void add_lanes() {
    for (int k = 0; k < 8; ++k) {
      wall_masked += static_cast<std::uint32_t>(lanes_wall_masked[k]);
      kept += static_cast<std::uint32_t>(lanes_kept[k]);
      in_height += static_cast<std::uint32_t>(lanes_in_height[k]);
    }
  }
};

// With a face found, points must stay clear of it (by mm or raw steps) and the face replaces the margin on
// its side; otherwise the margin applies.
struct BorderLimits {
  float face[kBorders];
  float lim_lo[kBorders];
  bool any_wall = false;
  unsigned found = 0;  // bit k: border k's face was found
  float clear_mm, clear_per_mm2;
  BorderLimits(const FilterSetup& s, const FilterStats& st, const FieldFilterConfig& cfg,
               const DepthModel& m) {
    for (int b = 0; b < kBorders; ++b) {
      face[b] = st.walls[b].found ? st.walls[b].offset_mm : -1e9f;
      lim_lo[b] = st.walls[b].found ? -1e9f : s.lim[b];
      any_wall = any_wall || st.walls[b].found;
      found |= st.walls[b].found ? 1u << b : 0u;
    }
    clear_mm = static_cast<float>(cfg.wall_clearance_mm);
    clear_per_mm2 = static_cast<float>(cfg.wall_clearance_raw / (10.0 * m.constants().depth_scale_cm));
  }
};

// Pass 2's broadcast constants: the vertex geometry, the height band, the window and the face search.
struct Pass2Constants {
  V8 zero{}, ox, oy, h0, ax, ay, ah, lo, hi, doff, dscale, range, half, search, w_lo, w_hi;
  Pass2Constants(const PixelGeometry& g, const DepthModel& model, const FilterSetup& s) {
    ox = zero + g.ox, oy = zero + g.oy, h0 = zero + g.h0, ax = zero + g.ax, ay = zero + g.ay;
    ah = zero + g.ah, lo = zero + s.h_lo, hi = zero + s.h_hi, doff = zero + model.depth_offset_f();
    dscale = zero + model.depth_scale_f(), range = zero + s.range;
    half = zero + s.half_w, search = zero + s.search, w_lo = zero + s.w_lo, w_hi = zero + s.w_hi;
  }
};

// Wall-top samples among eight vertices (lanes top, even columns only) within the search distance of a
// border go to the face histograms: robot_to_field and border_distances eight at a time (the same floats).
[[gnu::always_inline]] inline void add_wall_samples(const Pass2Constants& k, const FieldFrame8& field8,
                                                    const I8& top, const V8& x, const V8& y,
                                                    WallHistograms& hist) {
  V8 fx, fy;
  field8.to_field(x, y, fx, fy);
  const V8 s1 = field8.len - fx, s3 = field8.wid - fy;
  const V8 vs = k.search;
  const I8 near = ((fx >= -vs) & (fx <= vs)) | ((s1 >= -vs) & (s1 <= vs)) | ((fy >= -vs) & (fy <= vs)) |
                  ((s3 >= -vs) & (s3 <= vs));
  for (std::uint32_t in = simd::bits_from_lanes(top & near) & 0x55u; in; in &= in - 1) {
    const int j = std::countr_zero(in);
    const float sd[kBorders] = {fx[j], s1[j], fy[j], s3[j]};
    hist.add(sd);
  }
}

// What pass 2 reads and writes for one frame.
struct Pass2 {
  const FilterSetup& s;
  const PixelGeometry& g;
  const Pass2Constants& k;
  const FieldFrame8& field8;
  const std::uint16_t* raw;
  VertexImage& vertices;
  WallHistograms& hist;
  FilterCounts& n;
};

// Pass 2 for the candidates bits8 of one group of eight (row v, first column u0): the exact vertices, the
// height test, wall-top samples on every 2nd row and column, and (kWindow) pass 3's no-pose window test.
// Pass 3's window counts in pass 2 (lane by lane, as FilterCounts).
struct WindowLanes {
  I8 in_height{}, kept{};
};

template <bool kWindow>
[[gnu::always_inline]] inline std::uint32_t vertex_group(const Pass2& p, int v, int u0, std::uint32_t bits8,
                                                         WindowLanes& counts) {
  const Pass2Constants& k = p.k;
  const auto r = static_cast<std::size_t>(v);
  const int i = v * kWidth + u0;
  V8 c, q;
  I8 was;
  simd::load(p.g.xu + u0, c);
  simd::floats_from_raw(p.raw + i, q);
  simd::lanes_from_bits(bits8, was);
  // DepthModel::depth_mm by division, eight at a time (the same floats); a candidate's raw value is valid
  // (pass 1), so its depth is positive (DepthModel: every raw value in the valid range has one); the others
  // get depth 0 as from the table (their quotient, maybe of a zero t, is dropped)
  const V8 t = k.doff - q;
  const V8 d = simd::zero_unless(was, k.dscale / t);
  // PixelGeometry::vertex, eight at a time, in the same order of operations (the same floats)
  const V8 x = k.ox + d * (c * k.ax + p.g.bx[r]), y = k.oy + d * (c * k.ay + p.g.by[r]),
           h = k.h0 + d * (c * k.ah + p.g.bh[r]);
  const I8& cand = was;
  const I8 keep = cand & (h > k.lo) & (h <= k.hi);
  // stored also for pixels off the mask (never read there)
  simd::store(p.vertices.x_mm() + i, x);
  simd::store(p.vertices.y_mm() + i, y);
  simd::store(p.vertices.h_mm() + i, h);
  simd::store(p.vertices.depth_mm() + i, d);
  if (p.s.walls && (v & 1) == 0) {  // (lanes whose bit is 0x55: the even columns)
    const I8 top = cand & (h >= k.w_lo) & (h <= k.w_hi);
    if (simd::bits_from_lanes(top) & 0x55u) add_wall_samples(k, p.field8, top, x, y, p.hist);
  }
  if constexpr (kWindow) {  // pass 3's window test (below), the same floats
    const I8 in_window = keep & (x > k.zero) & (x <= k.range) & (y <= k.half) & (y >= -k.half);
    counts.in_height -= keep;
    counts.kept -= in_window;
    return simd::bits_from_lanes(in_window);
  }
  return simd::bits_from_lanes(keep);
}

// Passes 1 and 2, row by row: the candidates from raw values alone (the wall-top band is included when faces
// are searched), and right away (while the row is in the cache) the exact vertices of the candidates and
// the height test (paper: y > 0 and y <= 35 cm). Returns the pixels with a valid raw value.
template <bool kWindow>
[[gnu::always_inline]] inline std::uint32_t vertex_pass(const Pass2& p, const CandidateTest& cand_test,
                                                        MaskRow* bits) {
  simd::S16 valid = {};
  WindowLanes counts;
  for (int v = 0; v < kHeight; ++v) {
    MaskRow& row_bits = bits[static_cast<std::size_t>(v)];
    cand_test.row(p.raw + v * kWidth, p.g.xu, p.g.bh[static_cast<std::size_t>(v)], row_bits, valid);
    simd::rewrite_busy_groups_in_bits(row_bits, [&](int gi, std::uint32_t bits8) {
      return vertex_group<kWindow>(p, v, gi * kGroup, bits8, counts);
    });
  }
  p.n.lanes_in_height += counts.in_height;
  p.n.lanes_kept += counts.kept;
  std::uint32_t n = 0;
  for (int k = 0; k < 16; ++k) n += static_cast<std::uint32_t>(valid[k]);
  return n;
}

// Pass 3 with a pose and no boxes, eight pixels at a time: inside the field, clear of the walls (the same
// tests as field_test below, in the same order of operations). kFound has bit k set when border k's face was
// found: that border gets the wall test and no margin test, the others the margin test alone. The test
// left out is false for every point field_test sees (its face or its margin is at -1e9 mm, and a vertex
// lies within the depth model's range, under 10^6 mm), so the result is field_test's.
template <unsigned kFound>
void field_pass(const BorderLimits& b, const FieldFrame8& field8, const VertexImage& vertices, MaskRow* bits,
                FilterCounts& n) {
  const V8 zero = {};
  const V8 vclear = zero + b.clear_mm, vcpm = zero + b.clear_per_mm2;
  I8 in_height{}, wall_masked{}, kept{};
  rewrite_busy_groups(bits, [&](int, int i, std::uint32_t bits8) {
    V8 x, y, d;
    I8 cand;
    simd::lanes_from_bits(bits8, cand);
    simd::load(vertices.x_mm() + i, x);
    simd::load(vertices.y_mm() + i, y);
    simd::load(vertices.depth_mm() + i, d);
    V8 fx, fy;
    field8.to_field(x, y, fx, fy);
    I8 wall = {}, outside = {};
    if constexpr (kFound != 0) {
      const V8 t = d * d * vcpm;
      const V8 clear = simd::max_of(t, vclear);  // std::max(clear_mm, t)
      if constexpr ((kFound & 1u) != 0) wall = wall | (fx < (zero + b.face[0]) + clear);
      if constexpr ((kFound & 2u) != 0) wall = wall | ((field8.len - fx) < (zero + b.face[1]) + clear);
      if constexpr ((kFound & 4u) != 0) wall = wall | (fy < (zero + b.face[2]) + clear);
      if constexpr ((kFound & 8u) != 0) wall = wall | ((field8.wid - fy) < (zero + b.face[3]) + clear);
      wall = wall & cand;
    }
    if constexpr ((kFound & 1u) == 0) outside = outside | (fx < zero + b.lim_lo[0]);
    if constexpr ((kFound & 2u) == 0) outside = outside | (-fx < zero + b.lim_lo[1]);
    if constexpr ((kFound & 4u) == 0) outside = outside | (fy < zero + b.lim_lo[2]);
    if constexpr ((kFound & 8u) == 0) outside = outside | (-fy < zero + b.lim_lo[3]);
    const I8 keep = cand & ~wall & ~outside;
    in_height -= cand;
    wall_masked -= wall;
    kept -= keep;
    return simd::bits_from_lanes(keep);
  });
  n.lanes_in_height += in_height;
  n.lanes_wall_masked += wall_masked;
  n.lanes_kept += kept;
}

using FieldPass = void (*)(const BorderLimits&, const FieldFrame8&, const VertexImage&, MaskRow*,
                           FilterCounts&);

// field_pass for each set of found faces (bit k: border k).
template <unsigned... kFound>
constexpr std::array<FieldPass, sizeof...(kFound)> field_passes(std::integer_sequence<unsigned, kFound...>) {
  return {&field_pass<kFound>...};
}
constexpr auto kFieldPasses = field_passes(std::make_integer_sequence<unsigned, 1u << kBorders>{});

// One pixel's field test at field point (fx, fy): inside the field and clear of the walls (sets wall when a
// face drops it).
bool field_test(const BorderLimits& b, const FieldFilterConfig& cfg, float fx, float fy, const Vertex& q,
                bool& wall) {
  float sb[kBorders];
  border_distances(fx, fy, static_cast<float>(cfg.field_length_mm), static_cast<float>(cfg.field_width_mm),
                   sb);
  const float clear = std::max(b.clear_mm, q.depth_mm * q.depth_mm * b.clear_per_mm2);
  // a border whose face was found replaces the margin on that side (lim_lo is then -inf)
  const float signed_f[kBorders] = {fx, -fx, fy, -fy};
  bool outside = false;
  for (int k = 0; k < kBorders; ++k) {
    wall |= sb[k] < b.face[k] + clear;
    outside |= signed_f[k] < b.lim_lo[k];
  }
  wall &= b.any_wall;
  return !wall && !outside;
}

// Whether a field point at height h lies in a static-map box (grown by inflate in x and y) that applies to
// the robot's team.
bool in_static_map(const FieldFilterConfig& cfg, float inflate, float fx, float fy, float h) {
  for (const Box3& bx : cfg.static_map)
    if ((bx.team < 0 || bx.team == cfg.team) && fx >= bx.x_min - inflate && fx <= bx.x_max + inflate &&
        fy >= bx.y_min - inflate && fy <= bx.y_max + inflate && h >= bx.z_min && h <= bx.z_max)
      return true;
  return false;
}

// What pass 3 with boxes reads for one frame.
struct BoxPass {
  const FilterSetup& s;
  const BorderLimits& b;
  const FieldFilterConfig& cfg;
  const std::optional<PoseTransform>& pose;
  const VertexImage& vertices;
};

// Pass 3 with boxes, pixel by pixel: the field test (or the no-pose window), then the static map and the
// self-mask.
bool box_test(const BoxPass& p, const Vertex& q, bool& wall, FilterStats& st) {
  if (!p.pose) return (q.x_mm > 0.0f) & (q.x_mm <= p.s.range) & (std::fabs(q.y_mm) <= p.s.half_w);
  float fx, fy;
  p.pose->to_field(q.x_mm, q.y_mm, fx, fy);
  if (!field_test(p.b, p.cfg, fx, fy, q, wall)) return false;
  if (in_static_map(p.cfg, p.s.inflate, fx, fy, q.h_mm)) {
    ++st.static_masked;
    return false;
  }
  return true;
}

void box_pass(const BoxPass& p, MaskRow* bits, FilterCounts& n, FilterStats& st) {
  rewrite_busy_groups(bits, [&](int, int i0, std::uint32_t bits8) {
    std::uint32_t kept_bits = 0;
    for (int i = i0; i < i0 + kGroup; ++i) {
      if (!((bits8 >> (i - i0)) & 1u)) continue;
      const Vertex q = p.vertices.at(i);
      bool wall = false;
      bool keep = box_test(p, q, wall, st);
      if (keep && std::any_of(p.cfg.self_mask.begin(), p.cfg.self_mask.end(),
                              [&](const Box3& bx) { return bx.contains(q.x_mm, q.y_mm, q.h_mm); })) {
        ++st.self_masked;
        keep = false;
      }
      ++n.in_height;
      n.wall_masked += wall;
      n.kept += keep;
      kept_bits |= std::uint32_t{keep} << (i - i0);
    }
    return kept_bits;
  });
}

}  // namespace

FilterStats KP_AVX2_ENTRY(filter_field)(const FilterInput& in, const FieldFilterConfig& cfg,
                                        const FilterOutput& out) {
  KP_DISPATCH(filter_field_avx2(in, cfg, out));
  static_assert(kPixels % 8 == 0);
  FilterStats st;
  const FilterSetup s(cfg, in.pose);
  const PixelGeometry g(in.model, in.rays, in.floor);
  const CandidateTest cand_test(in.model, g, s.walls ? std::min(s.h_lo, s.w_lo) : s.h_lo,
                                s.walls ? std::max(s.h_hi, s.w_hi) : s.h_hi);
  WallHistograms hist{s.search, std::min(kMaxWallBins, static_cast<int>(2.0f * s.search / kWallBin) + 1)};
  const FieldFrame8 field8(in.pose, static_cast<float>(cfg.field_length_mm),
                           static_cast<float>(cfg.field_width_mm));
  FilterCounts n;
  // 1-2. The row bitsets then hold what pass 2 kept: pass 3 visits only their groups. Without a pose and
  // boxes, pass 2 also applies pass 3's window test while the vertices are in registers (a pass 3 that
  // re-reads them costs more than the test) and there is no pass 3.
  const Pass2Constants k(g, in.model, s);
  const Pass2 p2{s, g, k, field8, in.raw, out.vertices, hist, n};
  st.valid_depth = s.window_in_pass2 ? vertex_pass<true>(p2, cand_test, out.bits)
                                     : vertex_pass<false>(p2, cand_test, out.bits);
  if (s.walls) hist.estimate(cfg.wall_min_points, st.walls);

  // 3. Inside the field (or the no-pose window), clear of the walls, outside the static map and self-mask.
  // Branch-free where it can be: which side of a border a pixel falls is data, not a pattern.
  const BorderLimits b(s, st, cfg, in.model);
  if (in.pose && !s.boxes) {
    kFieldPasses[b.found](b, field8, out.vertices, out.bits, n);
  } else if (s.boxes) {
    std::optional<PoseTransform> t;
    if (in.pose) t.emplace(*in.pose);
    box_pass({s, b, cfg, t, out.vertices}, out.bits, n, st);
  }
  if (out.mask) mask_bytes_from_bits(out.bits, out.mask);
  n.add_lanes();
  st.in_height = n.in_height;
  st.wall_masked = n.wall_masked;
  st.kept = n.kept;
  return st;
}

}  // namespace kp
