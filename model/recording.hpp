// A recording in memory (SPEC "Recording"): the rows of the vector sensors, the optional
// columns, the array it was made with. Its files are read and written in model/io/
// (recording_csv.hpp: the CSV; recording_stream.hpp: any format chunk by chunk).
#pragma once

#include <optional>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <string>
#include <vector>

#include "model/common.hpp"
#include "model/simulator.hpp"

namespace gradcomp {

// Most vector sensors a recording holds (the arrays of model/array_geometry.hpp).
inline constexpr int kMaxRecordingSensors = 16;

struct Recording {
  std::string source;  // file name, for messages
  std::size_t rows = 0;
  // b1x,b1y,b1z,...,bNz per row (nT): rows x BWidth(), row-major. Sensors beyond
  // `sensors` (only with ReadOptions::min_sensors < 4) are absent from the file and hold
  // NaN. More than four sensors (up to kMaxRecordingSensors) are read when a command
  // asks for them (ReadOptions::min_sensors) and made by the array simulator
  // (model/array_simulator.hpp).
  std::vector<double> b_nT;
  int sensors = 4;  // vector sensors 1..sensors present
  // Values per row of b_nT: 12 (four sensors, NaN beyond `sensors`), or 3 N for N > 4.
  std::size_t BWidth() const { return 3 * static_cast<std::size_t>(sensors > 4 ? sensors : 4); }
  bool has_gref = false, has_gtrue = false, has_t = false, has_attitude = false;
  bool has_f = false;            // a scalar magnetometer column f_nT
  std::vector<double> f_nT;      // rows (nT)
  bool has_fref = false;         // fref_nT: the interference-free total field (simulated truth)
  std::vector<double> fref_nT;   // rows (nT)
  // f1_nT..f4_nT: the field's magnitude at each vector sensor (e.g. a scalar
  // magnetometer beside each fluxgate), rows x 4.
  bool has_f_sensors = false;
  std::vector<double> f_sensors_nT;
  double FSensor(std::size_t s, int sensor) const { return f_sensors_nT[4 * s + static_cast<std::size_t>(sensor)]; }
  std::vector<double> gref;      // rows x 9 (nT/m)
  std::vector<double> gtrue;     // rows x 9 (nT/m)
  std::vector<double> t_s;       // rows
  std::vector<double> attitude;  // rows x 3: roll, pitch, yaw (deg)
  // Only with ReadOptions::keep_lines: the header and each data row as written
  // (without line ending), so that compensate can keep every input column.
  std::string header_line;
  std::vector<std::string> lines;
  // The '#' comment lines before the header, as written (without line ending).
  std::vector<std::string> comments;
  // The array the recording was made with, when a comment line says so
  // ("# array positions_m = [[x, y, z], ...]", 2 to 16 sensors in m, sensor 1 first;
  // simulate and the arrays study write it).
  bool has_array = false;
  std::vector<Vec3> array_positions_m;
  // Only with ReadOptions::skip_bad_rows: the data rows left out for a bad value or a
  // wrong field count, and the messages of the first kSkippedListed of them (the
  // message a read without skipping would have thrown: file, line, column).
  std::size_t skipped_rows = 0;
  std::vector<std::string> skipped;
  static constexpr std::size_t kSkippedListed = 10;

  const double* Row(std::size_t s) const { return b_nT.data() + BWidth() * s; }
  Vec3 B(std::size_t s, int sensor) const {  // sensor 0..sensors - 1
    const double* p = Row(s) + 3 * sensor;
    return Vec3(p[0], p[1], p[2]);
  }
  Mat3 Gref(std::size_t s) const { return TensorAt(gref, s); }
  Mat3 Gtrue(std::size_t s) const { return TensorAt(gtrue, s); }
  // Rows [first, first + count) as a new recording (keeps lines when present).
  Recording Slice(std::size_t first, std::size_t count) const;

