// Stage 4: RLE + union-find labelling (paper section 4.2) and the join of stacked parts (a king's two
// halves).
#include "kp/labeling.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "kp/simd.hpp"

namespace kp {

namespace {

// The smallest (or largest) of the eight lanes, in three shuffle steps; as std::min / std::max would give.
template <bool kMax>
inline float fold(const simd::V8& v) {
  simd::V8 m = v;
  simd::V8 other;
  auto step = [&m, &other]() { m = kMax ? simd::max_of(m, other) : simd::min_of(m, other); };
  simd::swap_halves(m, other);
  step();
  simd::swap_pairs(m, other);
  step();
  simd::swap_neighbours(m, other);
  step();
  return m[0];
}
inline float fold_min(const simd::V8& v) {
  return fold<false>(v);
}
inline float fold_max(const simd::V8& v) {
  return fold<true>(v);
}

}  // namespace

namespace {

using simd::D4;

// One cluster's statistics over its runs of at least eight pixels, eight lanes at a time, kept in registers
// from its first such run to its last and folded into the Cluster once: minimum, maximum and the nearest
// vertex exactly as Cluster::add() gives them; the sums in another order (float lanes per run, then double
// lanes).
class RunAccumulator {
 public:
  using I8 = simd::I8;
  using V8 = simd::V8;
  using NF = simd::NativeF;
  using NI = simd::NativeI;

  explicit RunAccumulator(const VertexImage& v) : v_(v) {}

  // The n >= 8 consecutive vertices from pixel i: chunks of eight; one that would go past the run's end is
  // moved back to end there (minimum, maximum and nearest do not mind a pixel seen twice, the sums take only
  // its new lanes). The extent above kUpperHeightMm (pawns never reach it) is a second walk over the run,
  // made once the cluster has a vertex that high: fewer live registers in the first (one NEON register holds
  // four lanes).
  void add_run(int i, int n) {
    pixels_ += static_cast<std::uint32_t>(n);
    V8 sx = zero_, sy = zero_, x, y;
    int k = 0;
    for (; k + 8 <= n; k += 8) {
      chunk(i + k, lane_ + (i + k), x, y);
      sx += x;
      sy += y;
    }
    if (k < n) {
      const I8 at = lane_ + (i + n - 8);
      chunk(i + n - 8, at, x, y);
      const I8 fresh = at >= i + k;
      sx += simd::select(fresh, x, zero_);
      sy += simd::select(fresh, y, zero_);
    }
    D4 lo, hi;
    simd::halves_to_doubles(sx, lo, hi);
    sum_x_ += lo + hi;
    simd::halves_to_doubles(sy, lo, hi);
    sum_y_ += lo + hi;
    if (!simd::any(simd::widen(hi_h_) > upper_)) return;
    for (k = 0; k < n; k += 8) upper_chunk(k + 8 <= n ? i + k : i + n - 8);
  }

  /// Adds what was accumulated to c; c's nearest vertex (if any) is pixel c_nearest_at.
  void fold_into(Cluster& c, int c_nearest_at) const;

 private:
  // The chunk at s (pixel indices at): minimum, maximum and nearest, one native register of lanes at a time
  // into one register each (see simd::NativeF: their states stay in registers); its x and y for the sums.
  void chunk(int s, const I8& at, V8& x, V8& y) {
    V8 h;
    simd::load(v_.x_mm() + s, x);
    simd::load(v_.y_mm() + s, y);
    simd::load(v_.h_mm() + s, h);
    const V8 d2 = x * x + y * y;
    for (int g = 0; g < simd::kNativePerV8; ++g) {
      const NF hg = simd::native_group(h, g), xg = simd::native_group(x, g), yg = simd::native_group(y, g);
      const NF dg = simd::native_group(d2, g);
      const NI ag = simd::native_group(at, g);
      lo_h_ = simd::min_of(hg, lo_h_);
      hi_h_ = simd::max_of(hg, hi_h_);
      lo_x_ = simd::min_of(xg, lo_x_);
      hi_x_ = simd::max_of(xg, hi_x_);
      lo_y_ = simd::min_of(yg, lo_y_);
      hi_y_ = simd::max_of(yg, hi_y_);
      // a lane's pixel indices only grow along the walk (the runs in image order, a run's chunks in order,
      // its moved-back last chunk after them), so on a tie the earlier pixel stays: the first nearer one wins
      const NI nearer = dg < best_;
      best_ = simd::min_of(dg, best_);
      best_at_ = simd::select(nearer, ag, best_at_);
    }
  }

