// `ga`: the seed's binary genetic algorithm. The readings of the seed's parameters are
// documented in ga.hpp.
#include "estimators/ga.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fmt/format.h>
#include <limits>
#include <vector>

#include "estimators/registry.hpp"
#include "model/rng.hpp"

namespace gradcomp {

const SettingTable& GaSettingTable() {
  static const SettingTable table = {
      {"population", SettingType::kInteger, "30", "[2, 1000000]", "N, the individuals per generation"},
      {"gene_bits", SettingType::kInteger, "10", "[1, 52]",
       "bits per gene: each coefficient on a grid of 2^gene_bits points across its box"},
      {"generation_gap", SettingType::kNumber, "0.9", "(0, 1]",
       "the seed's 'coping probability': round(gap N) offspring replace the worst parents each generation"},
      {"crossover", SettingType::kNumber, "0.8", "[0, 1]", "probability of single-point crossover per mating pair"},
      {"mutation", SettingType::kNumber, "0.8", "[0, 1]", "probability that an offspring is mutated"},
      {"mutation_bit_rate", SettingType::kNumber, "1/L (L the chromosome length)", "[0, 1]",
       "rate at which each bit of a mutated offspring flips"},
      {"selective_pressure", SettingType::kNumber, "2", "[1, 2]",
       "linear ranking's pressure (2: the best gets fitness 2, the worst 0)"},
      {"coding", SettingType::kChoice, "gray", "gray | binary", "how a gene's bits map to its value"},
      {"generations", SettingType::kInteger, "max_iterations, else 5000", ">= 1",
       "the generation limit (the GA has no convergence test)"},
      {"stall_generations", SettingType::kInteger, "0 (off)", ">= 0",
       "stop (converged) when the best F has not dropped by more than function_tolerance |F| for this many "
       "generations"},
  };
  return table;
}

GaOptions GaOptions::FromSettings(const Settings& s) {
  s.Check("ga", GaSettingTable());  // every key, type and range
  GaOptions o;
  o.population = static_cast<int>(s.Integer("population", o.population));
  o.gene_bits = static_cast<int>(s.Integer("gene_bits", o.gene_bits));
  o.generation_gap = s.Number("generation_gap", o.generation_gap);
  o.crossover = s.Number("crossover", o.crossover);
  o.mutation = s.Number("mutation", o.mutation);
  o.mutation_bit_rate = s.Number("mutation_bit_rate", o.mutation_bit_rate);
  o.selective_pressure = s.Number("selective_pressure", o.selective_pressure);
  o.gray = s.String("coding", "gray") == "gray";
  o.generations = s.Integer("generations", 0);
  o.stall_generations = s.Integer("stall_generations", 0);
  return o;
}

namespace {

using Word = std::uint64_t;

// A population of fixed-length bit strings, packed LSB-first into 64-bit words, with
// one zero padding word per chromosome so a gene can always be read from two words.
class Chromosomes {
 public:
  Chromosomes(int count, int bits) : bits_(bits), words_((bits + 63) / 64 + 1), data_(std::size_t(count) * words_, 0) {}
  Word* operator[](int i) { return data_.data() + std::size_t(i) * words_; }
  const Word* operator[](int i) const { return data_.data() + std::size_t(i) * words_; }
  int words() const { return words_; }
  int bits() const { return bits_; }
  void Copy(int to, const Chromosomes& from, int i) { std::copy_n(from[i], words_, (*this)[to]); }

