// A hard iron that drifts: the change of each sensor's permanent field is the ramp and
// the step as written, and the simulator adds exactly that to each sensor's reading at
// the sample's time (the same seed without the drift is the reference: trajectory and
// noise draw from their own streams).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "model/hard_iron_drift.hpp"
#include "model/simulator.hpp"

namespace gradcomp {
namespace {

HardIronDrift RampAndStep() {
  HardIronDrift d;
  d.start_s = 2.0;
  d.rate_nT_per_s[2] = Vec3(0.5, 0.0, -0.25);
  d.step_s = 3.0;
  d.step_nT[1] = Vec3(40.0, -30.0, 20.0);
  return d;
}

TEST(HardIronDrift, IsTheRampFromItsStartAndTheStepFromItsTime) {
  const HardIronDrift d = RampAndStep();
  EXPECT_EQ(d.At(2, 1.0), Vec3::Zero());               // before the ramp
  EXPECT_EQ(d.At(2, 6.0), Vec3(2.0, 0.0, -1.0));        // 4 s of ramp
  EXPECT_EQ(d.At(1, 2.9), Vec3::Zero());               // before the step
  EXPECT_EQ(d.At(1, 3.0), Vec3(40.0, -30.0, 20.0));     // from its time on
  EXPECT_EQ(d.At(0, 100.0), Vec3::Zero());             // sensor 1: neither
  HardIronDrift bad = d;
  bad.rate_nT_per_s[3][1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(bad.Validate("hard_iron_drift"), InputError);
}

TEST(HardIronDrift, TheSimulatorAddsItToEachReadingAtTheSamplesTime) {
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
  sc.vehicle = Lv2013Vehicle();
  sc.noise.sigma_nT = 0.5;
  sc.trajectory.rate_hz = 10.0;
  const std::vector<SimulatedSample> still = Simulate(sc, 60, 11);
  sc.vehicle.hard_iron_drift = RampAndStep();
  const std::vector<SimulatedSample> moved = Simulate(sc, 60, 11);
  ASSERT_EQ(still.size(), moved.size());
  for (std::size_t s = 0; s < still.size(); ++s) {
    const double t = moved[s].pose.t_s;
    EXPECT_DOUBLE_EQ(t, static_cast<double>(s) / 10.0);
    for (int i = 0; i < 4; ++i) {
      const Vec3 want = sc.vehicle.hard_iron_drift->At(i, t);
      EXPECT_LT((moved[s].b_nT[i] - still[s].b_nT[i] - want).norm(), 1e-9) << s << " " << i;
    }
    // The truth does not move: the reference tensor is the fields' without interference.
    EXPECT_EQ(moved[s].gref, still[s].gref);
  }
}

}  // namespace
}  // namespace gradcomp
