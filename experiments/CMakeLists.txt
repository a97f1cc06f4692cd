# experiments: scenarios, sweeps, metrics, results and the gradcomp command.
add_library(gradcomp_experiments
  toml_reader.cpp
  config.cpp
  coefficients_io.cpp
  cmd_simulate.cpp
  cmd_calibrate.cpp
  cmd_compensate.cpp
  cmd_estimators.cpp
  cmd_run.cpp
  metrics.cpp
  sweep.cpp
  results_db.cpp
  harness.cpp
  merge.cpp
  report.cpp
  analysis.cpp
  cmd_analyze.cpp
  calibrate_model.cpp
  cmd_models.cpp)
target_link_libraries(gradcomp_experiments
  PUBLIC gradcomp_model gradcomp_estimators tomlplusplus::tomlplusplus CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json SQLite::SQLite3 Threads::Threads
  PRIVATE gradcomp_warnings)

target_compile_definitions(gradcomp_experiments PRIVATE GRADCOMP_VERSION="${PROJECT_VERSION}"
  GRADCOMP_GIT_COMMIT="${GRADCOMP_GIT_COMMIT}")

add_executable(gradcomp main.cpp)
target_compile_definitions(gradcomp PRIVATE GRADCOMP_VERSION="${PROJECT_VERSION}")
target_link_libraries(gradcomp PRIVATE gradcomp_experiments gradcomp_warnings)
