# the MJCF export is cross-checked against MuJoCo's own ray cast when MuJoCo is installed
if(TARGET mujoco::mujoco)
  target_link_libraries(${target} PRIVATE mujoco::mujoco)
  target_compile_definitions(${target} PRIVATE WMLOCO_HAVE_MUJOCO=1)
endif()
