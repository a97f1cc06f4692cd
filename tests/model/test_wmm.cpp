// World Magnetic Model 2025: the official test values, an independent synthesis of the
// field from the potential, the secular variation against finite differences in time,
// the geographic poles, and the errors of the coefficient parser and of Evaluate.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "model/common.hpp"
#include "model/rng.hpp"
#include "model/wmm.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;

const std::string kCofPath = std::string(GRADCOMP_SOURCE_DIR) + "/model/data/WMM.COF";

const MagneticModel& Wmm() {
  static const MagneticModel model = MagneticModel::Load(kCofPath);
  return model;
}

// |computed - printed| <= half a unit of the last printed digit. The 0.1 % slack only
// keeps a value lying exactly on a rounding boundary from failing; the double evaluation
// itself is good to ~1e-10 nT (FieldIsMinusTheGradientOfThePotential below).
double HalfUnit(double unit) { return 0.5 * unit * 1.001; }

// ---------------------------------------------------------------------------------
// Official WMM2025 test values, published by NOAA NCEI with the model in the public
// repository CIRES-Geomagnetism/wmm (commit ed8bc33bd29e5bf7ff11c74ecde9672cadf9fb09).

// tests/WMM2025_TEST_VALUE_TABLE_FOR_REPORT.txt: the table of the WMM2025 report.
// Columns as there, except the grid variation (not computed by MagneticModel), left out.
struct ReportRow {
  double year, height_km, lat_deg, lon_deg;
  double x, y, z, h, f, inc, dec;       // nT, deg
  double xdot, ydot, zdot, hdot, fdot;  // nT/yr
  double incdot, decdot;                // deg/yr
};
constexpr ReportRow kReportTable[] = {
    // clang-format off
    {2025.0, 0.0, 80.0, 0.0, 6521.6, 145.9, 54791.5, 6523.2, 55178.5, 83.21, 1.28, -8.3, 59.5, 31.1, -7.0, 30.1, 0.01, 0.52},
    {2025.0, 0.0, 0.0, 120.0, 39677.8, -109.6, -10580.2, 39677.9, 41064.3, -14.93, -0.16, 9.5, -23.1, 79.4, 9.6, -11.2, 0.11, -0.03},
    {2025.0, 0.0, -80.0, 240.0, 6117.5, 15751.9, -52022.5, 16898.1, 54698.2, -72.00, 68.78, 33.3, -8.6, 95.5, 4.0, -89.6, 0.03, -0.12},
    {2025.0, 100.0, 80.0, 0.0, 6216.0, 92.4, 52598.8, 6216.7, 52964.9, 83.26, 0.85, -7.7, 56.5, 28.7, -6.9, 27.6, 0.01, 0.52},
    {2025.0, 100.0, 0.0, 120.0, 37688.6, -96.2, -10152.1, 37688.7, 39032.1, -15.08, -0.15, 9.2, -21.0, 72.9, 9.2, -10.0, 0.11, -0.03},
    {2025.0, 100.0, -80.0, 240.0, 5907.6, 14780.3, -49540.7, 15917.1, 52035.0, -72.19, 68.21, 30.6, -8.0, 89.2, 3.9, -83.8, 0.03, -0.11},
    {2027.5, 0.0, 80.0, 0.0, 6500.8, 294.5, 54869.4, 6507.5, 55253.9, 83.24, 2.59, -8.3, 59.5, 31.1, -5.6, 30.3, 0.01, 0.53},
    {2027.5, 0.0, 0.0, 120.0, 39701.6, -167.4, -10381.8, 39702.0, 41036.9, -14.65, -0.24, 9.5, -23.1, 79.4, 9.6, -10.7, 0.11, -0.03},
    {2027.5, 0.0, -80.0, 240.0, 6200.7, 15730.3, -51783.7, 16908.3, 54474.2, -71.92, 68.49, 33.3, -8.6, 95.5, 4.2, -89.5, 0.04, -0.12},
    {2027.5, 100.0, 80.0, 0.0, 6196.7, 233.8, 52670.5, 6201.1, 53034.3, 83.29, 2.16, -7.7, 56.5, 28.7, -5.6, 27.8, 0.01, 0.52},
    {2027.5, 100.0, 0.0, 120.0, 37711.5, -148.7, -9969.8, 37711.8, 39007.4, -14.81, -0.23, 9.2, -21.0, 72.9, 9.3, -9.7, 0.11, -0.03},
    {2027.5, 100.0, -80.0, 240.0, 5984.0, 14760.1, -49317.7, 15927.0, 51825.7, -72.10, 67.93, 30.6, -8.0, 89.2, 4.0, -83.7, 0.03, -0.11},
    // clang-format on
};

// Printed to 0.1 nT, 0.1 nT/yr, 0.01 deg and 0.01 deg/yr: every element is checked to
// half of that.
TEST(Wmm2025, MatchesTheReportTestValueTable) {
  for (const ReportRow& r : kReportTable) {
    SCOPED_TRACE(::testing::Message()
                 << r.year << " " << r.height_km << " km " << r.lat_deg << " " << r.lon_deg);
    const FieldElements e = Wmm().Evaluate({r.lat_deg, r.lon_deg, r.height_km, r.year});
    const double nt = HalfUnit(0.1);
    const double deg = HalfUnit(0.01);
    EXPECT_NEAR(e.x_nT, r.x, nt);
    EXPECT_NEAR(e.y_nT, r.y, nt);
    EXPECT_NEAR(e.z_nT, r.z, nt);
    EXPECT_NEAR(e.h_nT, r.h, nt);
    EXPECT_NEAR(e.f_nT, r.f, nt);
    EXPECT_NEAR(e.inclination_deg, r.inc, deg);
    EXPECT_NEAR(e.declination_deg, r.dec, deg);
    EXPECT_NEAR(e.xdot_nT_yr, r.xdot, nt);
    EXPECT_NEAR(e.ydot_nT_yr, r.ydot, nt);
    EXPECT_NEAR(e.zdot_nT_yr, r.zdot, nt);
    EXPECT_NEAR(e.hdot_nT_yr, r.hdot, nt);
    EXPECT_NEAR(e.fdot_nT_yr, r.fdot, nt);
    EXPECT_NEAR(e.incdot_deg_yr, r.incdot, deg);
    EXPECT_NEAR(e.decdot_deg_yr, r.decdot, deg);
  }
}