  // The extent and bearing span of the lanes above kUpperHeightMm of the chunk at s.
  void upper_chunk(int s) {
    V8 h;
    simd::load(v_.h_mm() + s, h);
    const I8 up = h > upper_;
    if (!simd::any(up)) return;
    V8 x, y;
    simd::load(v_.x_mm() + s, x);
    simd::load(v_.y_mm() + s, y);
    ulx_ = simd::select(up, simd::min_of(x, ulx_), ulx_);
    uhx_ = simd::select(up, simd::max_of(x, uhx_), uhx_);
    uly_ = simd::select(up, simd::min_of(y, uly_), uly_);
    uhy_ = simd::select(up, simd::max_of(y, uhy_), uhy_);
    const I8 ahead = up & (x > one_);
    const V8 t = y / simd::select(ahead, x, one_);
    ult_ = simd::select(ahead, simd::min_of(t, ult_), ult_);
    uht_ = simd::select(ahead, simd::max_of(t, uht_), uht_);
  }

  const VertexImage& v_;
  const V8 zero_ = {}, one_ = zero_ + 1.0f, big_ = zero_ + 1e9f, upper_ = zero_ + kUpperHeightMm;
  const I8 lane_ = {0, 1, 2, 3, 4, 5, 6, 7};
  std::uint32_t pixels_ = 0;
  D4 sum_x_ = {}, sum_y_ = {};
  const NF nbig_ = NF{} + 1e9f;
  NF lo_h_ = nbig_, hi_h_ = -nbig_, lo_x_ = nbig_, hi_x_ = -nbig_, lo_y_ = nbig_, hi_y_ = -nbig_;
  NF best_ = NF{} + 1e18f;
  NI best_at_ = {};  // per lane: the first pixel at the best distance
  V8 ulx_ = big_, uhx_ = -big_, uly_ = big_, uhy_ = -big_, ult_ = big_, uht_ = -big_;
};

void RunAccumulator::fold_into(Cluster& c, int c_nearest_at) const {
  float nearest = c.nearest_d2;
  int nearest_at = c_nearest_at;
  for (int j = 0; j < simd::kNativeLanes; ++j) {
    if (best_[j] < nearest || (best_[j] == nearest && best_at_[j] < nearest_at)) {
      nearest = best_[j];
      nearest_at = best_at_[j];
    }
  }
  c.pixels += pixels_;
  c.sum_x_mm += (sum_x_[0] + sum_x_[1]) + (sum_x_[2] + sum_x_[3]);
  c.sum_y_mm += (sum_y_[0] + sum_y_[1]) + (sum_y_[2] + sum_y_[3]);
  c.min_h_mm = std::min(c.min_h_mm, fold_min(simd::widen(lo_h_)));
  c.max_h_mm = std::max(c.max_h_mm, fold_max(simd::widen(hi_h_)));
  c.min_x_mm = std::min(c.min_x_mm, fold_min(simd::widen(lo_x_)));
  c.max_x_mm = std::max(c.max_x_mm, fold_max(simd::widen(hi_x_)));
  c.min_y_mm = std::min(c.min_y_mm, fold_min(simd::widen(lo_y_)));
  c.max_y_mm = std::max(c.max_y_mm, fold_max(simd::widen(hi_y_)));
  c.up_min_x_mm = std::min(c.up_min_x_mm, fold_min(ulx_));
  c.up_max_x_mm = std::max(c.up_max_x_mm, fold_max(uhx_));
  c.up_min_y_mm = std::min(c.up_min_y_mm, fold_min(uly_));
  c.up_max_y_mm = std::max(c.up_max_y_mm, fold_max(uhy_));
  c.up_min_t = std::min(c.up_min_t, fold_min(ult_));
  c.up_max_t = std::max(c.up_max_t, fold_max(uht_));
  if (nearest_at != c_nearest_at) {  // the first vertex at the least distance, as add() would have kept it
    c.nearest_d2 = nearest;
    c.nearest_x_mm = v_.x_mm()[nearest_at];
    c.nearest_y_mm = v_.y_mm()[nearest_at];
  }
}

}  // namespace

void Cluster::merge(const Cluster& o) {
  pixels += o.pixels;
  sum_x_mm += o.sum_x_mm;
  sum_y_mm += o.sum_y_mm;
  min_h_mm = std::min(min_h_mm, o.min_h_mm);
  max_h_mm = std::max(max_h_mm, o.max_h_mm);
  min_x_mm = std::min(min_x_mm, o.min_x_mm);
  max_x_mm = std::max(max_x_mm, o.max_x_mm);
  min_y_mm = std::min(min_y_mm, o.min_y_mm);
  max_y_mm = std::max(max_y_mm, o.max_y_mm);
  if (o.nearest_d2 < nearest_d2) {
    nearest_d2 = o.nearest_d2;
    nearest_x_mm = o.nearest_x_mm;
    nearest_y_mm = o.nearest_y_mm;
  }
  up_min_x_mm = std::min(up_min_x_mm, o.up_min_x_mm);
  up_max_x_mm = std::max(up_max_x_mm, o.up_max_x_mm);
  up_min_y_mm = std::min(up_min_y_mm, o.up_min_y_mm);
  up_max_y_mm = std::max(up_max_y_mm, o.up_max_y_mm);
  up_min_t = std::min(up_min_t, o.up_min_t);
  up_max_t = std::max(up_max_t, o.up_max_t);
}

Labeler::Labeler(const LabelConfig& cfg, double depth_scale_cm)
    : cfg_(cfg),
      tol_mm_(static_cast<float>(cfg.join_tolerance_mm)),
      // one raw step at depth D is D^2 / (10 * scale_cm) mm (derivative of D = 10 scale / (offset - raw))
      tol_raw_per_mm2_(static_cast<float>(cfg.join_tolerance_raw / (10.0 * depth_scale_cm))) {
  runs_.resize(kPixels);  // (a row holds at most kWidth runs)
  bits_.resize(kHeight);
  row_start_.resize(kHeight + 1);
  parent_.resize(kPixels);
  cluster_of_root_.resize(kPixels);
  const auto maxc = static_cast<std::size_t>(std::max(1, cfg_.max_clusters));
  clusters_.reserve(maxc);
  cparent_.resize(maxc);
  remap_.resize(maxc);
  merged_.reserve(maxc);
  run_begin_.resize(maxc + 1);
  fill_.resize(maxc);
  run_order_.resize(kPixels);
}

namespace {

constexpr int kWords = kRowWords;  // a row as a bitset
static_assert(kWidth % 64 == 0 && std::endian::native == std::endian::little);

// The first column at or after pos whose bit in bits is clear (kWidth if none).
inline int next_clear(const std::uint64_t* bits, int pos) {
  if (pos >= kWidth) return kWidth;
  int w = pos / 64;
  std::uint64_t free = ~bits[w] & (~std::uint64_t{0} << (pos % 64));
  while (!free) {
    if (++w == kWords) return kWidth;
    free = ~bits[w];
  }
  return w * 64 + std::countr_zero(free);
}

}  // namespace

std::uint64_t Labeler::links8(const float* x, const float* y, const float* h, const float* depth) const {
  using simd::V8;
  V8 ax, ay, ah, ad, bx, by, bh, bd;
  simd::load(x - 1, ax);
  simd::load(y - 1, ay);
  simd::load(h - 1, ah);
  simd::load(depth - 1, ad);
  simd::load(x, bx);
  simd::load(y, by);
  simd::load(h, bh);
  simd::load(depth, bd);
  const V8 zero = {};
  // close(), eight at a time in the same order of operations
  const V8 d = simd::max_of(ad, bd);
  const V8 t = d * d * tol_raw_per_mm2_;
  const V8 tol = simd::max_of(t, zero + tol_mm_);
  const V8 dx = ax - bx, dy = ay - by, dh = ah - bh;
  // |d| as the sign bit cleared (std::fabs): a NaN stays NaN and fails, as in close()
  const V8 abs_x = simd::abs(dx), abs_y = simd::abs(dy), abs_h = simd::abs(dh);
  const simd::I8 ok = (abs_x <= tol) & (abs_y <= tol) & (abs_h <= tol);
  return simd::bits_from_lanes(ok);
}

void Labeler::encode_row(int v, const MaskRow& on, const VertexImage& p) {
  if (simd::row_empty(on)) return;  // (most rows of a sparse frame)
  const int i0 = v * kWidth;
  // links as a bitset: a mask pixel that joins its left neighbour
  MaskRow link;
  // (the row's planes once: on ARM each plane's offset costs instructions per load)
  const float *x = p.x_mm() + i0, *y = p.y_mm() + i0, *h = p.h_mm() + i0, *depth = p.depth_mm() + i0;
  simd::map_busy_groups_in_bits(on, link, [&](int g, std::uint32_t) -> std::uint32_t {
    const int u0 = g * 8;
    if (u0 > 0) return static_cast<std::uint32_t>(links8(x + u0, y + u0, h + u0, depth + u0));
    std::uint32_t l = 0;  // the row's first pixel has no left neighbour (and vertices[-1] does not exist)
    for (int k = 1; k < 8; ++k) l |= static_cast<std::uint32_t>(close(p.at(i0 + k - 1), p.at(i0 + k))) << k;
    return l;
  });
  std::uint64_t carry = 0;  // the left neighbour's mask bit across word boundaries
  for (int w = 0; w < kWords; ++w) {
    const std::uint64_t left = (on[w] << 1) | carry;
    carry = on[w] >> 63;
    link[w] &= on[w] & left;
  }
  // a run starts at a mask pixel not linked to its left neighbour and goes on while pixels are linked
  for (int w = 0; w < kWords; ++w) {
    for (std::uint64_t starts = on[w] & ~link[w]; starts; starts &= starts - 1) {
      const int begin = w * 64 + std::countr_zero(starts);
      const int end = next_clear(link.data(), begin + 1);
      const std::uint32_t idx = nruns_++;
      runs_[idx] = {static_cast<std::uint16_t>(v), static_cast<std::uint16_t>(begin),
                    static_cast<std::uint16_t>(end), idx};
      parent_[idx] = idx;
    }
  }
}

namespace {

// Union-find over indices 0..n-1 in parent (parent[i] == i: a root), with path halving; a union keeps the
// smaller root, so every root is the smallest index of its set. The runs' labelling and the stacking joins
// use it.
std::uint32_t set_find(std::uint32_t* parent, std::uint32_t i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];  // path halving
    i = parent[i];
  }
  return i;
}

