include(Catch)
include(${PROJECT_SOURCE_DIR}/cmake/WmlocoHeaderChecks.cmake)

# Catch2's main in one TU, shared by every test executable (Catch2's slow-compile advice)
add_library(wmloco_test_main STATIC support/main.cpp)
target_link_libraries(wmloco_test_main PUBLIC Catch2::Catch2 wmloco_dev)
target_include_directories(wmloco_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# one executable per module: every tests/<module>/*_test.cpp, discovered as "<module>.<name>"
file(GLOB module_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${module_dirs})
  get_filename_component(module ${dir} NAME)
  if(NOT IS_DIRECTORY ${dir} OR module STREQUAL "support" OR module STREQUAL "project")
    continue()
  endif()
  file(GLOB sources CONFIGURE_DEPENDS ${dir}/*_test.cpp)
  if(NOT sources)
    continue()
  endif()
  set(target wmloco_tests_${module})
  add_executable(${target} ${sources})
  set_target_properties(${target} PROPERTIES UNITY_BUILD ${WMLOCO_UNITY_TESTS})
  target_link_libraries(${target} PRIVATE wmloco_test_main)
  if(EXISTS ${dir}/extra.cmake)
    include(${dir}/extra.cmake)   # module-specific links (e.g. FCL bridge, MuJoCo cross-checks)
  endif()
  catch_discover_tests(${target} TEST_PREFIX "${module}." WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    PROPERTIES LABELS "unit;${module}")
endforeach()

# data parallelism under MPI (tests/dist/): registered only when MPI is found; two ranks on
# this machine, as root too (CI), more ranks than cores allowed
if(TARGET wmloco::mpi)
  add_executable(wmloco_mpi_training dist/mpi_training.cpp)
  target_link_libraries(wmloco_mpi_training PRIVATE wmloco_dev wmloco::mpi)
  set(mpi_environment OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1)
  foreach(mode parity resume)
    add_test(NAME dist.mpi_${mode}
      COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe ${MPIEXEC_PREFLAGS}
              $<TARGET_FILE:wmloco_mpi_training> ${MPIEXEC_POSTFLAGS} ${mode})
    set_tests_properties(dist.mpi_${mode} PROPERTIES LABELS "dist" TIMEOUT 300
      ENVIRONMENT "${mpi_environment}")
  endforeach()
  if(WMLOCO_BUILD_EXAMPLES)  # the train program under mpirun: resume, bad input
    add_test(NAME dist.train_mpi
      COMMAND bash ${PROJECT_SOURCE_DIR}/tests/dist/train_mpi.sh $<TARGET_FILE:train>
              ${MPIEXEC_EXECUTABLE})
    set_tests_properties(dist.train_mpi PROPERTIES LABELS "dist" TIMEOUT 600
      ENVIRONMENT "${mpi_environment}" PASS_REGULAR_EXPRESSION "train under mpirun: all ok")
  endif()
endif()

# fuzz targets (tests/fuzz/*_fuzz.cpp): every one replays its committed corpus under CTest with
# any compiler ("fuzz.<target>.corpus"); with -DWMLOCO_FUZZ=ON (clang) each is also a libFuzzer
# binary, wmloco_fuzz_<target>, built with ASan + UBSan (scripts/fuzz.sh runs them)
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/*_fuzz.cpp)
foreach(source ${fuzz_sources})
  get_filename_component(name ${source} NAME_WE)
  string(REGEX REPLACE "_fuzz$" "" fuzz_target ${name})
  add_executable(wmloco_replay_${fuzz_target} ${source} fuzz/replay_main.cpp)
  target_link_libraries(wmloco_replay_${fuzz_target} PRIVATE wmloco_dev)
  add_test(NAME fuzz.${fuzz_target}.corpus COMMAND wmloco_replay_${fuzz_target}
           ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${fuzz_target})
  set_tests_properties(fuzz.${fuzz_target}.corpus PROPERTIES LABELS "fuzz")
  if(WMLOCO_FUZZ)
    add_executable(wmloco_fuzz_${fuzz_target} ${source})
    target_link_libraries(wmloco_fuzz_${fuzz_target} PRIVATE wmloco_dev)
    target_compile_options(wmloco_fuzz_${fuzz_target} PRIVATE
      -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
    target_link_options(wmloco_fuzz_${fuzz_target} PRIVATE -fsanitize=fuzzer,address,undefined)
  endif()
endforeach()

# project-level checks: every public header on its own, the include graph, the installed package
wmloco_add_header_checks(wmloco_header_check ${PROJECT_SOURCE_DIR}/include)
add_test(NAME project.headers_compile_alone
  COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target wmloco_header_check --parallel 2)
set_tests_properties(project.headers_compile_alone PROPERTIES LABELS "project")

add_test(NAME project.include_graph_matches_design
  COMMAND ${CMAKE_COMMAND} -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include
          -P ${CMAKE_CURRENT_SOURCE_DIR}/project/check_layering.cmake)
set_tests_properties(project.include_graph_matches_design PROPERTIES LABELS "project")
add_test(NAME project.include_graph_check_rejects_a_violation
  COMMAND ${CMAKE_COMMAND} -DINCLUDE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/project/layering_violation
          -P ${CMAKE_CURRENT_SOURCE_DIR}/project/check_layering.cmake)
set_tests_properties(project.include_graph_check_rejects_a_violation PROPERTIES LABELS "project"
  PASS_REGULAR_EXPRESSION "core/bad.hpp: includes <wmloco/nn/linear.hpp>; .core. may include only")

add_test(NAME project.installed_package_builds_consumer
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
          -DCONSUMER_DIR=${PROJECT_SOURCE_DIR}/examples/consumer
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_check
          -P ${CMAKE_CURRENT_SOURCE_DIR}/project/install_consumer.cmake)
set_tests_properties(project.installed_package_builds_consumer PROPERTIES LABELS "project")
