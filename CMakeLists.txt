cmake_minimum_required(VERSION 3.20)
project(semsuper VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Semantic-SuPer: semantic-aware tracking of deforming surgical scenes on Vulkan compute")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SEMSUPER_BUILD_TESTS "Build the Catch2 test suite" ON)
option(SEMSUPER_WERROR "Treat compiler warnings as errors" OFF)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include(SemsuperShaders)

find_package(Vulkan REQUIRED)
find_package(glm REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
include(SemsuperOpenImageIO)
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d video videoio)
# File formats and the command line: JSON (header-only), YAML, CLI11 (header-only).
find_package(nlohmann_json 3.10 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 2.1 REQUIRED)

# Warnings for our own targets only.
add_library(semsuper_warnings INTERFACE)
target_compile_options(semsuper_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion
                       -Wno-missing-field-initializers $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict> $<$<BOOL:${SEMSUPER_WERROR}>:-Werror>)
install(TARGETS semsuper_warnings EXPORT semsuperTargets)

# Dependencies run one way: tools -> tracker, io -> engine. Each folder is its own target and
# links only what it may use, so a wrong-way include fails to compile.
add_subdirectory(shaders)
add_subdirectory(engine)
add_subdirectory(io)
add_subdirectory(tracker)
add_subdirectory(tools)

if(SEMSUPER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Exported CMake package: find_package(semsuper) gives semsuper::engine, ::shaders, ::io, ::tracker.
set(SEMSUPER_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/semsuper")
install(EXPORT semsuperTargets NAMESPACE semsuper:: DESTINATION "${SEMSUPER_CMAKE_DIR}")
configure_package_config_file(cmake/semsuperConfig.cmake.in
                              "${CMAKE_CURRENT_BINARY_DIR}/semsuperConfig.cmake"
                              INSTALL_DESTINATION "${SEMSUPER_CMAKE_DIR}")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/semsuperConfigVersion.cmake"
                                 COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/semsuperConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/semsuperConfigVersion.cmake"
              cmake/SemsuperOpenImageIO.cmake
        DESTINATION "${SEMSUPER_CMAKE_DIR}")
