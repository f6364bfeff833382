cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

# tf2_msgs has no PyPI wheel: this package generates upstream's TFMessage (ros2/geometry2,
# Jazzy) from the identical definition, so its type hash and wire format are upstream's.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
