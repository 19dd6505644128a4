cmake_minimum_required(VERSION 3.20)
project(holocl VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Portable OpenCL kernels for stochastic light field holography")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HOLOCL_BUILD_TESTS "Build the Boost.Test suites" ON)
option(HOLOCL_BUILD_CLI "Build the holocl command-line tool" ON)
option(HOLOCL_BUILD_BENCH "Build the benchmark programs" ON)
option(HOLOCL_BUILD_PYTHON "Build the Python extension (bindings/python; pyproject.toml turns it on)" OFF)

include(GNUInstallDirs)

# OpenCL 1.2 is the portability floor: the kernels must run unchanged on PoCL and on GPU drivers.
find_package(OpenCL REQUIRED)
find_package(clFFT 2 CONFIG REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(OpenEXR 3 CONFIG REQUIRED)
find_package(PNG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3 fftw3f)
find_path(VKFFT_INCLUDE_DIR vkFFT.h REQUIRED)
find_package(Threads REQUIRED)
# MPI (docs/scaling.md): on by default where CMake's FindMPI finds it; without it Comm is one rank.
find_package(MPI COMPONENTS C QUIET)
option(HOLOCL_MPI "Build with MPI (Open MPI): optimizations across ranks under mpirun" ${MPI_C_FOUND})
if(HOLOCL_MPI AND NOT MPI_C_FOUND)
  message(FATAL_ERROR "HOLOCL_MPI is ON but no MPI was found: install libopenmpi-dev openmpi-bin or pass -DHOLOCL_MPI=OFF")
endif()
message(STATUS "holocl: HOLOCL_MPI=${HOLOCL_MPI}")
# OpenCV (docs/calibration.md, "Registration"): only its core and imgproc, found by name, since Debian's component
# packages (libopencv-imgproc-dev) ship no CMake config. Without it `calibrate --register` says it is unavailable.
find_path(HOLOCL_OPENCV_INCLUDE_DIR opencv2/imgproc.hpp PATH_SUFFIXES opencv4)
find_library(HOLOCL_OPENCV_CORE opencv_core)
find_library(HOLOCL_OPENCV_IMGPROC opencv_imgproc)
set(HOLOCL_OPENCV_FOUND OFF)
if(HOLOCL_OPENCV_INCLUDE_DIR AND HOLOCL_OPENCV_CORE AND HOLOCL_OPENCV_IMGPROC)
  set(HOLOCL_OPENCV_FOUND ON)
endif()
option(HOLOCL_OPENCV "Build with OpenCV: registration of camera captures onto the model grid" ${HOLOCL_OPENCV_FOUND})
if(HOLOCL_OPENCV AND NOT HOLOCL_OPENCV_FOUND)
  message(FATAL_ERROR "HOLOCL_OPENCV is ON but OpenCV's core and imgproc were not found: install libopencv-imgproc-dev or pass -DHOLOCL_OPENCV=OFF")
endif()
message(STATUS "holocl: HOLOCL_OPENCV=${HOLOCL_OPENCV}")

add_subdirectory(lib)
if(HOLOCL_BUILD_CLI)
  add_subdirectory(bindings/cli)
endif()
if(HOLOCL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(HOLOCL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
if(HOLOCL_BUILD_PYTHON)
  add_subdirectory(bindings/python)
endif()
option(HOLOCL_BUILD_EXAMPLES "Build examples/ (the tests run them)" ON)
if(HOLOCL_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

# --- package export: find_package(holocl CONFIG) + holocl::holocl -------------------------------
include(CMakePackageConfigHelpers)
set(HOLOCL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/holocl)
install(EXPORT holoclTargets NAMESPACE holocl:: DESTINATION ${HOLOCL_CMAKE_DIR})
configure_package_config_file(cmake/holoclConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/holoclConfig.cmake INSTALL_DESTINATION ${HOLOCL_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/holoclConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/holoclConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/holoclConfigVersion.cmake
  DESTINATION ${HOLOCL_CMAKE_DIR})
