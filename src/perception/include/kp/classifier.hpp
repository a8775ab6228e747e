// Stage 5: classification of clusters by height and socket circle fit (paper section 4.3).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "kp/circle_fit.hpp"
#include "kp/labeling.hpp"
#include "kp/types.hpp"

namespace kp {

/// Which circle fit decides validity and gives the centre.
enum class FitMethod : std::uint8_t {
  kAlgebraic = 0,    ///< the paper's normal equations only
  kGeometric = 1,    ///< geometric fit with a free radius
  kKnownRadius = 2,  ///< radius checked on the silhouette width, centre from the known-radius geometric fit
};

/// Parameters of the classifier; heights are a cluster's highest point above the floor.
struct ClassifyConfig {
  int min_pixels = 200;                 ///< smaller clusters are dismissed (px; paper: 200)
  double min_element_height_mm = 30.0;  ///< lower clusters are floor noise (mm)
  double pawn_max_mm = 65.0;            ///< a pawn (~50) is lower than this (mm)
  double two_pawns_min_mm = 88.0;       ///< two pawns (~100) are at least this high; between: no element (mm;
                                        ///< a wall is 70, a box may be anything)
  double two_pawns_max_mm = 175.0;      ///< two pawns below, king (~250) above (mm)
  double king_max_mm = 275.0;           ///< king below, king on one pawn (~300) above (mm)
  double king_on_pawn_max_mm = 325.0;   ///< king on one pawn below, king on two pawns (~350) above (mm)
  double slice_min_mm = 20.0;           ///< socket slice for the circle fit, lower bound (mm; paper: 30)
  double slice_max_mm = 45.0;           ///< socket slice, upper bound (mm; paper: 35)
  double radius_mm = 100.0;             ///< socket radius (mm; paper: 10 cm)
  double radius_tolerance_mm = 20.0;    ///< valid if |r - radius| <= this (mm; paper: 2 cm)
  double max_fit_rms_mm = 10.0;         ///< residual limit of the fit at close range (mm)
  double max_fit_rms_raw = 1.6;  ///< ... grown to this many raw depth steps at the cluster's range (raw)
  int min_fit_points = 12;       ///< fewer slice vertices: no fit, not an element (count)
  int max_fit_points = 400;      ///< more slice vertices are thinned evenly to this many (count)
  double max_element_extent_mm = 300.0;  ///< an element's footprint spans at most this in x and y (mm)
  double max_element_extent_raw =
      3.0;  ///< ... plus this many raw depth steps at its range (noise spreads it)
  FitMethod fit_method = FitMethod::kKnownRadius;
  double robot_min_height_mm = 120.0;      ///< a non-element cluster this tall is the enemy robot (mm)
  double robot_max_height_mm = 2000.0;     ///< ... and one reaching higher is a person, dropped (mm; on the
                                           ///< robot field.max_height_mm cuts lower; the station lowers it)
  double king_max_upper_width_mm = 190.0;  ///< a king's figure is at most this wide across the line of sight
                                           ///< above 150 mm (mm; a 120 mm block turned 45 degrees: 170)
  double robot_min_width_mm = 160.0;   ///< ... and, if taller than two_pawns_max, this wide above 150 mm (mm)
  bool occlusion = true;               ///< a silhouette cut by a nearer object is tested on its visible side
  double occluder_margin_mm = 50.0;    ///< a cut: the pixel beside the edge is this much nearer (mm)
  int occluder_gap_px = 24;            ///< ... past at most this many pixels without depth (px; shadow)
  int occluder_border_px = 3;          ///< slice pixels this close to a cut edge are left out (px)
  double upper_slice_min_mm = 60.0;    ///< a stack's second slice, in its lower 100 mm cylinder (mm)
  double upper_slice_max_mm = 95.0;    ///< ... upper bound (mm)
  double split_top_overlap_mm = 40.0;  ///< a cluster over an element from this far below its top (mm)
  double figure_min_half_width_mm = 30.0;  ///< a cut element must show this much past its centre (mm)
  double both_cut_min_width_mm = 120.0;    ///< an element cut on both sides shows at least this width (mm)
  double figure_inset_mm = 10.0;  ///< a cut king's figure stays this far inside its base's visible edge (mm)
  double min_faces_ratio = 0.75;  ///< one or two straight faces must fit at least this much worse than the
                                  ///< circle, or the slice is a box's (ratio of residuals)
  double min_faces_ratio_cut = 0.7;  ///< ... on a cut slice (a shorter arc is straighter)
  bool touching = true;  ///< a cluster that is no element is split along its socket slice: a pawn or two
                         ///< pawns touching another object (joined to it only above the slice) is one part
  double touching_join_mm = 20.0;  ///< slice runs of adjacent rows are one part if they differ this little in
                                   ///< depth (mm) ...
  double touching_join_raw = 2.0;  ///< ... or by this many raw depth steps at their depth, if more (raw)
  double touching_top_inset_mm =
      30.0;  ///< a part's height: its highest point this far inside its radius (mm)
  double touching_height_tolerance_mm = 12.0;  ///< ... within this of a pawn's (50) or two pawns' (100) (mm)
  double touching_min_top_share = 0.75;  ///< ... and at least this share of the points there within 10 mm of
                                         ///< it (a flat top; ratio)
  double touching_radius_tolerance_mm = 10.0;  ///< a part's radius is within this of the radius (mm) ...
  double touching_radius_tolerance_mm_per_m =
      2.5;  ///< ... grown by this per metre of range (a pixel's width)
};

/// Which sides of a cluster's slice silhouette, across the line of sight, a nearer object hides.
enum class Cut : std::uint8_t {
  kNone = 0,   ///< both edges are the element's own
  kLeft = 1,   ///< the left edge (robot +y side) borders a nearer object
  kRight = 2,  ///< the right edge borders a nearer object
  kBoth = 3,
};

std::string_view cut_name(Cut c);

/// Counters of one classification pass.
struct ClassifyStats {
  std::uint32_t clusters = 0;   ///< clusters seen
  std::uint32_t too_small = 0;  ///< dismissed below min_pixels
  std::uint32_t too_low = 0;    ///< dismissed below min_element_height
  std::uint32_t rejected = 0;   ///< neither element nor robot (wall strips, clutter)
  std::uint32_t people = 0;     ///< ... of them taller than robot_max_height: people
  std::uint32_t truncated = 0;  ///< detections beyond kMaxDetections
};

/// Why a cluster of at least min_pixels became what it became (for debugging a setup).
enum class Verdict : std::uint8_t {
  kElement = 0,          ///< a game element
  kTooLow = 1,           ///< highest point below min_element_height: dropped
  kFewFitPoints = 2,     ///< too few socket-slice vertices for a fit
  kTooWide = 3,          ///< footprint wider than max_element_extent
  kFitFailed = 4,        ///< the circle fit did not converge
  kRadius = 5,           ///< fitted radius outside radius +- tolerance
  kResidual = 6,         ///< fit residual above the limit
  kBetweenClasses = 7,   ///< highest point between a pawn's and two pawns' (a wall's top, 70 mm)
  kWideAbove = 8,        ///< a king by height and socket, but wider above 150 mm than any figure (a robot)
  kCutBothSides = 9,     ///< a nearer object hides both edges: the width cannot be checked
  kCentreHidden = 10,    ///< a nearer object hides one edge and the centre: a figure there would not show
  kStraightFaces = 11,   ///< the slice is closer to one or two straight lines than to the circle (a box)
  kTouchingTop = 12,     ///< a part of a split slice, round, but no flat top at a pawn's or two pawns' height
  kTouchingRadius = 13,  ///< ... of that height, but its radius outside the split parts' tolerance
};

/// The classifier's record of one cluster.
struct ClusterVerdict {
  std::uint32_t cluster = 0;            ///< index into the labeler's clusters
  Verdict verdict = Verdict::kElement;  ///< the element test's outcome
  bool robot = false;                   ///< not an element, but tall enough: reported as the enemy robot
  bool person = false;                  ///< not an element, and taller than a robot: a person, dropped
  float x_mm = 0, y_mm = 0;             ///< footprint centroid, robot frame (mm)
  float max_h_mm = 0;                   ///< highest point (mm)
  float min_h_mm = 0;                   ///< lowest point (mm)
  float extent_x_mm = 0;                ///< footprint bounding box size along robot x (mm)
  float extent_y_mm = 0;                ///< footprint bounding box size along robot y (mm)
  std::uint32_t pixels = 0;             ///< pixels
  std::uint32_t fit_points = 0;         ///< socket-slice vertices
  float radius_mm = 0;                  ///< fitted radius (mm)
  float rms_mm = 0;                     ///< fit residual (mm)
  float max_rms_mm = 0;                 ///< the residual limit at its range (mm)
  float faces_rms_mm = 0;               ///< residual of the best one or two straight faces (mm; 0: not tried)
  Cut cut = Cut::kNone;                 ///< edges of the slice silhouette hidden by a nearer object
  bool upper_slice = false;             ///< the verdict comes from the stack's second slice
  bool split_top = false;               ///< its height came from a cluster split off above it
  bool touching = false;  ///< an element found as one part of the socket slice of cluster `cluster`, which
                          ///< touches it (the record of the cluster itself comes first)
};

std::string_view verdict_name(Verdict v);

/// The height class of a highest point, or nothing below min_element_height.
std::optional<ElementClass> class_by_height(const ClassifyConfig& cfg, float max_h_mm);

/// Classifies the clusters of one frame into detections; buffers sized at construction.
class Classifier {
 public:
  Classifier(const ClassifyConfig& cfg, double depth_scale_cm, int max_clusters);