// tests/WMM2025_FINAL_TEST_VALUES_HIGHPREC.txt: 100 points over 2025.0-2029.5, heights
// 0-98 km, in the file's column order.
struct HighPrecisionRow {
  double year, height_km, lat_deg, lon_deg;
  double dec, inc;                      // deg, printed to 0.01
  double h, x, y, z, f;                 // nT, printed to 1e-6
  double decdot, incdot;                // deg/yr, printed to 1e-6
  double hdot, xdot, ydot, zdot, fdot;  // nT/yr, printed to 1e-6
};
constexpr HighPrecisionRow kHighPrecisionTable[] = {
    // clang-format off
    {2025.0, 28, 89, -121, -99.77, 88.47, 1504.298146, -255.388723, -1482.460628, 56194.288771, 56214.419888, 2.491706, -0.009987, 10.285640, 62.723738, -21.242793, 18.075146, 18.343917},
    {2025.0, 48, 80, -96, -29.91, 87.77, 2164.285547, 1875.982280, -1079.269389, 55623.044051, 55665.134163, 1.248417, -0.057537, 55.469239, 71.596398, 13.214774, -12.148507, -9.982652},
    {2025.0, 54, 82, 87, 54.89, 87.68, 2302.427342, 1324.336929, 1883.428620, 56740.772059, 56787.466800, 0.884574, 0.036130, -34.169939, -48.732002, -7.505574, 41.134755, 39.715524},
    {2025.0, 65, 43, 93, 0.50, 64.10, 24300.764692, 24299.852822, 210.517066, 50037.923998, 55626.621348, -0.019813, 0.030822, -3.938347, -3.865401, -8.437166, 60.388819, 52.601187},
    {2025.0, 51, -33, 109, -5.49, -67.50, 21838.046477, 21737.778822, -2090.274098, -52710.003920, 57054.752538, 0.069861, 0.026375, 29.809763, 32.221578, 23.651711, -3.334040, 14.490015},
    {2025.0, 39, -59, -8, -15.75, -58.55, 14918.115796, 14358.095523, -4049.107540, -24389.086374, 28589.818346, 0.010988, 0.055916, -0.905656, -0.095123, 2.999401, 54.951779, -47.350226},
    {2025.0, 3, -50, -103, 27.96, -54.89, 22106.041373, 19526.532799, 10362.990980, -31437.562789, 38431.724126, -0.032104, 0.024888, -42.140973, -31.417096, -30.696074, 88.952383, -97.003616},
    {2025.0, 94, -29, -110, 15.74, -38.25, 24181.990098, 23275.471080, 6559.046509, -19063.605287, 30792.688931, -0.011062, 0.027107, -42.453758, -39.595926, -16.008811, 52.018933, -65.544285},
    {2025.0, 66, 14, 143, -0.19, 12.82, 35003.635649, 35003.441364, -116.624818, 7966.315182, 35898.700342, -0.055086, -0.003859, 10.848172, 10.735986, -33.689325, -0.010939, 10.575266},
    {2025.0, 18, 0, 21, 1.29, -26.06, 29282.246275, 29274.811882, 659.800118, -14316.722540, 32594.761714, 0.030544, 0.079429, -8.761425, -9.110937, 15.408838, 54.581250, -31.844958},
    {2025.5, 6, -36, -137, 20.28, -52.11, 25353.230658, 23781.930678, 8786.698927, -32577.518648, 41280.516301, 0.025348, 0.014224, -34.463126, -36.214518, -1.422651, 60.968936, -69.281309},
    {2025.5, 63, 26, 81, 0.51, 41.07, 34803.980117, 34802.613433, 308.431881, 30332.056989, 46166.554053, 0.018525, 0.021888, 20.342054, 20.241534, 11.432574, 41.122831, 42.353703},
    {2025.5, 69, 38, -144, 12.93, 56.97, 23096.337032, 22510.804524, 5167.636206, 35525.990264, 42373.774537, -0.105300, -0.007297, -33.951051, -23.593092, -48.967345, -62.123761, -70.589724},
    {2025.5, 50, -70, -133, 57.21, -71.94, 16656.709403, 9021.847823, 14001.865232, -51084.838301, 53731.803175, -0.036998, 0.045634, 8.590794, 13.694592, 1.395803, 111.703074, -103.537175},
    {2025.5, 8, -52, -75, 14.91, -49.63, 20005.506364, 19331.857134, 5147.774727, -23532.664273, 30886.996822, -0.098427, -0.028885, -58.502212, -47.688987, -48.263512, 44.775999, -72.006513},
    {2025.5, 8, -66, 17, -33.14, -59.55, 18154.870136, 15201.438652, -9925.501123, -30881.123197, 35822.382382, -0.112991, 0.041932, 10.080437, -11.133189, -35.489343, 34.582697, -24.703647},
    {2025.5, 22, -37, 140, 9.28, -68.62, 21688.847590, 21404.761773, 3498.897430, -55397.587760, 59492.006517, 0.028818, 0.004094, 0.393984, -1.371020, 10.829532, 10.653875, -9.777010},
    {2025.5, 40, -12, -129, 10.76, -15.46, 29105.866326, 28594.451238, 5432.201489, -8052.525092, 30199.248583, -0.009568, 0.030404, -39.188467, -37.592705, -12.089297, 27.469404, -45.094246},
    {2025.5, 44, 33, -118, 11.10, 57.89, 23678.743422, 23235.835850, 4558.379362, 37727.715752, 44542.826874, -0.075717, -0.021971, -41.700619, -34.896682, -38.734089, -98.573110, -105.659134},
    {2025.5, 50, -81, -67, 28.13, -67.61, 18292.842720, 16132.682326, 8623.494405, -44412.283868, 48032.062762, -0.099291, 0.019879, -12.853806, 3.608124, -34.016532, 74.964128, -74.210029},
    {2026.0, 74, -57, 3, -22.51, -58.65, 14362.206593, 13268.119649, -5498.179626, -23576.062921, 27606.226129, -0.037845, 0.082339, 12.945610, 8.327751, -13.719801, 55.005355, -40.240277},
    {2026.0, 46, -24, -122, 14.01, -34.17, 26638.500090, 25846.118652, 6448.863284, -18080.399376, 32194.883578, 0.000271, 0.019932, -40.514451, -39.339842, -9.685735, 41.034418, -56.566841},
    {2026.0, 69, 23, 63, 1.17, 35.92, 34565.858527, 34558.605297, 708.078839, 25043.405885, 42684.549360, 0.013234, 0.010624, 23.857027, 23.688475, 8.470762, 27.058242, 35.194683},
    {2026.0, 33, -3, -147, 9.71, -2.12, 30957.666082, 30514.086409, 5221.840663, -1146.978999, 30978.906535, -0.006185, 0.036855, -36.361404, -35.276692, -9.427361, 21.287924, -37.124648},
    {2026.0, 47, -72, -22, -6.32, -61.16, 18392.516222, 18280.800055, -2024.105320, -33397.486160, 38127.112857, -0.048225, 0.017330, -15.939764, -17.546607, -13.632509, 52.849287, -53.982732},
    {2026.0, 62, -14, 99, -1.43, -44.70, 33448.275663, 33437.828630, -835.919473, -33100.922253, 47058.030120, 0.061400, 0.072480, 38.755947, 39.639639, 34.864408, 45.397052, -4.385324},
    {2026.0, 83, 86, -46, -30.61, 86.84, 3000.255301, 2582.099403, -1527.839829, 54279.308437, 54362.163830, 1.221388, -0.002547, 3.280093, 35.392266, 53.372894, 15.551936, 15.709262},
    {2026.0, 82, -64, 87, -81.74, -75.40, 13974.248411, 2007.074870, -13829.362571, -53663.514288, 55453.154865, -0.187260, -0.029553, -23.144309, -48.522801, 16.344602, -24.623137, 17.996086},
    {2026.0, 34, -19, 43, -14.98, -52.33, 20212.448819, 19525.694050, -5224.017527, -26182.862330, 33076.961273, -0.135700, 0.023383, 51.024088, 36.917850, -59.432251, -44.004821, 66.012531},
    {2026.0, 56, -81, 40, -59.77, -68.45, 17877.818542, 9000.536024, -15446.900890, -45267.890393, 48670.301997, -0.146798, 0.017031, -1.330470, -40.246526, -21.910829, 42.754262, -40.254140},
    {2026.5, 14, 0, 80, -3.10, -17.15, 39489.089663, 39431.415992, -2133.456168, -12188.838466, 41327.424134, 0.056431, 0.021103, 33.618195, 35.670346, 37.019904, 5.553327, 30.484922},
    {2026.5, 12, -82, -68, 29.79, -68.07, 18497.480257, 16052.819558, 9190.416754, -45940.146795, 49524.275496, -0.104864, 0.021236, -11.118018, 7.171828, -34.904116, 76.756556, -75.354213},
    {2026.5, 44, -46, -42, -11.36, -54.39, 14140.316272, 13863.176808, -2785.834358, -19744.304022, 24285.511845, 0.039043, -0.119143, -63.277988, -60.139435, 21.913412, 1.623579, -38.163791},
    {2026.5, 43, 17, 52, 1.19, 23.95, 36002.676553, 35994.907968, 747.876551, 15990.895993, 39394.180708, -0.010785, 0.016571, 20.351040, 20.487426, -6.352799, 21.505886, 27.328663},
    {2026.5, 64, 10, 78, -1.53, 7.53, 39441.702532, 39427.724480, -1049.971869, 5214.811025, 39784.948821, 0.031231, 0.021184, 27.794943, 28.357414, 20.751458, 18.512565, 29.981674},
    {2026.5, 12, 33, -145, 11.96, 52.51, 24672.289649, 24136.839639, 5112.225422, 32162.934508, 40536.110231, -0.086620, 0.000340, -40.973255, -32.355349, -44.980044, -53.017362, -67.004405},
    {2026.5, 12, -79, 115, -137.58, -77.37, 13023.480845, -9613.650418, -8785.714482, -58104.306533, 59545.961164, -0.241722, 0.014808, 7.471685, -42.581077, 35.518140, 37.027107, -34.496496},
    {2026.5, 14, -33, -114, 18.12, -44.10, 24613.183584, 23393.133584, 7653.110952, -23854.293436, 34275.882505, -0.000322, 0.022971, -42.803882, -40.639067, -13.440897, 60.620545, -72.925914},
    {2026.5, 19, 29, 66, 2.24, 46.04, 32749.959268, 32725.000691, 1278.343380, 33958.454002, 47177.711160, 0.018224, 0.011101, 23.712541, 23.287876, 11.334193, 37.754815, 43.636705},
    {2026.5, 86, -11, 167, 10.24, -31.60, 33105.255278, 32578.377044, 5882.794932, -20368.224196, 38869.300019, 0.013426, -0.025948, -16.653141, -17.766581, 4.674631, -10.422224, -8.722161},
    {2027.0, 37, -66, -5, -17.22, -59.04, 17159.836500, 16390.771268, -5079.626554, -28608.243575, 33360.029814, -0.043630, 0.039964, -2.074991, -5.850093, -11.867216, 48.695530, -42.826703},
    {2027.0, 67, 72, -115, 13.73, 84.84, 5026.868699, 4883.287833, 1192.857435, 55689.615237, 55916.032175, -0.315901, -0.072636, 66.581032, 71.256140, -11.124661, -50.889259, -44.697541},
    {2027.0, 44, 22, 174, 6.46, 31.89, 28867.487799, 28683.972510, 3249.857362, 17961.198575, 33999.066253, -0.024375, -0.000168, 2.815221, 4.179894, -11.885941, 1.634357, 3.253718},
    {2027.0, 54, 54, 178, 0.63, 65.46, 20617.099795, 20615.871559, 225.041793, 45149.631876, 49634.202547, -0.170729, 0.012944, -3.909066, -3.238256, -61.473597, 18.434524, 15.145168},
    {2027.0, 57, -43, 50, -48.27, -63.13, 16833.417225, 11203.748204, -12563.437494, -33221.366617, 37242.759503, -0.165742, -0.033376, 12.323002, -28.141121, -41.606787, -72.317297, 70.078525},
    {2027.0, 44, -43, -111, 24.31, -52.57, 22462.470699, 20471.522067, 9245.505620, -29347.556906, 36957.295441, -0.006299, 0.024728, -40.058633, -35.491603, -18.738696, 78.579889, -86.747247},
    {2027.0, 12, -63, 178, 57.87, -79.14, 11720.691727, 6233.774935, 9925.455386, -61075.730989, 62190.188377, 0.151793, 0.036783, 27.353301, -11.747306, 39.678751, 69.308326, -62.911163},
    {2027.0, 38, 27, -169, 8.48, 42.66, 26106.758229, 25821.061601, 3851.701313, 24058.365347, 35501.658671, -0.058765, 0.013094, -19.135886, -14.976028, -29.306273, -6.601488, -18.545527},
    {2027.0, 61, 59, -77, -16.48, 78.68, 10884.812802, 10437.775689, -3087.391846, 54397.713552, 55476.034370, 0.230418, -0.074136, 59.669126, 69.634646, 25.051419, -67.643997, -54.621632},
    {2027.0, 67, -47, -32, -13.52, -57.98, 12805.786103, 12450.832543, -2994.148743, -20475.298079, 24150.072239, 0.115550, -0.077078, -52.470761, -44.977997, 37.378183, 22.627270, -47.007290},
    {2027.5, 8, 62, 53, 19.39, 76.67, 12997.751893, 12260.425578, 4315.497527, 54849.810218, 56368.814385, 0.099601, 0.030088, -12.884268, -19.655269, 17.035218, 74.003425, 69.038304},
    {2027.5, 77, -68, -7, -16.19, -59.82, 17262.817301, 16578.099495, -4813.676173, -29680.383821, 34335.550744, -0.048399, 0.032649, -5.108702, -8.972297, -12.579376, 47.699056, -43.800575},
    {2027.5, 98, -5, 159, 7.79, -23.22, 33857.496691, 33544.960996, 4589.735713, -14525.780052, 36841.937629, -0.005671, -0.036102, -11.751062, -11.188278, -4.913401, -20.218524, -2.827531},
    {2027.5, 34, -29, -107, 15.64, -37.45, 24446.053109, 23540.396213, 6592.363667, -18723.097084, 30792.269761, -0.017007, 0.030517, -44.335923, -40.736596, -18.943541, 54.615130, -68.406867},
    {2027.5, 60, 27, 65, 1.85, 42.83, 33079.422542, 33062.159421, 1068.555172, 30667.425573, 45108.083389, 0.016699, 0.011093, 23.388908, 23.065275, 10.391374, 33.592654, 39.990433},
    {2027.5, 73, -72, 95, -102.64, -76.49, 13306.747292, -2912.418045, -12984.118939, -55399.217725, 56974.931751, -0.235287, -0.006801, -8.442550, -51.471801, 20.197772, 6.191978, -7.992526},
    {2027.5, 96, -46, -85, 17.93, -47.37, 19914.457641, 18947.658009, 6129.590452, -21631.434316, 29402.458634, -0.091418, -0.005439, -53.229644, -40.865392, -46.615842, 53.698344, -75.558704},
    {2027.5, 0, -13, -59, -17.49, -15.26, 22401.493010, 21365.849306, -6732.560620, -6112.313520, 23220.406233, -0.173690, -0.385680, -68.873971, -86.099325, -44.070217, -143.226783, -28.743372},
    {2027.5, 16, 66, -178, 0.37, 75.67, 13821.614337, 13821.326215, 89.244328, 54092.646409, 55830.559897, -0.327448, 0.003026, -1.280867, -0.770805, -78.997758, 6.899408, 6.367545},
    {2027.5, 72, -87, 38, -65.44, -70.97, 16661.696834, 6926.051596, -15153.941754, -48295.635435, 51088.947370, -0.148310, 0.021340, 0.540463, -39.001360, -18.419660, 56.777921, -53.497300},
    {2028.0, 49, 20, 167, 5.10, 26.82, 30251.262453, 30131.436134, 2689.876669, 15295.611788, 33898.298187, -0.020383, -0.011359, 9.497816, 10.417136, -9.874921, -2.728173, 7.244961},
    {2028.0, 71, 5, -13, -6.47, -17.66, 28323.200567, 28142.647915, -3192.970202, -9017.928693, 29724.177504, 0.166481, -0.073692, -18.125869, -8.732692, 83.815865, -34.350117, -6.850172},
    {2028.0, 95, 14, 65, -0.51, 17.44, 36933.940251, 36932.466767, -329.910612, 11601.180703, 38713.089985, 0.011924, 0.011881, 29.013291, 29.080794, 7.427118, 17.527263, 32.932326},
    {2028.0, 86, -85, -79, 41.09, -70.25, 16867.459172, 12713.115116, 11085.480728, -46988.258092, 49924.018042, -0.121705, 0.024621, -3.420695, 20.969078, -29.252744, 73.025430, -69.886927},
    {2028.0, 30, -36, -64, -4.65, -40.08, 17398.651081, 17341.333537, -1411.102609, -14639.967305, 22738.551012, -0.162162, -0.152944, -69.721104, -73.485198, -43.425730, -20.660569, -40.045784},
    {2028.0, 75, 79, 125, -18.59, 87.42, 2582.332595, 2447.595900, -823.235047, 57308.751756, 57366.902212, -0.910648, 0.022931, -21.221891, -33.198946, -32.136170, 39.082660, 38.087754},
    {2028.0, 21, 6, -32, -14.34, -8.70, 28453.070088, 27567.094260, -7045.034525, -4352.046687, 28783.980055, 0.177960, -0.311470, -29.041854, -6.255704, 92.814073, -153.852374, -5.445988},
    {2028.0, 1, -76, -75, 29.87, -65.23, 19597.635210, 16993.742946, 9761.147808, -42479.847250, 46782.525885, -0.086171, 0.016127, -22.854241, -5.137167, -36.941289, 80.971555, -83.098300},
    {2028.0, 45, -46, -41, -11.68, -54.96, 13897.562372, 13609.973828, -2812.623735, -19816.196211, 24203.798713, 0.048411, -0.117246, -62.721602, -59.047199, 24.193263, 3.174357, -38.612991},
    {2028.0, 11, -22, -21, -23.24, -57.67, 13528.270036, 12430.606447, -5337.987778, -21373.837958, 25295.356080, 0.176027, -0.196560, -92.571749, -68.660974, 74.716931, -16.002042, -35.987260},
    {2028.5, 28, 54, -120, 15.43, 73.74, 15286.094495, 14735.145798, 4066.959949, 52393.678137, 54578.037650, -0.147623, -0.053732, 20.801434, 30.530225, -32.430768, -111.448817, -101.162318},
    {2028.5, 68, -58, 156, 41.57, -81.52, 9282.943032, 6944.959164, 6159.591995, -62264.415929, 62952.605366, 0.218259, 0.014957, 11.274695, -15.028950, 33.936954, 35.824068, -33.769886},
    {2028.5, 39, -65, -88, 29.45, -60.20, 20609.270068, 17946.905687, 10131.662696, -35982.872979, 41466.964689, -0.076076, 0.014457, -36.693634, -18.500934, -41.868201, 85.117374, -92.097328},
    {2028.5, 27, -23, 81, -13.27, -58.58, 25625.329284, 24940.672257, -5883.907569, -41948.733657, 49156.421313, 0.129297, -0.007968, 18.629651, 31.409843, 52.004836, -43.610533, 46.927695},
    {2028.5, 11, 34, 0, 1.57, 46.77, 29089.194286, 29078.234597, 798.434048, 30945.577813, 42471.284539, 0.111314, 0.010464, 15.380882, 13.823891, 56.915296, 27.686933, 30.707939},
    {2028.5, 72, -62, 65, -67.87, -68.50, 17434.847799, 6567.891205, -16150.440331, -44267.327811, 47576.992646, -0.176819, -0.022421, -7.894025, -52.815238, -12.956527, -30.762466, 25.729685},
    {2028.5, 55, 86, 70, 67.64, 87.57, 2370.361097, 901.741754, 2192.139033, 55926.154052, 55976.363930, 1.341225, 0.014915, -13.210618, -56.340956, 8.891342, 32.415740, 31.827250},
    {2028.5, 59, 32, 163, 0.15, 43.10, 28217.204381, 28217.104175, 75.200106, 26405.862611, 38645.571587, -0.043407, 0.005164, 13.000120, 13.057045, -21.342658, 16.936400, 21.064439},
    {2028.5, 65, 48, 148, -9.55, 61.79, 23693.546804, 23365.167010, -3931.047029, 44177.553125, 50130.233993, -0.040524, 0.019409, 4.495479, 1.652822, -17.271572, 44.310648, 41.173752},
    {2028.5, 95, 30, 28, 4.56, 44.27, 29786.406936, 29692.133298, 2367.965026, 29039.808439, 41599.765773, 0.034245, 0.035803, 8.349023, 6.907310, 18.410171, 44.444119, 37.003480},
    {2029.0, 95, -60, -59, 8.58, -55.17, 18095.598879, 17893.018948, 2700.105868, -26011.845842, 31687.013474, -0.053323, -0.035373, -49.689333, -46.620155, -24.066802, 37.170306, -58.889314},
    {2029.0, 95, -70, 42, -55.06, -64.54, 18202.660480, 10426.249753, -14920.796381, -38237.047006, 42348.655378, -0.157751, 0.012766, 3.604264, -39.016467, -31.660684, 14.381378, -11.435882},
    {2029.0, 50, 87, -154, -73.48, 89.07, 906.920459, 257.877420, -869.484879, 55992.308183, 55999.652503, 1.562405, -0.064156, 62.930173, 41.603892, -53.300475, 13.406039, 14.423442},
    {2029.0, 58, 32, 19, 4.11, 46.03, 29434.989012, 29359.395781, 2108.188210, 30508.465542, 42393.219362, 0.056569, 0.028397, 10.593100, 8.484435, 29.745872, 41.240139, 37.033780},
    {2029.0, 57, 34, -13, -1.89, 45.74, 28257.277809, 28241.863242, -933.225495, 28997.458189, 40488.595068, 0.154151, -0.026819, 21.195169, 23.694393, 75.283010, -5.404499, 10.921620},
    {2029.0, 38, -76, 49, -64.28, -67.36, 18412.640681, 7991.121323, -16588.167977, -44151.303941, 47836.837024, -0.160186, 0.012467, -0.041101, -46.394534, -22.304306, 27.140173, -25.065010},
    {2029.0, 49, -50, -179, 32.11, -71.33, 18080.593790, 15315.042731, 9610.272521, -53522.651338, 56494.088877, 0.110906, 0.012602, -5.111774, -22.932228, 26.927867, 53.956270, -52.754307},
    {2029.0, 90, -55, -171, 38.65, -72.79, 16416.538468, 12821.507915, 10252.398258, -52995.143972, 55479.618058, 0.117199, 0.024083, 2.622098, -18.923406, 27.863957, 70.344114, -66.418097},
    {2029.0, 41, 42, -19, -4.13, 56.44, 24503.475397, 24439.977735, -1762.893879, 36929.897501, 44319.720622, 0.180959, -0.034375, 24.712482, 30.216258, 75.411786, -10.849192, 4.622821},
    {2029.0, 19, 46, -22, -5.65, 60.89, 22632.016516, 22522.142232, -2227.393290, 40651.688191, 46527.066578, 0.196585, -0.034725, 25.397648, 32.916674, 74.775309, -12.351198, 1.562595},
    {2029.5, 31, 13, -132, 9.04, 31.41, 28145.022897, 27795.620707, 4421.061344, 17187.983590, 32978.312476, -0.039071, 0.025976, -57.604250, -53.874337, -28.002848, -17.659477, -58.365744},
    {2029.5, 93, -2, 158, 7.09, -17.84, 34067.301020, 33806.520595, 4207.156292, -10964.647547, 35788.329028, -0.010065, -0.038403, -8.149803, -7.348347, -6.945244, -22.576489, -0.841015},
    {2029.5, 51, -76, 40, -56.34, -66.22, 18517.441118, 10263.650094, -15412.758102, -42018.541264, 45917.898858, -0.148779, 0.015688, 0.140771, -39.943896, -26.768531, 30.856345, -28.179249},
    {2029.5, 64, 22, -132, 10.23, 43.76, 26014.780783, 25601.266218, 4619.955329, 24914.378368, 36020.758857, -0.057237, 0.010172, -55.619345, -50.120044, -35.452393, -44.412257, -70.887703},
    {2029.5, 26, -65, 55, -63.48, -65.71, 18695.741849, 8347.198524, -16728.868464, -41431.528035, 45454.397791, -0.179396, -0.005003, 1.416835, -51.746426, -27.403316, -12.788863, 12.239760},
    {2029.5, 66, -21, 32, -14.63, -56.68, 16100.322907, 15578.335534, -4066.430831, -24494.877642, 29312.444941, -0.198629, 0.076846, 37.723336, 22.403071, -63.533684, 14.184486, 8.866905},
    {2029.5, 18, 9, -172, 9.24, 15.85, 30922.514410, 30520.999126, 4966.941695, 8779.472279, 32144.689001, -0.000053, 0.016657, -17.137150, -16.910013, -2.781046, 4.848633, -15.161302},
    {2029.5, 63, 88, 26, 36.52, 87.37, 2539.900024, 2041.140972, 1511.567287, 55286.620082, 55344.931586, 1.375737, 0.002257, -1.029565, -37.121853, 48.397411, 25.084712, 25.011033},
    {2029.5, 33, 17, 5, 0.89, 13.77, 34026.126581, 34021.976056, 531.446418, 8341.137769, 35033.582023, 0.078642, 0.026998, 3.099752, 2.369935, 46.745426, 17.756374, 7.238224},
    {2029.5, 77, -18, 138, 4.45, -47.55, 31847.600506, 31751.497580, 2472.257962, -34817.395113, 47186.021876, -0.036580, 0.012491, 0.895474, 2.471158, -20.201885, 14.262673, -9.919684},
    // clang-format on
};

