# experiments: scenarios, sweeps, metrics, results and the gradcomp command.
add_library(gradcomp_experiments
  toml_reader.cpp
  config.cpp
  coefficients_io.cpp
  cmd_simulate.cpp
  cmd_calibrate.cpp
  cmd_compensate.cpp
  cmd_estimators.cpp)
target_link_libraries(gradcomp_experiments
  PUBLIC gradcomp_model gradcomp_estimators tomlplusplus::tomlplusplus CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE gradcomp_warnings)

add_executable(gradcomp main.cpp)
target_compile_definitions(gradcomp PRIVATE GRADCOMP_VERSION="${PROJECT_VERSION}")
target_link_libraries(gradcomp PRIVATE gradcomp_experiments gradcomp_warnings)
