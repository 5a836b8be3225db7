# tf2_msgs/TFMessage only (no PyPI wheel carries it), field for field as ros2/geometry2 defines it.
cmake_minimum_required(VERSION 3.10)
project(tf2_msgs C CXX)
set(INTERFACE_DEPENDENCIES geometry_msgs)
include("${CMAKE_CURRENT_SOURCE_DIR}/../interface_package.cmake")
