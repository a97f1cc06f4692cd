// What one trial needs of a model of a scalar magnetometer (tolles-lawson: its own rows,
// no array, no mode): the rank and condition of its design, the solve, and the
// scalar metrics of an estimate on the test rows.
//
// With the simulator's truth (fref_nT, the interference-free total field) the metrics
// are those of the interference itself: d = f - fref before and d - A p after
// compensation, each with its mean removed (a constant the band-pass cannot see);
// comp_percent = 100 (1 - std(after) / std(before)); parameter errors against the
// vehicle's coefficients (Vehicle::scalar), meaningful for a band-passed model (the
// default): unfiltered, the fit also carries the earth's field |B| (through the
// induced diagonal or the bias), which the truth does not count. No Cramer-Rao bound
// (NaN): the band-passed noise is coloured and the design carries b1's noise. Without truth (a real recording) only what the data say: the
// standard deviation of f and of f - A p on the test rows, unfiltered (mean removed)
// and in the model's pass band (its Butterworth filter, zero-phase, `trim` rows
// dropped at either end); comp_percent and the errors are NaN.
#pragma once

#include <memory>

#include "experiments/run/mode_evaluation.hpp"

namespace gradcomp {

std::unique_ptr<ModeEvaluation> EvaluateScalarModel(const CalibrationModel& model, const ModeData& data);

}  // namespace gradcomp
