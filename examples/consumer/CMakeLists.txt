# A downstream project: what a user writes to consume an installed wmloco.
cmake_minimum_required(VERSION 3.21)
project(wmloco_consumer LANGUAGES CXX)
find_package(wmloco CONFIG REQUIRED)
add_executable(wmloco_consumer main.cpp)
target_link_libraries(wmloco_consumer PRIVATE wmloco::wmloco)
