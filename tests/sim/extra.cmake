# the G1 files live in the repository; tests read them through this absolute path
target_compile_definitions(${target} PRIVATE WMLOCO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(TARGET mujoco::mujoco)
  target_link_libraries(${target} PRIVATE mujoco::mujoco)
  target_compile_definitions(${target} PRIVATE WMLOCO_HAVE_MUJOCO=1)
endif()
