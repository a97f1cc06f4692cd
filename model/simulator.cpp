#include "model/simulator.hpp"

#include <fmt/format.h>

#include "model/rng.hpp"

namespace gradcomp {

std::array<Vec3, 4> TrueSensorFields(const Scenario& sc, const Pose& pose) {
  const Mat3& r = pose.body_to_ned;
  const Vec3 earth_body = r.transpose() * sc.background.Ned_nT();
  std::array<Vec3, 4> b;
  for (int i = 0; i < 4; ++i) {
    const Vec3 world = pose.position_m + r * sc.positions_m[i];
    b[i] = earth_body + r.transpose() * DipoleField_nT(sc.targets, world);
  }
  return b;
}

namespace {

// f = |B_1| + A(b1') c + noise (Vehicle::ScalarMagnetometer), A from the recorded b1'.
void AddScalarMagnetometer(const Scenario& sc, std::uint64_t seed, std::vector<SimulatedSample>& out) {
  const Vehicle::ScalarMagnetometer& m = *sc.vehicle.scalar;
  const Eigen::Index n = static_cast<Eigen::Index>(out.size());
  if (n == 0) return;
  Eigen::VectorXd bx(n), by(n), bz(n);
  for (Eigen::Index s = 0; s < n; ++s) {
    const Vec3& b1 = out[static_cast<std::size_t>(s)].b_nT[0];
    bx[s] = b1[0], by[s] = b1[1], bz[s] = b1[2];
  }
  const Eigen::MatrixXd a = TlDesignMatrix(bx, by, bz, m.design);
  if (static_cast<std::size_t>(a.cols()) != m.coefficients_nT.size())
    throw InputError(fmt::format("scalar magnetometer: {} coefficients for {} design columns",
                                 m.coefficients_nT.size(), a.cols()));
  const Eigen::VectorXd interference =
      a * Eigen::Map<const Eigen::VectorXd>(m.coefficients_nT.data(), a.cols());
  Rng f_rng(DeriveSeed({seed, 3}));
  for (Eigen::Index s = 0; s < n; ++s) {
    SimulatedSample& smp = out[static_cast<std::size_t>(s)];
    smp.f_nT = smp.fref_nT + interference[s] + sc.noise.f_sigma_nT * f_rng.Normal();
  }
}

}  // namespace

std::vector<SimulatedSample> Simulate(const Scenario& sc, std::size_t n, std::uint64_t seed) {
  const Gradiometer grad = Gradiometer::FromPositions(sc.positions_m);
  Rng traj_rng(DeriveSeed({seed, 1}));
  Rng noise_rng(DeriveSeed({seed, 2}));
  const std::vector<Pose> poses = GenerateTrajectory(sc.trajectory, n, traj_rng);
  const Vec3 earth_ned = sc.background.Ned_nT();
  const Vec3 centroid = grad.Centroid_m();

  // Eddy currents: E_i dB_1/dt, with dB_1/dt (true field at sensor 1, body frame) by
  // central differences of the smooth trajectory over +-1 ms (truncation ~1e-7 relative).
  const bool eddy = sc.vehicle.HasEddyCurrents();
  if (eddy && sc.trajectory.kind != TrajectoryKind::kSmooth)
    throw InputError(fmt::format("[vehicle] E_s (eddy currents) needs trajectory kind \"smooth\" (differentiable "
                                 "in time), not \"{}\"",
                                 ToString(sc.trajectory.kind)));
  constexpr double kRateStep_s = 1e-3;
  std::vector<SimulatedSample> out(n);
  for (std::size_t s = 0; s < n; ++s) {
    SimulatedSample& smp = out[s];
    smp.pose = poses[s];
    const Mat3& r = smp.pose.body_to_ned;
    const std::array<Vec3, 4> b_true = TrueSensorFields(sc, smp.pose);
    const Vec3 driver = sc.induced_driver == InducedDriver::kReferenceTotal
                            ? b_true[0]
                            : Vec3(r.transpose() * earth_ned);
    smp.b_nT = sc.vehicle.Measure(b_true, driver);
    if (eddy) {
      const double t = smp.pose.t_s;
      const Vec3 rate = (TrueSensorFields(sc, SmoothPose(sc.trajectory, t + kRateStep_s))[0] -
                         TrueSensorFields(sc, SmoothPose(sc.trajectory, t - kRateStep_s))[0]) /
                        (2 * kRateStep_s);
      for (int i = 0; i < 4; ++i) smp.b_nT[i] += sc.vehicle.E_s[i] * rate;
    }
    if (sc.vehicle.sensor_errors)  // model/sensor_errors.hpp: M_i B + o_i, before the noise
      for (int i = 0; i < 4; ++i) smp.b_nT[i] = (*sc.vehicle.sensor_errors)[static_cast<std::size_t>(i)].Read(smp.b_nT[i]);
    for (int i = 0; i < 4; ++i) {
      for (int c = 0; c < 3; ++c) smp.b_nT[i][c] += sc.noise.sigma_nT * noise_rng.Normal();
      if (sc.noise.bias_nT) smp.b_nT[i] += (*sc.noise.bias_nT)[i];
    }
    smp.gref = grad.DifferenceTensor(b_true);
    if (sc.vehicle.scalar) smp.fref_nT = b_true[0].norm();
    const Vec3 centroid_world = smp.pose.position_m + r * centroid;
    smp.gtrue = r.transpose() * DipoleGradient_nT_m(sc.targets, centroid_world) * r;
  }
  if (sc.vehicle.scalar) AddScalarMagnetometer(sc, seed, out);
  return out;
}

}  // namespace gradcomp
