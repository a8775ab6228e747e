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
  // without the exact test.
  void row(const std::uint16_t* __restrict r, const float* __restrict xu, float bh, MaskRow& bits,
           simd::S16& valid) const {
    using simd::U16;
    constexpr int kBlock = 32;
    const float sb = scale * bh;
    std::uint16_t qa = 0, qb = 0;
    const bool open = window(sb, qa, qb);
    const U16 none = {};
    const U16 vmin = none + rmin, vspan = none + static_cast<std::uint16_t>(rmax - rmin), va = none + qa,
              vwin = none + static_cast<std::uint16_t>(qb - qa);
    bits = {};
    const V8 vzero = {};
    const V8 voff = vzero + off, vsa = vzero + sa, vsb = vzero + sb, vlo = vzero + lo_t, vhi = vzero + hi_t,
             vrmin = vzero + static_cast<float>(rmin), vrmax = vzero + static_cast<float>(rmax);
    for (int c = 0; c < kWidth; c += kBlock) {
      U16 q0, q1;
      std::memcpy(&q0, r + c, sizeof q0);
      std::memcpy(&q1, r + c + 16, sizeof q1);
      // unsigned wrap-around: q - a <= b - a is a <= q <= b; a true lane is -1
      valid -= ((q0 - vmin) <= vspan) + ((q1 - vmin) <= vspan);
      if (!open || !simd::any(((q0 - va) <= vwin) | ((q1 - va) <= vwin))) continue;
      std::uint32_t block = 0;
      for (int j = 0; j < kBlock; j += 8) {  // the exact test, eight pixels at a time
        V8 q, x8;
        simd::floats_from_raw(r + c + j, q);
        std::memcpy(&x8, xu + c + j, sizeof x8);
        const V8 t = voff - q;
        const V8 sk = vsa * x8 + vsb;
        const I8 in = (q >= vrmin) & (q <= vrmax) & (vlo * t < sk) & (sk <= vhi * t);
        block |= simd::bits_from_lanes(in) << j;
      }
      bits[static_cast<std::size_t>(c / 64)] |= std::uint64_t{block} << (c % 64);
    }
  }
};

constexpr int kGroup = 8;  // pixels tested together: a group without a candidate costs one load

