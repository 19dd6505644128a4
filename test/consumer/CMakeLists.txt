# A project outside holocl's tree that uses only the installed package.
cmake_minimum_required(VERSION 3.20)
project(holocl_consumer LANGUAGES CXX)
find_package(holocl 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE holocl::holocl)