// Joins the sets of a and b; true if they were apart.
bool set_unite(std::uint32_t* parent, std::uint32_t a, std::uint32_t b) {
  a = set_find(parent, a);
  b = set_find(parent, b);
  if (a == b) return false;
  parent[std::max(a, b)] = std::min(a, b);
  return true;
}

}  // namespace

std::uint32_t Labeler::find(std::uint32_t i) {
  return set_find(parent_.data(), i);
}

void Labeler::unite(std::uint32_t a, std::uint32_t b) {
  set_unite(parent_.data(), a, b);
}

void Labeler::label(const std::uint8_t* mask, const VertexImage& vertices) {
  for (int v = 0; v < kHeight; ++v) {
    MaskRow& row = bits_[static_cast<std::size_t>(v)];
    row = {};
    for (int u = 0; u < kWidth; ++u)
      row[static_cast<std::size_t>(u / 64)] |= std::uint64_t{mask[v * kWidth + u] != 0} << (u % 64);
  }
  label(bits_.data(), vertices);
}

// Joins with the upper neighbour: overlapping runs of consecutive rows, per overlapping column.
void Labeler::join_rows(int v, const VertexImage& vertices) {
  std::uint32_t a = row_start_[static_cast<std::size_t>(v - 1)];
  const std::uint32_t a_end = row_start_[static_cast<std::size_t>(v)];
  std::uint32_t b = a_end;
  const std::uint32_t b_end = row_start_[static_cast<std::size_t>(v + 1)];
  const int up = (v - 1) * kWidth, cur = v * kWidth;
  while (a < a_end && b < b_end) {
    const Run& ra = runs_[a];
    const Run& rb = runs_[b];
    const int lo = std::max(ra.begin, rb.begin);
    const int hi = std::min(ra.end, rb.end);
    if (lo < hi && find(a) != find(b)) {
      for (int u = lo; u < hi; ++u) {
        if (!close(vertices.at(up + u), vertices.at(cur + u))) continue;
        unite(a, b);
        break;
      }
    }
    if (ra.end < rb.end) {
      ++a;
    } else {
      ++b;
    }
  }
}

