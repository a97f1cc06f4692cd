#include "experiments/usecase/compensate.hpp"

#include <fmt/format.h>

#include "model/common.hpp"
#include "model/compensation.hpp"

namespace gradcomp {

Compensator::Compensator(CoefficientsFile file, std::string source, std::string option)
    : file_(std::move(file)), source_(std::move(source)), option_(std::move(option)) {
  model_ = ModelOf(file_, source_);
  if (!model_->UsesGradiometer()) return;
  try {
    grad_ = Gradiometer::FromPositions(file_.positions_m);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: key \"positions_m\": {}", source_, e.what()));
  }
}

const std::vector<std::string>& Compensator::TensorColumns() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const char* s : kTensorSuffix) n.push_back(std::string("g") + s);
    for (const char* s : kTensorSuffix) n.push_back(std::string("gm_") + s);
    return n;
  }();
  return names;
}

ReadOptions Compensator::Reading() const {
  ReadOptions ro;
  ro.min_sensors = model_->SensorsNeeded();
  // A per-row model reads gref_* too: the before/after figures against the reference.
  ro.columns = model_->RecordingColumns(Mode::kReference) | (PerRow() ? kColumnsGref : 0u);
  return ro;
}

void Compensator::CheckRecording(const Recording& header, const std::string& recording,
                                 const std::vector<std::string>& names, const std::optional<NamedArray>& array) const {
  if (PerRow()) {
    const NamedArray mine{option_ + " " + source_, file_.positions_m};
    if (array) RefuseArrayMismatch(*array, mine);
    RefuseRecordedArrayMismatch(header, recording, mine);
  }
  for (const std::string& name : SplitFields(header.header_line))
    for (const auto& n : names)
      if (n == name)
        throw InputError(fmt::format("{}: already has a column '{}', which compensate writes; remove or rename it",
                                     recording, name));
}

void Compensator::CompensateRowBy(const Coefficients& c, const Eigen::VectorXd& p, const Recording& rec,
                                  std::size_t s, const Vec3& rate, Mat3* g, Mat3* gm) const {
  std::array<Vec3, 4> b;
  for (int i = 0; i < 4; ++i) b[static_cast<std::size_t>(i)] = rec.B(s, i);
  *gm = grad_.DifferenceTensor(b);
  *g = model_->ParametersAreTheta() ? gradcomp::Compensate(*gm, c, b[0], grad_.a())  // seed eq. 18
                                    : model_->Compensate(p, *gm, b[0], rate, grad_.a());
}

void Compensator::CompensateRow(const Recording& rec, std::size_t s, const Vec3& rate, Mat3* g, Mat3* gm) const {
  CompensateRowBy(file_.coefficients, file_.parameters, rec, s, rate, g, gm);
}

void Compensator::CompensateRowWith(const Eigen::VectorXd& p, const Recording& rec, std::size_t s, const Vec3& rate,
                                    Mat3* g, Mat3* gm) const {
  CompensateRowBy(model_->ParametersAreTheta() ? Coefficients::FromTheta(Theta(p)) : file_.coefficients, p, rec, s,
                  rate, g, gm);
}

AppendedColumns Compensate(const Compensator& calibration, const Recording& rec,
                           const std::optional<NamedArray>& array) {
  calibration.CheckRecording(rec, rec.source, {}, array);
  const CalibrationModel& model = calibration.model();
  if (!calibration.PerRow()) return model.CompensationColumns(calibration.file().parameters, rec);
  if (rec.sensors < 4)
    throw InputError(fmt::format("{}: has {} vector sensor(s); model '{}' reads four", rec.source, rec.sensors,
                                 model.Name()));
  // Models with eddy terms need dB1'/dt from the recording's t (bad input without).
  const std::vector<Vec3> rate = model.NeedsRate() ? ReferenceRate(rec) : std::vector<Vec3>();
  AppendedColumns out;
  out.names = Compensator::TensorColumns();
  out.values.resize(18 * rec.rows);
  for (std::size_t s = 0; s < rec.rows; ++s) {
    Mat3 g, gm;
    calibration.CompensateRow(rec, s, rate.empty() ? Vec3::Zero() : rate[s], &g, &gm);
    double* row = out.values.data() + 18 * s;
    for (int k = 0; k < 9; ++k) row[k] = g(k / 3, k % 3), row[9 + k] = gm(k / 3, k % 3);
  }
  return out;
}

}  // namespace gradcomp
