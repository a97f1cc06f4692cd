// The boundary between the `cmaes` estimator (cmaes_estimator.cpp) and pagmo2, which it
// loads at its first solve (dlopen) rather than with every gradcomp process: libpagmo's
// static initialisation takes about 60 ms, the whole start of a command otherwise.
// The module (cmaes_pagmo.cpp, built as its own shared object) runs the generations;
// the estimator keeps its settings, its checks and its summary. Plain types only, so
// that nothing of gradcomp's but this header is shared across the boundary.
#pragma once

#include <cstddef>

extern "C" {

// One CMA-ES solve on a box (pagmo::cmaes, one generation per evolve call, memory on,
// bounds forced), stopped by the first of: a tolerance met (pagmo returned without
// evaluating), `generations` generations, `max_evaluations` evaluations, or
// deadline_passed(context) returning nonzero.
struct GradcompCmaesRun {
  // In.
  int dimension = 0;
  const double* lower = nullptr;  // dimension values each
  const double* upper = nullptr;
  const double* start = nullptr;  // individual 0 of the first population
  unsigned long long population = 0;
  long long generations = 0;
  unsigned long long max_evaluations = 0;
  double sigma0 = 0, ftol = 0, xtol = 0;
  unsigned population_seed = 0, algorithm_seed = 0;
  void* context = nullptr;
  double (*objective)(void* context, const double* x) = nullptr;
  int (*deadline_passed)(void* context) = nullptr;
  // Out.
  double* best = nullptr;  // dimension values, written: the champion
  double best_f = 0, spread = 0;  // the champion's F; best - worst F of the last population
  long long generations_run = 0;
  unsigned long long evaluations = 0;
  enum Stop { kTolerance, kGenerations, kEvaluations, kDeadline } stop = kGenerations;
};

// Runs it; exceptions (pagmo's, the objective's) propagate to the caller.
void gradcomp_cmaes_run(GradcompCmaesRun* run);
using GradcompCmaesRunFn = void (*)(GradcompCmaesRun*);
}