// Resolves the label graph: one cluster per root (up to the clusters' capacity); returns how many.
std::uint32_t Labeler::resolve_clusters() {
  const std::size_t max_clusters = clusters_.capacity();
  std::uint32_t nc = 0;
  for (std::uint32_t r = 0; r < nruns_; ++r) {
    const std::uint32_t root = find(r);
    if (root == r) {
      if (nc < max_clusters) {
        cluster_of_root_[r] = nc++;
      } else {
        cluster_of_root_[r] = kNoCluster;
        overflow_ = true;
      }
    }
    runs_[r].label = cluster_of_root_[root];
  }
  return nc;
}

// Cluster c's statistics over its runs: runs shorter than eight pixel by pixel (most clusters are one or
// two flying pixels), the others as vectors.
void Labeler::cluster_stats(std::uint32_t c, const VertexImage& vertices) {
  Cluster& cl = clusters_[c];
  int nearest_at = -1;
  bool long_runs = false;
  for (std::uint32_t k = run_begin_[c]; k < run_begin_[c + 1]; ++k) {
    const Run& run = runs_[run_order_[k]];
    const int i = run.row * kWidth + run.begin, n = run.end - run.begin;
    long_runs = long_runs || n >= 8;
    if (n >= 8) continue;
    for (int j = i; j < i + n; ++j) {
      const float before = cl.nearest_d2;
      cl.add(vertices.at(j));
      if (cl.nearest_d2 < before) nearest_at = j;
    }
  }
  if (!long_runs) return;
  RunAccumulator acc(vertices);
  for (std::uint32_t k = run_begin_[c]; k < run_begin_[c + 1]; ++k) {
    const Run& run = runs_[run_order_[k]];
    if (run.end - run.begin >= 8) acc.add_run(run.row * kWidth + run.begin, run.end - run.begin);
  }
  acc.fold_into(cl, nearest_at);
}

