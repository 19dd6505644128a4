# Every bench/src/*.cpp is one program bench_<name>; bench/run builds and runs them all (contract: bench/README.md).
file(GLOB HOLOCL_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
foreach(src IN LISTS HOLOCL_BENCH_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(bench_${name} ${src})
  target_link_libraries(bench_${name} PRIVATE holocl::holocl PkgConfig::FFTW3 fftw3_threads fftw3f_threads
                        Threads::Threads)
  # bindings/cli/options.hpp: the command line's option grammar, which the bench programs share.
  target_include_directories(bench_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/bindings/cli)
  # Default results folder: bench/results/<device slug> in the source tree, wherever the program is started from.
  target_compile_definitions(bench_${name} PRIVATE HOLOCL_BENCH_RESULTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/results")
  target_compile_options(bench_${name} PRIVATE -Wall -Wextra)
endforeach()
