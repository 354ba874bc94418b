# Finds every dependency of occplan. A missing one stops configuration with the Debian package
# that provides it (scripts/install-deps.sh installs them all).

include(FindPkgConfig)

macro(occplan_missing what package)
  message(FATAL_ERROR
    "occplan: ${what} not found. Install the Debian package '${package}' "
    "(or run scripts/install-deps.sh as root).")
endmacro()

macro(occplan_find_config name package)
  find_package(${name} ${ARGN} QUIET)
  if(NOT ${name}_FOUND)
    occplan_missing("${name}" "${package}")
  endif()
endmacro()

find_package(PkgConfig QUIET)
if(NOT PkgConfig_FOUND)
  occplan_missing("pkg-config" "pkg-config")
endif()

find_package(Threads REQUIRED)

# Linear algebra.
occplan_find_config(Eigen3 libeigen3-dev 3.3 NO_MODULE)

# Files, CLI, logs.
occplan_find_config(yaml-cpp libyaml-cpp-dev)
occplan_find_config(CLI11 libcli11-dev)
occplan_find_config(nlohmann_json nlohmann-json3-dev 3.2)
occplan_find_config(fmt libfmt-dev)
occplan_find_config(spdlog libspdlog-dev)
occplan_find_config(pugixml libpugixml-dev)

# Pictures.
pkg_check_modules(CAIRO QUIET IMPORTED_TARGET cairo)
if(NOT CAIRO_FOUND)
  occplan_missing("Cairo (pkg-config cairo)" "libcairo2-dev")
endif()
find_package(GIF QUIET)
if(NOT GIF_FOUND)
  occplan_missing("giflib" "libgif-dev")
endif()

# Planning, collision, optimisation.
find_package(Boost 1.74 QUIET COMPONENTS serialization filesystem system)
if(NOT Boost_FOUND)
  occplan_missing("Boost serialization/filesystem/system (needed by OMPL)"
                  "libboost-serialization-dev libboost-filesystem-dev libboost-system-dev")
endif()
find_package(ompl QUIET)
if(NOT OMPL_FOUND)
  occplan_missing("OMPL" "libompl-dev")
endif()
if(NOT TARGET occplan_ompl)
  add_library(occplan_ompl INTERFACE IMPORTED)
  target_include_directories(occplan_ompl INTERFACE ${OMPL_INCLUDE_DIRS})
  target_link_libraries(occplan_ompl INTERFACE ${OMPL_LIBRARIES} Boost::serialization
                        Boost::filesystem Boost::system)
endif()
occplan_find_config(fcl libfcl-dev)
pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
if(NOT IPOPT_FOUND)
  occplan_missing("Ipopt (pkg-config ipopt)" "coinor-libipopt-dev")
endif()
occplan_find_config(NLopt libnlopt-cxx-dev)

# Neural network. Any LibTorch works through -DTorch_DIR=...; Debian's is found by default.
find_package(Torch QUIET)
if(NOT Torch_FOUND)
  occplan_missing("LibTorch (find_package(Torch); or set Torch_DIR to another LibTorch)"
                  "libtorch-dev libopenblas0-pthread")
endif()
# Data-parallel training compiles against LibTorch's c10d ProcessGroupGloo, whose header includes
# Gloo's (a LibTorch from elsewhere may carry its own copy among its include directories).
find_path(OCCPLAN_GLOO_INCLUDE_DIR gloo/config.h HINTS ${TORCH_INCLUDE_DIRS})
if(NOT OCCPLAN_GLOO_INCLUDE_DIR)
  occplan_missing("Gloo's headers (gloo/config.h, for LibTorch's ProcessGroupGloo)" "libgloo-dev")
endif()
# Debian's LibTorch uses whatever libblas.so.3 the system selects: require OpenBLAS so that it
# is not the 3-8x slower reference BLAS.
if(EXISTS "/etc/debian_version" AND NOT OCCPLAN_ALLOW_REFERENCE_BLAS)
  find_file(OCCPLAN_OPENBLAS_LIB NAMES libopenblas.so.0
            PATHS /usr/lib/x86_64-linux-gnu/openblas-pthread /usr/lib/aarch64-linux-gnu/openblas-pthread
            NO_DEFAULT_PATH)
  if(NOT OCCPLAN_OPENBLAS_LIB)
    occplan_missing("OpenBLAS (LibTorch would run on the reference BLAS; "
                    "-DOCCPLAN_ALLOW_REFERENCE_BLAS=ON overrides)" "libopenblas0-pthread")
  endif()
endif()

# Real data.
find_package(Protobuf QUIET)
if(NOT Protobuf_FOUND OR NOT Protobuf_PROTOC_EXECUTABLE)
  occplan_missing("protobuf and protoc" "libprotobuf-dev protobuf-compiler")
endif()

# Checkpoint archives are checked (CRC-32, deflated records) before LibTorch reads them.
find_package(ZLIB QUIET)
if(NOT ZLIB_FOUND)
  occplan_missing("zlib" "zlib1g-dev")
endif()

# Tests and benchmarks.
if(OCCPLAN_BUILD_TESTS)
  occplan_find_config(GTest "libgtest-dev libgmock-dev")
endif()
if(OCCPLAN_BUILD_BENCHMARKS)
  occplan_find_config(benchmark libbenchmark-dev)
endif()

message(STATUS "occplan: Eigen ${Eigen3_VERSION}, OMPL ${OMPL_VERSION}, FCL ${fcl_VERSION}, "
               "Ipopt ${IPOPT_VERSION}, NLopt ${NLopt_VERSION}, Torch ${Torch_VERSION}, "
               "protobuf ${Protobuf_VERSION}, yaml-cpp ${yaml-cpp_VERSION}, Cairo ${CAIRO_VERSION}")