// Y, D, I and the rates of D, I, Y and Z match to half a unit of the printed digit.
// The table's X is not that good: it differs from an exact evaluation of the model by up
// to 7.2e-4 nT (2e-8 relative, far below the model's own error of ~100 nT), while Y and Z
// agree to 5e-7 nT. FieldIsMinusTheGradientOfThePotential below evaluates the model
// independently (explicit Legendre polynomials, numerical gradient of the potential) and
// agrees with Evaluate to better than 1e-6 nT at these very points (5e-7, the rounding of
// its finite differences; in extended precision the two agree to 2e-10 nT), so the
// difference is the table's. It enters H and F through X (tolerance 1e-3 nT), and Z,
// dX/dt, dH/dt, dF/dt through the small rotation by phi' - phi and the rate of X (up to
// 2.2e-6 in nT or nT/yr; tolerance 3e-6).
TEST(Wmm2025, MatchesTheHighPrecisionTestValues) {
  constexpr double kTableX_nT = 1e-3;
  constexpr double kCoupled = 3e-6;
  for (const HighPrecisionRow& r : kHighPrecisionTable) {
    SCOPED_TRACE(::testing::Message()
                 << r.year << " " << r.height_km << " km " << r.lat_deg << " " << r.lon_deg);
    const FieldElements e = Wmm().Evaluate({r.lat_deg, r.lon_deg, r.height_km, r.year});
    EXPECT_NEAR(e.declination_deg, r.dec, HalfUnit(0.01));
    EXPECT_NEAR(e.inclination_deg, r.inc, HalfUnit(0.01));
    EXPECT_NEAR(e.y_nT, r.y, HalfUnit(1e-6));
    EXPECT_NEAR(e.decdot_deg_yr, r.decdot, HalfUnit(1e-6));
    EXPECT_NEAR(e.incdot_deg_yr, r.incdot, HalfUnit(1e-6));
    EXPECT_NEAR(e.ydot_nT_yr, r.ydot, HalfUnit(1e-6));
    EXPECT_NEAR(e.zdot_nT_yr, r.zdot, HalfUnit(1e-6));
    EXPECT_NEAR(e.x_nT, r.x, kTableX_nT);
    EXPECT_NEAR(e.h_nT, r.h, kTableX_nT);
    EXPECT_NEAR(e.f_nT, r.f, kTableX_nT);
    EXPECT_NEAR(e.z_nT, r.z, kCoupled);
    EXPECT_NEAR(e.xdot_nT_yr, r.xdot, kCoupled);
    EXPECT_NEAR(e.hdot_nT_yr, r.hdot, kCoupled);
    EXPECT_NEAR(e.fdot_nT_yr, r.fdot, kCoupled);
  }
}

