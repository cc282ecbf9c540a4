find_package(GTest REQUIRED)
include(GoogleTest)

set(MANYEYES_TEST_DEFS
  MANYEYES_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  MANYEYES_BINARY="$<TARGET_FILE:manyeyes>"
  MANYEYES_BINARY_DIR="${CMAKE_BINARY_DIR}")

# Pure computation: no DDS.
add_executable(manyeyes_unit_tests
  unit/test_clock.cpp
  unit/test_kinematics.cpp
  unit/test_camera.cpp
  unit/test_kalman.cpp
  unit/test_lunge.cpp
  unit/test_controller.cpp
  unit/test_commander.cpp
  unit/test_tracker.cpp
  unit/test_supervisor.cpp
  unit/test_separation.cpp
  unit/test_occupancy.cpp
  unit/test_config.cpp
  unit/test_mcap.cpp
  unit/test_calibration.cpp
  unit/test_timing_model.cpp
  unit/test_trajectory.cpp
  unit/test_world.cpp
  unit/test_capability.cpp
  unit/test_worker_pool.cpp
  unit/test_renderer.cpp
  unit/test_host_stalls.cpp
  unit/test_layout.cpp)
target_link_libraries(manyeyes_unit_tests PRIVATE manyeyes::core manyeyes::storage GTest::gtest_main manyeyes_warnings)
target_compile_definitions(manyeyes_unit_tests PRIVATE ${MANYEYES_TEST_DEFS})
gtest_discover_tests(manyeyes_unit_tests PROPERTIES LABELS unit)

# What viewers are given: the Foxglove conversions, the WebSocket server on loopback, the
# report pages (no DDS).
add_executable(manyeyes_viewer_tests
  unit/test_viewer.cpp
  unit/test_foxglove_server.cpp
  unit/test_report_page.cpp)
target_link_libraries(manyeyes_viewer_tests PRIVATE manyeyes::bridge manyeyes::report GTest::gtest_main manyeyes_warnings)
target_include_directories(manyeyes_viewer_tests PRIVATE ${WEBSOCKETPP_INCLUDE_DIR} ${ASIO_INCLUDE_DIR})
target_compile_definitions(manyeyes_viewer_tests PRIVATE ${MANYEYES_TEST_DEFS})
gtest_discover_tests(manyeyes_viewer_tests PROPERTIES LABELS unit)

# Contracts and alarm bookkeeping (Fast DDS XML, no network).
add_executable(manyeyes_contract_tests
  unit/test_contracts.cpp
  unit/test_alarm_book.cpp
  unit/test_deadline_gap.cpp
  unit/test_conversions.cpp)
target_link_libraries(manyeyes_contract_tests PRIVATE manyeyes::framework GTest::gtest_main manyeyes_warnings)
target_compile_definitions(manyeyes_contract_tests PRIVATE ${MANYEYES_TEST_DEFS})
gtest_discover_tests(manyeyes_contract_tests PROPERTIES LABELS contracts)

# The pipeline's systems on the discrete-event executor (no DDS, no threads).
add_executable(manyeyes_system_tests unit/test_systems.cpp unit/test_plain_frame.cpp)
target_link_libraries(manyeyes_system_tests PRIVATE manyeyes::occupancy manyeyes::tracker manyeyes::commander
                      manyeyes::robot GTest::gtest_main manyeyes_warnings)
target_compile_definitions(manyeyes_system_tests PRIVATE ${MANYEYES_TEST_DEFS})
gtest_discover_tests(manyeyes_system_tests PROPERTIES LABELS systems)

# docs/safety.md's validation table against every system's declared inputs.
add_executable(manyeyes_validation_table_tests unit/test_validation_table.cpp)
target_link_libraries(manyeyes_validation_table_tests PRIVATE manyeyes::components GTest::gtest_main manyeyes_warnings)
target_compile_definitions(manyeyes_validation_table_tests PRIVATE ${MANYEYES_TEST_DEFS})
gtest_discover_tests(manyeyes_validation_table_tests PROPERTIES LABELS unit)

# Real DDS in one process (each test its own domain id).
# Hostile samples through every deserializer, the entry validation and the logic (label fuzz:
# in the sanitizer pass too)
add_executable(manyeyes_fuzz_tests fuzz/test_fuzz.cpp)
target_link_libraries(manyeyes_fuzz_tests PRIVATE manyeyes::occupancy manyeyes::tracker manyeyes::commander
                      manyeyes::robot GTest::gtest_main manyeyes_warnings)
target_compile_definitions(manyeyes_fuzz_tests PRIVATE ${MANYEYES_TEST_DEFS})
gtest_discover_tests(manyeyes_fuzz_tests PROPERTIES LABELS fuzz DISCOVERY_TIMEOUT 60)

add_executable(manyeyes_dds_tests dds/test_node_alarms.cpp dds/test_security.cpp dds/test_latest_delivery.cpp
               dds/test_clock_step.cpp dds/test_failure_path.cpp)
