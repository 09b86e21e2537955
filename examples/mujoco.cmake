# The programs that run on MuJoCo link it when it is found: bind_mujoco, train, evaluate and
# rollout_view with --backend mujoco, and gym_train's MuJoCo v4 tasks (without MuJoCo,
# bind_mujoco builds as a stub that prints a skip note and --backend mujoco is an error that says
# so). Included by examples/CMakeLists.txt.
if(TARGET mujoco::mujoco)
  foreach(program bind_mujoco train evaluate gym_train rollout_view)
    if(TARGET ${program})
      target_link_libraries(${program} PRIVATE mujoco::mujoco)
      target_compile_definitions(${program} PRIVATE WMLOCO_HAVE_MUJOCO=1)
    endif()
  endforeach()
  foreach(program train evaluate)
    if(TARGET ${program})
      wmloco_add_smoke_test(${program}.mujoco ${program} --backend mujoco)
    endif()
  endforeach()
  wmloco_add_smoke_test(gym_train.mujoco gym_train --task Hopper-v4)
endif()
