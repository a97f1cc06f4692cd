#include "model/recording.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fmt/format.h>
#include <iterator>

#include <sys/mman.h>

namespace gradcomp {

std::string SensorColumnName(int sensor, int axis) {
  return fmt::format("b{}{}", sensor + 1, "xyz"[axis]);
}

const std::array<std::string, 12>& RequiredColumns() {
  static const std::array<std::string, 12> cols = {"b1x", "b1y", "b1z", "b2x", "b2y", "b2z",
                                                   "b3x", "b3y", "b3z", "b4x", "b4y", "b4z"};
  return cols;
}

Mat3 Recording::TensorAt(const std::vector<double>& v, std::size_t s) {
  Mat3 g;
  const double* p = v.data() + 9 * s;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) g(r, c) = p[3 * r + c];
  return g;
}

Recording Recording::Slice(std::size_t first, std::size_t count) const {
  Recording out;
  out.source = source;
  out.rows = count;
  auto copy = [&](const std::vector<double>& in, std::vector<double>& o, std::size_t width) {
    if (in.empty()) return;
    o.assign(in.begin() + static_cast<std::ptrdiff_t>(first * width),
             in.begin() + static_cast<std::ptrdiff_t>((first + count) * width));
  };
  for (const RowVector& v : RowVectors(*this)) copy(this->*v.values, out.*v.values, v.width);
  out.has_gref = has_gref, out.has_gtrue = has_gtrue, out.has_t = has_t,
  out.has_attitude = has_attitude;
  out.sensors = sensors;
  out.has_f = has_f;
  out.has_fref = has_fref;
  out.has_f_sensors = has_f_sensors;
  out.header_line = header_line;
  out.comments = comments;
  out.has_array = has_array;
  out.array_positions_m = array_positions_m;
  if (!lines.empty())
    out.lines.assign(lines.begin() + static_cast<std::ptrdiff_t>(first),
                     lines.begin() + static_cast<std::ptrdiff_t>(first + count));
  return out;
}


std::array<RowVector, 8> RowVectors(const Recording& rec) {
  std::array<RowVector, 8> out{};
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = {kRowVectorFields[i].values, i == 0 ? rec.BWidth() : kRowVectorFields[i].width};
  return out;
}

void ReserveLarge(std::vector<double>& v, std::size_t n) {
  v.reserve(n);
  constexpr std::size_t kHuge = std::size_t(2) << 20;
  const std::size_t bytes = n * sizeof(double);
  if (bytes < 2 * kHuge) return;
  const auto begin = reinterpret_cast<std::uintptr_t>(v.data());
  const std::uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t last = (begin + bytes) & ~(kHuge - 1);
  if (last > first) ::madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
}

std::string FormatArray(const std::array<Vec3, 4>& positions_m) {
  return FormatArray(std::vector<Vec3>(positions_m.begin(), positions_m.end()));
}

std::string FormatArray(const std::vector<Vec3>& positions_m) {
  std::vector<std::string> s;
  for (const auto& p : positions_m) s.push_back(fmt::format("[{}, {}, {}]", p[0], p[1], p[2]));
  return fmt::format("[{}]", fmt::join(s, ", "));
}

std::string ArrayComment(const std::array<Vec3, 4>& positions_m) {
  return ArrayComment(std::vector<Vec3>(positions_m.begin(), positions_m.end()));
}

std::string ArrayComment(const std::vector<Vec3>& positions_m) {
  return fmt::format("{} = {}", kArrayCommentKey, FormatArray(positions_m));
}

void SetRecordingArray(Recording& rec, const std::vector<Vec3>& positions_m) {
  const std::string prefix = fmt::format("# {} ", kArrayCommentKey);
  std::erase_if(rec.comments, [&](const std::string& c) { return c.rfind(prefix, 0) == 0; });
  rec.comments.push_back("# " + ArrayComment(positions_m));
  rec.has_array = true;
  rec.array_positions_m = positions_m;
}

std::optional<std::array<Vec3, 4>> FourSensorArray(const Recording& rec) {
  if (!rec.has_array || rec.array_positions_m.size() != 4) return std::nullopt;
  return std::array<Vec3, 4>{rec.array_positions_m[0], rec.array_positions_m[1], rec.array_positions_m[2],
                             rec.array_positions_m[3]};
}

double ArrayDistance(const std::array<Vec3, 4>& a, const std::array<Vec3, 4>& b) {
  double d = 0;
  for (int i = 0; i < 4; ++i) d = std::max(d, (a[i] - b[i]).norm());
  return d;
}

Recording ToRecording(const std::vector<SimulatedSample>& samples, const std::string& source) {
  Recording rec;
  rec.source = source;
  rec.rows = samples.size();
  rec.has_gref = rec.has_gtrue = rec.has_t = rec.has_attitude = true;
  rec.b_nT.reserve(12 * rec.rows);
  rec.gref.reserve(9 * rec.rows);
  rec.gtrue.reserve(9 * rec.rows);
  rec.has_f = rec.has_fref = !samples.empty() && !std::isnan(samples.front().f_nT);
  for (const auto& s : samples) {
    if (rec.has_f) rec.f_nT.push_back(s.f_nT), rec.fref_nT.push_back(s.fref_nT);
    for (const auto& b : s.b_nT) rec.b_nT.insert(rec.b_nT.end(), {b[0], b[1], b[2]});
    const Tensor9 gr = Flatten(s.gref), gt = Flatten(s.gtrue);
    rec.gref.insert(rec.gref.end(), gr.data(), gr.data() + 9);
    rec.gtrue.insert(rec.gtrue.end(), gt.data(), gt.data() + 9);
    rec.t_s.push_back(s.pose.t_s);
    rec.attitude.insert(rec.attitude.end(),
                        {s.pose.attitude.roll_deg, s.pose.attitude.pitch_deg, s.pose.attitude.yaw_deg});
  }
  return rec;
}

void SetIntensityPerRow(Recording& rec, const std::vector<double>& f_nT) {
  if (f_nT.size() != rec.rows) throw std::logic_error("SetIntensityPerRow: values and rows differ");
  rec.has_f_sensors = true;
  rec.f_sensors_nT.assign(4 * rec.rows, 0.0);
  for (std::size_t s = 0; s < rec.rows; ++s)
    for (std::size_t i = 0; i < 4; ++i) rec.f_sensors_nT[4 * s + i] = f_nT[s];
}

void SetModelIntensity(Recording& rec, const std::vector<SimulatedSample>& samples) {
  std::vector<double> f_nT;
  f_nT.reserve(samples.size());
  for (const SimulatedSample& smp : samples) {
    if (std::isnan(smp.latitude_deg)) throw std::logic_error("SetModelIntensity: a sample without a place");
    f_nT.push_back(MagneticModel::Builtin()
                       .Evaluate({smp.latitude_deg, smp.longitude_deg, smp.height_km, smp.decimal_year})
                       .f_nT);
  }
  SetIntensityPerRow(rec, f_nT);
}

}  // namespace gradcomp