 private:
  int bits_, words_;
  std::vector<Word> data_;
};

// Reads `n` (<= 52) bits starting at bit `pos`.
inline Word ReadBits(const Word* c, int pos, int n) {
  const int w = pos >> 6, off = pos & 63;
  Word v = c[w] >> off;
  if (off + n > 64) v |= c[w + 1] << (64 - off);
  return v & ((Word(1) << n) - 1);
}

inline Word GrayToBinary(Word g) {
  for (int shift = 1; shift < 64; shift <<= 1) g ^= g >> shift;
  return g;
}

// Single-point crossover: exchange bits [cut, L) of a and b.
inline void SwapTail(Word* a, Word* b, int cut, int words) {
  int w = cut >> 6;
  const Word mask = ~Word(0) << (cut & 63);
  const Word d = (a[w] ^ b[w]) & mask;
  a[w] ^= d, b[w] ^= d;
  for (++w; w < words; ++w) std::swap(a[w], b[w]);
}

inline void FlipBit(Word* c, int pos) { c[pos >> 6] ^= Word(1) << (pos & 63); }

class Ga final : public Estimator {
 public:
  const EstimatorInfo& Info() const override { return info(); }
  void CheckOptions(const EstimatorOptions& o) const override {
    CheckGenericOptions(o);
    GaOptions::FromSettings(o.settings);  // typed and checked there
  }
  // Budget-bound: N + generations x round(gap N) evaluations at ~0.17 us each
  // (22.7 ms for the seed's 5000 generations in results/bench).
  double PlannedSeconds(long long, const EstimatorOptions& o) const override {
    const GaOptions ga = GaOptions::FromSettings(o.settings);
    const double evals = static_cast<double>(ga.population) +
                         static_cast<double>(GenerationLimit(ga, o)) * SelectedPerGeneration(ga);
    const double capped = o.max_evaluations > 0 ? std::min(evals, static_cast<double>(o.max_evaluations)) : evals;
    return 1.7e-7 * capped;
  }
  static long long GenerationLimit(const GaOptions& ga, const EstimatorOptions& o) {
    if (ga.generations > 0) return ga.generations;
    if (o.max_iterations > 0) return o.max_iterations;
    return GaOptions::kDefaultGenerations;
  }
  // Offspring per generation: round(gap N), at least 2, at most N.
  static int SelectedPerGeneration(const GaOptions& ga) {
    return std::min(ga.population,
                    std::max(2, static_cast<int>(std::floor(ga.population * ga.generation_gap + 0.5))));
  }
  static const EstimatorInfo& info() {
    static const EstimatorInfo i{
        "ga",
        "the seed's genetic algorithm (N 30, 10-bit Gray-coded genes, gap 0.9, pc 0.8, pm 0.8; "
        "ranking + SUS, single-point crossover, elitist reinsertion)",
        /*uses_bounds=*/true, /*needs_box=*/true, /*stochastic=*/true,
        // 10-bit genes: the grid optimum is ~1e-2 F(0) (see ga.hpp); 0.1 with margin.
        Accuracy::kGlobalWithinBudget, /*objective_ratio=*/0.1, GaSettingTable(), "gradcomp"};
    return i;
  }

