# estimators: the calibration problem and every estimator behind one interface.
add_library(gradcomp_estimators
  problem.cpp
  statistics_kernel.cpp
  calibration_model.cpp
  coefficients_model.cpp
  physical_model.cpp
  eddy_model.cpp
  model_uncertainty.cpp
  prior.cpp
  prior_weight.cpp
  estimator.cpp
  setting_table.cpp
  registry.cpp
  lls.cpp
  streaming_qr.cpp
  online_least_squares.cpp
  uncertainty.cpp
  array_identifiability.cpp
  array_model.cpp
  dipole_fit.cpp
  ellipsoid_fit.cpp
  versions.cpp
  ga.cpp
  ceres_estimator.cpp
  ipopt_estimator.cpp
  nlopt_estimator.cpp
  cmaes_estimator.cpp
  tolles_lawson_model.cpp
  sensor_model.cpp)
target_link_libraries(gradcomp_estimators
  PUBLIC gradcomp_model
  PRIVATE gradcomp_warnings Ceres::ceres NLopt::nlopt PkgConfig::IPOPT ${CMAKE_DL_LIBS})
# The statistics kernel's sums are single products and additions, never fused: its
# AVX-512 variant is compiled for a target that has fused multiply-adds.
set_source_files_properties(statistics_kernel.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# The pagmo2 side of `cmaes`: a module of its own, loaded at the estimator's first solve
# (cmaes_pagmo.hpp), so that libpagmo's static initialisation (about 60 ms) is not
# part of every gradcomp process. The estimator finds it beside the program or library
# that holds it, else where the build made it.
add_library(gradcomp_cmaes_pagmo MODULE cmaes_pagmo.cpp)
target_include_directories(gradcomp_cmaes_pagmo PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(gradcomp_cmaes_pagmo PRIVATE gradcomp_warnings Pagmo::pagmo)
set_target_properties(gradcomp_cmaes_pagmo PROPERTIES CXX_VISIBILITY_PRESET hidden)
add_dependencies(gradcomp_estimators gradcomp_cmaes_pagmo)
target_compile_definitions(gradcomp_estimators PRIVATE
  GRADCOMP_CMAES_MODULE_PATH="$<TARGET_FILE:gradcomp_cmaes_pagmo>"
  GRADCOMP_CMAES_MODULE_NAME="$<TARGET_FILE_NAME:gradcomp_cmaes_pagmo>")
# versions.cpp reads pagmo's version from its headers (no linking).
target_include_directories(gradcomp_estimators PRIVATE $<TARGET_PROPERTY:Pagmo::pagmo,INTERFACE_INCLUDE_DIRECTORIES>)
