cmake_minimum_required(VERSION 3.21)
# Installs the build tree into a temporary prefix, moves the prefix (an installed package must
# not depend on where it was installed), builds examples/consumer against it with
# find_package(wmloco CONFIG REQUIRED), then runs the consumer away from the source tree with no
# WMLOCO_DATA_DIR: it must load the G1 and the shipped policy from the moved prefix and walk 5 s.
file(REMOVE_RECURSE ${WORK_DIR})
set(installed ${WORK_DIR}/installed)
set(prefix ${WORK_DIR}/prefix)
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${installed}
  RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "install failed (${rc})")
endif()
file(RENAME ${installed} ${prefix})
execute_process(COMMAND ${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/build
  -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "configuring the consumer failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/build RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "building the consumer failed (${rc})")
endif()
unset(ENV{WMLOCO_DATA_DIR})
execute_process(COMMAND ${WORK_DIR}/build/wmloco_consumer WORKING_DIRECTORY ${WORK_DIR}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}${err}")
if(rc)
  message(FATAL_ERROR "the consumer exited with ${rc}")
endif()
foreach(data models/unitree_g1/g1_12dof.xml models/pretrained/g1_flat_ppo/checkpoint)
  string(FIND "${out}" "${prefix}/share/wmloco/${data}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "the consumer did not load ${data} from the moved prefix ${prefix}")
  endif()
endforeach()