void Labeler::KP_AVX2_ENTRY(label)(const MaskRow* bits, const VertexImage& vertices) {
  KP_DISPATCH(label_avx2(bits, vertices));
  nruns_ = 0;
  clusters_.clear();
  overflow_ = false;
  stacked_joins_ = 0;
  // Run-length encoding; a run also ends where two horizontal neighbours fail the 3D test.
  for (int v = 0; v < kHeight; ++v) {
    row_start_[static_cast<std::size_t>(v)] = nruns_;
    encode_row(v, bits[v], vertices);
  }
  row_start_[kHeight] = nruns_;
  for (int v = 1; v < kHeight; ++v) join_rows(v, vertices);
  // the runs grouped by cluster, then each cluster's statistics over its runs in one go
  const std::uint32_t nc = resolve_clusters();
  group_runs_by_cluster(
      runs(), nc, [](std::uint32_t label) { return label != kNoCluster; }, run_begin_.data(), fill_.data(),
      run_order_.data());
  // every cluster starts fresh: copies of one (the default constructor zeroes with a rep stos, which costs
  // more per cluster than a copy)
  static const Cluster kFresh{};
  clusters_.assign(nc, kFresh);
  for (std::uint32_t c = 0; c < nc; ++c) cluster_stats(c, vertices);
  join_stacked_parts();
}

