cmake_minimum_required(VERSION 3.8)
project(use_mini_decision_msgs C CXX)

find_package(ament_cmake REQUIRED)
find_package(mini_decision_msgs REQUIRED)
find_package(rosidl_typesupport_cpp REQUIRED)
find_package(rosidl_typesupport_introspection_cpp REQUIRED)

# The same programs tests/interop/rosidl_check.sh builds by hand, here found
# through the installed package as any node's CMakeLists would.
get_filename_component(here "${CMAKE_CURRENT_SOURCE_DIR}" REALPATH)
set(shared ${here}/../../rosidl)
add_executable(use_msgs_c ${shared}/use_msgs.c)
target_link_libraries(use_msgs_c ${mini_decision_msgs_TARGETS})
add_executable(use_msgs_cpp ${shared}/use_msgs.cpp)
target_link_libraries(use_msgs_cpp ${mini_decision_msgs_TARGETS})
add_executable(typesupport typesupport.cpp)
target_link_libraries(typesupport ${mini_decision_msgs_TARGETS})
ament_target_dependencies(typesupport rosidl_typesupport_cpp rosidl_typesupport_introspection_cpp)

install(TARGETS use_msgs_c use_msgs_cpp typesupport DESTINATION lib/${PROJECT_NAME})
ament_package()
