// Circle fits on the socket slice: the paper's algebraic least squares, a geometric fit, a known-radius fit.
#pragma once

#include <span>

namespace kp {

/// A point on the floor plane (mm).
struct Point2f {
  float x = 0.0f;  ///< mm
  float y = 0.0f;  ///< mm
};

/// Result of a circle fit.
struct CircleFit {
  bool ok = false;   ///< false: too few points or a singular system
  double cx = 0.0;   ///< centre x (mm)
  double cy = 0.0;   ///< centre y (mm)
  double r = 0.0;    ///< radius (mm)
  double rms = 0.0;  ///< RMS of the geometric residuals |p - c| - r (mm)
};

/// The paper's fit (section 4.3): rows A + B(-x) + C(-y) = -(x^2 + y^2), normal equations A^T A x = A^T b,
/// centre (B/2, C/2), r^2 = xm^2 + ym^2 - A. Computed on coordinates relative to the centroid.
CircleFit fit_circle_algebraic(std::span<const Point2f> pts);

/// Geometric fit: minimises sum (|p - c| - r)^2 by Gauss-Newton from an initial circle.
CircleFit fit_circle_geometric(std::span<const Point2f> pts, const CircleFit& init, int iterations = 15);

/// Centre-only geometric fit with a known radius, from an initial centre.
CircleFit fit_circle_known_radius(std::span<const Point2f> pts, double radius, double cx0, double cy0,
                                  int iterations = 15);

/// The points' mean (mm), summed in double lanes; (0, 0) without points.
void centroid(std::span<const Point2f> pts, double& mx, double& my);

/// RMS distance (mm) of the points to the best pair of straight lines that split them at one place along
/// the direction across (-uy, ux) (a box's two faces meeting at a corner; one face if that fits better),
/// each line by total least squares over at least min_side points; the split is tried at 31 places evenly
/// across the points' width (no sort, no allocation), on at most about 96 of them taken evenly. 0 for fewer
/// than 2 min_side points.
double two_faces_rms(std::span<const Point2f> pts, double ux, double uy, int min_side = 6);

/// RMS geometric residual of a circle over the points (mm).
double circle_rms(std::span<const Point2f> pts, double cx, double cy, double r);

}  // namespace kp
