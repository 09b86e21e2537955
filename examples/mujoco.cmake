# bind_mujoco runs the locomotion task on MuJoCo: link it when MuJoCo is found (otherwise it
# builds as a stub that prints a skip note). Included by examples/CMakeLists.txt.
if(TARGET bind_mujoco AND TARGET mujoco::mujoco)
  target_link_libraries(bind_mujoco PRIVATE mujoco::mujoco)
  target_compile_definitions(bind_mujoco PRIVATE WMLOCO_HAVE_MUJOCO=1)
endif()
