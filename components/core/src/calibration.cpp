#include "manyeyes/calibration.hpp"

#include "manyeyes/calibration_file.hpp"

#include <algorithm>
#include <optional>
#include <cmath>
#include <sstream>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

namespace manyeyes {

std::vector<Vec3> calibration_positions(const CalibrationConfig& c) {
  std::vector<Vec3> out;
  auto at = [&](int axis, int i) {
    return c.grid[axis] == 1 ? 0.5 * (c.box_min[axis] + c.box_max[axis])
                             : c.box_min[axis] + (c.box_max[axis] - c.box_min[axis]) * i / (c.grid[axis] - 1);
  };
  for (int z = 0; z < c.grid[2]; ++z)
    for (int yy = 0; yy < c.grid[1]; ++yy) {
      const int y = z % 2 ? c.grid[1] - 1 - yy : yy;
      for (int xx = 0; xx < c.grid[0]; ++xx) {
        const int x = (yy + z * c.grid[1]) % 2 ? c.grid[0] - 1 - xx : xx;
        out.emplace_back(at(0, x), at(1, y), at(2, z));
      }
    }
  return out;
}

// ---- BlinkAccumulator ---------------------------------------------------------------------

void BlinkAccumulator::add(const cv::Mat& frame, bool lit) {
  cv::Mat& sum = lit ? lit_sum_ : dark_sum_;
  if (sum.empty()) sum = cv::Mat::zeros(frame.size(), CV_32F);
  cv::accumulate(frame, sum);
  ++(lit ? lit_ : dark_);
}

void BlinkAccumulator::clear() {
  lit_sum_.release();
  dark_sum_.release();
  lit_ = dark_ = 0;
}

cv::Mat BlinkAccumulator::difference() const {
  if (!lit_ || !dark_) return {};
  cv::Mat d = lit_sum_ / lit_ - dark_sum_ / dark_;
  return d;
}

// ---- locate_lamp ----------------------------------------------------------------------------

LampSighting locate_lamp(const cv::Mat& diff, const LampLocatorSettings& st) {
  LampSighting out;
  double peak = 0;
  cv::Point at;
  cv::minMaxLoc(diff, nullptr, &peak, nullptr, &at);
  out.peak = peak;
  if (peak < st.min_peak) {
    std::ostringstream s;
    s << "too faint (peak " << std::lround(peak) << " < " << st.min_peak << " grey levels): hidden or out of view";
    out.reason = s.str();
    return out;
  }
  cv::Mat bright = diff > 0.5 * peak;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bright, labels, stats, centroids, 8, CV_32S);
  const int mine = labels.at<int>(at);
  for (int l = 1; l < n; ++l) {
    if (l == mine || stats.at<int>(l, cv::CC_STAT_AREA) < st.min_area_px) continue;
    out.reason = "two bright blobs change with the lamp (a reflection?)";
    return out;
  }
  // weighted centroid over the blob's box widened by 2 px: the anti-aliased rim carries the
  // sub-pixel position, so faint edge pixels count with their (small) weights
  const int x0 = stats.at<int>(mine, cv::CC_STAT_LEFT) - 2, y0 = stats.at<int>(mine, cv::CC_STAT_TOP) - 2;
  const int x1 = x0 + stats.at<int>(mine, cv::CC_STAT_WIDTH) + 3, y1 = y0 + stats.at<int>(mine, cv::CC_STAT_HEIGHT) + 3;
  if (x0 < 0 || y0 < 0 || x1 >= diff.cols || y1 >= diff.rows) {
    out.reason = "touches the image border";
    return out;
  }
  const double floor = 0.08 * peak;  // below: noise and flicker, not lamp
  double w = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  int area = 0;
  for (int y = y0; y <= y1; ++y) {
    const float* row = diff.ptr<float>(y);
    for (int x = x0; x <= x1; ++x) {
      const double v = row[x];
      if (v <= floor) continue;
      w += v;
      sx += v * x;
      sy += v * y;
      sxx += v * x * x;
      syy += v * y * y;
      sxy += v * x * y;
      area += v > 0.5 * peak;
    }
  }
  out.area_px = area;
  if (area < st.min_area_px) {
    out.reason = "blob of " + std::to_string(area) + " px is smaller than " + std::to_string(st.min_area_px);
    return out;
  }
  const double mx = sx / w, my = sy / w;
  const double cxx = sxx / w - mx * mx, cyy = syy / w - my * my, cxy = sxy / w - mx * my;
  const double tr = cxx + cyy, det = cxx * cyy - cxy * cxy;
  const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
  const double l1 = tr / 2 + disc, l2 = std::max(1e-9, tr / 2 - disc);
  // a lamp image a few pixels across is round; one cut by a link is not
  if (area >= 12 && std::sqrt(l1 / l2) > st.max_elongation) {
    std::ostringstream s;
    s.precision(2);
    s << "elongated blob (axis ratio " << std::sqrt(l1 / l2) << "): partly hidden";
    out.reason = s.str();
    return out;
  }
  out.found = true;
  out.pixel = Eigen::Vector2d(mx, my);
  return out;
}

