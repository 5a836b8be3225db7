# tier4_vehicle_msgs/BatteryStatus, field for field as tier4/tier4_autoware_msgs defines it: the battery charge Autoware's vehicle interfaces report.
cmake_minimum_required(VERSION 3.10)
project(tier4_vehicle_msgs C CXX)
set(INTERFACE_DEPENDENCIES builtin_interfaces)
include("${CMAKE_CURRENT_SOURCE_DIR}/../interface_package.cmake")