// ---------------------------------------------------------------------------------
// Independent synthesis: the field as minus the numerical gradient of the potential
//   V = a sum_n (a/r)^(n+1) sum_m [g cos(m lambda) + h sin(m lambda)] P_n^m(cos theta)
// with P_n^m from the explicit polynomial P_{n,m}(x) = (1 - x^2)^(m/2) d^m/dx^m P_n(x),
// P_n(x) = 2^-n sum_k (-1)^k C(n,k) C(2n-2k,n) x^(n-2k), Schmidt factor
// sqrt(2 (n-m)!/(n+m)!) for m > 0; WGS-84 geometry and the geodetic frame from ECEF
// vectors. Nothing here shares code or recursions with the implementation.

double Binomial(int n, int k) {
  double b = 1.0;
  for (int i = 1; i <= k; ++i) b = b * (n - k + i) / i;
  return b;
}

double Factorial(int n) {
  double f = 1.0;
  for (int i = 2; i <= n; ++i) f *= i;
  return f;
}

// Schmidt semi-normalised P_n^m(x), x = cos theta.
double SchmidtLegendre(int n, int m, double x) {
  // Coefficients c[j] of x^j of P_n, then differentiated m times.
  std::vector<double> c(static_cast<std::size_t>(n) + 1, 0.0);
  for (int k = 0; 2 * k <= n; ++k)
    c[static_cast<std::size_t>(n - 2 * k)] =
        (k % 2 ? -1.0 : 1.0) * Binomial(n, k) * Binomial(2 * n - 2 * k, n) / std::ldexp(1.0, n);
  double poly = 0.0;
  for (int j = n; j >= m; --j)
    poly = poly * x + c[static_cast<std::size_t>(j)] * Factorial(j) / Factorial(j - m);
  const double s = std::sqrt(std::max(0.0, 1.0 - x * x));
  const double norm = m == 0 ? 1.0 : std::sqrt(2.0 * Factorial(n - m) / Factorial(n + m));
  return norm * std::pow(s, m) * poly;
}

