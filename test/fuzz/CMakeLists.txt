# libFuzzer harnesses for holocl's readers of untrusted input (targets.hpp). A project of its own, so that the
# normal g++ build never sees clang-only flags:
#   cmake -S test/fuzz -B build-fuzz -G Ninja -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14
# or simply scripts/fuzz.sh. The library is built again from this checkout with -fsanitize=fuzzer-no-link plus
# ASan/UBSan, so coverage and sanitizer checks reach holocl's own code; system libraries (OpenEXR, libpng, libjpeg,
# nlohmann-json is header-only and so is instrumented) run uninstrumented.
cmake_minimum_required(VERSION 3.20)
project(holocl_fuzz LANGUAGES C CXX)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz harnesses need clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++-14")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

set(HOLOCL_FUZZ_SANITIZERS "-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer")
# Instrument everything built below (the library included) for coverage and the sanitizers.
string(APPEND CMAKE_C_FLAGS " -fsanitize=fuzzer-no-link ${HOLOCL_FUZZ_SANITIZERS}")
string(APPEND CMAKE_CXX_FLAGS " -fsanitize=fuzzer-no-link ${HOLOCL_FUZZ_SANITIZERS}")
string(APPEND CMAKE_EXE_LINKER_FLAGS " ${HOLOCL_FUZZ_SANITIZERS}")
string(APPEND CMAKE_SHARED_LINKER_FLAGS " ${HOLOCL_FUZZ_SANITIZERS}")

set(HOLOCL_BUILD_TESTS OFF)
set(HOLOCL_BUILD_CLI OFF)
set(HOLOCL_BUILD_BENCH OFF)
set(HOLOCL_BUILD_PYTHON OFF)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../.. holocl EXCLUDE_FROM_ALL)

file(GLOB HOLOCL_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src IN LISTS HOLOCL_FUZZ_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE holocl::holocl)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()

# The seed generator (an ordinary program; its output is committed under corpus/).
find_package(OpenEXR 3 CONFIG REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
add_executable(make_seeds make_seeds.cpp)
target_link_libraries(make_seeds PRIVATE holocl::holocl OpenEXR::OpenEXR PNG::PNG JPEG::JPEG)
