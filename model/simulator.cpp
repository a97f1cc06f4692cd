#include "model/simulator.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "model/rng.hpp"

namespace gradcomp {

std::array<Vec3, 4> TrueSensorFields(const Scenario& sc, const Pose& pose) {
  const Mat3& r = pose.body_to_ned;
  const Vec3 earth_body = r.transpose() * sc.background.NedAt_nT(pose.position_m, pose.t_s);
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

// The samples in consecutive ranges, each range's draws continuing the streams of the
// one before: ranges [0, a), [a, b), ... give the samples of one range [0, b).
class Simulator {
 public:
  Simulator(const Scenario& sc, std::uint64_t seed)
      : sc_(sc), grad_(Gradiometer::FromPositions(sc.positions_m)), traj_rng_(DeriveSeed({seed, 1})),
        noise_rng_(DeriveSeed({seed, 2})), centroid_(grad_.Centroid_m()),
        eddy_(sc.vehicle.HasEddyCurrents()) {
    // Eddy currents: E_i dB_1/dt, with dB_1/dt (true field at sensor 1, body frame) by
    // central differences of the smooth trajectory over +-1 ms (truncation ~1e-7 relative).
    if (eddy_ && sc.trajectory.kind != TrajectoryKind::kSmooth)
      throw InputError(fmt::format("[vehicle] E_s (eddy currents) needs trajectory kind \"smooth\" (differentiable "
                                   "in time), not \"{}\"",
                                   ToString(sc.trajectory.kind)));
  }

  // Samples [first, first + n) into out (resized to n); first is where the last call ended.
  void Next(std::size_t first, std::size_t n, std::vector<SimulatedSample>& out) {
    const Scenario& sc = sc_;
    const std::vector<Pose> poses = GenerateTrajectory(sc.trajectory, first, n, traj_rng_);
    constexpr double kRateStep_s = 1e-3;
    out.resize(n);
    for (std::size_t s = 0; s < n; ++s) {
      SimulatedSample& smp = out[s];
      smp.pose = poses[s];
      const Mat3& r = smp.pose.body_to_ned;
      const std::array<Vec3, 4> b_true = TrueSensorFields(sc, smp.pose);
      const Vec3 driver = sc.induced_driver == InducedDriver::kReferenceTotal
                              ? b_true[0]
                              : Vec3(r.transpose() * sc.background.NedAt_nT(smp.pose.position_m, smp.pose.t_s));
      smp.b_nT = sc.vehicle.Measure(b_true, driver);
      if (eddy_) {
        const double t = smp.pose.t_s;
        const Vec3 rate = (TrueSensorFields(sc, SmoothPose(sc.trajectory, t + kRateStep_s))[0] -
                           TrueSensorFields(sc, SmoothPose(sc.trajectory, t - kRateStep_s))[0]) /
                          (2 * kRateStep_s);
        for (int i = 0; i < 4; ++i) smp.b_nT[i] += sc.vehicle.E_s[i] * rate;
      }
      if (sc.vehicle.hard_iron_drift)  // B_i^h(t): the permanent field's change by now
        for (int i = 0; i < 4; ++i) smp.b_nT[i] += sc.vehicle.hard_iron_drift->At(i, smp.pose.t_s);
      if (sc.vehicle.sensor_errors)  // model/sensor_errors.hpp: M_i B + o_i, before the noise
        for (int i = 0; i < 4; ++i)
          smp.b_nT[i] = (*sc.vehicle.sensor_errors)[static_cast<std::size_t>(i)].Read(smp.b_nT[i]);
      for (int i = 0; i < 4; ++i) {
        for (int c = 0; c < 3; ++c) smp.b_nT[i][c] += sc.noise.sigma_nT * noise_rng_.Normal();
        if (sc.noise.bias_nT) smp.b_nT[i] += (*sc.noise.bias_nT)[i];
      }
      if (sc.background.wmm) {
        const GeodeticPoint g = sc.background.wmm->At(smp.pose.position_m, smp.pose.t_s);
        smp.latitude_deg = g.latitude_deg, smp.longitude_deg = g.longitude_deg;
        smp.height_km = g.height_km, smp.decimal_year = g.decimal_year;
      }
      smp.gref = grad_.DifferenceTensor(b_true);
      smp.f_nT = smp.fref_nT = std::numeric_limits<double>::quiet_NaN();
      if (sc.vehicle.scalar) smp.fref_nT = b_true[0].norm();
      const Vec3 centroid_world = smp.pose.position_m + r * centroid_;
      smp.gtrue = r.transpose() * DipoleGradient_nT_m(sc.targets, centroid_world) * r;
    }
  }

 private:
  const Scenario& sc_;
  Gradiometer grad_;
  Rng traj_rng_, noise_rng_;
  Vec3 centroid_;
  bool eddy_;
};

}  // namespace

void SimulateChunked(const Scenario& sc, std::size_t n, std::uint64_t seed, std::size_t chunk_rows,
                     const std::function<void(std::size_t, std::vector<SimulatedSample>&)>& consume) {
  chunk_rows = std::max<std::size_t>(1, chunk_rows);
  if (sc.vehicle.scalar) {
    // The scalar magnetometer's eddy terms differentiate the whole series: simulated whole.
    const std::vector<SimulatedSample> all = Simulate(sc, n, seed);
    std::vector<SimulatedSample> part;
    for (std::size_t first = 0; first < n; first += chunk_rows) {
      part.assign(all.begin() + static_cast<std::ptrdiff_t>(first),
                  all.begin() + static_cast<std::ptrdiff_t>(std::min(n, first + chunk_rows)));
      consume(first, part);
    }
    return;
  }
  Simulator sim(sc, seed);
  std::vector<SimulatedSample> part;
  for (std::size_t first = 0; first < n; first += chunk_rows) {
    sim.Next(first, std::min(chunk_rows, n - first), part);
    consume(first, part);
  }
}

std::vector<SimulatedSample> Simulate(const Scenario& sc, std::size_t n, std::uint64_t seed) {
  std::vector<SimulatedSample> out;
  Simulator(sc, seed).Next(0, n, out);
  if (sc.vehicle.scalar) AddScalarMagnetometer(sc, seed, out);
  return out;
}

}  // namespace gradcomp