// V (nT km) at geocentric (r, theta, lambda) from coefficients coef(n, m, cos_or_sin),
// or with lambda_derivative its (analytic) derivative dV/dlambda: differencing in
// lambda would lose too many digits near the poles, where it is divided by sin theta.
template <typename Coef>
double Potential(const Coef& coef, double r_km, double theta, double lambda,
                 bool lambda_derivative = false) {
  constexpr double a = 6371.2;
  double v = 0.0;
  for (int n = 1; n <= 12; ++n)
    for (int m = 0; m <= n; ++m) {
      const double c = std::cos(m * lambda), s = std::sin(m * lambda);
      const double angular = lambda_derivative ? m * (coef(n, m, 1) * c - coef(n, m, 0) * s)
                                               : coef(n, m, 0) * c + coef(n, m, 1) * s;
      v += a * std::pow(a / r_km, n + 1) * angular * SchmidtLegendre(n, m, std::cos(theta));
    }
  return v;
}

// North, east, down components in the geodetic frame of -grad V at a geodetic point.
template <typename Coef>
Vec3 MinusGradientNED(const Coef& coef, const GeodeticPoint& p) {
  constexpr double a = 6378.137, f = 1.0 / 298.257223563, e2 = f * (2.0 - f);
  const double phi = p.latitude_deg * kDegToRad, lambda = p.longitude_deg * kDegToRad;
  const double n_km = a / std::sqrt(1.0 - e2 * std::sin(phi) * std::sin(phi));
  const Vec3 ecef((n_km + p.height_km) * std::cos(phi) * std::cos(lambda),
                  (n_km + p.height_km) * std::cos(phi) * std::sin(lambda),
                  (n_km * (1.0 - e2) + p.height_km) * std::sin(phi));
  const double r = ecef.norm();
  const double theta = std::acos(ecef.z() / r);
  // Central differences in r and theta, Richardson-extrapolated (error O(step^4)).
  const auto deriv = [](const auto& fn, double step) {
    const auto d = [&](double s) { return (fn(s) - fn(-s)) / (2.0 * s); };
    return (4.0 * d(step) - d(2.0 * step)) / 3.0;
  };
  const double dv_dr = deriv([&](double s) { return Potential(coef, r + s, theta, lambda); }, 1.0);
  const double dv_dtheta =
      deriv([&](double s) { return Potential(coef, r, theta + s, lambda); }, 1e-4);
  const double dv_dlambda = Potential(coef, r, theta, lambda, true);
  // Spherical unit vectors and B = -grad V.
  const Vec3 e_r = ecef / r;
  const Vec3 e_theta(std::cos(theta) * std::cos(lambda), std::cos(theta) * std::sin(lambda),
                     -std::sin(theta));
  const Vec3 e_lambda(-std::sin(lambda), std::cos(lambda), 0.0);
  const Vec3 b =
      -(dv_dr * e_r + dv_dtheta / r * e_theta + dv_dlambda / (r * std::sin(theta)) * e_lambda);
  // Geodetic north, east, down.
  const Vec3 north(-std::sin(phi) * std::cos(lambda), -std::sin(phi) * std::sin(lambda),
                   std::cos(phi));
  const Vec3 east(-std::sin(lambda), std::cos(lambda), 0.0);
  const Vec3 down(-std::cos(phi) * std::cos(lambda), -std::cos(phi) * std::sin(lambda),
                  -std::sin(phi));
  return Vec3(b.dot(north), b.dot(east), b.dot(down));
}

