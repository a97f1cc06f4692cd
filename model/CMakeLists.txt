# model: physics and simulation of the seed paper. Depends on nothing of ours.
add_library(gradcomp_model
  dipole.cpp
  localisation.cpp
  gradiometer.cpp
  background.cpp
  vehicle.cpp
  compensation.cpp
  trajectory.cpp
  simulator.cpp
  recording.cpp
  atomic_file.cpp)
target_include_directories(gradcomp_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gradcomp_model PUBLIC Eigen3::Eigen fmt::fmt PRIVATE gradcomp_warnings)
