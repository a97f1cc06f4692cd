# estimators: the calibration problem and every estimator behind one interface.
add_library(gradcomp_estimators
  problem.cpp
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
  uncertainty.cpp
  array_identifiability.cpp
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
  PRIVATE gradcomp_warnings Ceres::ceres NLopt::nlopt Pagmo::pagmo PkgConfig::IPOPT)