int Labeler::cluster_at(int u, int v) const {
  if (u < 0 || u >= kWidth || v < 0 || v >= kHeight) return -1;
  for (std::uint32_t r = row_start_[static_cast<std::size_t>(v)];
       r < row_start_[static_cast<std::size_t>(v) + 1]; ++r) {
    if (u >= runs_[r].begin && u < runs_[r].end)
      return runs_[r].label < clusters_.size() ? static_cast<int>(runs_[r].label) : -1;
  }
  return -1;
}

// Parts of one object whose footprints overlap on the floor plane, one standing on the other (paper 4.2: the
// upper and lower parts of a king), become one cluster.
void Labeler::join_stacked_parts() {
  const auto n = static_cast<std::uint32_t>(clusters_.size());
  for (std::uint32_t i = 0; i < n; ++i) cparent_[i] = i;
  const auto gap = static_cast<float>(cfg_.stack_gap_mm);
  const auto margin = static_cast<float>(cfg_.stack_margin_mm);
  const auto min_px = static_cast<std::uint32_t>(std::max(0, cfg_.stack_min_pixels));
  for (std::uint32_t i = 0; i < n; ++i) {
    const Cluster& ci = clusters_[i];
    if (ci.pixels < min_px) continue;
    for (std::uint32_t j = i + 1; j < n; ++j) {
      const Cluster& cj = clusters_[j];
      if (cj.pixels < min_px) continue;
      const Cluster& upper = ci.min_h_mm > cj.min_h_mm ? ci : cj;
      const Cluster& lower = ci.min_h_mm > cj.min_h_mm ? cj : ci;
      if (upper.min_h_mm < lower.max_h_mm - gap || upper.min_h_mm > lower.max_h_mm + gap) continue;
      const float ux = upper.mean_x(), uy = upper.mean_y();
      if (ux < lower.min_x_mm - margin || ux > lower.max_x_mm + margin || uy < lower.min_y_mm - margin ||
          uy > lower.max_y_mm + margin)
        continue;
      if (set_unite(cparent_.data(), i, j)) ++stacked_joins_;
    }
  }
  if (stacked_joins_ == 0) return;
  merged_.clear();
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t r = set_find(cparent_.data(), i);
    if (r == i) {
      remap_[i] = static_cast<std::uint32_t>(merged_.size());
      merged_.push_back(clusters_[i]);
    } else {
      remap_[i] = remap_[r];  // r < i, already mapped
      merged_[remap_[r]].merge(clusters_[i]);
    }
  }
  for (std::uint32_t r = 0; r < nruns_; ++r) {
    if (runs_[r].label < n) runs_[r].label = remap_[runs_[r].label];
  }
  clusters_.swap(merged_);
}

}  // namespace kp