// Points of the high-precision table plus random ones (away from the poles, where the
// spherical gradient divides by sin theta); the field and, through the potential of
// gdot and hdot, its secular variation, to 1e-6 nT and 1e-6 nT/yr.
TEST(Wmm2025, FieldIsMinusTheGradientOfThePotential) {
  const MagneticModel& wmm = Wmm();
  std::vector<GeodeticPoint> points;
  for (const HighPrecisionRow& r : kHighPrecisionTable)
    points.push_back({r.lat_deg, r.lon_deg, r.height_km, r.year});
  Rng rng(2025);
  for (int i = 0; i < 40; ++i)
    points.push_back({std::asin(rng.Uniform(-0.999, 0.999)) / kDegToRad, rng.Uniform(-180.0, 180.0),
                      rng.Uniform(-1.0, 850.0), rng.Uniform(2025.0, 2030.0)});
  for (const GeodeticPoint& p : points) {
    SCOPED_TRACE(::testing::Message() << p.decimal_year << " " << p.height_km << " km "
                                      << p.latitude_deg << " " << p.longitude_deg);
    const double dt = p.decimal_year - wmm.epoch_year();
    const auto at_date = [&](int n, int m, int sine) {
      return sine ? wmm.h_nT(n, m) + dt * wmm.hdot_nT_yr(n, m)
                  : wmm.g_nT(n, m) + dt * wmm.gdot_nT_yr(n, m);
    };
    const auto rate = [&](int n, int m, int sine) {
      return sine ? wmm.hdot_nT_yr(n, m) : wmm.gdot_nT_yr(n, m);
    };
    const Vec3 b = MinusGradientNED(at_date, p);
    const Vec3 bdot = MinusGradientNED(rate, p);
    const FieldElements e = wmm.Evaluate(p);
    EXPECT_NEAR(e.x_nT, b.x(), 1e-6);
    EXPECT_NEAR(e.y_nT, b.y(), 1e-6);
    EXPECT_NEAR(e.z_nT, b.z(), 1e-6);
    EXPECT_NEAR(e.xdot_nT_yr, bdot.x(), 1e-6);
    EXPECT_NEAR(e.ydot_nT_yr, bdot.y(), 1e-6);
    EXPECT_NEAR(e.zdot_nT_yr, bdot.z(), 1e-6);
  }
}

// ---------------------------------------------------------------------------------
// Secular variation against centred differences in time of the elements themselves:
// an independent check of the rate formulas (Hdot, Fdot, Idot, Ddot from X, Y, Z and
// their rates). X, Y, Z are linear in t, so their differences are exact up to rounding
// (step 1e-4 yr); H, F, I, D are not, and the truncation error of the
// centred difference, step^2/6 times the third time derivative, stays below 1e-7 even
// next to a dip pole, where H is small and D turns by 10 deg/yr. Rounding: ~1e-16 F /
// step ~ 5e-8 nT/yr. Tolerances: 1e-6 nT/yr, 1e-6 deg/yr.
TEST(Wmm2025, SecularVariationIsTheTimeDerivativeOfTheElements) {
  const MagneticModel& wmm = Wmm();
  constexpr double kStep_yr = 1e-4;
  Rng rng(7);
  std::vector<GeodeticPoint> points;
  for (int i = 0; i < 300; ++i)
    points.push_back({std::asin(rng.Uniform(-1.0, 1.0)) / kDegToRad, rng.Uniform(-180.0, 180.0),
                      rng.Uniform(-1.0, 850.0), rng.Uniform(2025.0 + kStep_yr, 2030.0 - kStep_yr)});
  // Next to the north and south dip poles (H = 146 and 358 nT) and at the geographic poles.
  points.push_back({85.9, 139.3, 0.0, 2027.0});
  points.push_back({-63.8, 135.9, 0.0, 2027.0});
  points.push_back({90.0, 10.0, 0.0, 2026.0});
  points.push_back({-90.0, -75.0, 300.0, 2028.0});
  for (const GeodeticPoint& p : points) {
    SCOPED_TRACE(::testing::Message() << p.decimal_year << " " << p.height_km << " km "
                                      << p.latitude_deg << " " << p.longitude_deg);
    GeodeticPoint before = p, after = p;
    before.decimal_year -= kStep_yr;
    after.decimal_year += kStep_yr;
    const FieldElements e = wmm.Evaluate(p);
    const FieldElements e0 = wmm.Evaluate(before);
    const FieldElements e1 = wmm.Evaluate(after);
    const auto rate = [&](double FieldElements::*m) { return (e1.*m - e0.*m) / (2.0 * kStep_yr); };
    EXPECT_NEAR(e.xdot_nT_yr, rate(&FieldElements::x_nT), 1e-6);
    EXPECT_NEAR(e.ydot_nT_yr, rate(&FieldElements::y_nT), 1e-6);
    EXPECT_NEAR(e.zdot_nT_yr, rate(&FieldElements::z_nT), 1e-6);
    EXPECT_NEAR(e.hdot_nT_yr, rate(&FieldElements::h_nT), 1e-6);
    EXPECT_NEAR(e.fdot_nT_yr, rate(&FieldElements::f_nT), 1e-6);
    EXPECT_NEAR(e.incdot_deg_yr, rate(&FieldElements::inclination_deg), 1e-6);
    EXPECT_NEAR(e.decdot_deg_yr, rate(&FieldElements::declination_deg), 1e-6);
  }
}

// ---------------------------------------------------------------------------------
// Geographic poles. There the east component needs the limit of P_n^1 / cos phi'; the
// values must be finite, continuous with the points just off the pole on the same
// meridian, and the horizontal field must be one fixed vector seen from frames that turn
// with the meridian: (X, Y) rotates by +lambda at the north pole and by -lambda at the
// south pole, so Z, H, F and I do not depend on the longitude.

void ExpectAllFinite(const FieldElements& e) {
  for (double v :
       {e.x_nT, e.y_nT, e.z_nT, e.h_nT, e.f_nT, e.inclination_deg, e.declination_deg, e.xdot_nT_yr,
        e.ydot_nT_yr, e.zdot_nT_yr, e.hdot_nT_yr, e.fdot_nT_yr, e.incdot_deg_yr, e.decdot_deg_yr})
    EXPECT_TRUE(std::isfinite(v));
}

TEST(Wmm2025, ValuesAtTheGeographicPolesAreFiniteAndContinuous) {
  for (double lat : {90.0, -90.0})
    for (double height : {-1.0, 0.0, 400.0, 850.0})
      for (double lon : {0.0, 45.0, -120.0, 180.0}) {
        SCOPED_TRACE(::testing::Message() << lat << " " << lon << " " << height << " km");
        const FieldElements pole = Wmm().Evaluate({lat, lon, height, 2027.3});
        ExpectAllFinite(pole);
        // 1e-6 deg (0.1 m) off the pole along the meridian: the field changes by at most
        // a few nT per km there, i.e. < 1e-3 nT; the rates likewise.
        const double near_lat = lat > 0 ? lat - 1e-6 : lat + 1e-6;
        const FieldElements near = Wmm().Evaluate({near_lat, lon, height, 2027.3});
        EXPECT_NEAR(pole.x_nT, near.x_nT, 1e-3);
        EXPECT_NEAR(pole.y_nT, near.y_nT, 1e-3);
        EXPECT_NEAR(pole.z_nT, near.z_nT, 1e-3);
        EXPECT_NEAR(pole.xdot_nT_yr, near.xdot_nT_yr, 1e-3);
        EXPECT_NEAR(pole.ydot_nT_yr, near.ydot_nT_yr, 1e-3);
        EXPECT_NEAR(pole.declination_deg, near.declination_deg, 1e-4);
      }
}

