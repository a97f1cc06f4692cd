#include "estimators/problem.hpp"
#include "estimators/statistics_kernel.hpp"
#include "model/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <fmt/format.h>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>

namespace gradcomp {

Mode ModeFromString(const std::string& s) {
  if (s == "constraint") return Mode::kConstraint;
  if (s == "reference") return Mode::kReference;
  if (s == "scalar") return Mode::kScalar;
  if (s == "integrated") return Mode::kIntegrated;
  throw InputError(fmt::format("unknown mode '{}'; expected constraint, reference, scalar or integrated", s));
}

const char* ToString(Mode m) {
  switch (m) {
    case Mode::kConstraint: return "constraint";
    case Mode::kReference: return "reference";
    case Mode::kScalar: return "scalar";
    case Mode::kIntegrated: return "integrated";
  }
  return "constraint";
}

Bounds Bounds::Paper() {
  Bounds b;
  for (int i = 0; i < 27; ++i) b.lower[i] = 0.0, b.upper[i] = 0.01;
  for (int i = 27; i < 36; ++i) b.lower[i] = 0.0, b.upper[i] = 10.0;
  return b;
}

Bounds Bounds::WideBox() {
  Bounds b;
  for (int i = 0; i < 27; ++i) b.lower[i] = -0.05, b.upper[i] = 0.05;
  for (int i = 27; i < 36; ++i) b.lower[i] = -200.0, b.upper[i] = 200.0;
  return b;
}

Bounds Bounds::FromName(const std::string& name) {
  if (name == "paper") return Paper();
  if (name == "none") return None();
  throw InputError(fmt::format("unknown bounds '{}'; expected paper or none", name));
}

Eigen::Matrix<double, 9, 1> ModeFunctional(Mode mode, const Mat3& g) {
  Eigen::Matrix<double, 9, 1> y = Eigen::Matrix<double, 9, 1>::Zero();
  if (mode == Mode::kConstraint) {
    // Seed eq. 19-20: asymmetry of the 12, 13, 23 pairs and the trace.
    y[0] = g(0, 1) - g(1, 0);
    y[1] = g(0, 2) - g(2, 0);
    y[2] = g(1, 2) - g(2, 1);
    y[3] = g(0, 0) + g(1, 1) + g(2, 2);
  } else {
    y = Flatten(g);
  }
  return y;
}

Eigen::Matrix<double, 9, 9> ResidualMap(Mode mode, const Mat3& a) {
  // Column g = 3r + j of C is the mode functional of e_r (row j of a): the tensor that
  // a unit M[r][j] produces through D = M a.
  Eigen::Matrix<double, 9, 9> c;
  for (int r = 0; r < 3; ++r)
    for (int j = 0; j < 3; ++j) {
      Mat3 unit = Mat3::Zero();
      unit.row(r) = a.row(j);
      c.col(3 * r + j) = ModeFunctional(mode, unit);
    }
  return c;
}

Vector36 CalibrationProblem::Scale() {
  Vector36 s;
  for (int i = 0; i < 27; ++i) s[i] = kScaleK;
  for (int i = 27; i < 36; ++i) s[i] = kScaleB_nT;
  return s;
}

// theta index of internal entry (group g = 3r + j, component p).
static inline int ThetaIndex(int g, int p) {
  const int r = g / 3, j = g % 3;
  return p < 3 ? 9 * r + 3 * j + p : 27 + 3 * r + j;
}

int CalibrationProblem::ThetaIndexOfInternal(int i) { return ThetaIndex(i / 4, i % 4); }

Vector36 CalibrationProblem::ToInternal(const Theta& theta) {
  Vector36 x;
  for (int g = 0; g < 9; ++g)
    for (int p = 0; p < 4; ++p) x[4 * g + p] = theta[ThetaIndex(g, p)] / (p < 3 ? kScaleK : kScaleB_nT);
  return x;
}

Theta CalibrationProblem::FromInternal(const Vector36& x) {
  Theta t;
  for (int g = 0; g < 9; ++g)
    for (int p = 0; p < 4; ++p) t[ThetaIndex(g, p)] = x[4 * g + p] * (p < 3 ? kScaleK : kScaleB_nT);
  return t;
}

Bounds CalibrationProblem::ToInternal(const Bounds& b) {
  Bounds out;
  out.lower = ToInternal(b.lower);
  out.upper = ToInternal(b.upper);
  return out;
}

CalibrationProblem::CalibrationProblem(const Recording& rec, const Gradiometer& grad, Mode mode)
    : CalibrationProblem(rec, grad, mode, 0, rec.rows) {}

CalibrationProblem::CalibrationProblem(const Recording& rec, const Gradiometer& grad, Mode mode,
                                       std::size_t first, std::size_t count)
    : rec_(&rec), first_(first), mode_(mode), grad_(grad), n_(ResidualsPerSample(mode)),
      samples_(count) {
  if (SensorsMode(mode))
    throw InputError(fmt::format("the seed's coefficients have no residuals in the {} mode (the field's magnitude at "
                                 "each sensor{}): it calibrates models of the sensors (model 'sensors')",
                                 ToString(mode), mode == Mode::kIntegrated ? ", the corrected fields' tensor" : ""));
  if (first + count > rec.rows)
    throw InputError(fmt::format("{}: samples {}..{} requested but the recording has {} rows",
                                 rec.source, first, first + count, rec.rows));
  has_reference_ = mode == Mode::kReference && rec.has_gref;
  c_ = ResidualMap(mode, grad.a());
  q_ = c_.transpose() * c_;
  Accumulate();
  // Hessian 2 Q kron Phi, with x[4 g + p].
  for (int g = 0; g < 9; ++g)
    for (int h = 0; h < 9; ++h) hessian_.block<4, 4>(4 * g, 4 * h) = 2.0 * q_(g, h) * phi_;
}

Mat3 CalibrationProblem::Gm(std::size_t s) const {
  const double* b = Rec().Row(first_ + s);
  Mat3 delta;
  for (int i = 0; i < 3; ++i)
    for (int c = 0; c < 3; ++c) delta(c, i) = b[3 * (i + 1) + c] - b[c];
  return delta * grad_.a();
}

Eigen::Matrix<double, 9, 1> CalibrationProblem::Y(std::size_t s) const {
  return ModeFunctional(mode_, Gm(s) - Gref(s));
}

Eigen::Vector4d CalibrationProblem::Phi(std::size_t s) const {
  const double* b = Rec().Row(first_ + s);
  return Eigen::Vector4d(b[0] * kScaleK, b[1] * kScaleK, b[2] * kScaleK, kScaleB_nT);
}

void ProblemStatistics::Add(const ProblemStatistics& o) {
  samples += o.samples;
  phi += o.phi;
  yfull += o.yfull;
  s_gg += o.s_gg;
}

ProblemStatistics AccumulateBlock(const Recording& rec, const Mat3& a, bool use_gref, std::size_t first,
                                  std::size_t count) {
  // One O(m) pass. y depends on the mode only through a fixed linear functional of
  // G_m - G_ref, so accumulate Y_full = sum phi~ vec(G_m - G_ref)^T (4 x 9) and
  // S = sum vec vec^T (9 x 9) and map them at the end.
  // The products of z = [phi~; vec(G_m - G_ref)] (statistics_kernel.hpp): Phi, Y_full
  // and S are the upper triangle of sum z z^T, each entry the plain sum of single
  // products in sample order.
  ProblemStatistics st;
  st.samples = count;
  ProductSums sums;
  ProductGroup group;
  const std::size_t stride = rec.BWidth();
  for (std::size_t s = first; s < first + count; s += ProductGroup::kSamples) {
    const std::size_t n = std::min(ProductGroup::kSamples, first + count - s);
    FillGroup(group, rec.Row(s), stride, use_gref ? rec.gref.data() + 9 * s : nullptr, n, a, kScaleK, kScaleB_nT);
    AddProducts(sums, group, n);
  }
  for (int i = 0; i < kProductWidth; ++i)
    for (int j = i; j < kProductWidth; ++j) {
      const double v = sums.At(i, j);
      if (j < 4) st.phi(i, j) = st.phi(j, i) = v;
      else if (i < 4) st.yfull(i, j - 4) = v;
      else st.s_gg(i - 4, j - 4) = st.s_gg(j - 4, i - 4) = v;
    }
  return st;
}

CalibrationProblem::CalibrationProblem(const ProblemStatistics& stats, const Gradiometer& grad, Mode mode,
                                       bool has_reference)
    : rec_(nullptr), first_(0), mode_(mode), grad_(grad), n_(ResidualsPerSample(mode)), samples_(stats.samples) {
  has_reference_ = mode == Mode::kReference && has_reference;
  c_ = ResidualMap(mode, grad.a());
  q_ = c_.transpose() * c_;
  Finish(stats);
  for (int g = 0; g < 9; ++g)
    for (int h = 0; h < 9; ++h) hessian_.block<4, 4>(4 * g, 4 * h) = 2.0 * q_(g, h) * phi_;
}

ProblemStatistics AccumulateStatistics(const Recording& rec, const Mat3& a, bool use_gref, std::size_t first,
                                       std::size_t count, std::size_t block_rows, int threads) {
  // Blocks summed on their own (each thread takes the next block not yet taken), added
  // in block order (kStatisticsBlockRows): the same bits on any number of threads.
  block_rows = std::max<std::size_t>(1, block_rows);
  const std::size_t blocks = (count + block_rows - 1) / block_rows;
  std::vector<ProblemStatistics> sums(blocks);
  std::atomic<std::size_t> next{0};
  RunOnThreads(std::min(blocks, static_cast<std::size_t>(threads > 0 ? threads : DefaultThreads())),
               [&](std::size_t) {
                 for (std::size_t k; (k = next.fetch_add(1)) < blocks;) {
                   const std::size_t b = k * block_rows;
                   sums[k] = AccumulateBlock(rec, a, use_gref, first + b, std::min(block_rows, count - b));
                 }
               });
  ProblemStatistics total;
  for (const ProblemStatistics& st : sums) total.Add(st);
  return total;
}

ProblemStatistics StreamStatistics(RecordingStream& stream, const Mat3& a, bool use_gref, std::size_t first,
                                   std::size_t count, int threads, std::size_t block_rows, std::size_t* rows) {
  const std::size_t end = count > 0 ? first + count : std::numeric_limits<std::size_t>::max();
  std::map<std::size_t, ProblemStatistics> parts;
  std::mutex mu;
  StreamOptions so;
  so.chunk_rows = std::max<std::size_t>(1, block_rows);
  so.align_row = first;
  so.threads = threads;
  const std::size_t n = stream.ForEachChunk(so, [&](std::size_t chunk, std::size_t row0, const Recording& part) {
    const std::size_t b = std::max(first, row0), e = std::min(end, row0 + part.rows);
    if (b >= e) return;
    ProblemStatistics st = AccumulateBlock(part, a, use_gref, b - row0, e - b);
    const std::lock_guard<std::mutex> lock(mu);
    parts.emplace(chunk, std::move(st));
  });
  if (rows) *rows = n;
  ProblemStatistics total;
  for (const auto& [chunk, st] : parts) total.Add(st);
  return total;
}

const Recording& CalibrationProblem::Rec() const {
  if (!rec_)
    throw std::logic_error("CalibrationProblem: built from statistics alone, it has no per-sample data");
  return *rec_;
}

void CalibrationProblem::Accumulate() {
  Finish(AccumulateStatistics(*rec_, grad_.a(), has_reference_, first_, samples_));
}

void CalibrationProblem::Finish(const ProblemStatistics& stats) {
  phi_ = stats.phi;
  const Eigen::Matrix<double, 4, 9>& yfull = stats.yfull;
  const Eigen::Matrix<double, 9, 9>& s_gg = stats.s_gg;
  // Functional L (9 x 9 map from vec(G) to y; first n rows used).
  Eigen::Matrix<double, 9, 9> l = Eigen::Matrix<double, 9, 9>::Zero();
  for (int i = 0; i < 9; ++i) {
    Tensor9 e = Tensor9::Zero();
    e[i] = 1.0;
    l.col(i) = ModeFunctional(mode_, Unflatten(e));
  }
  // Y = sum phi~ y^T = yfull L^T ; Y C = yfull L^T C ; Syy = tr(L S L^T).
  y_ = yfull * l.transpose();
  yc_ = y_ * c_;
  syy_mat_ = l * s_gg * l.transpose();
  syy_ = syy_mat_.trace();
}

double CalibrationProblem::ObjectiveInternal(const double* x) const {
  const Eigen::Map<const Eigen::Matrix<double, 4, 9>> X(x);
  const Eigen::Matrix<double, 4, 9> px = phi_.lazyProduct(X);
  return syy_ - 2.0 * X.cwiseProduct(yc_).sum() + px.lazyProduct(q_).cwiseProduct(X).sum();
}

double CalibrationProblem::ObjectiveInternal(const Vector36& x) const {
  return ObjectiveInternal(x.data());
}

double CalibrationProblem::ObjectiveAndGradientInternal(const double* x, double* grad) const {
  const Eigen::Map<const Eigen::Matrix<double, 4, 9>> X(x);
  const Eigen::Matrix<double, 4, 9> px = phi_.lazyProduct(X);
  const Eigen::Matrix<double, 4, 9> pxq = px.lazyProduct(q_);
  if (grad) {
    Eigen::Map<Eigen::Matrix<double, 4, 9>> g(grad);
    g = 2.0 * (pxq - yc_);
  }
  return syy_ - 2.0 * X.cwiseProduct(yc_).sum() + pxq.cwiseProduct(X).sum();
}

void CalibrationProblem::SampleResidualsInternal(std::size_t s, const double* x, double* r,
                                                 double* jac) const {
  const Eigen::Map<const Eigen::Matrix<double, 4, 9>> X(x);
  const Eigen::Vector4d f = Phi(s);
  const Eigen::Matrix<double, 9, 1> m = X.transpose() * f;  // entries of M, index 3r + j
  const Eigen::Matrix<double, 9, 1> y = Y(s);
  for (int i = 0; i < n_; ++i) r[i] = y[i] - c_.row(i).dot(m);
  if (jac) {
    // dr_i / dX[p][g] = -C[i][g] phi~[p]; row-major n x 36 with column 4 g + p.
    for (int i = 0; i < n_; ++i)
      for (int g = 0; g < 9; ++g)
        for (int p = 0; p < 4; ++p) jac[i * kNumTheta + 4 * g + p] = -c_(i, g) * f[p];
  }
}

double CalibrationProblem::SampleObjectiveDirect(std::size_t s, const Theta& theta) const {
  const Coefficients coeffs = Coefficients::FromTheta(theta);
  // Seed eq. 18, then eq. 20 (constraint) or the reference residual.
  const Mat3 g_hat = Compensate(Gm(s), coeffs, B1(s), grad_.a());
  if (mode_ == Mode::kConstraint) {
    const double f12 = g_hat(0, 1) - g_hat(1, 0), f13 = g_hat(0, 2) - g_hat(2, 0),
                 f23 = g_hat(1, 2) - g_hat(2, 1), tr = g_hat.trace();
    return f12 * f12 + f13 * f13 + f23 * f23 + tr * tr;
  }
  return (g_hat - Gref(s)).squaredNorm();
}

}  // namespace gradcomp
