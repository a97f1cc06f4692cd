# GoogleTest suite. One executable per layer; every TEST is a ctest test
# (gtest_discover_tests), so `ctest -R Dipole` and friends work.
include(GoogleTest)

# Helpers shared by the test executables (temporary directories, file I/O).
add_library(gradcomp_test_support INTERFACE)
target_include_directories(gradcomp_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(gradcomp_model_tests
  model/test_dipole.cpp
  model/test_localisation.cpp
  model/test_gradiometer.cpp
  model/test_array_geometry.cpp
  model/test_array_simulator.cpp
  model/test_interference.cpp
  model/test_background.cpp
  model/test_trajectory.cpp
  model/test_simulator_chunks.cpp
  model/test_recording.cpp
  model/io/test_recording_stream.cpp
  model/test_tolles_lawson.cpp
  model/test_figures_of_merit.cpp
  model/io/test_mat_file.cpp
  model/io/test_hdf5_file.cpp
  model/io/test_hdf5_recording.cpp
  model/io/test_hdf5_strict.cpp
  model/io/test_mat_v5_check.cpp
  model/io/test_xyz_file.cpp
  model/io/test_csv_table.cpp
  model/io/test_column_map.cpp
  model/io/test_import_stream.cpp
  model/test_scalar_magnetometer.cpp
  model/io/test_read_recording.cpp
  model/test_sensor_errors.cpp
  model/test_hard_iron_drift.cpp
  model/test_suggest.cpp
  model/test_plausibility.cpp
  model/test_wmm.cpp
  model/io/test_recording_skip.cpp)
# matio and HDF5 write the test files the readers read.
target_link_libraries(gradcomp_model_tests
  PRIVATE gradcomp_model gradcomp_test_support GTest::gtest_main gradcomp_warnings
  PkgConfig::MATIO PkgConfig::HDF5)
# Real flight data from MagNav.jl's test suite (tests/data/magnav/README.md).
target_compile_definitions(gradcomp_model_tests PRIVATE GRADCOMP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  GRADCOMP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(gradcomp_model_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS model)

add_executable(gradcomp_experiments_tests
  experiments/test_scenario.cpp
  experiments/test_simulate_cli.cpp
  experiments/test_locate_cli.cpp
  experiments/test_locate_array_cli.cpp
  experiments/test_import_cli.cpp
  experiments/test_tolles_lawson_cli.cpp
  experiments/test_compensate_cli.cpp
  experiments/test_online_cli.cpp
  experiments/test_wmm_background_cli.cpp
  experiments/test_seed_cli.cpp
  experiments/test_did_you_mean_cli.cpp
  experiments/test_calibrate_bounds_cli.cpp
  experiments/test_dry_run_cli.cpp
  experiments/test_estimators_cli.cpp
  experiments/test_arrays_cli.cpp
  experiments/test_array_study_cli.cpp
  experiments/test_streaming_cli.cpp
  experiments/test_experiment_checks.cpp
  experiments/test_units_and_rows_cli.cpp
  experiments/test_prior_cli.cpp
  experiments/test_field_cli.cpp
  experiments/test_output_targets_cli.cpp
  experiments/test_bad_inputs_cli.cpp
  experiments/test_user_messages_cli.cpp)
target_link_libraries(gradcomp_experiments_tests
  PRIVATE gradcomp_experiments gradcomp_test_support GTest::gtest_main gradcomp_warnings)
target_compile_definitions(gradcomp_experiments_tests PRIVATE
  GRADCOMP_EXE="$<TARGET_FILE:gradcomp>"
  GRADCOMP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The CLI tests run the gradcomp binary: build it first.
add_dependencies(gradcomp_experiments_tests gradcomp)
gtest_discover_tests(gradcomp_experiments_tests DISCOVERY_TIMEOUT 30 PROPERTIES LABELS experiments)

add_executable(gradcomp_estimators_tests
  estimators/test_problem.cpp
  estimators/test_streaming_statistics.cpp
  estimators/test_statistics_kernel.cpp
  estimators/test_lls.cpp
  estimators/test_streaming_qr.cpp
  estimators/test_online_least_squares.cpp
  estimators/test_default_box.cpp
  estimators/test_conformance.cpp
  estimators/test_uncertainty.cpp
  estimators/test_array_identifiability.cpp
  estimators/test_array_model.cpp
  estimators/test_faults.cpp
  estimators/test_dipole_fit.cpp
  estimators/test_models.cpp
  estimators/test_model_conformance.cpp
  estimators/test_prior.cpp
  estimators/test_tolles_lawson_model.cpp
  estimators/test_ellipsoid_fit.cpp
  estimators/test_sensor_model.cpp
  estimators/test_sensor_model_integrated.cpp
  estimators/test_setting_table.cpp)
target_link_libraries(gradcomp_estimators_tests
  PRIVATE gradcomp_estimators gradcomp_test_support GTest::gtest_main gradcomp_warnings)
target_include_directories(gradcomp_estimators_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/estimators)
# Real flight data from MagNav.jl's test suite (tests/data/magnav/README.md).
target_compile_definitions(gradcomp_estimators_tests PRIVATE GRADCOMP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
gtest_discover_tests(gradcomp_estimators_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS estimators)

add_executable(gradcomp_harness_tests
  experiments/test_metrics.cpp
  experiments/test_calibrate_cli.cpp
  experiments/test_harness.cpp
  experiments/test_harness_parity.cpp
  experiments/test_shards.cpp
  experiments/test_analysis.cpp
  experiments/test_results.cpp
  experiments/test_overwrite.cpp
  experiments/test_report.cpp
  experiments/test_localisation_metric.cpp
  experiments/test_model_runs.cpp
  experiments/test_tolles_lawson_runs.cpp
  experiments/test_sensor_error_runs.cpp
  experiments/test_prior_runs.cpp
  experiments/test_hull_runs.cpp
  experiments/test_scalar_mode_cli.cpp)
target_link_libraries(gradcomp_harness_tests
  PRIVATE gradcomp_experiments gradcomp_test_support GTest::gtest_main gradcomp_warnings SQLite::SQLite3)
target_compile_definitions(gradcomp_harness_tests PRIVATE
  GRADCOMP_EXE="$<TARGET_FILE:gradcomp>"
  GRADCOMP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(gradcomp_harness_tests gradcomp)
gtest_discover_tests(gradcomp_harness_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS harness)

# scripts/plot.py (issue #7): figures from a run directory. Runs with the system interpreter
# (Debian's python3-matplotlib and python3-numpy); exit 77 = skipped when they are missing.
if(EXISTS /usr/bin/python3)
  add_test(NAME plot_script COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_plot.py -v)
  set_tests_properties(plot_script PROPERTIES
    LABELS scripts
    TIMEOUT 120
    SKIP_RETURN_CODE 77
    ENVIRONMENT "GRADCOMP_PLOT_SCRIPT=${PROJECT_SOURCE_DIR}/scripts/plot.py")
endif()

# The documentation's research numbers (issue 15): scripts/readme_numbers.py on a
# hand-made results directory, and every marked number of README.md and docs/*.md
# against the committed results.
file(GLOB GRADCOMP_DOC_PAGES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*.md)
if(EXISTS /usr/bin/python3)
  add_test(NAME readme_numbers_script
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_readme_numbers.py)
  add_test(NAME readme_numbers
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/readme_numbers.py --check ${PROJECT_SOURCE_DIR}/README.md
            ${GRADCOMP_DOC_PAGES} --results ${PROJECT_SOURCE_DIR}/results)
  set_tests_properties(readme_numbers_script readme_numbers PROPERTIES LABELS scripts TIMEOUT 60
    ENVIRONMENT "GRADCOMP_README_NUMBERS=${PROJECT_SOURCE_DIR}/scripts/readme_numbers.py")
endif()

# Statements corrected once (tests/data/docs/retired_claims.txt) stay out of the pages.
if(EXISTS /usr/bin/python3)
  add_test(NAME docs_claims
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/test_doc_claims.py
            ${CMAKE_CURRENT_SOURCE_DIR}/data/docs/retired_claims.txt ${PROJECT_SOURCE_DIR}/README.md ${GRADCOMP_DOC_PAGES})
  set_tests_properties(docs_claims PROPERTIES LABELS docs TIMEOUT 60)
endif()

# The run report in headless Chromium (Debian's chromium, installed by
# scripts/install-deps.sh): loads the page of a small run, checks that it shows every
# table and figure without console errors, and takes a screenshot.
add_test(NAME report_browser
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/browser/test_report_browser.py)
set_tests_properties(report_browser PROPERTIES
  LABELS browser
  TIMEOUT 300
  ENVIRONMENT "GRADCOMP_EXE=$<TARGET_FILE:gradcomp>;GRADCOMP_SOURCE_DIR=${PROJECT_SOURCE_DIR}")

# The documentation's shell examples (README.md, docs/*.md) run as written, from a fresh
# directory, by scripts/doc_examples.py (directives in the Markdown shrink or skip a few).
add_test(NAME doc_examples
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/doc_examples.py --gradcomp $<TARGET_FILE:gradcomp>
          ${PROJECT_SOURCE_DIR}/README.md ${GRADCOMP_DOC_PAGES})
set_tests_properties(doc_examples PROPERTIES LABELS docs TIMEOUT 600)

# docs/estimators.md is generated from the estimator registry (`gradcomp estimators
# --markdown`); it fails when the committed page and the code differ.
add_test(NAME estimators_doc
  COMMAND bash -c "\"$1\" estimators --markdown | diff -u \"$2\" - || { echo 'docs/estimators.md differs from the registry: regenerate it with gradcomp estimators --markdown > docs/estimators.md' >&2; exit 1; }"
          estimators_doc $<TARGET_FILE:gradcomp> ${PROJECT_SOURCE_DIR}/docs/estimators.md)
set_tests_properties(estimators_doc PROPERTIES LABELS docs TIMEOUT 60)

# docs/models.md's reference block (between <!-- models:begin --> and <!-- models:end -->)
# is generated from the model registry (`gradcomp models --markdown`).
add_test(NAME models_doc
  COMMAND bash -c "sed -n '/^<!-- models:begin -->$/,/^<!-- models:end -->$/p' \"$2\" | sed '1d;$d' | diff -u - <(\"$1\" models --markdown) || { echo 'docs/models.md differs from the registry: replace its block between the models markers with gradcomp models --markdown' >&2; exit 1; }"
          models_doc $<TARGET_FILE:gradcomp> ${PROJECT_SOURCE_DIR}/docs/models.md)
set_tests_properties(models_doc PROPERTIES LABELS docs TIMEOUT 60)

# scripts/slurm/submit.sh on a real single-node Slurm cluster (munged, slurmctld,
# slurmd on loopback, started and stopped by the test; issue #9). Needs root: it
# installs slurm-wlm and munge when missing. Fails, never skips, when the cluster
# cannot start.
add_test(NAME slurm_cluster
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/test_slurm.sh $<TARGET_FILE:gradcomp> ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm_cluster PROPERTIES LABELS slurm TIMEOUT 900)

# The test executables compile their files in batches of 8 (a unity build): the
# GoogleTest, Eigen and project headers are parsed and instantiated once per batch
# instead of once per file, which halves the suite's compile time. File-local helpers
# therefore need names of their own within an executable (or come from
# test_support.hpp, cli_support.hpp and the fixtures).
set_target_properties(gradcomp_model_tests gradcomp_experiments_tests gradcomp_estimators_tests
  gradcomp_harness_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