// ---- calibrate_camera ---------------------------------------------------------------------

namespace {

constexpr int kParams = 12;  // fx fy cx cy k1 k2 | rotation increment (3) | t (3)
using Params = Eigen::Matrix<double, kParams, 1>;

CameraModel model_of(const Params& p, const Mat3& r0, int width, int height) {
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = p[0];
  k.fy = p[1];
  k.cx = p[2];
  k.cy = p[3];
  k.distortion = {p[4], p[5], 0, 0, 0};
  const Vec3 w(p[6], p[7], p[8]);
  const Mat3 r =
      (w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() : Mat3::Identity()) * r0;
  return CameraModel(k, r, Vec3(p[9], p[10], p[11]));
}

// residuals (projected - observed), 2 per point; a point behind the camera counts 1e3 px
Eigen::VectorXd residuals(const Params& p, const Mat3& r0, int width, int height,
                          const std::vector<const Correspondence*>& pts) {
  const CameraModel m = model_of(p, r0, width, height);
  Eigen::VectorXd r(2 * pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const auto px = m.project(pts[i]->world);
    if (!px) {
      r[2 * i] = r[2 * i + 1] = 1e3;
      continue;
    }
    r.segment<2>(2 * i) = *px - pts[i]->pixel;
  }
  return r;
}

// Levenberg-Marquardt (Marquardt's diagonal scaling, numeric Jacobian).
int refine(Params& p, const Mat3& r0, int width, int height, const std::vector<const Correspondence*>& pts,
           bool fix_k2 = false) {
  double lambda = 1e-3;
  Eigen::VectorXd r = residuals(p, r0, width, height, pts);
  double cost = r.squaredNorm();
  int it = 0;
  for (; it < 200; ++it) {
    Eigen::MatrixXd j(r.size(), kParams);
    for (int k = 0; k < kParams; ++k) {
      if (fix_k2 && k == 5) {  // a zero column: the damping keeps k2 where it is
        j.col(k).setZero();
        continue;
      }
      Params q = p;
      const double h = 1e-7 * std::max(1.0, std::abs(p[k]));
      q[k] += h;
      j.col(k) = (residuals(q, r0, width, height, pts) - r) / h;
    }
    const Eigen::MatrixXd jtj = j.transpose() * j;
    const Eigen::VectorXd g = j.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 12 && !improved; ++tries) {
      Eigen::MatrixXd a = jtj;
      for (int k = 0; k < kParams; ++k) a(k, k) += lambda * std::max(jtj(k, k), 1e-12);
      const Params step = a.ldlt().solve(-g);
      const Params q = p + step;
      const Eigen::VectorXd rq = residuals(q, r0, width, height, pts);
      const double cq = rq.squaredNorm();
      if (cq < cost) {
        const double gain = cost - cq;
        p = q;
        r = rq;
        cost = cq;
        lambda = std::max(1e-9, lambda / 3);
        improved = true;
        if (gain < 1e-12 * std::max(1.0, cost)) return it + 1;
      } else {
        lambda *= 4;
      }
    }
    if (!improved) break;
  }
  return it;
}

