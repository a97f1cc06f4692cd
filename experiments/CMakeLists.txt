# experiments: scenarios, sweeps, metrics, results and the gradcomp command, in five
# libraries that depend only downwards: config <- results <- run <- usecase <- cli.

# config: TOML reading, the typed experiment, sweep expansion, estimator specs.
add_library(gradcomp_experiments_config
  config/toml_reader.cpp
  config/trial_mode.cpp
  config/config.cpp
  config/sweep.cpp
  config/estimator_specs.cpp
  config/array_study_config.cpp
  config/array_tables.cpp)
target_link_libraries(gradcomp_experiments_config
  PUBLIC gradcomp_model gradcomp_estimators tomlplusplus::tomlplusplus fmt::fmt
  PRIVATE gradcomp_warnings)

# results: the column table, the SQLite store, the run directory (lock, manifest,
# shard identity), the tables, merge, the coefficients file and the output guard.
add_library(gradcomp_experiments_results
  results/columns.cpp
  results/results_db.cpp
  results/shard.cpp
  results/run_dir.cpp
  results/output_guard.cpp
  results/tables.cpp
  results/merge.cpp
  results/coefficients_io.cpp
  results/plot_script.cpp
  results/html_report.cpp)
target_link_libraries(gradcomp_experiments_results
  PUBLIC gradcomp_experiments_config nlohmann_json::nlohmann_json SQLite::SQLite3
  PRIVATE gradcomp_warnings)
target_compile_definitions(gradcomp_experiments_results PRIVATE GRADCOMP_VERSION="${PROJECT_VERSION}"
  GRADCOMP_GIT_COMMIT="${GRADCOMP_GIT_COMMIT}")

# run: one trial and its metrics, the shard plan, the runner (pool, progress, signals).
add_library(gradcomp_experiments_run
  run/metrics.cpp
  run/analysis.cpp
  run/trial.cpp
  run/hull_trial.cpp
  run/shard_plan.cpp
  run/runner.cpp
  run/localisation_metric.cpp
  run/memory_plan.cpp
  run/effective_experiment.cpp
  run/mode_evaluation.cpp
  run/scalar_evaluation.cpp
  run/quiet_area_prior.cpp
  run/model_analysis.cpp
  run/array_study.cpp)
target_link_libraries(gradcomp_experiments_run
  PUBLIC gradcomp_experiments_results Threads::Threads
  PRIVATE gradcomp_warnings)

# usecase: what a front end asks for (calibrate, compensate, analyze, locate, field) and the one flow
# that does it, under the command line and the Python module.
add_library(gradcomp_experiments_usecase
  usecase/request.cpp
  usecase/prior_input.cpp
  usecase/calibrate.cpp
  usecase/compensate.cpp
  usecase/online.cpp
  usecase/compensate_file.cpp
  usecase/analyze.cpp
  usecase/locate.cpp
  usecase/field.cpp)
target_link_libraries(gradcomp_experiments_usecase
  PUBLIC gradcomp_experiments_run Threads::Threads
  PRIVATE gradcomp_warnings)

# cli: one file per subcommand.
add_library(gradcomp_experiments_cli
  cli/simulate.cpp
  cli/calibrate.cpp
  cli/compensate.cpp
  cli/analyze.cpp
  cli/run.cpp
  cli/merge.cpp
  cli/table.cpp
  cli/report.cpp
  cli/locate.cpp
  cli/import.cpp
  cli/console.cpp
  cli/models.cpp
  cli/arrays.cpp
  cli/estimators.cpp
  cli/rerun.cpp
  cli/field.cpp
  cli/parse_errors.cpp
  cli/input_arguments.cpp)
target_link_libraries(gradcomp_experiments_cli
  PUBLIC gradcomp_experiments_usecase CLI11::CLI11
  PRIVATE gradcomp_warnings)
# One file per subcommand, each parsing CLI11, fmt and the project's headers: compiled
# in batches of 8 (a unity build), which parses them once per batch. File-local
# helpers therefore need names of their own within the library.
set_target_properties(gradcomp_experiments_cli PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
# The results and run libraries likewise.
set_target_properties(gradcomp_experiments_results gradcomp_experiments_run PROPERTIES UNITY_BUILD ON
  UNITY_BUILD_BATCH_SIZE 8)

# Everything above, for the tests.
add_library(gradcomp_experiments INTERFACE)
target_link_libraries(gradcomp_experiments INTERFACE gradcomp_experiments_cli)

# The executable stays at build/<preset>/experiments/gradcomp.
add_executable(gradcomp cli/main.cpp)
target_compile_definitions(gradcomp PRIVATE GRADCOMP_VERSION="${PROJECT_VERSION}")
target_link_libraries(gradcomp PRIVATE gradcomp_experiments_cli gradcomp_warnings)
