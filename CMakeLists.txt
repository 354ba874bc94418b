cmake_minimum_required(VERSION 3.20)
project(occplan VERSION 0.1.0 LANGUAGES CXX C
        DESCRIPTION "Occlusion-aware motion planning with non-redundant hidden-agent prediction")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(OCCPLAN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(OCCPLAN_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(OCCPLAN_BUILD_FUZZERS "Build the clang libFuzzer targets (tests/fuzz/) when clang is found" ON)
option(OCCPLAN_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(BUILD_SHARED_LIBS "Build occplan's libraries as shared libraries" ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(OccplanDependencies)

# Installed binaries find the installed libraries.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)

# Warnings for occplan's own targets only.
add_library(occplan_warnings INTERFACE)
target_compile_options(occplan_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local
                       $<$<BOOL:${OCCPLAN_WARNINGS_AS_ERRORS}>:-Werror>)

# occplan_add_module(NAME DEPENDS <targets> [PRIVATE_DEPENDS <targets>] [DIRS <src dirs>])
# One library per module: src/<name>/*.cc with headers in include/occplan/<name>/.
set(OCCPLAN_MODULES "")
function(occplan_add_module name)
  cmake_parse_arguments(ARG "" "" "DEPENDS;PRIVATE_DEPENDS;DIRS" ${ARGN})
  if(NOT ARG_DIRS)
    set(ARG_DIRS "src/${name}")
  endif()
  set(sources "")
  foreach(dir ${ARG_DIRS})
    file(GLOB dir_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cc")
    list(APPEND sources ${dir_sources})
  endforeach()
  add_library(occplan_${name} ${sources})
  add_library(occplan::${name} ALIAS occplan_${name})
  set_target_properties(occplan_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME occplan_${name}
                        POSITION_INDEPENDENT_CODE ON)
  target_include_directories(occplan_${name} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(occplan_${name} PUBLIC ${ARG_DEPENDS}
                        PRIVATE ${ARG_PRIVATE_DEPENDS} $<BUILD_INTERFACE:occplan_warnings>)
  set(OCCPLAN_MODULES ${OCCPLAN_MODULES} occplan_${name} PARENT_SCOPE)
endfunction()

# Modules, in the direction of the data flow (no module reaches back).
occplan_add_module(scene)
occplan_add_module(scenario DEPENDS occplan_scene PRIVATE_DEPENDS yaml-cpp)
occplan_add_module(perception DEPENDS occplan_scene PRIVATE_DEPENDS yaml-cpp)
# Assignment problems (Hungarian matching for training and evaluation).
occplan_add_module(matching)
occplan_add_module(render DEPENDS occplan_scene occplan_perception PRIVATE_DEPENDS PkgConfig::CAIRO)
# Real-data scene sources.
occplan_add_module(womd DEPENDS occplan_scene PRIVATE_DEPENDS protobuf::libprotobuf)
file(GLOB OCCPLAN_WOMD_PROTOS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/proto/*.proto")
if(OCCPLAN_WOMD_PROTOS)
  # Generated code stays private to the module: public headers never include it. APPEND_PATH
  # makes protoc see proto/ as the import root, so the files land directly in build/proto/
  # (which protoc does not create itself).
  file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/proto")
  protobuf_generate(TARGET occplan_womd LANGUAGE cpp PROTOS ${OCCPLAN_WOMD_PROTOS} APPEND_PATH
                    IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}/proto"
                    PROTOC_OUT_DIR "${CMAKE_CURRENT_BINARY_DIR}/proto"
                    OUT_VAR OCCPLAN_WOMD_GENERATED)
  target_include_directories(occplan_womd PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/proto")
  # protoc's output is not ours to keep warning-free across protobuf versions: silence warnings
  # in the generated *.pb.cc only (occplan's own sources keep every warning).
  foreach(generated ${OCCPLAN_WOMD_GENERATED})
    if(generated MATCHES "\\.pb\\.cc$")
      set_source_files_properties(${generated} PROPERTIES COMPILE_OPTIONS "-w")
    endif()
  endforeach()
endif()
occplan_add_module(commonroad DEPENDS occplan_scene PRIVATE_DEPENDS pugixml::pugixml)
# Learned predictors (LibTorch) and their trainer.
occplan_add_module(model DEPENDS occplan_scene occplan_perception ${TORCH_LIBRARIES}
                   PRIVATE_DEPENDS yaml-cpp)
occplan_add_module(train DEPENDS occplan_model occplan_matching occplan_scenario occplan_womd
                   PRIVATE_DEPENDS yaml-cpp ZLIB::ZLIB)
# Data-parallel training (src/train/distributed.cc) uses LibTorch's c10d ProcessGroupGloo, whose
# header is compiled only with USE_C10D_GLOO and needs Gloo's headers (libgloo-dev). Private:
# occplan's public headers never include c10d, so nothing else (an installed occplan's users
# included) needs the definition; the symbols are in LibTorch's own libtorch_cpu.
target_compile_definitions(occplan_train PRIVATE USE_C10D_GLOO)
target_include_directories(occplan_train PRIVATE ${OCCPLAN_GLOO_INCLUDE_DIR})
# The paper's metrics, and the evaluator that runs trained models over test samples.
occplan_add_module(eval DEPENDS occplan_scene occplan_matching occplan_train
                   PRIVATE_DEPENDS nlohmann_json::nlohmann_json)
occplan_add_module(collision DEPENDS occplan_scene PRIVATE_DEPENDS fcl)
# The Predictor seam and the learned predictors behind it.
occplan_add_module(predict DEPENDS occplan_model occplan_train
                   PRIVATE_DEPENDS nlohmann_json::nlohmann_json)
# The planning stack: hypotheses → collision world → OMPL sampler → Ipopt / NLopt refinement.
occplan_add_module(planners DEPENDS occplan_scene occplan_perception occplan_collision
                   occplan_predict PRIVATE_DEPENDS occplan_ompl PkgConfig::IPOPT NLopt::nlopt
                   nlohmann_json::nlohmann_json yaml-cpp)
# The closed loop: execute, re-observe, re-plan against replaying true agents.
occplan_add_module(sim DEPENDS occplan_planners PRIVATE_DEPENDS nlohmann_json::nlohmann_json)

# The umbrella target users link: occplan::occplan.
add_library(occplan INTERFACE)
add_library(occplan::occplan ALIAS occplan)
target_link_libraries(occplan INTERFACE ${OCCPLAN_MODULES})

# The command-line tool.
file(GLOB OCCPLAN_APP_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cc")
add_executable(occplan_cli ${OCCPLAN_APP_SOURCES})
set_target_properties(occplan_cli PROPERTIES OUTPUT_NAME occplan)
target_link_libraries(occplan_cli PRIVATE occplan CLI11::CLI11 nlohmann_json::nlohmann_json
                      fmt::fmt occplan_warnings)

# The example program: a readable tutorial of the one-call planning API, run by CTest.
add_executable(plan_around_occlusion examples/plan_around_occlusion.cc)
target_link_libraries(plan_around_occlusion PRIVATE occplan::occplan occplan_warnings)
if(OCCPLAN_BUILD_TESTS)
  enable_testing()
  add_test(NAME example_plan_around_occlusion COMMAND plan_around_occlusion)
  set_tests_properties(example_plan_around_occlusion PROPERTIES TIMEOUT 300 LABELS example)
endif()

if(OCCPLAN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(OCCPLAN_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
# Operational tools (fault injection).
add_subdirectory(tools)

# Installation and the exported CMake package (find_package(occplan) → occplan::occplan).
include(CMakePackageConfigHelpers)
install(TARGETS ${OCCPLAN_MODULES} occplan EXPORT occplanTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS occplan_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/occplan DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/occplan/scenarios)
install(EXPORT occplanTargets NAMESPACE occplan:: FILE occplanTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/occplan)
configure_package_config_file(cmake/occplanConfig.cmake.in
        "${CMAKE_CURRENT_BINARY_DIR}/occplanConfig.cmake"
        INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/occplan)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/occplanConfigVersion.cmake"
        COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/occplanConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/occplanConfigVersion.cmake"
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/occplan)
