// Simulation of an N-sensor array (issue 19) on a vehicle described by the sources in
// its hull, so that one vehicle can carry any array.
//
// Vehicle. The seed gives the interference per sensor (K_i, B_i^h of eq. 6-8 at four
// fixed positions); an array of other positions needs the interference as a function of
// position. Here it comes from point sources in the body frame:
//   - permanent: a dipole of moment m_q (A m^2) at q: B^h(p) = mu0/4pi (3 (m.u) u - m) / |r|^3,
//     r = p - q, u = r / |r| (model/dipole.hpp);
//   - induced: a small soft-iron body of polarisability alpha_q = chi V (m^3, isotropic,
//     chi << 1) at q, magnetised by the driving field B^b: moment alpha_q B^b / mu0, so
//     the field at p is K(p) B^b with K(p) = sum_q alpha_q / (4 pi) (3 u u^T - I) / |r|^3
//     (dimensionless, symmetric and traceless).
// Sensor i at p_i reads B_i' = B_i + K(p_i) B^b + B^h(p_i) (seed eq. 8) with B^b the true
// total field at sensor 1 (seed eq. 13), plus white noise sigma_nT per axis.
//
// Per-baseline coefficients. B_1' = (I + K_1) B_1 + B^h_1 gives B_1 = (I + K_1)^-1 (B_1' -
// B^h_1), so the interference in difference i is m_i = k_i1 B_1' + b_i1 with
//   k_i1 = (K_i - K_1) (I + K_1)^-1,   b_i1 = B^h_i - B^h_1 - k_i1 B^h_1
// (the seed's eq. 14-17, for any i = 2 ... N): exact, so what an estimator misses is
// what the geometry and the mode cannot see, and the noise.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "model/array_geometry.hpp"
#include "model/background.hpp"
#include "model/dipole.hpp"
#include "model/recording.hpp"
#include "model/trajectory.hpp"

namespace gradcomp {

struct HullSource {
  Vec3 position_m = Vec3::Zero();  // body frame
  double polarisability_m3 = 0.0;  // alpha = chi V of an induced source (0: none)
  Vec3 moment_Am2 = Vec3::Zero();  // permanent moment (body frame)
};

struct HullVehicle {
  std::vector<HullSource> sources;
  // K(p): the induced field per unit driving field at body point p_m.
  Mat3 InducedAt(const Vec3& p_m) const;
  // B^h(p) (nT): the permanent field at body point p_m.
  Vec3 PermanentAt(const Vec3& p_m) const;
  // Throws InputError naming `where`: a value not finite, a negative polarisability, or
  // a source within min_distance_m of a sensor position (the point-source model does
  // not hold there).
  void Validate(const std::string& where, const std::vector<Vec3>& sensors_m, double min_distance_m = 0.2) const;
};

// The per-baseline coefficients of the header, theta order of
// estimators/array_identifiability.hpp (k_i1 row-major for i = 2..N, then b_i1):
// 12 (N - 1) values, k dimensionless, b in nT.
Eigen::VectorXd TrueArrayCoefficients(const HullVehicle& v, const std::vector<Vec3>& sensors_m);

// The geometry's sensor positions moved so that their centroid is at centroid_m (body
// frame): baselines unchanged.
std::vector<Vec3> PlaceArray(const ArrayGeometry& geometry, const Vec3& centroid_m);

struct ArrayScenario {
  std::vector<Vec3> positions_m;  // sensor positions in the body frame, sensor 1 first
  HullVehicle vehicle;
  EarthField background;
  std::vector<Dipole> targets;  // world frame
  TrajectoryConfig trajectory;
  double sigma_nT = 0.0;  // white Gaussian per axis per sensor
};

struct ArraySample {
  Pose pose;
  std::vector<Vec3> b_nT;      // measured B_i' (body frame)
  std::vector<Vec3> clean_nT;  // the true fields B_i, no interference, no noise
  Mat3 gtrue;                  // analytic tensor at the array's centroid (body frame)
};

// n samples from `seed`: the trajectory and the noise draw from separate streams, so
// that sigma moves nothing else and two arrays on one seed fly the same poses.
std::vector<ArraySample> SimulateArray(const ArrayScenario& sc, std::size_t n, std::uint64_t seed);

// The samples as a recording of N sensors (t, attitude, b1x..bNz; gref_* the
// generalised difference algorithm of `geometry` on the clean fields, seed eq. 5;
// gtrue_*), its array recorded as declared (SetRecordingArray of the geometry's
// positions: a placed array has the same baselines, which are what every model uses).
// geometry.sensors() must equal the samples' sensor count.
Recording ToArrayRecording(const std::vector<ArraySample>& samples, const ArrayGeometry& geometry,
                           const std::string& source);

}  // namespace gradcomp