// robot_to_field eight points at a time, in the same order of operations (the same floats); len and wid are
// the field's size, for border_distances.
struct FieldFrame8 {
  V8 px, py, c, s, len, wid;
  FieldFrame8(const std::optional<Pose2D>& pose, float cos_h, float sin_h, float length, float width) {
    const V8 zero = {};
    px = zero + (pose ? pose->x_mm : 0.0f);
    py = zero + (pose ? pose->y_mm : 0.0f);
    c = zero + cos_h;
    s = zero + sin_h;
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

FilterStats filter_field(const std::uint16_t* raw, const DepthModel& model, const RobotRays& rays,
                         const FloorPlane& floor, const FieldFilterConfig& cfg,
                         const std::optional<Pose2D>& pose, std::uint8_t* mask, VertexImage& vertices,
                         MaskRow* bits) {
  static_assert(kPixels % 8 == 0);
  FilterStats st;
  const float h_lo = static_cast<float>(cfg.floor_margin_mm);
  const float h_hi = static_cast<float>(cfg.max_height_mm);
  const float m = static_cast<float>(cfg.margin_mm);
  const float fx_lo = m, fx_hi = static_cast<float>(cfg.field_length_mm) - m;
  const float fy_lo = m, fy_hi = static_cast<float>(cfg.field_width_mm) - m;
  const float range = static_cast<float>(cfg.no_pose_max_range_mm);
  const float half_w = static_cast<float>(cfg.no_pose_half_width_mm);
  const float inflate = static_cast<float>(cfg.static_map_inflate_mm);
  const float cos_h = pose ? std::cos(pose->heading_rad) : 1.0f;
  const float sin_h = pose ? std::sin(pose->heading_rad) : 0.0f;
  const float length = static_cast<float>(cfg.field_length_mm),
              width = static_cast<float>(cfg.field_width_mm);
  const bool walls = pose && cfg.walls_enabled;
  const float w_lo = static_cast<float>(cfg.wall_height_mm) - 15.0f;
  const float w_hi = static_cast<float>(cfg.wall_height_mm) + 10.0f;

  // 1. Candidates from raw values alone (the wall-top band is included when faces are searched), row by row,
  // and right away (while the row is in the cache) 2. the exact vertices of the candidates and the height
  // test (paper: y > 0 and y <= 35 cm); wall-top samples on every 2nd row and column go to the face
  // histograms. The row bitsets then hold what pass 2 kept: pass 3 visits only their groups. Without a pose
  // and boxes, pass 2 also applies pass 3's window test while the vertices are in registers (a pass 3 that
  // re-reads them costs more than the test) and there is no pass 3.
  const bool boxes = !cfg.static_map.empty() || !cfg.self_mask.empty();
  const bool window_in_pass2 = !pose && !boxes;
  std::uint32_t wall_masked = 0, kept = 0, in_height = 0;
  const PixelGeometry g(model, rays, floor);
  const CandidateTest cand_test(model, g, walls ? std::min(h_lo, w_lo) : h_lo,
                                walls ? std::max(h_hi, w_hi) : h_hi);
  const float search = static_cast<float>(cfg.wall_search_mm);
  WallHistograms hist{search, std::min(kMaxWallBins, static_cast<int>(2.0f * search / kWallBin) + 1)};
  const FieldFrame8 field8(pose, cos_h, sin_h, length, width);
  {
    const V8 zero = {};
    const V8 vox = zero + g.ox, voy = zero + g.oy, vh0 = zero + g.h0, vax = zero + g.ax, vay = zero + g.ay,
             vah = zero + g.ah, vlo = zero + h_lo, vhi = zero + h_hi, vdoff = zero + model.depth_offset_f(),
             vdscale = zero + model.depth_scale_f(), vone = zero + 1.0f, vrange = zero + range,
             vhalf = zero + half_w, vsearch = zero + search;
    simd::S16 valid = {};
    // (compiled twice: with and without the window test, so the usual frame's loop carries none of it)
    const auto pass2 = [&](auto window_tag) {
      for (int v = 0; v < kHeight; ++v) {
        const auto r = static_cast<std::size_t>(v);
        MaskRow& row_bits = bits[r];
        cand_test.row(raw + v * kWidth, g.xu, g.bh[r], row_bits, valid);
        simd::rewrite_busy_groups_in_bits(row_bits, [&](int gi, std::uint32_t bits8) {
          const int u0 = gi * kGroup, i = v * kWidth + u0;
          V8 c, q;
          I8 was;
          std::memcpy(&c, g.xu + u0, sizeof c);
          simd::floats_from_raw(raw + i, q);
          simd::lanes_from_bits(bits8, was);
          // DepthModel::depth_mm by division, eight at a time (the same floats); a candidate's raw value is
          // valid (pass 1), the others get depth 0 as from the table
          const V8 t = vdoff - q;
          const V8 d = was ? vdscale / (was ? t : vone) : zero;
          // PixelGeometry::vertex, eight at a time, in the same order of operations (the same floats)
          const V8 x = vox + d * (c * vax + g.bx[r]), y = voy + d * (c * vay + g.by[r]),
                   h = vh0 + d * (c * vah + g.bh[r]);
          const I8 cand = was & (d > zero);
          const I8 keep = cand & (h > vlo) & (h <= vhi);
          // stored also for pixels off the mask (never read there)
          std::memcpy(vertices.x_mm() + i, &x, sizeof x);
          std::memcpy(vertices.y_mm() + i, &y, sizeof y);
          std::memcpy(vertices.h_mm() + i, &h, sizeof h);
          std::memcpy(vertices.depth_mm() + i, &d, sizeof d);
          if (walls && (v & 1) == 0) {  // wall-top samples on every 2nd row and column go to the histograms
            // (lanes whose bit is 0x55: the even columns)
            const I8 top = cand & (h >= zero + w_lo) & (h <= zero + w_hi);
            if (simd::bits_from_lanes(top) & 0x55u) {
              // robot_to_field and border_distances eight at a time (the same floats); only the samples
              // within the search distance of a border can land in a histogram
              V8 fx, fy;
              field8.to_field(x, y, fx, fy);
              const V8 s1 = field8.len - fx, s3 = field8.wid - fy;
              const I8 near = ((fx >= -vsearch) & (fx <= vsearch)) | ((s1 >= -vsearch) & (s1 <= vsearch)) |
                              ((fy >= -vsearch) & (fy <= vsearch)) | ((s3 >= -vsearch) & (s3 <= vsearch));
              for (std::uint32_t in = simd::bits_from_lanes(top & near) & 0x55u; in; in &= in - 1) {
                const int k = std::countr_zero(in);
                const float sd[kBorders] = {fx[k], s1[k], fy[k], s3[k]};
                hist.add(sd);
              }
            }
          }
          if constexpr (decltype(window_tag)::value) {  // pass 3's window test (below), the same floats
            const std::uint32_t in_window =
                simd::bits_from_lanes(keep & (x > zero) & (x <= vrange) & (y <= vhalf) & (y >= -vhalf));
            in_height += static_cast<std::uint32_t>(std::popcount(simd::bits_from_lanes(keep)));
            kept += static_cast<std::uint32_t>(std::popcount(in_window));
            return in_window;
          }
          return simd::bits_from_lanes(keep);
        });
      }
    };
    if (window_in_pass2) {
      pass2(std::true_type{});
    } else {
      pass2(std::false_type{});
    }
    for (int k = 0; k < 16; ++k) st.valid_depth += static_cast<std::uint32_t>(valid[k]);
  }
  if (walls) hist.estimate(cfg.wall_min_points, st.walls);

  // with a face found, points must stay clear of it (by mm or raw steps); otherwise the margin applies
  float face[kBorders];
  bool any_wall = false;
  for (int b = 0; b < kBorders; ++b) {
    face[b] = st.walls[b].found ? st.walls[b].offset_mm : -1e9f;
    any_wall = any_wall || st.walls[b].found;
  }
  const float clear_mm = static_cast<float>(cfg.wall_clearance_mm);
  const float clear_per_mm2 =
      static_cast<float>(cfg.wall_clearance_raw / (10.0 * model.constants().depth_scale_cm));

  // 3. Inside the field (or the no-pose window), clear of the walls, outside the static map and self-mask.
  // Branch-free where it can be: which side of a border a pixel falls is data, not a pattern.
  const float lim_lo[kBorders] = {st.walls[0].found ? -1e9f : fx_lo, st.walls[1].found ? -1e9f : -fx_hi,
                                  st.walls[2].found ? -1e9f : fy_lo, st.walls[3].found ? -1e9f : -fy_hi};
  // (without a pose and boxes, pass 2 did it)
  if (pose && !boxes) {  // eight pixels at a time, the same tests as below in the same order of operations
    const V8 zero = {};
    const V8 vclear = zero + clear_mm, vcpm = zero + clear_per_mm2;
    const I8 any = zero < (any_wall ? zero + 1.0f : zero);
    rewrite_busy_groups(bits, [&](int, int i, std::uint32_t bits8) {
      V8 x, y, d;
      I8 cand;
      simd::lanes_from_bits(bits8, cand);
      std::memcpy(&x, vertices.x_mm() + i, sizeof x);
      std::memcpy(&y, vertices.y_mm() + i, sizeof y);
      std::memcpy(&d, vertices.depth_mm() + i, sizeof d);
      V8 fx, fy;
      field8.to_field(x, y, fx, fy);
      const V8 t = d * d * vcpm;
      const V8 clear = vclear < t ? t : vclear;  // std::max(clear_mm, t)
      I8 wall = (fx < (zero + face[0]) + clear) | ((field8.len - fx) < (zero + face[1]) + clear) |
                (fy < (zero + face[2]) + clear) | ((field8.wid - fy) < (zero + face[3]) + clear);
      const I8 outside = (fx < zero + lim_lo[0]) | (-fx < zero + lim_lo[1]) | (fy < zero + lim_lo[2]) |
                         (-fy < zero + lim_lo[3]);
      wall = wall & any & cand;
      const I8 keep = cand & ~wall & ~outside;
      in_height += static_cast<std::uint32_t>(std::popcount(bits8));
      wall_masked += static_cast<std::uint32_t>(std::popcount(simd::bits_from_lanes(wall)));
      const std::uint32_t kept_bits = simd::bits_from_lanes(keep);
      kept += static_cast<std::uint32_t>(std::popcount(kept_bits));
      return kept_bits;
    });
  } else if (boxes) {
    rewrite_busy_groups(bits, [&](int, int i0, std::uint32_t bits8) {
      std::uint32_t kept_bits = 0;
      for (int i = i0; i < i0 + kGroup; ++i) {
        const bool cand = (bits8 >> (i - i0)) & 1u;
        const Vertex q = vertices.at(i);
        bool keep = cand, wall = false;
        if (pose) {
          float fx, fy, sb[kBorders];
          robot_to_field(*pose, q.x_mm, q.y_mm, cos_h, sin_h, fx, fy);
          border_distances(fx, fy, length, width, sb);
          const float clear = std::max(clear_mm, q.depth_mm * q.depth_mm * clear_per_mm2);
          // a border whose face was found replaces the margin on that side (lim_lo is then -inf)
          const float signed_f[kBorders] = {fx, -fx, fy, -fy};
          bool outside = false;
          for (int k = 0; k < kBorders; ++k) {
            wall |= sb[k] < face[k] + clear;
            outside |= signed_f[k] < lim_lo[k];
          }
          wall &= any_wall & cand;
          keep = cand & !wall & !outside;
          if (keep && boxes) {
            for (const Box3& bx : cfg.static_map) {
              if (fx >= bx.x_min - inflate && fx <= bx.x_max + inflate && fy >= bx.y_min - inflate &&
                  fy <= bx.y_max + inflate && q.h_mm >= bx.z_min && q.h_mm <= bx.z_max) {
                ++st.static_masked;
                keep = false;
                break;
              }
            }
          }
        } else {
          keep = cand & (q.x_mm > 0.0f) & (q.x_mm <= range) & (std::fabs(q.y_mm) <= half_w);
        }
        if (keep && boxes) {
          for (const Box3& bx : cfg.self_mask) {
            if (bx.contains(q.x_mm, q.y_mm, q.h_mm)) {
              ++st.self_masked;
              keep = false;
              break;
            }
          }
        }
        in_height += cand;
        wall_masked += wall;
        kept += keep;
        kept_bits |= std::uint32_t{keep} << (i - i0);
      }
      return kept_bits;
    });
  }
  if (mask) mask_bytes_from_bits(bits, mask);
  st.in_height = in_height;
  st.wall_masked = wall_masked;
  st.kept = kept;
  return st;
}

}  // namespace kp
