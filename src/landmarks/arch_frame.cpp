#include "landmarks/arch_frame.h"

#include "landmarks/cross_check.h"
#include "landmarks/landmarker.h"
#include "mesh/laplacian.h"
#include "registration/procrustes.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace cleftplate {
namespace {

constexpr double kDegree = M_PI / 180;
constexpr int kBins = 120;            // 3° each, all round the centre
constexpr double kOpenRise = 2.5;     // mm: a radius whose lowest tissue stands this far above the crest's median is open
constexpr double kMinOpening = 40;    // degrees: an arch's open back, seen from inside (held-out phantoms: about 50–130°)
constexpr double kMaxOpening = 200;
constexpr double kMinVault = 1.0;     // mm: the tissue at the centre stands at least this far above the crest
constexpr int kFitRounds = 6;
constexpr double kSearchHalfAngle = 3;    // degrees about a crest point's angle
constexpr double kSearchHalfRadius = 7;   // mm about its radius

/// The lowest tissue along each 3° sector about the origin of the plane of `q`'s first two
/// coordinates (the third-lowest vertex: a stray vertex does not count); NaN where none lies.
std::vector<double> lowest_per_sector(const Eigen::MatrixXd& q) {
  std::vector<std::array<double, 3>> lowest(kBins, {1e9, 1e9, 1e9});
  for (Eigen::Index v = 0; v < q.rows(); ++v) {
    const double r = q.row(v).head<2>().norm();
    if (r < 3 || r > 45) continue;
    double angle = std::atan2(q(v, 1), q(v, 0)) / kDegree;
    if (angle < 0) angle += 360;
    const int bin = std::min(kBins - 1, static_cast<int>(angle / (360.0 / kBins)));
    auto& l = lowest[bin];
    if (q(v, 2) < l[2]) {
      l[2] = q(v, 2);
      std::sort(l.begin(), l.end());
    }
  }
  std::vector<double> height(kBins, std::numeric_limits<double>::quiet_NaN());
  for (int b = 0; b < kBins; ++b)
    if (lowest[b][2] < 1e8) height[b] = lowest[b][2];
  return height;
}

double median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

struct Reading {
  bool arch = false;
  double posterior = 0;  // degrees in the plane's coordinates
  double opening = 0;    // degrees
  double crest = 0;      // median height of the crest
  double vault = 0;      // the centre's tissue above the crest, mm
};

/// The arch seen in coordinates `q` (the occlusal axis third, superior up): its open back and
/// whether the tissue inside stands over the crest.
Reading read_arch(const Eigen::MatrixXd& q) {
  Reading reading;
  const std::vector<double> height = lowest_per_sector(q);
  std::vector<double> seen;
  for (double h : height)
    if (!std::isnan(h)) seen.push_back(h);
  if (static_cast<int>(seen.size()) < kBins / 3) return reading;
  reading.crest = median(seen);
  std::vector<char> open(kBins);
  for (int b = 0; b < kBins; ++b) open[b] = std::isnan(height[b]) || height[b] > reading.crest + kOpenRise;
  // The longest run of open sectors, round the circle.
  int best_start = -1, best_length = 0;
  for (int b = 0; b < kBins; ++b) {
    if (!open[b] || open[(b + kBins - 1) % kBins]) continue;  // runs start after a closed sector
    int length = 0;
    while (length < kBins && open[(b + length) % kBins]) ++length;
    if (length > best_length) best_start = b, best_length = length;
  }
  const double sector = 360.0 / kBins;
  reading.opening = best_length * sector;
  if (best_start < 0 || reading.opening < kMinOpening || reading.opening > kMaxOpening) return reading;
  reading.posterior = (best_start + 0.5 * best_length) * sector;
  std::vector<double> centre;
  for (Eigen::Index v = 0; v < q.rows(); ++v)
    if (q.row(v).head<2>().norm() < 6) centre.push_back(q(v, 2));
  if (centre.empty()) return reading;
  // The surface over the centre: its lowest part is the palate (a cast's base lies above it).
  std::sort(centre.begin(), centre.end());
  reading.vault = centre[centre.size() / 10] - reading.crest;
  reading.arch = reading.vault > kMinVault;
  return reading;
}

Eigen::MatrixXd transformed(const Eigen::MatrixXd& vertices, const Eigen::Matrix4d& m) {
  return (vertices * m.topLeftCorner<3, 3>().transpose()).rowwise() + m.topRightCorner<3, 1>().transpose();
}

/// The template's crest points onto the crest at their angles about the arch's centre, from the
/// frame `frame`: the lowest tissue in a narrow sector about each, near its radius, then the rigid
/// fit, a few times over.
std::optional<ArchFrame> fit_crest(const Mesh& scan, Eigen::Matrix4d frame, const Landmarks& reference) {
  ArchFrame result;
  for (int round = 0; round < kFitRounds; ++round) {
    const Eigen::MatrixXd q = transformed(scan.vertices, frame);
    std::vector<Eigen::Vector3d> source, target;
    for (const char* name : {landmark::kTuberosityRight, landmark::kCanineRight, landmark::kIncisal, landmark::kCanineLeft,
                             landmark::kTuberosityLeft}) {
      const Eigen::Vector3d r = reference.at(name);
      const Eigen::Vector2d d = (r - kArchCentre).head<2>();
      const double angle = std::atan2(d.y(), d.x()), radius = d.norm();
      std::array<double, 3> lowest{1e9, 1e9, 1e9};
      std::array<Eigen::Index, 3> which{-1, -1, -1};
      for (Eigen::Index v = 0; v < q.rows(); ++v) {
        const Eigen::Vector2d e = q.row(v).head<2>().transpose() - kArchCentre.head<2>();
        if (std::abs(e.norm() - radius) > kSearchHalfRadius) continue;
        const double off = std::remainder(std::atan2(e.y(), e.x()) - angle, 2 * M_PI);
        if (std::abs(off) > kSearchHalfAngle * kDegree || q(v, 2) < -15 || q(v, 2) > 15) continue;
        // The three lowest, in order: the third is the one taken (a stray vertex does not count).
        for (int k = 0; k < 3; ++k)
          if (q(v, 2) < lowest[k]) {
            for (int m = 2; m > k; --m) lowest[m] = lowest[m - 1], which[m] = which[m - 1];
            lowest[k] = q(v, 2), which[k] = v;
            break;
          }
      }
      const Eigen::Index v = which[2] >= 0 ? which[2] : which[0];
      if (v < 0) continue;
      source.push_back(scan.vertex(static_cast<int>(v)));
      target.push_back(r);
    }
    if (source.size() < 4) return std::nullopt;
    frame = weighted_procrustes(source, target, std::vector<double>(source.size(), 1.0), false).matrix();
    double sum = 0;
    for (size_t k = 0; k < source.size(); ++k)
      sum += (frame.topLeftCorner<3, 3>() * source[k] + frame.topRightCorner<3, 1>() - target[k]).squaredNorm();
    result.fit = std::sqrt(sum / source.size());
  }
  result.scan_to_template = frame;
  return result;
}

}  // namespace

