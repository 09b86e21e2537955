# the [mujoco] tests run the Gymnasium v4 tasks of examples/gym/mujoco_tasks.hpp when MuJoCo is found
if(TARGET mujoco::mujoco)
  target_link_libraries(${target} PRIVATE mujoco::mujoco)
  target_compile_definitions(${target} PRIVATE WMLOCO_HAVE_MUJOCO=1)
endif()
