# Autoware's control command types (Control, Lateral, Longitudinal), field for field as autowarefoundation/autoware_msgs defines them, so ev_plant's tests can speak to its Autoware adapter without an Autoware installation.
cmake_minimum_required(VERSION 3.10)
project(autoware_control_msgs C CXX)
set(INTERFACE_DEPENDENCIES builtin_interfaces)
include("${CMAKE_CURRENT_SOURCE_DIR}/../interface_package.cmake")