TEST(Wmm2025, HorizontalFieldAtAPoleTurnsWithTheMeridian) {
  for (double lat : {90.0, -90.0}) {
    const double turn = lat > 0 ? 1.0 : -1.0;
    const FieldElements ref = Wmm().Evaluate({lat, 0.0, 10.0, 2026.0});
    for (double lon : {37.0, 90.0, 200.0, -75.0}) {
      SCOPED_TRACE(::testing::Message() << lat << " " << lon);
      const FieldElements e = Wmm().Evaluate({lat, lon, 10.0, 2026.0});
      const double c = std::cos(turn * lon * kDegToRad), s = std::sin(turn * lon * kDegToRad);
      EXPECT_NEAR(e.x_nT, c * ref.x_nT - s * ref.y_nT, 1e-7);
      EXPECT_NEAR(e.y_nT, s * ref.x_nT + c * ref.y_nT, 1e-7);
      EXPECT_NEAR(e.xdot_nT_yr, c * ref.xdot_nT_yr - s * ref.ydot_nT_yr, 1e-9);
      EXPECT_NEAR(e.ydot_nT_yr, s * ref.xdot_nT_yr + c * ref.ydot_nT_yr, 1e-9);
      EXPECT_NEAR(e.z_nT, ref.z_nT, 1e-7);
      EXPECT_NEAR(e.h_nT, ref.h_nT, 1e-7);
      EXPECT_NEAR(e.f_nT, ref.f_nT, 1e-7);
      EXPECT_NEAR(e.inclination_deg, ref.inclination_deg, 1e-10);
    }
  }
}

// Longitudes wrap: 240, -120, 600 and -840 degrees are one meridian.
TEST(Wmm2025, LongitudeWraps) {
  const FieldElements ref = Wmm().Evaluate({-80.0, -120.0, 0.0, 2025.0});
  for (double lon : {240.0, 600.0, -840.0, -120.0 + 360.0 * 1000.0}) {
    SCOPED_TRACE(lon);
    const FieldElements e = Wmm().Evaluate({-80.0, lon, 0.0, 2025.0});
    EXPECT_NEAR(e.x_nT, ref.x_nT, 1e-9);
    EXPECT_NEAR(e.y_nT, ref.y_nT, 1e-9);
    EXPECT_NEAR(e.z_nT, ref.z_nT, 1e-9);
    EXPECT_NEAR(e.decdot_deg_yr, ref.decdot_deg_yr, 1e-12);
  }
}

// ---------------------------------------------------------------------------------
// Evaluate's input checks.

TEST(Wmm2025, RefusesLatitudesOutsideTheSphere) {
  for (double lat : {91.0, -90.0001, 180.0}) {
    const std::string msg = InputErrorMessage([&] { Wmm().Evaluate({lat, 0.0, 0.0, 2026.0}); });
    EXPECT_TRUE(Contains(msg, "latitude")) << msg;
    EXPECT_TRUE(Contains(msg, "[-90, 90]")) << msg;
  }
  EXPECT_TRUE(Contains(InputErrorMessage([] {
                         Wmm().Evaluate({91.0, 0.0, 0.0, 2026.0});
                       }),
                       "latitude 91 deg"));
}

TEST(Wmm2025, RefusesDatesOutsideTheValidityWindow) {
  EXPECT_DOUBLE_EQ(Wmm().valid_from_year(), 2025.0);
  EXPECT_DOUBLE_EQ(Wmm().valid_until_year(), 2030.0);
  for (double year : {2024.99, 2030.01, 2019.0, 2035.0}) {
    const std::string msg = InputErrorMessage([&] { Wmm().Evaluate({10.0, 20.0, 0.0, year}); });
    EXPECT_TRUE(Contains(msg, "WMM-2025")) << msg;
    EXPECT_TRUE(Contains(msg, "validity window 2025.0 to 2030.0")) << msg;
  }
  // Both ends of the window are valid.
  ExpectAllFinite(Wmm().Evaluate({10.0, 20.0, 0.0, 2025.0}));
  ExpectAllFinite(Wmm().Evaluate({10.0, 20.0, 0.0, 2030.0}));
}

TEST(Wmm2025, RefusesHeightsOutsideTheModelsRange) {
  for (double height : {-1.01, 850.5, -6000.0, 20000.0}) {
    const std::string msg = InputErrorMessage([&] {
      Wmm().Evaluate({10.0, 20.0, height, 2026.0});
    });
    EXPECT_TRUE(Contains(msg, "[-1, 850] km")) << msg;
  }
  ExpectAllFinite(Wmm().Evaluate({10.0, 20.0, -1.0, 2026.0}));
  ExpectAllFinite(Wmm().Evaluate({10.0, 20.0, 850.0, 2026.0}));
}

TEST(Wmm2025, RefusesNonFiniteInputs) {
  const double nan = std::nan(""), inf = HUGE_VAL;
  EXPECT_TRUE(Contains(InputErrorMessage([&] {
                         Wmm().Evaluate({nan, 0.0, 0.0, 2026.0});
                       }),
                       "latitude"));
  EXPECT_TRUE(Contains(InputErrorMessage([&] {
                         Wmm().Evaluate({0.0, inf, 0.0, 2026.0});
                       }),
                       "longitude"));
  EXPECT_TRUE(Contains(InputErrorMessage([&] {
                         Wmm().Evaluate({0.0, 0.0, nan, 2026.0});
                       }),
                       "height"));
  EXPECT_TRUE(Contains(InputErrorMessage([&] { Wmm().Evaluate({0.0, 0.0, 0.0, -inf}); }), "date"));
}

// ---------------------------------------------------------------------------------
// The coefficient file and its parser.

TEST(WmmCof, LoadsTheWmm2025File) {
  const MagneticModel& m = Wmm();
  EXPECT_DOUBLE_EQ(m.epoch_year(), 2025.0);
  EXPECT_EQ(m.name(), "WMM-2025");
  EXPECT_EQ(m.release_date(), "11/13/2024");
  // First and last lines of the file.
  EXPECT_DOUBLE_EQ(m.g_nT(1, 0), -29351.8);
  EXPECT_DOUBLE_EQ(m.h_nT(1, 0), 0.0);
  EXPECT_DOUBLE_EQ(m.gdot_nT_yr(1, 0), 12.0);
  EXPECT_DOUBLE_EQ(m.g_nT(1, 1), -1410.8);
  EXPECT_DOUBLE_EQ(m.h_nT(1, 1), 4545.4);
  EXPECT_DOUBLE_EQ(m.hdot_nT_yr(1, 1), -21.5);
  EXPECT_DOUBLE_EQ(m.g_nT(12, 12), -0.7);
  EXPECT_DOUBLE_EQ(m.h_nT(12, 12), 0.2);
  EXPECT_DOUBLE_EQ(m.gdot_nT_yr(12, 12), -0.1);
  EXPECT_DOUBLE_EQ(m.hdot_nT_yr(12, 12), -0.1);
}

// The model every command uses is the file's, coefficient for coefficient.
TEST(WmmCof, TheBuiltinModelIsTheShippedFile) {
  const MagneticModel& file = Wmm();
  const MagneticModel& builtin = MagneticModel::Builtin();
  EXPECT_EQ(builtin.name(), file.name());
  EXPECT_EQ(builtin.epoch_year(), file.epoch_year());
  for (int n = 1; n <= MagneticModel::kMaxDegree; ++n)
    for (int m = 0; m <= n; ++m) {
      EXPECT_EQ(builtin.g_nT(n, m), file.g_nT(n, m)) << n << " " << m;
      EXPECT_EQ(builtin.h_nT(n, m), file.h_nT(n, m)) << n << " " << m;
      EXPECT_EQ(builtin.gdot_nT_yr(n, m), file.gdot_nT_yr(n, m)) << n << " " << m;
      EXPECT_EQ(builtin.hdot_nT_yr(n, m), file.hdot_nT_yr(n, m)) << n << " " << m;
    }
}

