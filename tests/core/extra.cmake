# the PNG writer against an independent decoder: wmloco_png_dump writes PNGs and the pixels they
# hold, png_check.py decodes them with Python's zlib (standard library only) and compares
add_executable(wmloco_png_dump ${dir}/png_dump.cpp)
target_link_libraries(wmloco_png_dump PRIVATE wmloco_dev)
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
  add_test(NAME core.png_decodes_with_python_zlib
    COMMAND ${Python3_EXECUTABLE} ${dir}/png_check.py $<TARGET_FILE:wmloco_png_dump>
            ${CMAKE_CURRENT_BINARY_DIR}/png_check)
  set_tests_properties(core.png_decodes_with_python_zlib PROPERTIES LABELS "unit;core")
endif()
# building the module's tests (e.g. scripts/sanitize.sh core) builds the helper its CTest runs
add_dependencies(${target} wmloco_png_dump)