target_link_libraries(manyeyes_dds_tests PRIVATE manyeyes::components GTest::gtest_main manyeyes_warnings)
target_compile_definitions(manyeyes_dds_tests PRIVATE ${MANYEYES_TEST_DEFS})
add_dependencies(manyeyes_dds_tests manyeyes)  # `manyeyes security init` makes the test CA
gtest_discover_tests(manyeyes_dds_tests PROPERTIES LABELS dds)

# `manyeyes calibrate` and `manyeyes collage` over DDS: the cell state the whole runs use.
add_executable(manyeyes_setup_tests setup/test_setup.cpp)
target_link_libraries(manyeyes_setup_tests PRIVATE manyeyes::core GTest::gtest_main manyeyes_warnings)
target_compile_definitions(manyeyes_setup_tests PRIVATE ${MANYEYES_TEST_DEFS})
target_include_directories(manyeyes_setup_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(manyeyes_setup_tests manyeyes)
gtest_discover_tests(manyeyes_setup_tests PROPERTIES LABELS cli TIMEOUT 400 RUN_SERIAL TRUE FIXTURES_SETUP cell_state)

# The command-line program, across processes (each test its own domain id).
add_executable(manyeyes_cli_tests cli/test_cli.cpp)
target_link_libraries(manyeyes_cli_tests PRIVATE manyeyes::framework manyeyes::storage opencv_videoio GTest::gtest_main manyeyes_warnings)
target_compile_definitions(manyeyes_cli_tests PRIVATE ${MANYEYES_TEST_DEFS})
target_include_directories(manyeyes_cli_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(manyeyes_cli_tests manyeyes)
# whole runs measure timing: keep them off the cores the other tests use
gtest_discover_tests(manyeyes_cli_tests PROPERTIES LABELS cli TIMEOUT 300 RUN_SERIAL TRUE FIXTURES_REQUIRED cell_state)

# Seeing the cell: the live bridge, the pages in chromium, an export for Foxglove.
add_executable(manyeyes_viewer_cli_tests cli/test_viewer_cli.cpp)
target_link_libraries(manyeyes_viewer_cli_tests PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json manyeyes_warnings)
target_compile_definitions(manyeyes_viewer_cli_tests PRIVATE ${MANYEYES_TEST_DEFS})
target_include_directories(manyeyes_viewer_cli_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(manyeyes_viewer_cli_tests manyeyes)
gtest_discover_tests(manyeyes_viewer_cli_tests PROPERTIES LABELS cli TIMEOUT 300 RUN_SERIAL TRUE FIXTURES_REQUIRED cell_state)

# The capability experiment, whole (about 4.5 minutes here: a timeout of its own).
add_executable(manyeyes_capability_tests cli/test_capability_experiment.cpp)
target_link_libraries(manyeyes_capability_tests PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json manyeyes_warnings)
target_compile_definitions(manyeyes_capability_tests PRIVATE ${MANYEYES_TEST_DEFS})
target_include_directories(manyeyes_capability_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(manyeyes_capability_tests manyeyes)
# (on the kept cell state, tests/data/cell_state: no fixture)
gtest_discover_tests(manyeyes_capability_tests PROPERTIES LABELS cli TIMEOUT 1800 RUN_SERIAL TRUE)

# Cameras that plug in to a running cell: processes, and a probe on the domain.
add_executable(manyeyes_plug_in_tests cli/test_plug_in.cpp)
target_link_libraries(manyeyes_plug_in_tests PRIVATE manyeyes::framework GTest::gtest_main manyeyes_warnings)
target_compile_definitions(manyeyes_plug_in_tests PRIVATE ${MANYEYES_TEST_DEFS})
target_include_directories(manyeyes_plug_in_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(manyeyes_plug_in_tests manyeyes)
gtest_discover_tests(manyeyes_plug_in_tests PROPERTIES LABELS cli TIMEOUT 300 RUN_SERIAL TRUE FIXTURES_REQUIRED cell_state)

# The cell on several hosts (network namespaces, root only) and the network's faults.
# Whole cells on network namespaces (demo --hosts; root only), one executable per label.
function(manyeyes_hosts_test target source label)
  add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json manyeyes_warnings)
  target_compile_definitions(${target} PRIVATE ${MANYEYES_TEST_DEFS})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_dependencies(${target} manyeyes)
  gtest_discover_tests(${target} PROPERTIES LABELS ${label} TIMEOUT 300 RUN_SERIAL TRUE FIXTURES_REQUIRED cell_state)
endfunction()
manyeyes_hosts_test(manyeyes_hosts_tests cli/test_hosts.cpp hosts)
# The secured five-host cell: apart, as Fast DDS 2.9.1's handshakes sometimes stall (docs/testing.md).
manyeyes_hosts_test(manyeyes_hosts_secure_tests cli/test_hosts_secure.cpp upstream_flaky)

# Recorded samples (tests/data) through the pipeline's logic in stepped mode.
add_executable(manyeyes_recorded_tests recorded/test_recorded.cpp)
target_link_libraries(manyeyes_recorded_tests PRIVATE manyeyes::components GTest::gtest_main manyeyes_warnings)
target_compile_definitions(manyeyes_recorded_tests PRIVATE ${MANYEYES_TEST_DEFS})
target_include_directories(manyeyes_recorded_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gtest_discover_tests(manyeyes_recorded_tests PROPERTIES LABELS recorded)
