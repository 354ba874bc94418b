# The LibTorch-free modules and their unit tests a second time, with AddressSanitizer +
# UndefinedBehaviorSanitizer (gcc, -O1 -g), inside an ordinary (Release) build: what CI runs
# under the sanitizers (docs/reliability.md, Sanitizers). The whole suite under the sanitizers is
# the `asan` preset (CMakePresets.json), which instruments every target instead.
#
# The modules are compiled from their sources into one static library, so nothing here links
# the uninstrumented copies of the main build, and none of these tests loads LibTorch.
#
# The default is what CI can afford (docs/reliability.md, Sanitizers): the geometry, ray casting
# and assignment code. Every LibTorch-free module and its tests (a longer build):
#   -DOCCPLAN_SANITIZED_MODULES="scene;scenario;perception;matching;render;womd;commonroad;collision"
#   -DOCCPLAN_SANITIZED_TESTS="scene;matching;perception;collision;render;generator;scenario_io;scenario_compile;scenario_files;scenario_render;womd;commonroad"
set(OCCPLAN_SANITIZED_MODULES "scene;perception;matching" CACHE STRING
    "LibTorch-free modules (src/NAME) compiled into the sanitized unit tests")
set(OCCPLAN_SANITIZED_TESTS "scene;matching;perception" CACHE STRING
    "Unit tests (tests/NAME_test.cc) built and run under the sanitizers (label asan)")
set(OCCPLAN_SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -O1 -g)
set(OCCPLAN_SANITIZE_LINK_FLAGS -fsanitize=address,undefined)

set(sources "")
foreach(module ${OCCPLAN_SANITIZED_MODULES})
  file(GLOB module_sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/src/${module}/*.cc")
  list(APPEND sources ${module_sources})
endforeach()
# The WOMD module's protoc output, generated for occplan_womd; compiled here again, without
# warnings as in the main build (it is protoc's code, not occplan's).
if("womd" IN_LIST OCCPLAN_SANITIZED_MODULES)
  get_target_property(womd_sources occplan_womd SOURCES)
  foreach(source ${womd_sources})
    if(source MATCHES "\\.pb\\.cc$")
      list(APPEND sources ${source})
      set_source_files_properties(${source} PROPERTIES GENERATED ON COMPILE_OPTIONS "-w")
    endif()
  endforeach()
endif()

add_library(occplan_sanitized_core STATIC ${sources})
if("womd" IN_LIST OCCPLAN_SANITIZED_MODULES)
  add_dependencies(occplan_sanitized_core occplan_womd)  # the generated *.pb.cc and *.pb.h
endif()
target_compile_options(occplan_sanitized_core PUBLIC ${OCCPLAN_SANITIZE_FLAGS})
target_link_options(occplan_sanitized_core PUBLIC ${OCCPLAN_SANITIZE_LINK_FLAGS})
target_include_directories(occplan_sanitized_core PUBLIC "${PROJECT_SOURCE_DIR}/include"
                           PRIVATE "${PROJECT_BINARY_DIR}/proto")
target_link_libraries(occplan_sanitized_core
                      PUBLIC yaml-cpp protobuf::libprotobuf pugixml::pugixml fcl PkgConfig::CAIRO
                      PRIVATE occplan_warnings)

# test_utils.cc without its LibTorch half (test_utils_model.cc).
add_library(occplan_sanitized_test_utils STATIC "${PROJECT_SOURCE_DIR}/tests/test_utils.cc")
target_link_libraries(occplan_sanitized_test_utils PUBLIC occplan_sanitized_core GTest::gtest
                      PRIVATE occplan_warnings)
target_compile_definitions(occplan_sanitized_test_utils PUBLIC
    OCCPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    OCCPLAN_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    OCCPLAN_CLI="$<TARGET_FILE:occplan_cli>")

foreach(name ${OCCPLAN_SANITIZED_TESTS})
  set(target sanitized_${name}_test)
  # default_options.cc: the asan preset's runtime options and suppression files, built in.
  add_executable(${target} "${PROJECT_SOURCE_DIR}/tests/${name}_test.cc" default_options.cc)
  target_link_libraries(${target} PRIVATE occplan_sanitized_test_utils GTest::gtest_main
                        GTest::gmock nlohmann_json::nlohmann_json occplan_warnings)
  target_compile_definitions(${target} PRIVATE
      OCCPLAN_LSAN_SUPPRESSIONS="${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp"
      OCCPLAN_UBSAN_SUPPRESSIONS="${CMAKE_CURRENT_SOURCE_DIR}/ubsan.supp")
  gtest_discover_tests(${target} TEST_PREFIX "asan:" DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 300 LABELS asan)
endforeach()