std::optional<ArchFrame> geometric_arch_frame(const Mesh& scan) {
  if (scan.num_vertices() < 100 || scan.num_triangles() < 100) return std::nullopt;
  const Eigen::VectorXd mass = lumped_mass(scan);
  const double total = mass.sum();
  if (!(total > 0)) return std::nullopt;
  const Eigen::Vector3d centroid = (scan.vertices.transpose() * mass) / total;
  const Eigen::MatrixXd centred = scan.vertices.rowwise() - centroid.transpose();
  const Eigen::Matrix3d covariance = centred.transpose() * mass.asDiagonal() * centred / total;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  const Eigen::Vector3d least = eigen.eigenvectors().col(0), most = eigen.eigenvectors().col(2);

  // Both ways along the least-spread axis, where the vault lies over the crest: the way whose
  // crest the template's fits better (a cast's base, seen from behind, can look like an arch too).
  const Landmarks& reference = reference_landmarks(CleftDiagnosis{CleftType::Cp, Side::None});
  std::optional<ArchFrame> best;
  for (const double sign : {1.0, -1.0}) {
    const Eigen::Vector3d up = sign * least, a = most, b = up.cross(a);
    Eigen::Matrix3d plane;
    plane.row(0) = a.transpose();
    plane.row(1) = b.transpose();
    plane.row(2) = up.transpose();
    const Reading reading = read_arch(centred * plane.transpose());
    if (!reading.arch) continue;
    // Anterior is away from the open back; the patient's right is anterior × superior.
    const Eigen::Vector3d posterior = std::cos(reading.posterior * kDegree) * a + std::sin(reading.posterior * kDegree) * b;
    const Eigen::Vector3d anterior = -posterior, right = anterior.cross(up);
    Eigen::Matrix4d frame = Eigen::Matrix4d::Identity();
    frame.block<1, 3>(0, 0) = right.transpose();
    frame.block<1, 3>(1, 0) = anterior.transpose();
    frame.block<1, 3>(2, 0) = up.transpose();
    frame.topRightCorner<3, 1>() =
        Eigen::Vector3d(kArchCentre.x(), kArchCentre.y(), -reading.crest) - frame.topLeftCorner<3, 3>() * centroid;
    if (const auto fitted = fit_crest(scan, frame, reference); fitted && (!best || fitted->fit < best->fit)) {
      best = fitted;
      best->opening = reading.opening;
    }
  }
  return best;
}

FrameDifference frame_difference(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix3d relative = a.topLeftCorner<3, 3>() * b.topLeftCorner<3, 3>().transpose();
  FrameDifference d;
  d.degrees = Eigen::AngleAxisd(relative).angle() / kDegree;
  // Where each frame's inverse puts the template's arch centre, in scan coordinates.
  const auto centre_in_scan = [](const Eigen::Matrix4d& m) -> Eigen::Vector3d {
    return m.topLeftCorner<3, 3>().transpose() * (kArchCentre - m.topRightCorner<3, 1>());
  };
  d.millimetres = (centre_in_scan(a) - centre_in_scan(b)).norm();
  return d;
}

}  // namespace cleftplate
