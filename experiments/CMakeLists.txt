# experiments: scenarios, sweeps, metrics, results and the gradcomp command.
add_library(gradcomp_experiments
  toml_reader.cpp
  config.cpp
  cmd_simulate.cpp)
target_link_libraries(gradcomp_experiments
  PUBLIC gradcomp_model gradcomp_estimators tomlplusplus::tomlplusplus CLI11::CLI11 fmt::fmt
  PRIVATE gradcomp_warnings)

add_executable(gradcomp main.cpp)
target_compile_definitions(gradcomp PRIVATE GRADCOMP_VERSION="${PROJECT_VERSION}")
target_link_libraries(gradcomp PRIVATE gradcomp_experiments gradcomp_warnings)
