cmake_minimum_required(VERSION 3.21)
project(wmloco VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "WM-LOCO: a recurrent world model trained jointly with PPO for humanoid locomotion")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(WMLOCO_BUILD_TESTS "Build the Catch2 test suite" ${PROJECT_IS_TOP_LEVEL})
option(WMLOCO_BUILD_EXAMPLES "Build the example programs" ${PROJECT_IS_TOP_LEVEL})
option(WMLOCO_BUILD_BENCHMARKS "Build the microbenchmarks (never run by ctest)" OFF)
# a module's test files share most of their template instantiations: compiled as one unity
# translation unit per module (up to 8 files) they take a third of the CPU; OFF recompiles
# only the edited file
option(WMLOCO_UNITY_TESTS "Compile each module's test files as one translation unit" ON)
set(WMLOCO_SANITIZE OFF CACHE STRING
  "Sanitizer of our tests and examples: OFF, address (ASan + UBSan; ON means the same) or thread")
set_property(CACHE WMLOCO_SANITIZE PROPERTY STRINGS OFF address thread)
option(WMLOCO_NATIVE "Compile benchmarks and example programs with -march=native" ON)
option(WMLOCO_WERROR "Treat warnings as errors in our own targets" OFF)
option(WMLOCO_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; ASan + UBSan)" OFF)

# dependencies of the headers: found here at the top level, since imported targets are
# directory-scoped (a find_package inside tests/ would not reach benchmarks/)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fcl REQUIRED)
find_package(ccd REQUIRED)
find_package(Threads REQUIRED)
# OpenMP lets Eigen run its GEMMs on several threads (training's 2-thread configuration); it is
# a flag of our own targets and a consumer's choice, not something the headers need
find_package(OpenMP COMPONENTS CXX)

add_library(wmloco INTERFACE)
add_library(wmloco::wmloco ALIAS wmloco)
target_include_directories(wmloco INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(wmloco INTERFACE cxx_std_20)
target_link_libraries(wmloco INTERFACE Eigen3::Eigen fcl ccd Threads::Threads)
# where core::data_file finds models/ (the G1, the Gymnasium tasks, the shipped policies): this
# source tree, or the installed share/wmloco, relative to the prefix so that it can be moved
set(WMLOCO_DATA_DESTINATION ${CMAKE_INSTALL_DATADIR}/wmloco)
target_compile_definitions(wmloco INTERFACE
  $<BUILD_INTERFACE:WMLOCO_DATA_DIR="${PROJECT_SOURCE_DIR}">
  $<INSTALL_INTERFACE:WMLOCO_DATA_DIR="$<INSTALL_PREFIX>/${WMLOCO_DATA_DESTINATION}">)

# MPI data parallelism (include/wmloco/dist/): an optional part of its own, never required by
# wmloco::wmloco; without MPI everything else builds and its tests are not registered
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  add_library(wmloco_mpi INTERFACE)
  add_library(wmloco::mpi ALIAS wmloco_mpi)
  target_link_libraries(wmloco_mpi INTERFACE wmloco MPI::MPI_CXX)
  # the C API only: OpenMPI's and MPICH's deprecated C++ bindings cost compile time and warnings
  target_compile_definitions(wmloco_mpi INTERFACE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
endif()

# the flags of our own targets (tests, examples, benchmarks); never exported
add_library(wmloco_dev INTERFACE)
target_link_libraries(wmloco_dev INTERFACE wmloco)
target_compile_options(wmloco_dev INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${WMLOCO_WERROR}>:-Werror>)
if(OpenMP_CXX_FOUND)
  target_link_libraries(wmloco_dev INTERFACE OpenMP::OpenMP_CXX)
endif()
target_compile_definitions(wmloco_dev INTERFACE WMLOCO_ENABLE_CHECKS=1
  WMLOCO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(WMLOCO_SANITIZE STREQUAL "thread")
  target_compile_options(wmloco_dev INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(wmloco_dev INTERFACE -fsanitize=thread)
elseif(WMLOCO_SANITIZE STREQUAL "address" OR WMLOCO_SANITIZE STREQUAL "ON")
  target_compile_options(wmloco_dev INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(wmloco_dev INTERFACE -fsanitize=address,undefined)
elseif(WMLOCO_SANITIZE)
  message(FATAL_ERROR
    "WMLOCO_SANITIZE must be OFF, address (or ON) or thread, got '${WMLOCO_SANITIZE}'")
endif()

if(WMLOCO_BUILD_TESTS OR WMLOCO_BUILD_BENCHMARKS)
  find_package(Catch2 2.13 REQUIRED)
endif()

# optional peers: examples, benchmarks and reference tools only; skipped cleanly when absent
if(WMLOCO_BUILD_EXAMPLES OR WMLOCO_BUILD_BENCHMARKS OR WMLOCO_BUILD_TESTS)
  find_package(mujoco CONFIG QUIET)
  # Debian's mujoco config lists /usr/include/libqhull_r (package libqhull-dev) without
  # depending on it, and CMake refuses a missing include dir; MuJoCo's headers do not need it
  if(TARGET mujoco::mujoco)
    get_target_property(mujoco_includes mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
    set(existing "")
    foreach(dir ${mujoco_includes})
      if(EXISTS ${dir})
        list(APPEND existing ${dir})
      endif()
    endforeach()
    set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${existing}")
  endif()
endif()
if(WMLOCO_BUILD_BENCHMARKS)
  find_package(Torch CONFIG QUIET)
  find_package(embree 3 CONFIG QUIET)
endif()

include(CTest)
if(BUILD_TESTING AND WMLOCO_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(WMLOCO_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(WMLOCO_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# installation: headers, the exported INTERFACE target, a config that finds our dependencies
install(DIRECTORY include/wmloco DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS wmloco EXPORT wmlocoTargets)
set(WMLOCO_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/wmloco)
install(EXPORT wmlocoTargets NAMESPACE wmloco:: DESTINATION ${WMLOCO_CMAKE_DIR})
configure_package_config_file(cmake/wmlocoConfig.cmake.in
  ${PROJECT_BINARY_DIR}/wmlocoConfig.cmake INSTALL_DESTINATION ${WMLOCO_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/wmlocoConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/wmlocoConfig.cmake ${PROJECT_BINARY_DIR}/wmlocoConfigVersion.cmake
  DESTINATION ${WMLOCO_CMAKE_DIR})
install(FILES LICENSE README.md DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/wmloco)
# the data the headers load, each folder with its licence; the shipped policies are ours (LICENSE)
install(DIRECTORY models/unitree_g1 models/gymnasium models/pretrained
  DESTINATION ${WMLOCO_DATA_DESTINATION}/models)
install(FILES LICENSE DESTINATION ${WMLOCO_DATA_DESTINATION}/models/pretrained)