  /// Writes detections sorted by range; returns how many.
  std::size_t classify(std::span<const Run> runs, std::span<const Cluster> clusters,
                       const VertexImage& vertices, const std::optional<Pose2D>& pose,
                       std::span<Detection> out, ClassifyStats& stats);
  /// classify() as built for x86-64-v3 (the default x86 build's AVX2 copy; simd::avx2_active() picks it).
  std::size_t classify_avx2(std::span<const Run> runs, std::span<const Cluster> clusters,
                            const VertexImage& vertices, const std::optional<Pose2D>& pose,
                            std::span<Detection> out, ClassifyStats& stats);

  /// Whether each robot detection gets its median, inter-quartile mean and top (the tracker's centres that
  /// need its points: a pass over them); off, they are its centroid.
  void set_robot_centres(bool on) { robot_centres_ = on; }

  /// What happened to each cluster of at least min_pixels in the last frame.
  std::span<const ClusterVerdict> verdicts() const { return {verdicts_.data(), verdicts_.size()}; }

 private:
  void gather_slices(std::span<const Run> runs, std::span<const Cluster> clusters,
                     const VertexImage& vertices, std::size_t nc);
  /// A height band of slice vertices (mm).
  struct Band {
    float lo_mm = 0.0f, hi_mm = 0.0f;
  };
  /// Columns [begin, end) of one image row (px).
  struct RowSpan {
    int row = 0, begin = 0, end = 0;
  };
  /// The labeller's runs and the frame's vertices.
  struct FrameView {
    std::span<const Run> runs;
    const VertexImage& vertices;
  };
  std::size_t gather_cluster(const FrameView& f, const Cluster& cl, std::size_t c, std::size_t ns, Band band,
                             Cut& cut);
  std::size_t gather_run(const RowSpan& span, const VertexImage& vertices, std::size_t ns, Band band);
  bool cut_beside(std::span<const Run> runs, const VertexImage& vertices, std::uint32_t r, int step) const;
  std::span<const Point2f> fit_points(std::size_t begin, std::size_t end);
  void judge(const Cluster& cl, std::optional<ElementClass> hc, std::span<const Point2f> pts,
             ClusterVerdict& cv, Detection& d);
  void fit_element(const Cluster& cl, ElementClass hc, std::span<const Point2f> pts, ClusterVerdict& cv,
                   Detection& d);
  void judge_upper_slice(const FrameView& f, const Cluster& cl, ElementClass hc, std::size_t c,
                         ClusterVerdict& cv, Detection& d);
  bool as_robot(const Cluster& cl, ClusterVerdict& cv, Detection& d) const;
  void robot_centres(const FrameView& f, std::size_t c, const Cluster& cl, Detection& d);
  void raise_split_tops(std::span<Detection> dets);
  std::size_t merge_split_elements(std::span<Detection> dets) const;
  bool figure_inside(const Cluster& cl, std::span<const Point2f> pts, Cut cut) const;
  bool straight_faces(std::span<const Point2f> pts, double ux, double uy, double rms,
                      ClusterVerdict& cv) const;
  /// One run's socket-slice points, sorted_[begin, end), and its part (union-find parent, then root).
  struct SliceRun {
    std::uint32_t run = 0, begin = 0, end = 0, parent = 0, points = 0;
  };
  std::size_t split_slice_runs(std::size_t c);
  void join_slice_parts(const FrameView& f, std::size_t count);
  std::uint32_t root_of(std::uint32_t i);
  Cut part_cut(const FrameView& f, std::size_t count, std::uint32_t root, double bx, double by);
  /// A split-off element's top (mm) and the share of its top region's points within 10 mm of it.
  struct PartTop {
    float top_mm = 0.0f;
    float flat_share = 0.0f;
  };
  PartTop part_top(const FrameView& f, std::size_t c, Detection& d) const;
  void split_touching(const FrameView& f, std::size_t c, std::span<Detection> out, std::size_t& n);
  /// A part of cluster `cluster`'s slice: its points sorted_[begin, end), and its edges hidden by nearer
  /// objects.
  struct PartOf {
    std::size_t cluster = 0;
    Cut cut = Cut::kNone;
    std::size_t begin = 0, end = 0;
  };
  Cluster points_cluster(const PartOf& part) const;
  void judge_part(const FrameView& f, const PartOf& part, const Cluster& pc, std::span<Detection> out,
                  std::size_t& n);
  void accept_part(const FrameView& f, std::size_t c, ClusterVerdict& cv, Detection& d,
                   std::span<Detection> out, std::size_t& n);