// The table of elements names every member once, in the struct's order.
TEST(WmmCof, TheElementsTableNamesEachElementOnce) {
  FieldElements e;
  double* first = &e.x_nT;
  const auto& columns = FieldElementColumns();
  for (std::size_t i = 0; i < columns.size(); ++i) EXPECT_EQ(&(e.*columns[i].value), first + i) << columns[i].name;
  static_assert(sizeof(FieldElements) == 14 * sizeof(double));
}

// The file as lines (line k of the file is lines[k - 1]) and back.
std::vector<std::string> CofLines() {
  std::istringstream in(test::ReadFile(kCofPath));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

std::string Join(const std::vector<std::string>& lines, const char* eol = "\n") {
  std::string s;
  for (const std::string& l : lines) s += l + eol;
  return s;
}

std::string ParseError(const std::string& text) {
  return InputErrorMessage([&] { MagneticModel::Parse(text, "WMM.COF"); });
}

TEST(WmmCof, TheFileHasTheStandardLayout) {
  const std::vector<std::string> lines = CofLines();
  ASSERT_EQ(lines.size(), 93u);  // header, 90 coefficients, two lines of 9s
  EXPECT_EQ(lines[6].substr(0, 6), "  3  0");
  EXPECT_EQ(lines[91].find_first_not_of('9'), std::string::npos);
}

TEST(WmmCof, WindowsLineEndingsParseTheSame) {
  const MagneticModel m = MagneticModel::Parse(Join(CofLines(), "\r\n"), "WMM.COF");
  const GeodeticPoint p{45.0, 7.0, 1.0, 2026.0};
  EXPECT_EQ(m.Evaluate(p).f_nT, Wmm().Evaluate(p).f_nT);
  EXPECT_EQ(m.name(), "WMM-2025");
}

TEST(WmmCof, TruncatedFileNamesTheLineWhereItEnds) {
  std::vector<std::string> lines = CofLines();
  lines.resize(50);  // header and the first 49 coefficients
  const std::string msg = ParseError(Join(lines));
  EXPECT_TRUE(Contains(msg, "WMM.COF: line 51: expected a line of 9s")) << msg;
  EXPECT_TRUE(Contains(msg, "end of file")) << msg;
  EXPECT_TRUE(Contains(msg, "49 of the 90")) << msg;
}

TEST(WmmCof, LineCutShortIsABadLine) {
  std::vector<std::string> lines = CofLines();
  lines[6] = lines[6].substr(0, 20);  // line 7 cut in the middle of h
  lines.resize(7);
  const std::string msg = ParseError(Join(lines));
  EXPECT_TRUE(Contains(msg, "WMM.COF: line 7: expected 'n m g h gdot hdot'")) << msg;
  EXPECT_TRUE(Contains(msg, "got '3  0    1361.0'")) << msg;
}

TEST(WmmCof, BadLinesAreNamed) {
  struct Case {
    int line;  // 1-based line replaced
    std::string text;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {7, "  3  0  1362.7  0.0  2.4", "line 7: expected 'n m g h gdot hdot'"},
      {7, "  3  0  abc  0.0  2.4  0.0",
       "line 7: expected 'n m g h gdot hdot': g = 'abc' is not a number"},
      {7, "  3.0  0  1362.7  0.0  2.4  0.0", "line 7: expected 'n m g h gdot hdot'"},
      {9, "  3  2  1237.0  nan  -1.5  5.2", "line 9: h = 'nan' is not a finite number"},
      {9, "  3  2  1237.0  -241.8  1e999  5.2", "line 9: gdot = '1e999' is not a finite number"},
      {9, " 13  2  1237.0  -241.8  -1.5  5.2", "line 9: degree n = 13 outside 1..12"},
      {9, "  0  0  1237.0  0.0  -1.5  0.0", "line 9: degree n = 0 outside 1..12"},
      {9, "  3  4  1237.0  -241.8  -1.5  5.2", "line 9: order m = 4 outside 0..n = 0..3"},
      {9, "  3 -1  1237.0  -241.8  -1.5  5.2", "line 9: order m = -1 outside 0..n = 0..3"},
      {7, "  3  0  1362.7  5.0  2.4  0.0", "line 7: h and hdot must be 0 for order m = 0"},
      {9, "  3  0  1362.7  0.0  2.4  0.0",
       "line 9: coefficient n = 3, m = 0 given again (first on line 7)"},
      {1, "2025.0 WMM-2025", "line 1: expected the header 'epoch model-name release-date'"},
      {1, "epoch WMM-2025 11/13/2024",
       "line 1: expected the header 'epoch model-name release-date'"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> lines = CofLines();
    lines[static_cast<std::size_t>(c.line - 1)] = c.text;
    const std::string msg = ParseError(Join(lines));
    EXPECT_TRUE(Contains(msg, "WMM.COF: " + c.expected)) << c.text << " -> " << msg;
  }
}

TEST(WmmCof, MissingDegreeIsNamedAtTheEndLine) {
  std::vector<std::string> kept;
  for (const std::string& l : CofLines())
    if (l.substr(0, 3) != "  5") kept.push_back(l);  // drop the 6 lines of degree 5
  ASSERT_EQ(kept.size(), 87u);
  const std::string msg = ParseError(Join(kept));
  // The first line of 9s is now line 86.
  EXPECT_TRUE(Contains(msg, "WMM.COF: line 86: the coefficients end here but 6 of the 90")) << msg;
  EXPECT_TRUE(Contains(msg, "(n 5, m 0), (n 5, m 1)")) << msg;
}

TEST(WmmCof, EmptyTextAndTrailingGarbage) {
  EXPECT_TRUE(Contains(ParseError(""), "WMM.COF: line 1: expected the header")) << ParseError("");
  EXPECT_TRUE(Contains(ParseError("\n\n"), "WMM.COF: line 3: expected the header"))
      << ParseError("\n\n");
  std::vector<std::string> lines = CofLines();
  lines.push_back("  1  0  -29351.8  0.0  12.0  0.0");
  const std::string msg = ParseError(Join(lines));
  EXPECT_TRUE(Contains(msg, "WMM.COF: line 94: expected nothing but lines of 9s after the end"))
      << msg;
}

TEST(WmmCof, LoadNamesAMissingFile) {
  test::TempDir dir;
  const std::string path = dir.File("absent.COF");
  const std::string msg = InputErrorMessage([&] { MagneticModel::Load(path); });
  EXPECT_TRUE(Contains(msg, path)) << msg;
  EXPECT_TRUE(Contains(msg, "cannot open")) << msg;
}

TEST(WmmCof, LoadNamesAnUnreadableFile) {
  test::TempDir dir;  // a directory is not a coefficient file; a missing file cannot be opened
  const std::string msg = InputErrorMessage([&] { MagneticModel::Load(dir.path().string()); });
  EXPECT_TRUE(Contains(msg, dir.path().string() + ": a directory, not a file: expected a magnetic model")) << msg;
  const std::string missing = InputErrorMessage([&] { MagneticModel::Load(dir.File("none.COF")); });
  EXPECT_TRUE(Contains(missing, "none.COF: cannot open a magnetic model coefficient file")) << missing;
}

TEST(WmmCof, LoadNamesTheFileInParseErrors) {
  test::TempDir dir;
  const std::string path = dir.File("bad.COF");
  std::vector<std::string> lines = CofLines();
  lines[4] = "  2  1  oops";
  test::WriteFile(path, Join(lines));
  const std::string msg = InputErrorMessage([&] { MagneticModel::Load(path); });
  EXPECT_TRUE(Contains(msg, path + ": line 5: expected 'n m g h gdot hdot'")) << msg;
}

}  // namespace
}  // namespace gradcomp
