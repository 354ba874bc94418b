# One GoogleTest executable per tests/<module>_test.cc, linked to the whole library, except the
# tests of the LibTorch-free modules: they link those modules only. A process that loads
# LibTorch (about 300 shared libraries) spends ~0.85 s of CPU before main, longer than most of
# these tests run, and CTest starts one process per test (docs/reliability.md, Sanitizers).
include(GoogleTest)

set(OCCPLAN_TORCH_FREE_MODULES occplan_scene occplan_scenario occplan_perception occplan_matching
    occplan_render occplan_womd occplan_commonroad occplan_collision)
set(OCCPLAN_TORCH_FREE_TESTS collision_test commonroad_test generator_test matching_test
    perception_test render_test scenario_compile_test scenario_files_test scenario_io_test
    scenario_render_test scene_test womd_test)

# test_utils.cc needs the LibTorch-free modules only; test_utils_model.cc, the whole library.
add_library(occplan_test_utils_core STATIC test_utils.cc)
target_link_libraries(occplan_test_utils_core PUBLIC ${OCCPLAN_TORCH_FREE_MODULES} GTest::gtest)
target_compile_definitions(occplan_test_utils_core PUBLIC
    OCCPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    OCCPLAN_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    OCCPLAN_CLI="$<TARGET_FILE:occplan_cli>")
add_library(occplan_test_utils STATIC test_utils_model.cc)
target_link_libraries(occplan_test_utils PUBLIC occplan_test_utils_core occplan)

file(GLOB OCCPLAN_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc")
foreach(source ${OCCPLAN_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  if(name IN_LIST OCCPLAN_TORCH_FREE_TESTS)
    set(utils occplan_test_utils_core)
  else()
    set(utils occplan_test_utils)
  endif()
  target_link_libraries(${name} PRIVATE ${utils} GTest::gtest_main GTest::gmock
                        nlohmann_json::nlohmann_json occplan_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endforeach()

# Extra links a test needs beyond occplan's public interface.
if(TARGET dependencies_test)
  target_link_libraries(dependencies_test PRIVATE occplan_ompl fcl PkgConfig::IPOPT NLopt::nlopt
                        ${TORCH_LIBRARIES} protobuf::libprotobuf yaml-cpp pugixml::pugixml
                        PkgConfig::CAIRO spdlog::spdlog)
endif()
if(TARGET scenario_io_test)
  target_link_libraries(scenario_io_test PRIVATE yaml-cpp)
endif()

# A tiny project that find_package(occplan)s an installed copy and links occplan::occplan.
add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBINARY_DIR=${PROJECT_BINARY_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_consumer
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600 LABELS install)

# The LibTorch-free modules and their unit tests again under ASan + UBSan (CI's sanitizer part).
option(OCCPLAN_SANITIZED_UNIT_TESTS
       "Also build the LibTorch-free modules and their unit tests with ASan + UBSan (label asan)" OFF)
if(OCCPLAN_SANITIZED_UNIT_TESTS)
  add_subdirectory(sanitizers)
endif()

# libFuzzer targets with their bounded CTest runs.
if(OCCPLAN_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# The distributed-training test starts `occplan train` ranks as child processes.
if(TARGET train_distributed_test)
  add_dependencies(train_distributed_test occplan_cli)
endif()

# The bad-input catalogue runs the occplan binary on every row.
if(TARGET bad_input_catalogue_test)
  add_dependencies(bad_input_catalogue_test occplan_cli)
endif()
