# lib/src/<layer>/*.cpp: one folder per layer (docs/architecture.md; scripts/check-layers.py checks the order).
file(GLOB_RECURSE HOLOCL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB HOLOCL_KERNELS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/kernels/*.cl)
set(HOLOCL_EMBEDDED ${CMAKE_CURRENT_BINARY_DIR}/generated/kernel_sources.cpp)
add_custom_command(
  OUTPUT ${HOLOCL_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
  COMMAND ${CMAKE_COMMAND} "-DOUT=${HOLOCL_EMBEDDED}" "-DFILES=${HOLOCL_KERNELS}"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${HOLOCL_KERNELS} ${PROJECT_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernels"
  VERBATIM)

configure_file(include/holocl/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/holocl/version.hpp @ONLY)

find_package(JPEG REQUIRED)  # libjpeg-turbo on Debian: view images of `holocl import`

add_library(holocl SHARED ${HOLOCL_SOURCES} ${HOLOCL_EMBEDDED})
add_library(holocl::holocl ALIAS holocl)
set_target_properties(holocl PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME holocl)
target_include_directories(holocl PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(holocl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${VKFFT_INCLUDE_DIR})
# Boost.Compute and the OpenCL headers appear in the public API (Device exposes its context and queue).
target_compile_definitions(holocl PUBLIC CL_TARGET_OPENCL_VERSION=120 CL_USE_DEPRECATED_OPENCL_1_2_APIS
  BOOST_COMPUTE_HAVE_THREAD_LOCAL BOOST_COMPUTE_THREAD_SAFE)
target_compile_definitions(holocl PRIVATE VKFFT_BACKEND=3)
target_compile_features(holocl PUBLIC cxx_std_17)
target_compile_options(holocl PRIVATE -Wall -Wextra)
target_link_libraries(holocl PUBLIC OpenCL::OpenCL Boost::headers
  PRIVATE clFFT OpenEXR::OpenEXR OpenEXR::OpenEXRCore PNG::PNG JPEG::JPEG PkgConfig::FFTW3 fftw3_threads fftw3f_threads Threads::Threads)

if(HOLOCL_MPI)
  # Private: only runtime/comm.cpp includes mpi.h; the public headers do not need it.
  target_compile_definitions(holocl PRIVATE HOLOCL_MPI)
  target_link_libraries(holocl PRIVATE MPI::MPI_C)
endif()

if(HOLOCL_OPENCV)
  # Private: only calibrate/registration.cpp includes OpenCV.
  target_compile_definitions(holocl PRIVATE HOLOCL_OPENCV)
  target_include_directories(holocl SYSTEM PRIVATE ${HOLOCL_OPENCV_INCLUDE_DIR})
  target_link_libraries(holocl PRIVATE ${HOLOCL_OPENCV_IMGPROC} ${HOLOCL_OPENCV_CORE})
endif()

install(TARGETS holocl EXPORT holoclTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/holocl DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp"
        PATTERN "fftw.hpp" EXCLUDE)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated/holocl/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/holocl)