 protected:
  EstimatorSummary DoSolveModel(const ModelProblem& p, const EstimatorOptions& o, const ParameterBounds& box) override {
    const int dim = p.dimension();
    const GaOptions ga = GaOptions::FromSettings(o.settings);
    const long long limit = GenerationLimit(ga, o);
    const Deadline deadline(o.time_budget_s);

    const int N = ga.population;
    const int n = ga.gene_bits;
    const int L = dim * n;
    const int nsel = SelectedPerGeneration(ga);
    const double bit_rate = ga.mutation_bit_rate >= 0 ? ga.mutation_bit_rate : 1.0 / L;
    // Geometric skip between flipped bits: log(U) / log(1 - r).
    const double inv_log_keep = bit_rate > 0 && bit_rate < 1 ? 1.0 / std::log1p(-bit_rate) : 0.0;

    // Decoding table: x_i = lower_i + v step_i.
    std::vector<double> lower(static_cast<std::size_t>(dim)), step(static_cast<std::size_t>(dim));
    const double levels = std::ldexp(1.0, n) - 1.0;
    for (int i = 0; i < dim; ++i) {
      lower[i] = box.lower[i];
      step[i] = (box.upper[i] - box.lower[i]) / levels;
    }

    Rng rng(o.seed);
    Chromosomes parents(N, L), offspring(nsel, L);
    std::vector<double> parent_f(N), offspring_f(nsel), fitness(N);
    std::vector<int> order(N), selected(nsel);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(dim), best_x = Eigen::VectorXd::Zero(dim);
    double best_f = std::numeric_limits<double>::infinity();
    long long evaluations = 0, best_generation = 0;

    // Decoded genes are kept per individual and updated incrementally: only the genes
    // that crossover cuts or mutation touches are decoded again (same values).
    std::vector<Eigen::VectorXd> parent_x(N, Eigen::VectorXd::Zero(dim)), offspring_x(nsel, Eigen::VectorXd::Zero(dim));
    auto decode_gene = [&](const Word* c, int i) {
      Word v = ReadBits(c, i * n, n);
      if (ga.gray) v = GrayToBinary(v);
      return lower[i] + static_cast<double>(v) * step[i];
    };
    auto evaluate = [&](const Eigen::VectorXd& xi) {
      x = xi;
      ++evaluations;
      double f = p.Objective(x.data());
      if (std::isnan(f)) f = std::numeric_limits<double>::infinity();
      return f;
    };
    auto consider = [&](double f, long long generation) {
      // x holds the individual just evaluated.
      if (f < best_f || evaluations == 1) {
        best_f = f;
        best_x = x;
        best_generation = generation;
      }
    };

    // Initial population: uniform random bits (toolbox crtbp).
    const int full_words = L / 64, tail_bits = L % 64;
    for (int i = 0; i < N; ++i) {
      Word* c = parents[i];
      for (int w = 0; w < full_words; ++w) c[w] = rng.Next();
      if (tail_bits) c[full_words] = rng.Next() & ((Word(1) << tail_bits) - 1);
      for (int g = 0; g < dim; ++g) parent_x[i][g] = decode_gene(c, g);
      parent_f[i] = evaluate(parent_x[i]);
      consider(parent_f[i], 0);
    }

    const double sp = ga.selective_pressure;
    long long generation = 0, last_improvement = 0;
    double stall_ref = best_f;
    SolveStatus status = SolveStatus::kMaxIterations;
    for (;;) {
      if (generation >= limit) {
        status = SolveStatus::kMaxIterations;
        break;
      }
      if (o.max_evaluations > 0 && evaluations + nsel > o.max_evaluations) {
        status = SolveStatus::kMaxEvaluations;
        break;
      }
      if (deadline.Passed()) {
        status = SolveStatus::kTimeBudget;
        break;
      }
      ++generation;

      // Linear ranking, best first; ties (equal F) share their mean fitness.
      for (int i = 0; i < N; ++i) order[i] = i;
      std::sort(order.begin(), order.end(), [&](int a, int b) {
        return parent_f[a] < parent_f[b] || (parent_f[a] == parent_f[b] && a < b);
      });
      for (int r = 0; r < N;) {
        int e = r + 1;
        while (e < N && parent_f[order[e]] == parent_f[order[r]]) ++e;
        // Rank position r (0 = best) has fitness sp - 2 (sp - 1) r / (N - 1).
        const double mean_r = 0.5 * (r + e - 1);
        const double f = sp - 2.0 * (sp - 1.0) * mean_r / (N - 1);
        for (int k = r; k < e; ++k) fitness[order[k]] = f;
        r = e;
      }

      // Stochastic universal sampling of nsel parents, then a shuffle for pairing.
      double total = 0;
      for (int i = 0; i < N; ++i) total += fitness[i];
      const double spacing = total / nsel;
      double pointer = rng.Uniform() * spacing, cum = fitness[0];
      for (int k = 0, i = 0; k < nsel; ++k, pointer += spacing) {
        while (cum <= pointer && i < N - 1) cum += fitness[++i];
        selected[k] = i;
      }
      for (int k = nsel - 1; k > 0; --k) std::swap(selected[k], selected[rng.Below(std::uint64_t(k) + 1)]);
      for (int k = 0; k < nsel; ++k) {
        offspring.Copy(k, parents, selected[k]);
        offspring_x[k] = parent_x[selected[k]];
      }

      // Single-point crossover of pairs (0,1), (2,3), ...
      for (int k = 0; k + 1 < nsel; k += 2)
        if (rng.Uniform() < ga.crossover) {
          const int cut = 1 + static_cast<int>(rng.Below(std::uint64_t(L - 1)));
          SwapTail(offspring[k], offspring[k + 1], cut, offspring.words());
          const int gc = cut / n;  // genes after gc lie wholly in the tail
          for (int g = gc + 1; g < dim; ++g) std::swap(offspring_x[k][g], offspring_x[k + 1][g]);
          if (cut % n == 0) {
            std::swap(offspring_x[k][gc], offspring_x[k + 1][gc]);
          } else {
            offspring_x[k][gc] = decode_gene(offspring[k], gc);
            offspring_x[k + 1][gc] = decode_gene(offspring[k + 1], gc);
          }
        }

      // Mutation: with probability p_m per offspring, flip each bit with bit_rate.
      for (int k = 0; k < nsel; ++k) {
        if (!(rng.Uniform() < ga.mutation)) continue;
        Word* c = offspring[k];
        if (bit_rate >= 1.0) {
          for (int b = 0; b < L; ++b) FlipBit(c, b);
          for (int g = 0; g < dim; ++g) offspring_x[k][g] = decode_gene(c, g);
        } else if (bit_rate > 0.0) {
          double pos = -1.0;
          int last_gene = -1;
          for (;;) {
            pos += 1.0 + std::floor(std::log(1.0 - rng.Uniform()) * inv_log_keep);
            if (pos >= L) break;
            const int bit = static_cast<int>(pos);
            FlipBit(c, bit);
            if (bit / n != last_gene && last_gene >= 0) offspring_x[k][last_gene] = decode_gene(c, last_gene);
            last_gene = bit / n;
          }
          if (last_gene >= 0) offspring_x[k][last_gene] = decode_gene(c, last_gene);
        }
      }

      for (int k = 0; k < nsel; ++k) {
        offspring_f[k] = evaluate(offspring_x[k]);
        consider(offspring_f[k], generation);
      }

      // Fitness-based reinsertion: the offspring replace the nsel worst parents.
      for (int k = 0; k < nsel; ++k) {
        const int slot = order[N - nsel + k];
        parents.Copy(slot, offspring, k);
        parent_x[slot] = offspring_x[k];
        parent_f[slot] = offspring_f[k];
      }

      if (ga.stall_generations > 0) {
        if (best_f < stall_ref - o.function_tolerance * std::abs(stall_ref)) {
          stall_ref = best_f;
          last_improvement = generation;
        } else if (generation - last_improvement >= ga.stall_generations) {
          status = SolveStatus::kConverged;
          break;
        }
      }
    }

    EstimatorSummary sum;
    sum.status = status;
    sum.parameters = p.FromInternal(best_x);
    sum.iterations = generation;
    sum.evaluations = evaluations;
    sum.message = fmt::format("N {}, {} bits/gene ({}), {} offspring/generation, best F {:.6g} at generation {}{}",
                              N, n, ga.gray ? "gray" : "binary", nsel, best_f, best_generation,
                              status == SolveStatus::kConverged
                                  ? fmt::format(", stalled for {} generations", ga.stall_generations)
                                  : std::string());
    return sum;
  }
};

}  // namespace

void RegisterGa(EstimatorRegistry& r) {
  r.Add(Ga::info(), [](const std::string&) { return std::make_unique<Ga>(); });
}

}  // namespace gradcomp
