// The seed's genetic algorithm (Lv et al. 2013, section 5), read as the classic
// binary GA of Goldberg / the MATLAB GA Toolbox (Chipperfield et al.):
//
//   population   N  = 30    individuals
//   gene_bits    n  = 10    bits per unknown: 36 unknowns -> a 360-bit chromosome;
//                           gene value v in [0, 2^n - 1] decodes to
//                           lower + v (upper - lower) / (2^n - 1)   (toolbox bs2rv,
//                           arithmetic scale, both bounds included)
//   coding       gray       the seed does not say. v is read from the gene's bits
//                           through the reflected Gray code by default (toolbox
//                           FieldD code 0); coding = binary gives plain binary. Plain
//                           binary fails on this problem: the coefficients lie near
//                           the middle of a symmetric box (|k| <= 0.05 around k ~ 1e-3),
//                           i.e. on the 0111..1 / 1000..0 Hamming cliff, and the
//                           elitist GA with ~1 flipped bit per offspring stalls there
//                           at F ~ F(0) (measured: F/F(0) 0.07 .. 1.07 over seeds, for
//                           any generation count); Gray coding reaches the 10-bit grid
//                           optimum (F/F(0) ~ 0.01) in ~1000-2000 generations.
//   generation_gap p_r = 0.9 ("coping probability"): each generation
//                           Nsel = max(round(N p_r), 2) = 27 offspring replace the 27
//                           worst parents; the best N - Nsel = 3 survive (elitism,
//                           toolbox reins with fitness-based reinsertion)
//   crossover    p_c = 0.8  per mating pair, single-point (toolbox xovsp): the
//                           shuffled offspring are paired (1,2), (3,4), ...; an odd
//                           last one is copied unchanged
//   mutation     p_m = 0.8  per offspring: with probability p_m an offspring is
//                           mutated, each of its bits flipping independently with
//                           rate mutation_bit_rate (default 1/L, L the chromosome
//                           length). A per-bit rate of 0.8 would make the GA a random
//                           search; this reading flips p_m = 0.8 bits per offspring
//                           on average, the scale of the toolbox's own default
//                           per-bit rate 0.7/L.
//   selection               linear ranking (selective_pressure 2: best 2, worst 0,
//                           ties share their mean fitness; toolbox 'ranking') and
//                           stochastic universal sampling (toolbox 'sus'), then a
//                           random shuffle before pairing.
//   generations             the generation limit (the GA has no convergence test):
//                           the `generations` setting, else EstimatorOptions::
//                           max_iterations when > 0, else kDefaultGenerations (5000,
//                           ~0.1 s; the 10-bit GA plateaus by ~2000 generations).
//                           Status kMaxIterations. stall_generations = S > 0 adds a
//                           stall test (off by default): stop with kConverged when
//                           the best F has not dropped by more than
//                           function_tolerance |F| for S generations.
//   also: max_evaluations (kMaxEvaluations; the initial population is always
//   evaluated) and time_budget_s (kTimeBudget), each checked before a generation;
//   the result is the best individual ever evaluated. One generation costs
//   nsel objective evaluations (O(36^2) each, from the sufficient statistics).
//
// Genes follow the problem's internal layout: gene i is x[i], i = 4 g + p (the four
// unknowns of one entry M[r][j] are adjacent, so single-point crossover tends to keep
// them together); it occupies chromosome bits [i n, i n + n), its bit k (weight 2^k
// under binary coding) at bit i n + k.
#pragma once

#include <string>

#include "estimators/estimator.hpp"

namespace gradcomp {

struct GaOptions {
  int population = 30;              // N >= 2
  int gene_bits = 10;               // n in [1, 52]
  double generation_gap = 0.9;      // (0, 1]
  double crossover = 0.8;           // per pair, [0, 1]
  double mutation = 0.8;            // per offspring, [0, 1]
  double mutation_bit_rate = -1.0;  // per bit of a mutated offspring, [0, 1]; < 0: 1/L
  double selective_pressure = 2.0;  // linear ranking, [1, 2]
  bool gray = true;                 // setting coding: "gray" (default) or "binary"
  long long generations = 0;        // 0: options.max_iterations, else kDefaultGenerations
  long long stall_generations = 0;  // 0: off

  // The generation limit when neither the `generations` setting nor
  // EstimatorOptions::max_iterations gives one.
  static constexpr long long kDefaultGenerations = 5000;

  // Reads settings population, gene_bits, generation_gap, crossover, mutation,
  // mutation_bit_rate, selective_pressure, coding, generations, stall_generations.
  // Throws InputError for unknown keys and invalid values.
  static GaOptions FromSettings(const Settings& s);
};

// The settings above, one row each: what FromSettings checks and the docs list.
const SettingTable& GaSettingTable();

}  // namespace gradcomp
