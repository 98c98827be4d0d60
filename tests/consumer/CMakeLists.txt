# A tiny project that uses an installed semsuper through its CMake package.
cmake_minimum_required(VERSION 3.20)
project(semsuper_consumer LANGUAGES CXX)
find_package(semsuper 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE semsuper::tracker semsuper::shaders semsuper::io)