// True when a link passes within clearance * lamp radius of the cone of sight lines from
// the camera centre to the lamp: part of the lamp may be behind it.
bool partly_hidden(const Vec3& eye, const Correspondence& c, double clearance) {
  if (c.lamp_radius <= 0) return false;
  const Vec3 to_lamp = c.world - eye;
  const double range = to_lamp.norm();
  const Vec3 dir = to_lamp / range;
  const double margin = clearance * c.lamp_radius;
  for (const auto& link : c.occluders) {
    // closest approach between the sight line (eye -> lamp) and the link's axis, sampled along
    // the sight line's last metre where links can be
    for (double s = std::max(0.0, range - 1.5); s < range - c.lamp_radius; s += 0.005) {
      const Vec3 q = eye + s * dir;
      const double allowed = link.radius + margin * (s / range);  // the cone narrows to the eye
      if (distance_to_segment(q, link.a, link.b) < allowed) return true;
    }
  }
  return false;
}

}  // namespace

namespace {

// Tsai's linear stages: the rotation, Tx, Ty, sx, f and Tz the nonlinear fit starts from;
// nothing when they give a negative focal length.
struct TsaiStart {
  Mat3 r;
  Params p;
};

std::optional<TsaiStart> tsai_linear(const std::vector<Correspondence>& points, int width, int height) {
  // Stage 1 (radial alignment): Xd y_c = sx Yd x_c, linear in
  // L = [sx r1, sx r2, sx r3, sx Tx, r4, r5, r6] / Ty.
  const double cx0 = (width - 1) / 2.0, cy0 = (height - 1) / 2.0;
  const int n = static_cast<int>(points.size());
  Eigen::MatrixXd a(n, 7);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    const Vec3& x = points[i].world;
    const double xd = points[i].pixel.x() - cx0, yd = points[i].pixel.y() - cy0;
    a.row(i) << yd * x.x(), yd * x.y(), yd * x.z(), yd, -xd * x.x(), -xd * x.y(), -xd * x.z();
    b[i] = xd;
  }
  const Eigen::VectorXd l = a.colPivHouseholderQr().solve(b);
  const double ty_abs = 1.0 / Vec3(l[4], l[5], l[6]).norm();
  const double sx = Vec3(l[0], l[1], l[2]).norm() * ty_abs;
  // the sign of Ty: the point furthest from the centre must land on its own side
  int far = 0;
  for (int i = 1; i < n; ++i)
    if ((points[i].pixel - Eigen::Vector2d(cx0, cy0)).norm() > (points[far].pixel - Eigen::Vector2d(cx0, cy0)).norm())
      far = i;
  Mat3 r;
  double tx = 0, ty = ty_abs;
  for (int attempt = 0; attempt < 2; ++attempt) {
    r.row(0) = Vec3(l[0], l[1], l[2]).transpose() * ty / sx;
    r.row(1) = Vec3(l[4], l[5], l[6]).transpose() * ty;
    tx = l[3] * ty / sx;
    const double xc = r.row(0).dot(points[far].world) + tx, yc = r.row(1).dot(points[far].world) + ty;
    const double xd = points[far].pixel.x() - cx0, yd = points[far].pixel.y() - cy0;
    if ((xc >= 0) == (xd >= 0) && (yc >= 0) == (yd >= 0)) break;
    ty = -ty_abs;
  }
  r.row(2) = r.row(0).cross(r.row(1));
  const Eigen::JacobiSVD<Mat3> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  r = svd.matrixU() * svd.matrixV().transpose();  // nearest rotation
  // Stage 2: f and Tz from  Yd (w + Tz) = f y_c  and  Xd (w + Tz) = sx f x_c.
  Eigen::MatrixXd a2(2 * n, 2);
  Eigen::VectorXd b2(2 * n);
  for (int i = 0; i < n; ++i) {
    const Vec3& x = points[i].world;
    const double xc = r.row(0).dot(x) + tx, yc = r.row(1).dot(x) + ty, w = r.row(2).dot(x);
    const double xd = points[i].pixel.x() - cx0, yd = points[i].pixel.y() - cy0;
    a2.row(2 * i) << yc, -yd;
    b2[2 * i] = w * yd;
    a2.row(2 * i + 1) << sx * xc, -xd;
    b2[2 * i + 1] = w * xd;
  }
  const Eigen::Vector2d ftz = a2.colPivHouseholderQr().solve(b2);
  if (!(ftz[0] > 0) || !std::isfinite(ftz[1])) return std::nullopt;
  TsaiStart start;
  start.r = r;
  start.p << sx * ftz[0], ftz[0], cx0, cy0, 0, 0, 0, 0, 0, tx, ty, ftz[1];
  return start;

}

}  // namespace

