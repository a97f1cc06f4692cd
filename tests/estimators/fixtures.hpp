// Simulated calibration data for estimator tests.
#pragma once

#include "estimators/problem.hpp"
#include "model/simulator.hpp"

namespace gradcomp::test {

struct Dataset {
  Scenario scenario;
  Gradiometer grad = Gradiometer::Trirectangular(1.0);
  Recording rec;
  Theta truth;
};

// lv2013 vehicle, trirectangular 1 m array, earth field 50000 nT / 60 deg / -5 deg,
// random attitudes; with_target adds the lv2013 experiment's dipole 30 m below.
inline Dataset MakeDataset(std::size_t n, std::uint64_t seed, bool with_target = true, double sigma_nT = 0.0,
                           TrajectoryKind kind = TrajectoryKind::kRandomAttitude) {
  Dataset d;
  d.scenario.positions_m = d.grad.positions_m();
  d.scenario.vehicle = Lv2013Vehicle();
  d.scenario.background = EarthField::Constant(50000.0, 60.0, -5.0);
  if (with_target) d.scenario.targets.push_back(Dipole{Vec3(0, 0, 30), Vec3(2e4, 1e4, 5e4)});
  d.scenario.trajectory.kind = kind;
  d.scenario.trajectory.spread_m = 4.0;
  d.scenario.noise.sigma_nT = sigma_nT;
  d.rec = ToRecording(Simulate(d.scenario, n, seed), "test");
  d.truth = TrueCoefficients(d.scenario.vehicle).ToTheta();
  return d;
}

}  // namespace gradcomp::test
