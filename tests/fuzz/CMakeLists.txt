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

# LibTorch for the targets that need it (TORCH below): Debian's libtorch is built with gcc and
# is not instrumented, which is fine: the sanitizers check occplan's code and what it hands over.
# Its compile flags (the libstdc++ ABI), include directories (less the compiler's own, which
# -isystem would reorder) and libraries, as the main build uses them.
set(OCCPLAN_FUZZ_TORCH_FLAGS ${TORCH_CXX_FLAGS})
foreach(dir ${TORCH_INCLUDE_DIRS})
  if(NOT dir IN_LIST CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES)
    list(APPEND OCCPLAN_FUZZ_TORCH_FLAGS "-isystem" "${dir}")
  endif()
endforeach()
set(OCCPLAN_FUZZ_TORCH_LIBS "")
if(TORCH_LIBRARY)
  get_filename_component(torch_lib_dir "${TORCH_LIBRARY}" DIRECTORY)
  if(NOT torch_lib_dir IN_LIST CMAKE_CXX_IMPLICIT_LINK_DIRECTORIES)
    list(APPEND OCCPLAN_FUZZ_TORCH_LIBS "-L${torch_lib_dir}" "-Wl,-rpath,${torch_lib_dir}")
  endif()
  list(APPEND OCCPLAN_FUZZ_TORCH_LIBS "-Wl,--no-as-needed" -ltorch -ltorch_cpu -lc10
       "-Wl,--as-needed")
endif()

# occplan_add_fuzzer(NAME [MODULES <module>...] [SOURCES <src/...cc>...] [TORCH]
#                    [GENERATED_FROM <target>...] [LIBS <-l...>])
# MODULES takes every source of src/<module>/, SOURCES single files (relative to the project).
function(occplan_add_fuzzer name)
  # INPUT_TIMEOUT: libFuzzer's -timeout in CTest [s], 1 unless given (see the checkpoint target).
  cmake_parse_arguments(ARG "TORCH" "INPUT_TIMEOUT" "MODULES;SOURCES;GENERATED_FROM;LIBS" ${ARGN})
  if(NOT ARG_INPUT_TIMEOUT)
    set(ARG_INPUT_TIMEOUT 1)
  endif()
  set(sources "${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzz.cc")
  foreach(module ${ARG_MODULES})
    file(GLOB module_sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/src/${module}/*.cc")
    list(APPEND sources ${module_sources})
  endforeach()
  foreach(source ${ARG_SOURCES})
    list(APPEND sources "${PROJECT_SOURCE_DIR}/${source}")
  endforeach()
  set(include_flags "-I${PROJECT_SOURCE_DIR}/include" "-I${PROJECT_SOURCE_DIR}/src")
  set(libs ${ARG_LIBS})
  if(ARG_TORCH)
    list(APPEND include_flags ${OCCPLAN_FUZZ_TORCH_FLAGS})
    list(APPEND libs ${OCCPLAN_FUZZ_TORCH_LIBS})
  endif()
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
            -o ${output} ${libs} -lpthread
    DEPENDS ${sources} ${ARG_GENERATED_FROM}
    COMMENT "Building libFuzzer target ${name}_fuzzer with clang (ASan + UBSan)"
    VERBATIM)
  add_custom_target(${name}_fuzzer ALL DEPENDS ${output})
  add_test(NAME fuzz_${name}
           COMMAND ${CMAKE_COMMAND} -DFUZZER=${output}
                   -DCORPUS=${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work-${name}
                   -DRUNS=${OCCPLAN_FUZZ_RUNS} -DSECONDS=${OCCPLAN_FUZZ_SECONDS}
                   -DINPUT_TIMEOUT=${ARG_INPUT_TIMEOUT}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.cmake)
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endfunction()

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/womd_fuzz.cc")
  occplan_add_fuzzer(womd MODULES scene womd GENERATED_FROM occplan_womd LIBS -lprotobuf)
endif()
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/commonroad_fuzz.cc")
  occplan_add_fuzzer(commonroad MODULES scene commonroad LIBS -lpugixml)
endif()
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/scenario_fuzz.cc")
  occplan_add_fuzzer(scenario MODULES scene scenario LIBS -lyaml-cpp)
endif()
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/hypotheses_fuzz.cc")
  # hypotheses.cc needs LibTorch's headers only (model::kFutureSteps); the libraries are linked
  # for any inline code they pull in.
  occplan_add_fuzzer(hypotheses MODULES scene perception
                     SOURCES src/predict/hypotheses.cc src/predict/prediction.cc TORCH
                     LIBS -lyaml-cpp)
endif()
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/checkpoint_fuzz.cc")
  # Opening the 125 KB with-optimiser seed takes LibTorch about 0.4 s under ASan on an idle
  # core, and over 1 s on a loaded 2-core CI machine running two tests at once: CTest's run
  # (replay and crash check) allows 10 s per input so that it does not fail for the machine's
  # load. The offline campaigns (scripts/fuzz-offline.sh) keep the 1 s hang limit.
  occplan_add_fuzzer(checkpoint INPUT_TIMEOUT 10 MODULES scene perception model
                     SOURCES src/train/checkpoint.cc src/train/archive_framing.cc TORCH
                     LIBS -lyaml-cpp -lz)
endif()