CalibrationSolution calibrate_camera(const std::vector<Correspondence>& points, int width, int height,
                                     const CalibrationSettings& st) {
  CalibrationSolution sol;
  sol.points_offered = static_cast<int>(points.size());
  const int n = static_cast<int>(points.size());
  if (n < st.min_points) {
    sol.reason = "only " + std::to_string(n) + " positions seen the lamp (at least " + std::to_string(st.min_points) +
                 " needed)";
    return sol;
  }
  // non-coplanar method: the points must fill a volume
  Vec3 mean = Vec3::Zero();
  for (const auto& c : points) mean += c.world;
  mean /= n;
  Mat3 cov = Mat3::Zero();
  for (const auto& c : points) cov += (c.world - mean) * (c.world - mean).transpose();
  cov /= n;
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(cov);
  const double thin = std::sqrt(std::max(0.0, eig.eigenvalues()[0])), wide = std::sqrt(eig.eigenvalues()[2]);
  if (thin < st.min_thickness_ratio * wide) {
    std::ostringstream s;
    s.precision(3);
    s << "the " << n << " points are nearly coplanar (spread " << thin * 1e3 << " mm out of their plane vs "
      << wide * 1e3 << " mm across it; Tsai's non-coplanar method needs a ratio of at least " << st.min_thickness_ratio
      << ")";
    sol.reason = s.str();
    return sol;
  }

  const auto start = tsai_linear(points, width, height);
  if (!start) {
    sol.reason = "Tsai's linear stage gave a negative focal length: the points do not fit a camera";
    return sol;
  }
  Mat3 r = start->r;
  Params p = start->p;

  // Stage 3: nonlinear least squares over every parameter, dropping outliers and refitting.
  std::vector<const Correspondence*> used;
  for (const auto& c : points) used.push_back(&c);
  sol.iterations += refine(p, r, width, height, used);
  // With the camera placed, leave out sightings a link may partly cover (their centroids are
  // pulled off the lamp's centre), then fit again.
  {
    const CameraModel first = model_of(p, r, width, height);
    std::vector<const Correspondence*> clear;
    for (const auto* c : used) {
      if (partly_hidden(first.centre(), *c, st.occlusion_clearance))
        sol.hidden_poses.push_back(c->pose);
      else
        clear.push_back(c);
    }
    if (static_cast<int>(clear.size()) < st.min_points) {
      sol.reason = "only " + std::to_string(clear.size()) + " of " + std::to_string(used.size()) +
                   " sightings are clear of the arm (at least " + std::to_string(st.min_points) + " needed)";
      return sol;
    }
    used = std::move(clear);
  }
  for (int round = 0; round < 4; ++round) {
    sol.iterations += refine(p, r, width, height, used);
    const Eigen::VectorXd res = residuals(p, r, width, height, used);
    std::vector<const Correspondence*> kept;
    for (std::size_t i = 0; i < used.size(); ++i) {
      if (res.segment<2>(2 * i).norm() <= st.max_residual_px)
        kept.push_back(used[i]);
      else
        sol.outlier_poses.push_back(used[i]->pose);
    }
    if (kept.size() == used.size()) break;
    if (static_cast<int>(kept.size()) < st.min_points) {
      sol.reason = std::to_string(used.size() - kept.size()) + " of " + std::to_string(used.size()) +
                   " points miss the fit by more than " + std::to_string(st.max_residual_px) + " px; " +
                   std::to_string(kept.size()) + " left (at least " + std::to_string(st.min_points) + " needed)";
      return sol;
    }
    used = std::move(kept);
  }
  // k2 acts at the image's rim: points that do not reach out far enough leave it free to run
  // off; then fit k1 alone rather than write a lens no calibration file may hold
  if (std::abs(p[5]) > kMaxDistortionCoefficient || std::abs(p[4]) > kMaxDistortionCoefficient) {
    p[5] = 0;
    sol.iterations += refine(p, r, width, height, used, true);
    sol.k2_fixed = true;
    if (std::abs(p[4]) > kMaxDistortionCoefficient) {
      sol.reason = "the distortion k1 = " + std::to_string(p[4]) + " is beyond ±" +
                   std::to_string(kMaxDistortionCoefficient) +
                   " even with k2 fixed: the points do not constrain the lens (more positions, spread wider)";
      return sol;
    }
  }
  sol.model = model_of(p, r, width, height);
  const Eigen::VectorXd res = residuals(p, r, width, height, used);
  sol.points_used = static_cast<int>(used.size());
  double sum = 0;
  for (std::size_t i = 0; i < used.size(); ++i) {
    const double e = res.segment<2>(2 * i).norm();
    sum += e * e;
    if (e > sol.worst_residual_px) {
      sol.worst_residual_px = e;
      sol.worst_pose = used[i]->pose;
    }
  }
  sol.reprojection_rms_px = std::sqrt(sum / static_cast<double>(used.size()));
  if (!std::isfinite(sol.reprojection_rms_px) || sol.reprojection_rms_px > st.max_residual_px) {
    sol.reason = "the refinement did not converge (RMS " + std::to_string(sol.reprojection_rms_px) + " px)";
    return sol;
  }
  sol.ok = true;
  return sol;
}

