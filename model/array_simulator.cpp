#include "model/array_simulator.hpp"

#include <cmath>
#include <fmt/format.h>
#include <limits>

#include "model/rng.hpp"

namespace gradcomp {

Mat3 HullVehicle::InducedAt(const Vec3& p_m) const {
  Mat3 k = Mat3::Zero();
  for (const HullSource& s : sources) {
    if (s.polarisability_m3 == 0.0) continue;
    const Vec3 r = p_m - s.position_m;
    const double d = r.norm();
    const Vec3 u = r / d;
    k += s.polarisability_m3 / (4.0 * kPi) * (3.0 * u * u.transpose() - Mat3::Identity()) / (d * d * d);
  }
  return k;
}

Vec3 HullVehicle::PermanentAt(const Vec3& p_m) const {
  Vec3 b = Vec3::Zero();
  for (const HullSource& s : sources)
    if (!s.moment_Am2.isZero(0.0)) b += DipoleField_nT(Dipole{s.position_m, s.moment_Am2}, p_m);
  return b;
}

void HullVehicle::Validate(const std::string& where, const std::vector<Vec3>& sensors_m, double min_distance_m) const {
  for (std::size_t q = 0; q < sources.size(); ++q) {
    const HullSource& s = sources[q];
    const std::string at = fmt::format("{} source {}", where, q + 1);
    if (!s.position_m.allFinite() || !s.moment_Am2.allFinite() || !std::isfinite(s.polarisability_m3))
      throw InputError(fmt::format("{}: position_m, moment_Am2 and polarisability_m3 must be finite", at));
    if (s.polarisability_m3 < 0)
      throw InputError(fmt::format("{}: polarisability_m3 must be >= 0 (chi V of soft iron), got {}", at,
                                   s.polarisability_m3));
    for (std::size_t i = 0; i < sensors_m.size(); ++i) {
      const double d = (sensors_m[i] - s.position_m).norm();
      if (d < min_distance_m)
        throw InputError(fmt::format("{}: {:.3g} m from sensor {}; a point source needs at least {} m (move it or "
                                     "the array)",
                                     at, d, i + 1, min_distance_m));
    }
  }
}

Eigen::VectorXd TrueArrayCoefficients(const HullVehicle& v, const std::vector<Vec3>& sensors_m) {
  const int n = static_cast<int>(sensors_m.size()), m = n - 1;
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(12 * m);
  const Mat3 k1 = v.InducedAt(sensors_m[0]);
  const Vec3 bh1 = v.PermanentAt(sensors_m[0]);
  const Mat3 inv = (Mat3::Identity() + k1).inverse();
  for (int i = 1; i < n; ++i) {
    const Mat3 k = (v.InducedAt(sensors_m[static_cast<std::size_t>(i)]) - k1) * inv;
    const Vec3 b = v.PermanentAt(sensors_m[static_cast<std::size_t>(i)]) - bh1 - k * bh1;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) theta[3 * m * r + 3 * (i - 1) + c] = k(r, c);
      theta[9 * m + m * r + (i - 1)] = b[r];
    }
  }
  return theta;
}

std::vector<Vec3> PlaceArray(const ArrayGeometry& geometry, const Vec3& centroid_m) {
  std::vector<Vec3> p = geometry.positions_m();
  const Vec3 shift = centroid_m - geometry.Centroid_m();
  for (Vec3& v : p) v += shift;
  return p;
}

std::vector<ArraySample> SimulateArray(const ArrayScenario& sc, std::size_t n, std::uint64_t seed) {
  const std::size_t sensors = sc.positions_m.size();
  Rng traj_rng(DeriveSeed({seed, 1})), noise_rng(DeriveSeed({seed, 2}));
  const std::vector<Pose> poses = GenerateTrajectory(sc.trajectory, n, traj_rng);
  std::vector<Mat3> k(sensors);
  std::vector<Vec3> bh(sensors);
  Vec3 centroid = Vec3::Zero();
  for (std::size_t i = 0; i < sensors; ++i) {
    k[i] = sc.vehicle.InducedAt(sc.positions_m[i]);
    bh[i] = sc.vehicle.PermanentAt(sc.positions_m[i]);
    centroid += sc.positions_m[i] / static_cast<double>(sensors);
  }
  const Vec3 earth_ned = sc.background.Ned_nT();
  std::vector<ArraySample> out(n);
  for (std::size_t s = 0; s < n; ++s) {
    ArraySample& smp = out[s];
    smp.pose = poses[s];
    const Mat3& r = smp.pose.body_to_ned;
    const Vec3 earth_body = r.transpose() * earth_ned;
    smp.clean_nT.resize(sensors);
    smp.b_nT.resize(sensors);
    for (std::size_t i = 0; i < sensors; ++i)
      smp.clean_nT[i] = earth_body + r.transpose() * DipoleField_nT(sc.targets, smp.pose.position_m + r * sc.positions_m[i]);
    const Vec3 driver = smp.clean_nT[0];  // seed eq. 13
    for (std::size_t i = 0; i < sensors; ++i) {
      smp.b_nT[i] = smp.clean_nT[i] + k[i] * driver + bh[i];  // seed eq. 8
      for (int c = 0; c < 3; ++c) smp.b_nT[i][c] += sc.sigma_nT * noise_rng.Normal();
    }
    smp.gtrue = r.transpose() * DipoleGradient_nT_m(sc.targets, smp.pose.position_m + r * centroid) * r;
  }
  return out;
}

Recording ToArrayRecording(const std::vector<ArraySample>& samples, const ArrayGeometry& geometry,
                           const std::string& source) {
  Recording rec;
  rec.source = source;
  rec.rows = samples.size();
  rec.sensors = geometry.sensors();
  rec.has_gref = rec.has_gtrue = rec.has_t = rec.has_attitude = true;
  const std::size_t width = rec.BWidth();
  rec.b_nT.assign(width * rec.rows, std::numeric_limits<double>::quiet_NaN());
  for (std::size_t s = 0; s < rec.rows; ++s) {
    const ArraySample& smp = samples[s];
    if (static_cast<int>(smp.b_nT.size()) != rec.sensors)
      throw InputError(fmt::format("{}: sample {} has {} sensors, the array {}", source, s + 1, smp.b_nT.size(),
                                   rec.sensors));
    for (std::size_t i = 0; i < smp.b_nT.size(); ++i)
      for (int c = 0; c < 3; ++c) rec.b_nT[width * s + 3 * i + static_cast<std::size_t>(c)] = smp.b_nT[i][c];
    const Tensor9 gr = Flatten(geometry.DifferenceTensor(smp.clean_nT)), gt = Flatten(smp.gtrue);
    rec.gref.insert(rec.gref.end(), gr.data(), gr.data() + 9);
    rec.gtrue.insert(rec.gtrue.end(), gt.data(), gt.data() + 9);
    rec.t_s.push_back(smp.pose.t_s);
    rec.attitude.insert(rec.attitude.end(),
                        {smp.pose.attitude.roll_deg, smp.pose.attitude.pitch_deg, smp.pose.attitude.yaw_deg});
  }
  SetRecordingArray(rec, geometry.positions_m());
  return rec;
}

}  // namespace gradcomp