  ClassifyConfig cfg_;
  double raw_step_per_mm2_;
  std::vector<Point2f> sorted_;             ///< socket-slice vertices grouped by cluster (mm)
  std::vector<std::uint32_t> run_order_;    ///< runs of the clusters worth fitting, grouped by cluster
  std::vector<std::uint32_t> offset_;       ///< cluster c's runs: run_order_[offset_[c], offset_[c + 1])
  std::vector<std::uint32_t> cursor_;       ///< (counting sort)
  std::vector<std::uint32_t> slice_begin_;  ///< cluster c's slice: sorted_[slice_begin_[c], ...[c + 1])
  std::size_t slices_end_ = 0;              ///< end of the frame's socket slices in sorted_
  std::vector<std::uint8_t> fitted_;        ///< 1: cluster c is big and high enough to be fitted
  std::vector<Cut> cut_;                    ///< cluster c's slice edges hidden by nearer objects
  std::vector<std::uint32_t> det_verdict_;  ///< detection i's record in verdicts_
  std::vector<Point2f> thinned_;
  std::vector<std::uint32_t> run_end_;  ///< end in sorted_ of run run_order_[k]'s socket-slice points
  bool recording_ = false;              ///< gather_cluster is filling run_end_ (the socket slices)
  std::vector<SliceRun> slice_runs_;    ///< the runs of the cluster being split that have slice points
  std::vector<ClusterVerdict> verdicts_;
  std::vector<Point2f> robot_points_;  ///< an even sample of a robot's points, top view (mm)
  std::vector<float> robot_sorted_;    ///< (their x or y, partly sorted for the quartiles)
  bool robot_centres_ = false;         ///< robot_centres() reads the robots' points
};

}  // namespace kp