// ---- compare_to_truth -----------------------------------------------------------------------

std::vector<Vec3> probe_grid(const Vec3& lo, const Vec3& hi, int nx, int ny, int nz) {
  std::vector<Vec3> out;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k)
        out.push_back(lo + (hi - lo).cwiseProduct(Vec3((i + 0.5) / nx, (j + 0.5) / ny, (k + 0.5) / nz)));
  return out;
}

CalibrationAccuracy compare_to_truth(const CameraModel& est, const CameraModel& truth, const std::vector<Vec3>& probes,
                                     double range_m) {
  CalibrationAccuracy a;
  const auto& ke = est.intrinsics();
  const auto& kt = truth.intrinsics();
  a.focal_error_pct = 100 * std::max(std::abs(ke.fx - kt.fx) / kt.fx, std::abs(ke.fy - kt.fy) / kt.fy);
  a.principal_point_error_px = std::hypot(ke.cx - kt.cx, ke.cy - kt.cy);
  a.centre_error_mm = 1e3 * (est.centre() - truth.centre()).norm();
  const Vec3 c_est = est.centre();
  for (const Vec3& probe : probes) {
    if (!truth.sees(probe)) continue;
    const Eigen::Vector2d px = *truth.project(probe);
    const Vec3 x = truth.centre() + range_m * truth.ray(px);
    a.ray_error_mm = std::max(a.ray_error_mm, 1e3 * (x - c_est).cross(est.ray(px)).norm());
  }
  return a;
}

}  // namespace manyeyes
