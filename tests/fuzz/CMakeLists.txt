# libFuzzer targets. They are compiled with clang (libFuzzer + AddressSanitizer +
# UndefinedBehaviorSanitizer) beside the main build, straight from the module sources they
# exercise, and each gets a CTest entry that runs a bounded number of inputs from its seed corpus
# (tests/fuzz/corpus/<name>/) and fails on any crash, sanitizer report, leak or input slower than
# the per-input timeout.
find_program(OCCPLAN_FUZZ_CXX NAMES clang++-14 clang++)
if(NOT OCCPLAN_FUZZ_CXX)
  message(STATUS "occplan: clang++ not found (Debian package 'clang'): fuzz targets are not built")
  return()
endif()

set(OCCPLAN_FUZZ_RUNS 20000 CACHE STRING "Inputs each fuzz test in CTest runs")
set(OCCPLAN_FUZZ_SECONDS 60 CACHE STRING "Upper bound on each fuzz test's time in CTest")

# occplan_add_fuzzer(NAME MODULES <module>... [GENERATED_FROM <target>...] [LIBS <-l...>])
function(occplan_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "MODULES;GENERATED_FROM;LIBS" ${ARGN})
  set(sources "${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzz.cc")
  foreach(module ${ARG_MODULES})
    file(GLOB module_sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/src/${module}/*.cc")
    list(APPEND sources ${module_sources})
  endforeach()
  set(include_flags "-I${PROJECT_SOURCE_DIR}/include" "-I${PROJECT_SOURCE_DIR}/src")
  foreach(target ${ARG_GENERATED_FROM})
    get_target_property(target_sources ${target} SOURCES)
    foreach(source ${target_sources})
      if(source MATCHES "\\.pb\\.cc$")
        list(APPEND sources ${source})
      endif()
    endforeach()
    list(APPEND include_flags "-I${PROJECT_BINARY_DIR}/proto")
  endforeach()
  set(output "${CMAKE_CURRENT_BINARY_DIR}/${name}_fuzzer")
  add_custom_command(
    OUTPUT ${output}
    COMMAND ${OCCPLAN_FUZZ_CXX} -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined
            -fno-sanitize-recover=all -fno-omit-frame-pointer ${include_flags} ${sources}
            -o ${output} ${ARG_LIBS} -lpthread
    DEPENDS ${sources} ${ARG_GENERATED_FROM}
    COMMENT "Building libFuzzer target ${name}_fuzzer with clang (ASan + UBSan)"
    VERBATIM)
  add_custom_target(${name}_fuzzer ALL DEPENDS ${output})
  add_test(NAME fuzz_${name}
           COMMAND ${CMAKE_COMMAND} -DFUZZER=${output}
                   -DCORPUS=${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work-${name}
                   -DRUNS=${OCCPLAN_FUZZ_RUNS} -DSECONDS=${OCCPLAN_FUZZ_SECONDS}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.cmake)
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endfunction()

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/womd_fuzz.cc")
  occplan_add_fuzzer(womd MODULES scene womd GENERATED_FROM occplan_womd LIBS -lprotobuf)
endif()
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/commonroad_fuzz.cc")
  occplan_add_fuzzer(commonroad MODULES scene commonroad LIBS -lpugixml)
endif()
