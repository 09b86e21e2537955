# the [mujoco] tests run the task on the MuJoCo binding of examples/mujoco when MuJoCo is found
if(TARGET mujoco::mujoco)
  target_link_libraries(${target} PRIVATE mujoco::mujoco)
  target_compile_definitions(${target} PRIVATE WMLOCO_HAVE_MUJOCO=1)
endif()