 private:
  static Mat3 TensorAt(const std::vector<double>& v, std::size_t s);
};

// The per-row value vectors of a recording, in one table: its values (row-major,
// `width` a row; b_nT's width grows with the sensors, Recording::BWidth) and the flag
// saying the recording has them (null: always there, the vector sensors). In this order:
// b_nT, gref, gtrue, t_s, attitude, f_nT, fref_nT, f_sensors_nT.
struct RowVectorField {
  std::vector<double> Recording::*values;
  bool Recording::*has;
  std::size_t width;  // b_nT: four sensors' 12
};
inline constexpr std::array<RowVectorField, 8> kRowVectorFields = {{
    {&Recording::b_nT, nullptr, 12},
    {&Recording::gref, &Recording::has_gref, 9},
    {&Recording::gtrue, &Recording::has_gtrue, 9},
    {&Recording::t_s, &Recording::has_t, 1},
    {&Recording::attitude, &Recording::has_attitude, 3},
    {&Recording::f_nT, &Recording::has_f, 1},
    {&Recording::fref_nT, &Recording::has_fref, 1},
    {&Recording::f_sensors_nT, &Recording::has_f_sensors, 4},
}};

// The same vectors with their values per row in rec (b_nT: rec.BWidth()): for the code
// that copies, clears or joins rows.
struct RowVector {
  std::vector<double> Recording::*values;
  std::size_t width;
};
std::array<RowVector, 8> RowVectors(const Recording& rec);

// The optional column groups of a recording, as a mask (ReadOptions::columns).
enum ColumnGroup : unsigned {
  kColumnsTime = 1,      // t
  kColumnsAttitude = 2,  // roll, pitch, yaw
  kColumnsGref = 4,      // gref_*
  kColumnsGtrue = 8,     // gtrue_*
  kColumnsF = 16,        // f_nT
  kColumnsFref = 32,     // fref_nT
  kColumnsFSensors = 64,  // f1_nT..f4_nT
  kAllColumnGroups = 127,
};

// v.reserve(n) and, for buffers of 4 MiB or more, transparent huge pages asked for
// before the first touch: fresh memory costs one page fault per 4 KiB page otherwise.
void ReserveLarge(std::vector<double>& v, std::size_t n);

// A recording in memory from simulated samples, as simulate would write and the reader
// would read it (t, attitude, b, gref, gtrue; f_nT and fref_nT with a scalar magnetometer).
Recording ToRecording(const std::vector<SimulatedSample>& samples, const std::string& source);
// Sets rec's f1_nT..f4_nT, row for row, to the World Magnetic Model's total intensity at
// each sample's place and date (samples of a [background] model = "wmm"): the magnitude
// the scalar and integrated modes are given on a survey, as calibrate --wmm-intensity
// gives it from a file's lat, lon, height_km and date. std::logic_error for samples
// without a place or of another count.
void SetModelIntensity(Recording& rec, const std::vector<SimulatedSample>& samples);
// Sets rec's f1_nT..f4_nT to f_nT[s] on every row s (one magnitude for the four
// sensors: the Earth's field model's, which does not change across the array).
void SetIntensityPerRow(Recording& rec, const std::vector<double>& f_nT);

// The key of the comment line that records an array ("# array positions_m = [...]").
inline constexpr std::string_view kArrayCommentKey = "array positions_m";
// The comment text (without "# ") that records an array in a recording:
// "array positions_m = [[x, y, z], [x, y, z], [x, y, z], [x, y, z]]" in shortest
// round-trip form.
std::string ArrayComment(const std::array<Vec3, 4>& positions_m);
std::string ArrayComment(const std::vector<Vec3>& positions_m);
// Records an array of N positions in rec: has_array, array_positions_m and its comment
// line (replacing an earlier one), so that both writers carry it.
void SetRecordingArray(Recording& rec, const std::vector<Vec3>& positions_m);
// The recording's array when its comment gives exactly four positions (what the seed's
// four-sensor checks compare with); nullopt otherwise.
std::optional<std::array<Vec3, 4>> FourSensorArray(const Recording& rec);
// Largest distance (m) between corresponding sensors of two arrays.
double ArrayDistance(const std::array<Vec3, 4>& a, const std::array<Vec3, 4>& b);
// An array for messages: "[[x, y, z], ...]".
std::string FormatArray(const std::array<Vec3, 4>& positions_m);
std::string FormatArray(const std::vector<Vec3>& positions_m);

// "b1x" ... of sensor 0..kMaxRecordingSensors - 1 and axis 0..2.
std::string SensorColumnName(int sensor, int axis);
// Required column names in SPEC order.
const std::array<std::string, 12>& RequiredColumns();

}  // namespace gradcomp
